#pragma once
// Reaction-curve tuning (section 3.2, Table 1): a step test, a first-order-plus-dead-time
// (FOPDT) model of its response,
//
//   y(t) = y0 + K du (1 - exp(-(t - t_step - L) / T))   for t >= t_step + L, else y0,
//
// fitted by the tangent method and by nonlinear least squares, and the PID gains of Table 1's
// formula (ziegler_nichols_table1, controller.hpp) and of the classic Ziegler-Nichols
// reaction-curve table.
//
// duav's plant of eq. (1) is a double integrator: its altitude has no open-loop reaction curve
// (a step in tau_u gives a parabola). The step test therefore runs under a light stabilising PD
// loop (the same as identification's) and steps tau_u on top of it; the reaction curve is that
// of the stabilised vehicle, from tau_u to z, and K is in mm/us. Because the stabiliser acts on
// the same error e = z - z_d as the PID, a PID tuned for the stabilised vehicle plus the
// stabiliser is again a PID on the bare vehicle, with the gains added (tuned_pid_gains).

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "duav/controller.hpp"
#include "duav/identification.hpp"

namespace duav {

struct FopdtModel {
  double y0 = 0.0;      ///< output before the step
  double gain_K = 0.0;  ///< steady-state change per unit input step
  double delay_L_s = 0.0;
  double time_constant_T_s = 0.0;
  /// The model's output at time t for an input step of du at t_step.
  double response(double t_s, double t_step_s, double du) const;
};

/// A recorded step test: output samples and the input step.
struct StepResponse {
  std::vector<double> t_s;
  std::vector<double> y;
  double t_step_s = 0.0;
  double du = 0.0;  ///< size of the input step (nonzero)
};

struct FopdtFit {
  FopdtModel model;
  /// One-sigma standard errors (least squares only; zeros for the tangent method).
  FopdtModel std_error;
  double rmse = 0.0;  ///< of the model against the data after the step
  std::string method;
  // Tangent construction, for the figure: the steepest point and its slope.
  double inflection_t_s = 0.0, inflection_y = 0.0, max_slope = 0.0;
};

struct TangentParams {
  /// Half-width of the centred local line fit that estimates the slope (noise suppression).
  double slope_half_window_s = 0.5;
  /// y0 is the mean over this long before the step; the final value the mean over the last
  /// settle_window_s of the record.
  double baseline_window_s = 5.0;
  double settle_window_s = 10.0;
  /// The record counts as settled unless the output's slope over the final window, times the
  /// record length after the step, exceeds this fraction of the total change and the slope is
  /// significant (beyond three standard errors: measurement noise alone does not unsettle it).
  double settled_fraction = 0.05;
};

/// The tangent method: the tangent at the steepest point of the response meets the initial
/// value at t_step + L and the final value at t_step + L + T; K = (y_final - y0) / du.
/// Throws duav::Error when the response has not settled (an integrating process has no final
/// value; stabilise it) or does not move.
FopdtFit fit_fopdt_tangent(const StepResponse& data, const TangentParams& params = {});

/// Levenberg-Marquardt (Eigen) on (y0, K, L, T) starting from `initial` (e.g. the tangent fit),
/// with standard errors from the Jacobian at the optimum. Throws duav::Error on failure.
FopdtFit fit_fopdt_least_squares(const StepResponse& data, const FopdtModel& initial);

/// The classic Ziegler-Nichols reaction-curve table (Ziegler & Nichols 1942) for a FOPDT model:
///   P:   K_p = T / (K L)
///   PI:  K_p = 0.9 T / (K L),  T_i = L / 0.3
///   PID: K_p = 1.2 T / (K L),  T_i = 2 L,  T_d = 0.5 L
/// returned in duav's parallel form K_I = K_p / T_i, K_D = K_p T_d.
enum class ZnController { kP, kPI, kPID };
PidGains ziegler_nichols_classic(const FopdtModel& model, ZnController kind = ZnController::kPID);

// ---------------------------------------------------------------------------------------------
// The step test on a Process (simulation or rig).

struct StepTestParams {
  double duration_s = 200.0;
  double step_time_s = 100.0;  ///< the vehicle settles at the setpoint before this
  double step_us = 40.0;       ///< added to tau_u from step_time_s on
  ControllerModel prior;       ///< hover feed-forward -c/b
  /// The light PD loop; kp = kd = 0 makes the test open loop (for self-regulating processes).
  StabiliserParams stabiliser;
};

/// The step test's command law (a duav::Controller named "step_test"): hover feed-forward,
/// stabiliser and the step.
std::unique_ptr<Controller> make_step_test_controller(const StepTestParams& params);

/// The gains to fly: the rule's gains for the stabilised vehicle plus the stabiliser's (which
/// acted on the same error), so that the PID alone reproduces the loop the rule assumed.
PidGains tuned_pid_gains(const PidGains& rule_gains, const StabiliserParams& stabiliser);

// ---------------------------------------------------------------------------------------------
// The experiment file (configs/experiments/tune_zn_*.yaml), keys:
//   config: ../sim_pid.yaml   # the experiment config
//   set: [...]                # overrides of that config
//   step_test: {duration_s, step_time_s, step_us, prior: {...}, stabiliser: {...}}
//   fit: {slope_half_window_s, baseline_window_s, settle_window_s, settled_fraction}

struct StepTestSpec {
  std::string source_file;
  std::string config_path;
  std::vector<std::string> overrides;
  StepTestParams test;
  bool prior_given = false;
  TangentParams tangent;
};

StepTestSpec parse_step_test_spec(const std::string& yaml_text, const std::string& source_name,
                                  const std::string& base_dir);
StepTestSpec load_step_test_spec(const std::string& path);
/// The prior from the config's controller model unless the file gives one.
void complete_from_config(StepTestSpec& spec, const ExperimentConfig& config);

/// Everything --tune-zn derives from one step test.
struct TuningResult {
  StepResponse response;
  FopdtFit tangent;
  std::optional<FopdtFit> least_squares;  ///< absent when it failed (least_squares_error says why)
  std::string least_squares_error;
  const FopdtModel& model() const { return least_squares ? least_squares->model : tangent.model; }
  PidGains table1;         ///< Table 1's formula at the model's L and T, as printed
  PidGains classic_rule;   ///< classic ZN PID for the stabilised vehicle
  PidGains classic_total;  ///< classic_rule plus the stabiliser: the gains to fly
};

/// Fits (tangent, then least squares from it) and computes both rules' gains.
TuningResult tune_from_step_test(const IdentificationData& data, const StepTestSpec& spec);

/// Writes step_response.csv (t_s, z_mm, tangent_fit_mm, lsq_fit_mm), tune_zn.json and two
/// runnable PID configs derived from `config` (the step test's experiment config):
/// pid_table1.yaml (Table 1 through controller.pid.ziegler_nichols) and pid_zn_classic.yaml
/// (the classic gains plus the stabiliser). Throws duav::Error on a write failure.
void write_tuning_outputs(const std::string& dir, const TuningResult& result,
                          const StepTestSpec& spec, const ExperimentConfig& config);

/// The step response of a recorded test (valid samples from baseline_window_s before the step).
StepResponse step_response_from(const IdentificationData& data, const StepTestParams& test,
                                const TangentParams& tangent);

}  // namespace duav
