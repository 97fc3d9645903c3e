#pragma once
// The controllers of section 3 behind one interface. Every controller returns tau_u [us], the
// command relative to tau_ESC0 (eq. 30), *before* the actuator chain (saturation, rate limit,
// finite check). Sign convention of the paper: e = z - z_d (eq. 4, eq. 14).

#include <array>
#include <limits>
#include <memory>
#include <string>

#include "duav/controller_telemetry.hpp"
#include "duav/counters.hpp"
#include "duav/fuzzy.hpp"
#include "duav/reference.hpp"

namespace duav {

struct ControllerInput {
  double t_s = 0.0;
  double dt_s = 0.0;       ///< time since the previous update (the sample time)
  double z_mm = 0.0;       ///< measured altitude
  double zdot_mm_s = 0.0;  ///< estimated vertical velocity
  ReferenceSample ref;
};

/// The controller's *nominal* model of eq. (1)-(2); it may differ from the simulated plant
/// (robustness studies).
struct ControllerModel {
  double b_mm_s2_per_us = 0.024674;
  double c_mm_s2 = -0.442705;
  double friction_accel_mm_s2 = 0.0;  ///< fbar_b / m in mm/s^2 (eq. 2)
};

class Controller {
 public:
  virtual ~Controller() = default;
  virtual const char* name() const = 0;  ///< "pid", "smc", "fsmfc" or "external"
  virtual void reset() = 0;
  /// One control sample. Returns tau_u [us].
  virtual double update(const ControllerInput& in) = 0;
  /// The tau_u the actuator chain actually applied after the last update (for anti-windup).
  virtual void on_applied(double /*tau_u_applied_us*/) {}
  virtual const ControllerTelemetry& telemetry() const = 0;
  /// Counters for summary.json (an external controller's missed and rejected replies).
  virtual Counters counters() const { return {}; }
  /// True once the controller can no longer command the vehicle (an external controller that
  /// stopped answering); the loop then aborts into the failsafe landing with fault() as reason.
  virtual bool faulted() const { return false; }
  virtual std::string fault() const { return {}; }
};

// ---------------------------------------------------------------------------------------------
// PID, section 3.2, parallel form:  tau_u = -(K_p e + K_I int e dt + K_D e')

enum class AntiWindup {
  kNone,
  kConditional,  ///< freeze the integrator while the command is saturated in the same direction
  /// Astrom-Hagglund tracking. With u_I = -K_I int e dt the integral of e gains
  /// (requested - applied) * dt / (K_I * T_t) per sample, which drives u_I toward what the
  /// actuator delivers; no effect when K_I = 0.
  kBackCalculation,
};

struct PidParams {
  double kp_us_per_mm = 2.809;    ///< Table 3
  double ki_us_per_mm_s = 0.118;  ///< Table 3
  double kd_us_s_per_mm = 4.858;  ///< Table 3
  /// First-order filter on the derivative term, time constant in s; 0 = unfiltered.
  double derivative_filter_time_constant_s = 0.0;
  AntiWindup anti_windup = AntiWindup::kConditional;
  double back_calculation_time_s = 1.0;  ///< T_t for kBackCalculation
  /// Feed the nominal hover command -c/b forward (0 at zero error otherwise; eq. 30 starts at 0).
  bool hover_feedforward = false;
  ControllerModel model;  ///< only for hover_feedforward
};

struct PidGains {
  double kp = 0.0, ki = 0.0, kd = 0.0;
};

/// Table 1's Ziegler-Nichols formula: K_p = 0.3053 T/L, K_I = 0.0787 L, K_D = 3.2384 L.
PidGains ziegler_nichols_table1(double delay_L_s, double time_constant_T_s);

// ---------------------------------------------------------------------------------------------
// Classical SMC, section 3.1, eq. (4)-(10).

/// What the leading 1/b of eq. (9) multiplies. kWholeLaw: solving eq. (7) = eq. (12) for tau gives
/// tau = (1/b)(z_d'' - c - f_b - delta_1 sign(sigma_1) - k_1 e_1'), the only reading under which
/// eq. (12) holds. kReferenceOnly: the literal typesetting, (1/b) z_d'' only.
enum class InverseGainScope { kWholeLaw, kReferenceOnly };

struct SmcParams {
  double k1_per_s = 0.126;      ///< Table 3, eq. (5)
  double delta1_mm_s2 = 0.705;  ///< Table 3, eq. (9)
  InverseGainScope inverse_b_scope = InverseGainScope::kWholeLaw;
  bool compensate_friction = true;  ///< subtract the nominal f_b(z') as eq. (9) does
  ControllerModel model;
};

// ---------------------------------------------------------------------------------------------
// F-SMFC, section 3.3, eq. (14)-(28).

/// How the virtual input tau_v = z'' of eq. (23)-(24) becomes tau_u. kInverseDynamics inverts the
/// nominal eq. (1): tau_u = (tau_v - c - f_b(z')) / b. kDirect applies tau_v as tau_u unchanged.
enum class VirtualInputMapping { kInverseDynamics, kDirect };

/// Input of the fuzzy scheduler: |e2| (Table 3's breakpoints are all >= 0) or the signed e2.
enum class FuzzyInput { kAbsError, kError };

/// Which sliding surface sigma_2 the reaching law of eq. (21) acts on (docs/controllers.md,
/// "Readings of the F-SMFC surface"). Each gives tau_v from sigma_2' = -delta_2 phi(sigma_2) with
/// z'' = tau_v (eq. 23).
enum class FsmfcSurface {
  /// Eq. (16) and (24) as printed: sigma_2 = e2' + k2 int e2, tau_v = z_d'' - k2 e2 - delta_2 phi.
  /// Its surface e2'' + k2 e2 = 0 is undamped.
  kPrinted,
  /// Eq. (17)'s surface: sigma_2 = e2' + k2 e2, tau_v = z_d'' - k2 e2' - delta_2 phi. No position
  /// stiffness except through delta_2 phi, whose slope is 0 at sigma_2 = 0.
  kDerivative,
  /// Remark 3 made Hurwitz, eq. (16)'s integral kept: sigma_2 = e2' + lambda e2 + k2 int e2,
  /// tau_v = z_d'' - lambda e2' - k2 e2 - delta_2 phi, lambda of fsmfc_damping_lambda().
  kDamped,
};

struct FsmfcParams {
  double xi2_mm_s = 360.0;                        ///< eq. (19), Table 3
  SugenoParams k_schedule;                        ///< eq. (28), Fig. 6, Table 3
  SugenoParams delta_schedule;                    ///< eq. (27), Fig. 7, Table 3
  double k2_min = 12.5, k2_max = 13.2;            ///< eq. (25), Table 3
  double delta2_min = 0.003, delta2_max = 0.004;  ///< eq. (26), Table 3
  FuzzyInput fuzzy_input = FuzzyInput::kAbsError;
  VirtualInputMapping mapping = VirtualInputMapping::kInverseDynamics;
  bool compensate_friction = true;
  FsmfcSurface surface = FsmfcSurface::kPrinted;
  /// T_L of kDamped [s]: the longest first-order lag 1/(T_L s + 1) in the loop (actuator or
  /// sensor) that the damped surface must tolerate; 1 s is section 4's filter. 0 = critically
  /// damped only.
  double tolerated_lag_s = 1.0;
  ControllerModel model;
};

/// lambda of FsmfcSurface::kDamped for a scheduled k2 [1/s]: max(2 sqrt(k2), 2 T_L k2). The first
/// term makes e2'' + lambda e2' + k2 e2 critically damped (a stable node); the second keeps
/// s^2 (T_L s + 1) + lambda s + k2 Hurwitz with a gain margin of 2 on k2 (Routh: lambda > T_L k2).
double fsmfc_damping_lambda(double k2_per_s2, double tolerated_lag_s);

/// Table 3's F-SMFC parameters, with delta_M = [0.003, 0.0035, 0.004] (the paper lists only the
/// bounds; see docs/controllers.md).
FsmfcParams paper_fsmfc_params();

std::unique_ptr<Controller> make_pid(const PidParams& params);
std::unique_ptr<Controller> make_smc(const SmcParams& params);
std::unique_ptr<Controller> make_fsmfc(const FsmfcParams& params);

}  // namespace duav
