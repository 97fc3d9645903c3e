#pragma once
// What every integrator of the plant shares: the split of eq. (1)'s forcing, the hybrid mode
// logic (friction stick/slip, ground and top stops) and the closed-form solution of the part of
// eq. (1) that is piecewise constant or exponential over a control sample.
//
// Over one *piece* (a control sample, cut further at the switching times of step disturbances)
// the commanded PWM u is constant (zero-order hold), the friction direction is fixed by the mode
// and the constant/step terms of d_sys are constant, so
//   z'' = b (p(t) - tau_esc0) + c - (fbar_b/m) dir + d_pc  +  d_sine(t)
//         \_____________ "held" forcing ____________________/    \_ smooth _/
// with p(t) = u + (p0 - u) exp(-(t - t0)/T) for the actuator lag and p = u otherwise. The held
// forcing integrates in closed form (HeldChannel); only the smooth sine terms need a numerical
// integrator. Because eq. (1) is linear in z and z' within a mode, the two parts superpose
// exactly: z = Z_held + z_rest, z' = V_held + v_rest.

#include <algorithm>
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
/// fire the same event again and again at one instant (a Zeno loop: 95 000 events at t = 241.5 s
/// of the paper's PID run with friction, before this was added). So after such a restart an
/// event function counts a crossing only beyond a margin, and it is armed (exact threshold) again
/// once the state has moved away from the boundary by more than that margin. The margins, 1 nm/s
/// and 1 nm, are far below anything physical and far above that noise.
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

/// Closed-form solution of the held forcing over one piece starting at t0 (see the file comment).
/// In a held regime the vehicle does not move: Z = z0, V = 0, and only the lag evolves.
struct HeldChannel {
  double t0 = 0.0;
  double z0 = 0.0, v0 = 0.0;  ///< Z_held, V_held at t0
  double lag0 = 0.0;          ///< p (actuator lag) or the held part of the sensor state at t0
  double u = 0.0;             ///< commanded PWM, held over the piece
  double accel = 0.0;     ///< b (u - tau0) + c - friction dir + d_pc; thrust of p0 - u extra (lag)
  double lag_gain = 0.0;  ///< b (p0 - u) for the actuator lag, else 0
  bool moving = true;

  struct Value {
    double z, v, lag, pwm;
  };
  /// Held-channel values at t (t0 <= t, within the piece). pwm is the PWM the thrust follows.
  Value at(const ModelConstants& m, double t) const {
    const double tau = t - t0;
    Value out;
    if (tau == 0.0) {  // the origin of the piece, asked for at every sample start
      out.z = z0;
      out.v = moving ? v0 : 0.0;
      out.lag = m.lag == PlantLag::kNone ? z0 : lag0;
      out.pwm = m.lag == PlantLag::kActuator ? lag0 : u;
      return out;
    }
    if (m.lag == PlantLag::kActuator) {
      const double x = tau / m.lag_T;
      // 1 - exp(-x) and x - (1 - exp(-x)) without cancellation for the small x of a 1-ms piece.
      const double one_minus_e = -std::expm1(-x);
      out.pwm = u + (lag0 - u) * (1.0 - one_minus_e);
      out.lag = out.pwm;
      if (moving) {
        out.v = v0 + accel * tau + lag_gain * m.lag_T * one_minus_e;
        out.z = z0 + v0 * tau + 0.5 * accel * tau * tau +
                lag_gain * m.lag_T * m.lag_T * (x - one_minus_e);
      } else {
        out.v = 0.0;
        out.z = z0;
      }
      return out;
    }
    out.pwm = u;
    if (moving) {
      out.v = v0 + accel * tau;
      out.z = z0 + v0 * tau + 0.5 * accel * tau * tau;
    } else {
      out.v = 0.0;
      out.z = z0;
    }
    if (m.lag == PlantLag::kSensor) {
      // s' = (Z - s)/T with Z = z0 + v0 tau + accel tau^2 / 2: the particular solution is the
      // polynomial Z - T Z' + T^2 Z'', plus the decaying homogeneous part.
      const double T = m.lag_T;
      const double a = moving ? accel : 0.0;
      const double v = moving ? v0 : 0.0;
      const double part0 = z0 - T * v + T * T * a;
      const double part = out.z - T * (v + a * tau) + T * T * a;
      out.lag = part + (lag0 - part0) * std::exp(-tau / T);
    } else {
      out.lag = out.z;
    }
    return out;
  }
};

/// Net acceleration of eq. (1) without friction for the thrust PWM pwm at time t.
inline double net_accel(const ModelConstants& m, const DisturbanceSplit& d, double d_held,
                        double pwm_us, double t_s) {
  return m.b * (pwm_us - m.tau0) + m.c + d_held + d.smooth(t_s);
}

/// Starts a held channel at t0 from the total state of the vehicle.
HeldChannel start_channel(const ModelConstants& m, const Regime& r, double t0, double z,
                          double zdot, double lag, double u, double d_held);

/// The state a plant holds before its first reset(): eq. (30), moved onto the nearer stop when the
/// rig's stops do not include z = 0.
PlantState default_state(const ModelConstants& m);

/// Throws duav::Error unless the state is finite and within the stops.
void check_initial_state(const ModelConstants& m, const PlantState& s);

}  // namespace duav::detail
