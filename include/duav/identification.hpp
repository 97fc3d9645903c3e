#pragma once
// System identification of eq. (1)-(2): b, c and the friction fbar_b from a logged experiment,
// by linear least squares in the *position* domain (no numerical differentiation of noisy z).
//
// The experiment (duav_run --identify, simulation or rig): the vehicle lifts off under a light
// PD stabiliser, then an excitation (a PRBS and/or steps in tau_u) is added to the command.
//
// The fit. Within a stretch of data where the vehicle is airborne and moves in one direction
// (sign s of z' known and constant), eq. (1) with the zero-order-held command tau_u,k integrates
// exactly, for every sample k of the stretch starting at k0:
//
//   z_k = z0 + v0 (t_k - t_k0) + b U_k + (c - s F) (t_k - t_k0)^2 / 2 + e_k
//   U_k = the double integral of the held tau_u from t_k0 to t_k (exact for a staircase)
//   F   = fbar_b / m, the friction acceleration of eq. (2) in mm/s^2
//
// with measurement noise e_k (d_s of eq. 3) and the stretch's unknown z0, v0 (and, for each known
// frequency w of a periodic d_sys, -(A_s sin w t_k + A_c cos w t_k) / w^2). The nuisance
// (z0, v0) of every stretch is projected out (Frisch-Waugh-Lovell), which leaves an ordinary
// least-squares problem in theta = (b, c, F), solved by SVD. Standard errors are the usual
// sigma^2 (X'X)^-1 with sigma^2 = RSS / (N - 3 - 2 J), J stretches: valid for white measurement
// noise, which the position-domain residual is (the regressor at k uses commands before k only).
// c and F are separable only across stretches of both directions, b from c only if tau_u varies;
// where the data cannot separate them the fit throws duav::Error saying which and why.

#include <Eigen/Dense>

#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "duav/config.hpp"
#include "duav/controller.hpp"
#include "duav/process.hpp"
#include "duav/telemetry.hpp"

namespace duav {

// ---------------------------------------------------------------------------------------------
// The identification experiment.

/// Maximum-length pseudo-random binary sequence from a Fibonacci LFSR of `order` bits: period
/// 2^order - 1 bits, 2^(order-1) of them ones. Values +-amplitude_us, one bit per bit_time_s.
struct PrbsParams {
  double amplitude_us = 0.0;  ///< 0 = no PRBS
  double bit_time_s = 1.0;
  int order = 9;           ///< 2..20
  std::uint32_t seed = 1;  ///< initial register, nonzero in its low `order` bits
};

class Prbs {
 public:
  explicit Prbs(PrbsParams params);  ///< throws std::invalid_argument on a bad order or seed
  /// +1 or -1 for bit n (periodic).
  int bit(std::int64_t n) const;
  /// The signal at time t_s after the start: +-amplitude_us, held for bit_time_s.
  double at(double t_s) const;
  std::size_t period() const { return bits_.size(); }

 private:
  PrbsParams params_;
  std::vector<std::int8_t> bits_;
};

/// An offset added to tau_u from t_s on (until the next step).
struct InputStep {
  double t_s = 0.0;
  double offset_us = 0.0;
};

/// The light PD loop that keeps the vehicle in the air and inside the rig while the excitation
/// runs: tau_u = u_hover - kp (z - z_d) - kd v, with v a first-order-filtered difference of the
/// measured z. The filter keeps the measurement noise from feeding back into the command at the
/// sample rate, which would correlate the regressors with the noise.
struct StabiliserParams {
  double setpoint_mm = 300.0;
  double lift_time_s = 30.0;  ///< the setpoint is reached by a ramp from the initial altitude
  double kp_us_per_mm = 0.5;
  double kd_us_s_per_mm = 10.0;
  double velocity_filter_time_constant_s = 0.5;
};

struct ExcitationParams {
  double start_s = 40.0;  ///< the excitation is added from here on
  PrbsParams prbs{20.0, 1.0, 9, 1};
  std::vector<InputStep> steps;  ///< times relative to start_s
};

struct IdentificationExperimentParams {
  double duration_s = 300.0;
  /// Prior guess of the model for the hover command -c/b (the values being identified).
  ControllerModel prior;
  StabiliserParams stabiliser;
  ExcitationParams excitation;
};

/// The experiment's command law as a duav::Controller: hover feed-forward from the prior, the
/// stabiliser on the loop's reference, plus the excitation. Name "identification".
std::unique_ptr<Controller> make_excitation_controller(const IdentificationExperimentParams& p);

/// The reference the stabiliser tracks: a ramp from z0_mm to the setpoint over lift_time_s, then
/// a hold until duration_s.
std::vector<Waypoint> identification_waypoints(const IdentificationExperimentParams& p,
                                               double z0_mm);

// ---------------------------------------------------------------------------------------------
// Data and fit.

struct IdentificationSample {
  double t_s = 0.0;
  double z_mm = 0.0;      ///< measured altitude at t_s
  double tau_u_us = 0.0;  ///< command applied (zero-order hold) from t_s to the next sample
  bool valid = true;      ///< false: stale or failsafe telemetry, or outside the running phase
  double z_true_mm = std::numeric_limits<double>::quiet_NaN();  ///< simulation only
};

struct IdentificationData {
  std::vector<IdentificationSample> samples;  ///< strictly increasing t_s
};

/// Collects IdentificationData from the experiment loop's ticks (running phase only).
class IdentificationRecorder final : public TelemetrySink {
 public:
  void on_run_start(const RunInfo&) override {}
  void on_tick(const TickRecord& tick) override;
  void on_phase(const PhaseEvent&) override {}
  void on_run_end(const RunSummary&) override {}
  const IdentificationData& data() const { return data_; }

 private:
  IdentificationData data_;
};

struct FitParams {
  enum class Friction {
    kEstimate,  ///< F is a parameter
    kFixed,     ///< F = fixed_friction_accel_mm_s2, known
  };
  Friction friction = Friction::kEstimate;
  double fixed_friction_accel_mm_s2 = 0.0;
  /// Half-width of the centred local line fit that estimates z' for the direction test.
  double velocity_half_window_s = 0.5;
  /// The direction counts as known where |z'| exceeds this many standard errors of its estimate
  /// and min_speed_mm_s.
  double sign_confidence = 5.0;
  double min_speed_mm_s = 0.2;
  double min_stretch_s = 2.0;     ///< shorter stretches are dropped
  double ground_z_mm = 0.0;       ///< samples within contact_margin_mm of either stop are
  double top_stop_z_mm = 1000.0;  ///< dropped (the contact forces are not in eq. 1)
  double contact_margin_mm = 10.0;
  /// Known frequencies of a periodic d_sys (eq. 3; eq. 29 has 1 rad/s): each adds a sine and a
  /// cosine amplitude to the fit, so that the disturbance does not bias b, c and F.
  std::vector<double> disturbance_frequencies_rad_s;
  /// Rig effects (docs/model.md, "Rig effects") to fit beside b, c and F, each one more column:
  ///   kThrustCurvature  a_2 of A(p) = c + b tau_u + a_2 tau_u^2: regressor the double integral
  ///                     of tau_u^2 (exact for the held command, like U);
  ///   kDragLinear       k_1 of D = k_1 z': regressor -(integral of the measured z), whose
  ///                     z0 t part the stretch's line absorbs;
  ///   kMotorLag         refused: T_m enters z through exp(-t/T_m), not linearly.
  enum class Term { kThrustCurvature, kDragLinear, kMotorLag };
  std::vector<Term> terms;
};

/// An extended term's estimate with its significance: a two-sided test of "the term is 0" at
/// the 5 % level, |value / std_error| > 1.96 (the t distribution with this many degrees of
/// freedom is the normal one to 1e-3).
struct TermEstimate {
  FitParams::Term term = FitParams::Term::kThrustCurvature;
  std::string name;  ///< the config key it fills, e.g. "curvature_mm_s2_per_us2"
  double value = 0.0, std_error = 0.0;
  double t_ratio() const { return std_error > 0.0 ? value / std_error : 0.0; }
  bool significant() const { return std::fabs(t_ratio()) > 1.96; }
};

struct Estimate {
  double value = 0.0;
  double std_error = 0.0;
};

/// d(t) = sine sin(w t) + cosine cos(w t), in mm/s^2, one per fitted frequency.
struct DisturbanceEstimate {
  double frequency_rad_s = 0.0;
  Estimate sine_mm_s2, cosine_mm_s2;
};

struct Stretch {
  std::size_t first = 0, last = 0;    ///< sample indices, inclusive
  int direction = 0;                  ///< sign of z'
  double z0_mm = 0.0, v0_mm_s = 0.0;  ///< fitted initial conditions
};

struct IdentificationResult {
  Estimate b_mm_s2_per_us;
  Estimate c_mm_s2;
  Estimate friction_accel_mm_s2;  ///< F = fbar_b / m; std_error 0 when fixed
  bool friction_estimated = true;
  std::vector<DisturbanceEstimate> disturbance;
  std::vector<TermEstimate> terms;  ///< FitParams::terms, in their order
  /// Covariance of (b, c, F, A_sin1, A_cos1, ..., terms) in parameter_names' order (the F row and
  /// column are zero when F is fixed).
  Eigen::MatrixXd covariance;
  std::vector<std::string> parameter_names;
  double residual_std_mm = 0.0;        ///< sqrt(RSS / dof)
  double noise_std_estimate_mm = 0.0;  ///< from second differences of z, independent of the fit
  std::size_t samples_used = 0;
  std::size_t dof = 0;
  double condition_number = 0.0;  ///< of the column-scaled reduced regressor matrix
  std::vector<Stretch> stretches;
  /// Per sample: the fitted z (NaN outside the stretches) and the stretch index (-1 outside).
  std::vector<double> fitted_z_mm;
  std::vector<int> stretch_of_sample;
  std::vector<double> velocity_estimate_mm_s;

  /// fbar_b [N] of eq. (2) for a known mass: F [mm/s^2] * m [kg] / 1000.
  Estimate friction_force_N(double mass_kg) const;
};

/// The least-squares fit described at the top of this header. Throws duav::Error when the data
/// cannot identify the parameters (no usable stretch, constant tau_u, one direction only, rank
/// deficiency), naming the cause.
IdentificationResult fit_plant_model(const IdentificationData& data, const FitParams& params);

/// Robust estimate of white measurement noise: the median absolute second difference of z,
/// which for smooth motion is the noise's, scaled for a Gaussian (6 sigma^2 per difference).
/// 0 for noise-free quantised data, whose error is not white.
double estimate_noise_std_mm(const std::vector<double>& z_mm);

/// A `plant:` YAML section holding the identified b, c and fbar_b (mass as given), commented
/// with the standard errors, for a config (see docs/identification in the report).
std::string identified_plant_yaml(const IdentificationResult& result, double mass_kg,
                                  const std::string& provenance);

/// The parameters a simulation really used, to compare with (simulated data only).
struct TruePlant {
  double b_mm_s2_per_us = 0.0, c_mm_s2 = 0.0, friction_accel_mm_s2 = 0.0;
  /// The sine and cosine amplitudes of d_sys at each fitted frequency (0 where it has none).
  std::vector<DisturbanceEstimate> disturbance;
};

/// The truth of a simulated experiment: the config's plant and its disturbance terms at the
/// fitted frequencies (a sine term A sin(w t + phi) is A cos(phi) sin + A sin(phi) cos).
TruePlant true_plant_of(const ExperimentConfig& config, const std::vector<double>& frequencies);

/// Writes identification.csv (t_s, z_mm, tau_u_us, valid, z_true_mm, zdot_estimate_mm_s,
/// stretch, z_fit_mm, residual_mm), identification.json (estimates, standard errors,
/// covariance, fit quality, and with `truth` the true values and z-scores) and
/// plant_identified.yaml into `dir` (created). Throws duav::Error when a file cannot be written.
void write_identification_outputs(const std::string& dir, const IdentificationData& data,
                                  const IdentificationResult& result, double mass_kg,
                                  const std::string& provenance,
                                  const std::optional<TruePlant>& truth,
                                  const Counters& process_counters = {});

/// The recorded data alone, without fit columns (when a fit fails, for inspection), as
/// <dir>/<file_name>.
void write_identification_data(const std::string& dir, const IdentificationData& data,
                               const std::string& file_name = "identification.csv");

// ---------------------------------------------------------------------------------------------
// The experiment file (configs/experiments/identify_*.yaml), keys:
//   config: ../sim_fsmfc.yaml      # the experiment config: plant, noise, actuator, sample time
//   set: [noise.std_mm=0.5]        # overrides of that config
//   experiment: {duration_s, prior: {b_mm_s2_per_us, c_mm_s2}, stabiliser: {...},
//                excitation: {start_s, prbs: {...}, steps: [[t_s, offset_us], ...]}}
//   fit: {friction: estimate|fixed, friction_force_N (fixed), velocity_half_window_s,
//         sign_confidence, min_speed_mm_s, min_stretch_s, contact_margin_mm,
//         disturbance_frequencies_rad_s: [1.0],
//         terms: [thrust_curvature, drag_linear]}   # rig effects (FitParams::Term); motor_lag
//                                                   # is refused with the reason

struct IdentificationSpec {
  std::string source_file;
  std::string config_path;  ///< resolved against the file; empty when it names none
  std::vector<std::string> overrides;
  IdentificationExperimentParams experiment;
  bool prior_given = false;  ///< else the config's controller model is the prior
  FitParams fit;
  std::optional<double> fixed_friction_force_N;  ///< fit.friction: fixed; else the config's
};

/// Parses the file; relative paths resolve against base_dir. Throws ConfigError.
IdentificationSpec parse_identification_spec(const std::string& yaml_text,
                                             const std::string& source_name,
                                             const std::string& base_dir);
IdentificationSpec load_identification_spec(const std::string& path);
/// Fills what the spec takes from the experiment config: the prior (controller model), the
/// stops for the fit, and the fixed friction (plant.friction_force_N / mass).
void complete_from_config(IdentificationSpec& spec, const ExperimentConfig& config);

}  // namespace duav
