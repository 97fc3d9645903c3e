#pragma once
// The vertical dynamics of the ducted-fan UAV, eq. (1)-(3) of Tran et al. 2021, with the
// actuator and the test rig's mechanical limits. Units throughout (see docs/model.md for the
// evidence): altitude z in mm, time in s, ESC command in PWM microseconds.
//
//   z'' = b * tau_u + c + f_b(z') + d_sys(t)                       eq. (1), (3)
//   f_b(z') = -(fbar_b / m) * sign(z')                             eq. (2)
//   tau_u   = tau_ESC - tau_ESC0                                    eq. (30): tau_ESC(0) = 1580 us
//
// Sensing noise d_s of eq. (3) is applied to the measurement only (SimulatedProcess), never to the
// dynamics.

#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

namespace duav {

/// Where the paper's 1/(T s + 1) low-pass filter sits (section 4, "the low pass filter is chosen
/// as 1/(s+1)"). Default kNone, the reading of the paper configs configs/sim_*.yaml, chosen with
/// Table 4 in view: PID and SMC land near it, in its order, only without the filter, and a lag
/// inside the loop (kActuator, kSensor) makes the paper's F-SMFC unstable. kReference, a
/// prefilter on z_d outside the loop, is the documented alternative (docs/model.md).
enum class LagPlacement {
  kNone,       ///< no filter
  kReference,  ///< prefilter on the reference; the plant itself has no lag (the loop applies it)
  kActuator,   ///< ESC/motor/thrust lag: the plant sees the filtered PWM
  kSensor,     ///< the altitude sensor's output is the filtered altitude
};

struct LagParams {
  LagPlacement placement = LagPlacement::kNone;
  double time_constant_s = 1.0;  ///< T in 1/(T s + 1); section 4 gives T = 1 s
};

/// The thrust map: z'' contributed by the ESC command p (the PWM the thrust follows), in mm/s^2,
/// everything of eq. (1) except friction and d_sys. docs/model.md, "Rig effects".
struct ThrustMap {
  enum class Kind {
    kLinear,      ///< eq. (1): b (p - tau_ESC0) + c, from PlantParams::b_mm_s2_per_us, c_mm_s2
    kPolynomial,  ///< sum_k a_k (p - tau_ESC0)^k, a_0 in mm/s^2, a_k in mm/s^2 per us^k
    kTable,       ///< a load-cell table: thrust T(p) in kgf, z'' = g (T(p)/m - 1)
  };
  Kind kind = Kind::kLinear;
  std::vector<double> coefficients;      ///< kPolynomial: a_0, a_1, a_2, ... (at least quadratic)
  std::vector<double> table_pwm_us;      ///< kTable: strictly increasing PWM
  std::vector<double> table_thrust_kgf;  ///< kTable: strictly increasing thrust
};

/// The rig effects eq. (1) leaves out; each is off by default (docs/model.md, "Rig effects").
struct RigEffects {
  ThrustMap thrust;
  /// First-order motor/ESC lag T_m p' = p_in - p, separate from the paper's 1/(T s + 1); 0 = off.
  double motor_lag_time_constant_s = 0.0;
  /// Aerodynamic drag -(k_1 z' + k_2 z'|z'|): k_1 in 1/s, k_2 in 1/mm; 0 = off.
  double drag_linear_per_s = 0.0;
  double drag_quadratic_per_mm = 0.0;
  /// Ground effect (Cheeseman-Bennett): thrust x 1 / (1 - (R / (4 h))^2), h = z + offset the
  /// rotor's height above the ground; off unless enabled.
  bool ground_effect = false;
  double rotor_radius_mm = 205.0;      ///< Table 5: hover (duct) diameter 410 mm
  double rotor_height_at_z0_mm = 0.0;  ///< rotor plane above the ground at z = 0; must be set
  bool any() const {
    return thrust.kind != ThrustMap::Kind::kLinear || motor_lag_time_constant_s > 0.0 ||
           drag_linear_per_s != 0.0 || drag_quadratic_per_mm != 0.0 || ground_effect;
  }
};

/// Standard gravity in the model's units, for the effects that need the thrust's absolute size
/// (load-cell table, ground effect).
constexpr double kStandardGravity_mm_s2 = 9806.65;

/// Parameters of eq. (1)-(2) and of the rig. Validated once by the config loader.
struct PlantParams {
  double b_mm_s2_per_us = 0.024674;  ///< eq. (1), identified (section 2)
  double c_mm_s2 = -0.442705;        ///< eq. (1), identified (section 2)
  double mass_kg = 2.39;             ///< section 4
  /// fbar_b of eq. (2), in N. The paper gives no value; see docs/model.md for the default.
  double friction_force_N = 0.0005;
  double tau_esc0_us = 1580.0;    ///< PWM at which tau_u = 0, eq. (30)
  double ground_z_mm = 0.0;       ///< the vehicle rests on the ground: z >= ground
  double top_stop_z_mm = 1000.0;  ///< the guide bars' top stop: z <= top (laser range 200-1000 mm)
  LagParams lag;
  RigEffects effects;

  /// f_b magnitude in the model's units: fbar_b [N] / m [kg] is m/s^2, times 1000 for mm/s^2.
  double friction_accel_mm_s2() const { return 1000.0 * friction_force_N / mass_kg; }
  /// tau_u that holds the vehicle still in free flight without friction or disturbance: -c/b.
  double hover_tau_u_us() const { return -c_mm_s2 / b_mm_s2_per_us; }
};

/// One additive term of d_sys(t) in eq. (3), in mm/s^2. The paper's eq. (29) is one kSine term
/// with amplitude 0.5 and frequency 1 rad/s.
struct DisturbanceTerm {
  enum class Kind { kSine, kConstant, kStep };
  Kind kind = Kind::kSine;
  double amplitude_mm_s2 = 0.0;
  double frequency_rad_s = 0.0;  ///< kSine only
  double phase_rad = 0.0;        ///< kSine only
  double start_s = 0.0;          ///< kStep: active for start_s <= t < end_s
  double end_s = 1e300;          ///< kStep only
};

/// d_sys(t): the sum of its terms; no terms means no disturbance.
class Disturbance {
 public:
  Disturbance() = default;
  explicit Disturbance(std::vector<DisturbanceTerm> terms) : terms_(std::move(terms)) {}
  double at(double t_s) const;
  const std::vector<DisturbanceTerm>& terms() const { return terms_; }

 private:
  std::vector<DisturbanceTerm> terms_;
};

/// Contact/friction regime of the hybrid plant. Transitions are located by root finding (CVODE)
/// so that the Coulomb sign change is not smeared over a step.
enum class PlantMode : std::uint8_t {
  kFree,       ///< moving, or about to move: kinetic friction opposes z'
  kStuck,      ///< at rest in the air, held by static friction (|net accel| <= fbar_b/m)
  kOnGround,   ///< resting on the ground stop
  kAtTopStop,  ///< pressed against the top stop
};

struct PlantState {
  double t_s = 0.0;
  double z_mm = 0.0;               ///< eq. (30): z(0) = 0
  double zdot_mm_s = 0.0;          ///< eq. (30): z'(0) = 0
  double applied_pwm_us = 1580.0;  ///< PWM the thrust follows (output of the last lag on)
  /// Output of the paper's actuator lag (kActuator) feeding the motor lag; NaN: applied_pwm_us.
  double lagged_command_us = std::numeric_limits<double>::quiet_NaN();
  double sensed_z_mm = 0.0;  ///< sensor output before noise (lag output for kSensor, else z)
  PlantMode mode = PlantMode::kOnGround;
};

enum class IntegratorMethod {
  kCvode,   ///< SUNDIALS CVODE with root finding for friction and contact events (default)
  kRk4,     ///< fixed-step classical RK4 with substeps, for sweeps; events resolved per substep
  kArkode,  ///< SUNDIALS ARKODE explicit Runge-Kutta (Dormand-Prince 5(4)), adaptive, root finding
};

struct IntegratorParams {
  IntegratorMethod method = IntegratorMethod::kCvode;
  /// CVODE and ARKODE tolerances. CVODE restarts at every sample whose command changed (the ZOH
  /// jump) and so starts each sample at order 1: 1e-12 keeps the paper loop within 1e-7 mm RMSE of
  /// the exact ZOH solution (1e-8: 6e-4 mm); docs/model.md, "CVODE".
  double rtol = 1e-12;
  double atol = 1e-12;
  int rk4_substeps = 1;     ///< RK4 steps per control sample
  double max_step_s = 0.0;  ///< CVODE and ARKODE max step; 0 = no limit
};

/// Work counters, for the benchmark and the summary.
struct IntegratorStats {
  std::int64_t steps = 0;
  std::int64_t rhs_evals = 0;
  std::int64_t root_events = 0;
  std::int64_t reinits = 0;
};

/// The continuous plant, advanced under a zero-order-held ESC command.
class Plant {
 public:
  virtual ~Plant() = default;
  virtual void reset(const PlantState& initial) = 0;
  /// Integrates from state().t_s to t_end_s with the commanded PWM held constant (ZOH).
  /// Throws SolverError when the integrator fails.
  virtual void advance_to(double t_end_s, double commanded_pwm_us) = 0;
  virtual const PlantState& state() const = 0;
  virtual IntegratorStats stats() const = 0;
};

/// The thrust map A(p) of the plant model (eq. (1)'s b (p - tau_ESC0) + c or the configured
/// polynomial or table), mm/s^2: what the checks of a config use (the load cell's whole thrust,
/// with the ground effect, is thrust_kgf in duav/plant_thrust.hpp).
double thrust_accel_mm_s2(const PlantParams& params, double pwm_us);
/// The PWM in [lo_us, hi_us] at which A(p) = 0 and rises through it (hover without friction,
/// drag, ground effect or disturbance), or NaN when there is none.
double hover_pwm_us(const PlantParams& params, double lo_us, double hi_us);

std::unique_ptr<Plant> make_plant(const PlantParams& params, const Disturbance& disturbance,
                                  const IntegratorParams& integrator);

}  // namespace duav
