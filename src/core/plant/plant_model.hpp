#pragma once
// The plant model, stated once: the vertical dynamics of eq. (1)-(3) with the rig effects as a
// right-hand side x' = f(t, x, u) over a declared state, and the event (witness) functions of
// the hybrid plant (friction stick/slip, ground and top stops). Every term of the dynamics is
// written here and only here (docs/model.md names each function); the integrators (CVODE,
// ARKODE, RK4) call PlantModel::rhs, PlantModel::net_accel and the event functions and know
// nothing of which terms the model has.
//
// The exact zero-order-hold discretisation (exact_plant.cpp) is a separate oracle for the tests;
// it uses only DisturbanceSplit and ModelConstants of this file.

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "duav/plant.hpp"

namespace duav::detail {

/// Which dynamic element the plant carries for the paper's 1/(T s + 1) filter.
enum class PlantLag { kNone, kActuator, kSensor };

inline PlantLag plant_lag(const LagParams& lag) {
  // Any other placement (no filter, or a filter outside the plant such as on the reference)
  // leaves the plant without a dynamic element between command and thrust or z and sensor.
  if (lag.placement == LagPlacement::kActuator) return PlantLag::kActuator;
  if (lag.placement == LagPlacement::kSensor) return PlantLag::kSensor;
  return PlantLag::kNone;
}

/// d_sys(t) of eq. (3) split into its smooth part (sine terms) and its piecewise-constant part
/// (constant and step terms), with the switching times of the latter.
class DisturbanceSplit {
 public:
  struct Sine {
    double amplitude, omega, phase;
  };
  explicit DisturbanceSplit(const Disturbance& d);
  /// Sum of the sine terms at t, mm/s^2.
  double smooth(double t_s) const {
    double sum = 0.0;
    for (const Sine& s : sines_) sum += s.amplitude * std::sin(s.omega * t_s + s.phase);
    return sum;
  }
  /// Sum of the constant and step terms on the piece that starts at t_s (a step is active on
  /// start_s <= t < end_s, so the value at a switching time belongs to the piece after it).
  double held(double t_s) const;
  /// First switching time strictly after t_s, or +inf.
  double next_switch_after(double t_s) const;
  bool has_smooth() const { return !sines_.empty(); }
  const std::vector<Sine>& sines() const { return sines_; }
  /// Bound on |smooth(t)| for every t: sum |A_i|.
  double smooth_bound() const { return smooth_bound_; }
  /// Bound on |smooth(t + h) - smooth(t)|: sum |A_i| min(2, |w_i| h).
  double smooth_change_bound(double h) const {
    double sum = 0.0;
    for (const Sine& s : sines_) {
      sum += std::abs(s.amplitude) * std::min(2.0, std::abs(s.omega) * h);
    }
    return sum;
  }

 private:
  struct Step {
    double amplitude, start, end;
  };
  std::vector<Sine> sines_;
  std::vector<Step> steps_;
  double constant_ = 0.0;
  double smooth_bound_ = 0.0;
  std::vector<double> switches_;  // sorted, unique
};

/// The plant's parameters in the form the integrators use.
struct ModelConstants {
  explicit ModelConstants(const PlantParams& p);
  double b, c, tau0, friction, ground, top, lag_T;
  PlantLag lag;
};

/// The regime of the hybrid plant and the friction direction that goes with it. In kFree with
/// friction, dir = sign(z') is held fixed between events (it changes only at a located z' = 0
/// event); without friction dir does not matter and is 0.
struct Regime {
  PlantMode mode = PlantMode::kFree;
  int dir = 0;
  /// Whether the free-flight event functions are armed, i.e. use their exact thresholds (see
  /// kVelocityEventTol_mm_s): false right after an event that left the state on the boundary.
  bool armed_velocity = true, armed_ground = true, armed_top = true;
  bool held() const { return mode != PlantMode::kFree; }
};

/// Which event the integrator located; the state is projected accordingly before settle().
enum class EventKind {
  kVelocityZero,  ///< z' reached 0 against the friction direction
  kGroundContact,
  kTopContact,
  kReleaseUp,    ///< net upward acceleration exceeded friction (stuck or on the ground)
  kReleaseDown,  ///< net downward acceleration exceeded friction (stuck or at the top)
};

/// Mode at a point where the vehicle is at (z, zdot) and eq. (1) without friction gives the
/// acceleration a_net. Projects z and zdot onto a stop when it is reached (inelastic contact) and
/// zeroes zdot when the vehicle comes to rest. A vehicle at rest moves only if |a_net| exceeds
/// the static friction fbar_b/m (or, at a stop, if a_net points away from it by more than that).
Regime settle(const ModelConstants& m, double& z, double& zdot, double a_net);

/// The regime after an event of the given kind; z and zdot are projected (contact: onto the
/// stop with zdot = 0; velocity zero: zdot = 0; release: unchanged, zdot = 0).
Regime after_event(const ModelConstants& m, EventKind kind, double& z, double& zdot, double a_net);

/// Whether a held regime must release at a piece boundary where a_net has changed (new command
/// without actuator lag, or a step disturbance switching). Same inequalities as the root
/// functions, so a release the root finder would report is never missed at a boundary.
bool releases(const ModelConstants& m, const Regime& r, double a_net, EventKind* kind);

/// Event re-arming. A state restarted exactly on a boundary (z' = 0 after a reversal or release,
/// z on a stop after lift-off) carries rounding and integration noise of either sign, which could
/// fire the same event again and again at one instant (a Zeno loop: tens of thousands of events at
/// t = 241.5 s of the paper's PID run with friction, without the margins). So after such a restart
/// an event function counts a crossing only beyond a margin, and it is armed (exact threshold)
/// again once the state has moved away from the boundary by more than that margin. The margins, 1
/// nm/s and 1 nm, are far below anything physical and far above that noise.
constexpr double kVelocityEventTol_mm_s = 1e-6;
constexpr double kContactEventTol_mm = 1e-6;

/// Arms every event function whose boundary the state (z, zdot) has left by the margin; with
/// reset = true it first disarms all of them (a regime that has just been entered). Inline:
/// the fixed-step plant calls it after every step of a free flight without friction, where the
/// velocity event (dir = 0) never arms.
inline void arm_events(const ModelConstants& m, Regime& r, double z, double zdot, bool reset) {
  if (reset) r.armed_velocity = r.armed_ground = r.armed_top = false;
  if (r.dir * zdot > kVelocityEventTol_mm_s) r.armed_velocity = true;
  if (z - m.ground > kContactEventTol_mm) r.armed_ground = true;
  if (m.top - z > kContactEventTol_mm) r.armed_top = true;
}

/// Root functions of a regime: values at (z, zdot, a_net). Unused slots are 1 (never a root).
/// Slot 0: z' against dir (free, with friction) or the first release condition; slot 1: ground
/// contact or the second release condition; slot 2: top contact. dirs[] are the crossing
/// directions that count (CVodeSetRootDirection).
constexpr int kNumEventFunctions = 3;
void event_functions(const ModelConstants& m, const Regime& r, double z, double zdot, double a_net,
                     double* g);
void event_directions(const ModelConstants& m, const Regime& r, int* dirs);
EventKind event_kind(const Regime& r, int slot);

/// What is held constant over one piece (a control sample, cut further at the switching times of
/// step disturbances): the zero-order-held command and the constant/step level of d_sys.
struct PieceInput {
  double u = 0.0;       ///< commanded PWM, us
  double d_held = 0.0;  ///< constant and step terms of d_sys on the piece, mm/s^2
};

/// Index of each state in the declared state vector; -1 for a lag that is off.
struct StateLayout {
  static constexpr int kZ = 0, kV = 1;
  int actuator = -1;  ///< the paper's 1/(T s + 1) on the command (LagPlacement::kActuator)
  int motor = -1;     ///< the rig's motor/ESC lag (RigEffects::motor_lag_time_constant_s)
  int sensor = -1;    ///< the paper's 1/(T s + 1) on the altitude (LagPlacement::kSensor)
  int size = 2;
};
constexpr int kMaxStates = 5;
using StateVector = std::array<double, kMaxStates>;

/// The vertical dynamics, eq. (1)-(3) plus the rig effects (docs/model.md):
///
///   z'   = v
///   v'   = a_net(t, x, u) - (fbar_b/m) dir                      (0 in a held regime)
///   a_net = G(z) (g + A(p)) - g  - D(v) + d_sys(t)               eq. (1), (3) and the effects
///   p_a' = (u - p_a) / T            the paper's actuator lag      (LagPlacement::kActuator)
///   p_m' = (p_in - p_m) / T_m       the motor/ESC lag, p_in = p_a or u
///   s'   = (z - s) / T              the paper's sensor lag        (LagPlacement::kSensor)
///
/// with p the PWM the thrust follows (p_m, else p_a, else u), A(p) the thrust map (thrust_accel),
/// G(z) the ground effect (ground_factor; G = 1 when off, and then a_net = A(p) - D(v) + d_sys
/// exactly, without adding and removing g), D(v) the drag (drag).
class PlantModel {
 public:
  PlantModel(const PlantParams& params, const Disturbance& disturbance);

  const ModelConstants& constants() const { return m_; }
  const StateLayout& layout() const { return layout_; }
  const DisturbanceSplit& disturbance_split() const { return d_; }

  /// The input held over the piece that starts at t_s under command u_us.
  PieceInput input(double u_us, double t_s) const { return {u_us, d_.held(t_s)}; }
  /// First time after t_s at which d_sys jumps (a step term switches), or +inf.
  double next_switch_after(double t_s) const { return d_.next_switch_after(t_s); }
  /// d_sys(t) on the piece of `in`: the sine terms at t plus the held level.
  double disturbance(double t_s, const PieceInput& in) const { return d_.smooth(t_s) + in.d_held; }

  /// Thrust map A(p), mm/s^2: eq. (1)'s b (p - tau_ESC0) + c, a polynomial in p - tau_ESC0, or
  /// the load-cell table g (T(p)/m - 1) interpolated linearly (extended linearly beyond its ends).
  double thrust_accel(double pwm_us) const {
    switch (thrust_kind_) {
      case ThrustMap::Kind::kLinear:
        return m_.b * (pwm_us - m_.tau0) + m_.c;
      case ThrustMap::Kind::kPolynomial: {
        const double x = pwm_us - m_.tau0;
        double sum = 0.0;  // Horner
        for (std::size_t k = poly_.size(); k-- > 0;) sum = sum * x + poly_[k];
        return sum;
      }
      case ThrustMap::Kind::kTable:
        return table_accel(pwm_us);
    }
    return 0.0;
  }
  /// dA/dp at p, mm/s^2 per us (identification, hover checks).
  double thrust_slope(double pwm_us) const;
  /// Ground effect G(z) = 1 / (1 - (R / (4 h))^2), h = z + rotor height at z = 0 (Cheeseman and
  /// Bennett 1955); 1 when off. Valid for h > R/4; the config requires h(ground) > R/4.
  double ground_factor(double z_mm) const {
    if (!ground_effect_) return 1.0;
    // 1 / (1 - (R/4)^2 / h^2) = h^2 / (h^2 - (R/4)^2): one division a call, not two.
    const double h = z_mm + ge_offset_, h2 = h * h;
    return h2 / (h2 - ge_quarter_radius_sq_);
  }
  /// Aerodynamic drag D(v) = k_1 v + k_2 v |v|, mm/s^2 (opposes v).
  double drag(double v_mm_s) const { return k1_ * v_mm_s + k2_ * v_mm_s * std::fabs(v_mm_s); }
  /// The PWM the thrust follows in state x under command u.
  double thrust_pwm(const double* x, double u_us) const {
    return pwm_slot_ >= 0 ? x[pwm_slot_] : u_us;
  }
  /// Eq. (1) without friction: a_net = G(z) (g + A(p)) - g - D(v) + d, with d = d_sys(t).
  double net_accel(const double* x, const PieceInput& in, double d) const {
    const double a = thrust_accel(thrust_pwm(x, in.u));
    const double thrust = ground_effect_
                              ? ground_factor(x[StateLayout::kZ]) * (kStandardGravity_mm_s2 + a) -
                                    kStandardGravity_mm_s2
                              : a;
    return thrust - (has_drag_ ? drag(x[StateLayout::kV]) : 0.0) + d;
  }
  /// a_net with the vehicle at rest at x (v = 0): the static-friction and release tests.
  double rest_accel(const double* x, const PieceInput& in, double d) const {
    StateVector r{};
    for (int i = 0; i < layout_.size; ++i) r[static_cast<std::size_t>(i)] = x[i];
    r[StateLayout::kV] = 0.0;
    return net_accel(r.data(), in, d);
  }

  /// x' = f(t, x, u) in regime r, with d = d_sys(t) (see the class comment). xdot has size().
  void rhs(const double* __restrict x, const PieceInput& in, double d, const Regime& r,
           double* __restrict xdot) const {
    if (r.held()) {
      // The stop or static friction carries whatever net force there is; only the lags move.
      xdot[StateLayout::kZ] = 0.0;
      xdot[StateLayout::kV] = 0.0;
    } else {
      xdot[StateLayout::kZ] = x[StateLayout::kV];
      xdot[StateLayout::kV] = net_accel(x, in, d) - m_.friction * r.dir;
    }
    if (!has_lags_) return;
    if (layout_.actuator >= 0) {
      xdot[layout_.actuator] = (in.u - x[layout_.actuator]) * inv_lag_T_;
    }
    if (layout_.motor >= 0) {
      const double p_in = layout_.actuator >= 0 ? x[layout_.actuator] : in.u;
      xdot[layout_.motor] = (p_in - x[layout_.motor]) * inv_motor_T_;
    }
    if (layout_.sensor >= 0) {
      xdot[layout_.sensor] = (x[StateLayout::kZ] - x[layout_.sensor]) * inv_lag_T_;
    }
  }

  /// The event functions of regime r at state x (see event_functions below).
  void events(const double* x, const PieceInput& in, double d, const Regime& r, double* g) const {
    const double a = r.held() ? rest_accel(x, in, d) : 0.0;
    event_functions(m_, r, x[StateLayout::kZ], x[StateLayout::kV], a, g);
  }

  /// The state vector of a PlantState (the lags start where the state says).
  StateVector pack(const PlantState& s) const;
  /// The PlantState of a state vector at t under command u in mode `mode`.
  PlantState unpack(double t, const double* x, double u_us, PlantMode mode) const;

  /// Whether every term is linear in the state and the input (the exact discretisation's model).
  bool is_linear() const {
    return thrust_kind_ == ThrustMap::Kind::kLinear && !ground_effect_ && k2_ == 0.0;
  }

 private:
  double table_accel(double pwm_us) const;

  ModelConstants m_;
  DisturbanceSplit d_;
  StateLayout layout_;
  ThrustMap::Kind thrust_kind_;
  std::vector<double> poly_;
  std::vector<double> table_p_, table_a_;
  bool ground_effect_;
  double ge_quarter_radius_, ge_offset_, ge_quarter_radius_sq_;
  double k1_, k2_;
  bool has_drag_;
  double inv_lag_T_, inv_motor_T_;
  // Derived once from layout_ (the right-hand side runs four times an RK4 step): the state slot
  // the thrust follows (-1: the command itself), and whether any lag state is declared.
  int pwm_slot_ = -1;
  bool has_lags_ = false;
};

/// The state a plant holds before its first reset(): eq. (30), moved onto the nearer stop when the
/// rig's stops do not include z = 0.
PlantState default_state(const ModelConstants& m);

/// Throws duav::Error unless the state is finite and within the stops.
void check_initial_state(const ModelConstants& m, const PlantState& s);

}  // namespace duav::detail
