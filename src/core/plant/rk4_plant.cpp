// Fixed-step classical RK4 on the full state (z, z', lag), for sweeps. Each control sample is cut
// into rk4_substeps equal substeps (and at step-disturbance switching times), so the ZOH command
// is constant over every RK4 step and the method keeps its fourth order. Events are resolved per
// substep: a substep whose end has crossed an event function is redone up to the crossing,
// located by regula falsi (Illinois) on the RK4 solution as a function of the step length, and
// finished in the new regime. So friction and contact are not smeared either, but the event time
// is that of the RK4 solution, not of the exact one (docs/model.md, "Integrators").
//
// The sine terms of d_sys (eq. 29) are the one transcendental cost of a step: RK4 needs them at
// t + h/2 and t + h. They are carried as (sin, cos) of each term's phase and advanced by a
// rotation through omega h/2, computed once for the step length the loop repeats, which makes a
// step cost a few multiplications instead of two calls of sin per term. Each rotation rounds at
// about 1e-16; the phase is re-anchored to sin(omega t + phi) every kReanchorSteps accepted
// steps and at every reset, so the carried values never drift by more than ~1e-13 of the
// amplitude (RK4's own error at 1 ms is ~1e-11 mm), and a run stays deterministic.

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "duav/error.hpp"
#include "plant_factories.hpp"
#include "plant_model.hpp"

namespace duav::detail {
namespace {

// More events than this inside one substep means the regimes chatter on the same instant.
constexpr int kMaxEventsPerSubstep = 64;
// Accepted steps between two exact evaluations of the sine terms (see the top of the file).
constexpr int kReanchorSteps = 1024;

struct X {
  double z, v, lag;
};

/// The sine terms of d_sys as rotating phasors: sin and cos of omega t + phi for each term, at
/// the plant's accepted time.
class SinePhasors {
 public:
  struct Phasor {
    double s = 0.0, c = 1.0;
    Phasor rotated(const Phasor& r) const { return {s * r.c + c * r.s, c * r.c - s * r.s}; }
    /// Rotated by a small angle d (|d| < 1e-8): first order, the d^2/2 left out is < 1e-16.
    Phasor nudged(double d) const { return {s + d * c, c - d * s}; }
  };

  explicit SinePhasors(const DisturbanceSplit& d) : terms_(d.sines()) {
    phase_.resize(terms_.size());
    half_turn_.resize(terms_.size());
  }

  std::size_t size() const { return terms_.size(); }

  /// Exact values at t (a reset or a re-anchor).
  [[gnu::noinline]] void anchor(double t) {
    for (std::size_t i = 0; i < terms_.size(); ++i) {
      const double a = terms_[i].omega * t + terms_[i].phase;
      phase_[i] = {std::sin(a), std::cos(a)};
    }
    steps_since_anchor_ = 0;
  }

  /// d_sine at t + h/2 and t + h from the accepted time t; the phasors at t + h go to `end` for
  /// accept(). The rotation through omega h/2 is reused while h stays within kSameStep of the
  /// step it was made for (the loop's steps differ in their last bits, k dt - (k-1) dt), and the
  /// difference is rotated in to first order.
  /// `end` must hold size() phasors (the plant sizes its buffers once).
  void ahead(double h, double* mid, double* at_end, std::vector<Phasor>* end) {
    const std::size_t n = terms_.size();
    if (n == 0) {
      *mid = *at_end = 0.0;
      return;
    }
    const double dh = turn_for(h);
    // Sums in locals and raw pointers: stores through *mid or into a vector would make the
    // compiler reload every operand after each term (it cannot rule out aliasing).
    const DisturbanceSplit::Sine* term = terms_.data();
    const Phasor* now = phase_.data();
    const Phasor* turn = half_turn_.data();
    Phasor* out = end->data();
    double sum_mid = 0.0, sum_end = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const TermAhead a = term_ahead(term[i].omega, now[i], turn[i], dh);
      sum_mid += term[i].amplitude * a.mid_sin;
      sum_end += term[i].amplitude * a.end.s;
      out[i] = a.end;
    }
    *mid = sum_mid;
    *at_end = sum_end;
  }

  /// Moves the phasors to the end t of an accepted step (`end` is left unspecified).
  void accept(std::vector<Phasor>* end, double t) {
    if (terms_.empty()) return;
    phase_.swap(*end);
    if (++steps_since_anchor_ >= kReanchorSteps) anchor(t);
  }

  /// ahead() and accept() for at most one sine term (the paper's eq. 29), with the end phasor
  /// kept here instead of in a buffer: the same arithmetic without the loop, for the plant's
  /// free-flight step. stage_single_end() copies that phasor into the buffer of ahead(), for a
  /// step the general path takes over.
  void ahead_single(double h, double* mid, double* at_end) {
    if (terms_.empty()) {
      *mid = *at_end = 0.0;
      return;
    }
    const double dh = turn_for(h);
    const DisturbanceSplit::Sine& term = terms_[0];
    const TermAhead a = term_ahead(term.omega, phase_[0], half_turn_[0], dh);
    single_end_ = a.end;
    // 0.0 + x as the sums of ahead(): the same bits, -0.0 included.
    *mid = 0.0 + term.amplitude * a.mid_sin;
    *at_end = 0.0 + term.amplitude * a.end.s;
  }
  void accept_single(double t) {
    if (terms_.empty()) return;
    phase_[0] = single_end_;
    if (++steps_since_anchor_ >= kReanchorSteps) anchor(t);
  }
  void stage_single_end(std::vector<Phasor>* end) const {
    if (!terms_.empty()) (*end)[0] = single_end_;
  }

 private:
  /// One term over the step from its phasor `now`: sin of its phase at the midpoint and its
  /// phasor at the end, by the rotation r through omega h/2 made for a step dh shorter.
  struct TermAhead {
    double mid_sin;
    Phasor end;
  };
  static TermAhead term_ahead(double omega, const Phasor& now, const Phasor& r, double dh) {
    const Phasor m = now.rotated(r);
    return {m.nudged(0.5 * omega * dh).s, m.rotated(r).nudged(omega * dh)};
  }

  /// Makes half_turn_ the rotation through omega h/2, kept while h stays within kSameStep of the
  /// step it was made for; returns h minus that step, which the callers rotate in to first order.
  double turn_for(double h) {
    constexpr double kSameStep = 1e-6;
    if (!(std::fabs(h - cached_h_) <= kSameStep * cached_h_)) make_turn(h);
    return h - cached_h_;
  }
  // Out of line with anchor(): rare, and their calls of sin would cost the per-step path its
  // registers.
  [[gnu::noinline]] void make_turn(double h) {
    for (std::size_t i = 0; i < terms_.size(); ++i) {
      const double a = 0.5 * terms_[i].omega * h;
      half_turn_[i] = {std::sin(a), std::cos(a)};
    }
    cached_h_ = h;
  }

  std::vector<DisturbanceSplit::Sine> terms_;
  std::vector<Phasor> phase_, half_turn_;
  Phasor single_end_;
  double cached_h_ = 0.0;
  int steps_since_anchor_ = 0;
};

class Rk4Plant final : public Plant {
 public:
  Rk4Plant(const PlantParams& params, const Disturbance& disturbance, int substeps)
      : m_(params),
        d_(disturbance),
        phasors_(d_),
        has_switches_(d_.next_switch_after(-std::numeric_limits<double>::infinity()) !=
                      std::numeric_limits<double>::infinity()),
        substeps_(substeps),
        free_flight_path_(!has_switches_ && phasors_.size() <= 1 && m_.lag == PlantLag::kNone),
        free_step_path_(free_flight_path_ && substeps_ == 1),
        inv_lag_T_(1.0 / m_.lag_T) {
    end_.resize(phasors_.size());
    scratch_.resize(phasors_.size());
    reset(default_state(m_));
  }

  void reset(const PlantState& initial) override {
    check_initial_state(m_, initial);
    t_ = initial.t_s;
    u_ = initial.applied_pwm_us;
    d_held_ = d_.held(t_);
    x_.z = initial.z_mm;
    x_.v = initial.zdot_mm_s;
    x_.lag = m_.lag == PlantLag::kSensor ? initial.sensed_z_mm : initial.applied_pwm_us;
    ds_ = smooth(t_);
    phasors_.anchor(t_);
    regime_ = settle(m_, x_.z, x_.v, a_net(x_, ds_));
    arm_events(m_, regime_, x_.z, x_.v, true);
    update_forcing();
    stats_ = IntegratorStats{};
    publish();
  }

  // Kept small: the common step (free_step) is inlined here, everything else is a call, so that
  // it does not pay the registers and the stack frame of the general path.
  void advance_to(double t_end_s, double commanded_pwm_us) override {
    // One test for the usual call, a finite command and a finite end after the plant time (no
    // NaN passes it); the rest is sorted out off the common path.
    constexpr double kMax = std::numeric_limits<double>::max();
    if (__builtin_expect(!(t_end_s > t_ && t_end_s <= kMax && std::fabs(commanded_pwm_us) <= kMax),
                         0)) {
      if (t_end_s == t_ && std::isfinite(commanded_pwm_us)) return;
      reject(t_end_s, commanded_pwm_us);
    }
    u_ = commanded_pwm_us;
    if (free_step_path_ && !regime_.held()) {
      free_step(t_end_s);
      return;
    }
    advance_general(t_end_s);
  }

  const PlantState& state() const override { return state_; }
  IntegratorStats stats() const override { return stats_; }

 private:
  // A non-finite time or command, or a time before the plant's.
  [[noreturn, gnu::noinline, gnu::cold]] void reject(double t_end_s, double pwm_us) const {
    if (!std::isfinite(t_end_s) || !std::isfinite(pwm_us)) {
      throw std::invalid_argument("Plant::advance_to: time and PWM must be finite");
    }
    throw std::invalid_argument("Plant::advance_to: t_end_s = " + std::to_string(t_end_s) +
                                " s is before the plant time " + std::to_string(t_) + " s");
  }

  // Every sample free_step does not take: the free flight in several substeps, or the general
  // path, the sample cut into pieces at the switching times of step disturbances and each piece
  // into rk4_substeps substeps.
  [[gnu::noinline]] void advance_general(double t_end_s) {
    if (free_flight_path_ && !regime_.held()) {
      free_substeps(t_end_s);
      t_ = t_end_s;
      publish();
      return;
    }
    double t = t_;
    while (t < t_end_s) {
      const double t1 = has_switches_ ? std::min(t_end_s, d_.next_switch_after(t)) : t_end_s;
      begin_piece(t);
      const double h = (t1 - t) / substeps_;
      for (int j = 0; j < substeps_; ++j) {
        substep(t + j * h, j + 1 == substeps_ ? t1 : t + (j + 1) * h);
      }
      t = t1;
    }
    t_ = t_end_s;
    publish();
  }

  double smooth(double t) const { return d_.has_smooth() ? d_.smooth(t) : 0.0; }
  double thrust_pwm(const X& x) const { return m_.lag == PlantLag::kActuator ? x.lag : u_; }
  double a_net(const X& x, double ds) const {
    return m_.b * (thrust_pwm(x) - m_.tau0) + m_.c + d_held_ + ds;
  }

  // z'' = b (thrust - tau0) + c - fbar_b/m dir + d_held + d_sine as  lag_coeff * lag + accel_.
  // held_accel_, -b tau0 + c - fbar_b/m dir + d_held, changes only with the regime and the
  // piece; without an actuator lag the command's b u is added to it per sample, in one
  // multiply-add because the closed loop waits on it every tick (b u and b tau0 round to
  // ~1e-14 mm/s^2, far below RK4's own error).
  void update_forcing() {
    const double f = m_.friction * regime_.dir;
    held_accel_ = -m_.b * m_.tau0 + m_.c - f + d_held_;
    lag_coeff_ = m_.lag == PlantLag::kActuator ? m_.b : 0.0;
    command_forcing();
  }
  void command_forcing() {
    accel_ = m_.lag == PlantLag::kActuator ? held_accel_ : m_.b * u_ + held_accel_;
  }

  // The right-hand side, specialised at compile time on the lag and on whether the vehicle moves
  // (this loop is the sweep path, so it must stay close to a hand-written RK4).
  template <PlantLag L, bool Held>
  X deriv(const X& x, double ds) const {
    X d;
    if constexpr (Held) {
      d.z = 0.0;
      d.v = 0.0;
    } else {
      d.z = x.v;
      if constexpr (L == PlantLag::kActuator) {
        d.v = lag_coeff_ * x.lag + accel_ + ds;
      } else {
        d.v = accel_ + ds;
      }
    }
    if constexpr (L == PlantLag::kActuator) {
      d.lag = (u_ - x.lag) * inv_lag_T_;
    } else if constexpr (L == PlantLag::kSensor) {
      d.lag = (x.z - x.lag) * inv_lag_T_;
    } else {
      d.lag = 0.0;
    }
    return d;
  }

  template <PlantLag L, bool Held>
  X rk4_step(const X& x, double h, double ds0, double dsm, double* ds1) const {
    if constexpr (L == PlantLag::kNone && !Held) {
      // Without a lag z'' = accel_ + d_sine(t) does not depend on the state, and the stages
      // collapse: k1 + 2 k2 + 2 k3 + k4 is 6 z' + h (a0 + 2 am) for z and a0 + 4 am + a1 for z',
      // with a0, am, a1 the accelerations at t, t + h/2, t + h. The same RK4 step in fewer
      // roundings, with accel_ entering last: the closed loop waits on the chain from the
      // command to the next altitude every tick (docs/performance.md).
      const double s = h / 6.0;
      const double z = (x.z + h * x.v + (h * s) * (ds0 + 2.0 * dsm)) + (0.5 * h * h) * accel_;
      const double v = (x.v + s * (ds0 + 4.0 * dsm + *ds1)) + h * accel_;
      return {z, v, x.lag};
    }
    const double hh = 0.5 * h;
    const X k1 = deriv<L, Held>(x, ds0);
    const X k2 = deriv<L, Held>({x.z + hh * k1.z, x.v + hh * k1.v, x.lag + hh * k1.lag}, dsm);
    const X k3 = deriv<L, Held>({x.z + hh * k2.z, x.v + hh * k2.v, x.lag + hh * k2.lag}, dsm);
    const X k4 = deriv<L, Held>({x.z + h * k3.z, x.v + h * k3.v, x.lag + h * k3.lag}, *ds1);
    const double s = h / 6.0;
    // Without a lag its state stays where it is (d lag = 0), exactly: x.lag + s * 0 is not
    // computed.
    const double lag =
        L == PlantLag::kNone ? x.lag : x.lag + s * (k1.lag + 2.0 * k2.lag + 2.0 * k3.lag + k4.lag);
    return {x.z + s * (k1.z + 2.0 * k2.z + 2.0 * k3.z + k4.z),
            x.v + s * (k1.v + 2.0 * k2.v + 2.0 * k3.v + k4.v), lag};
  }

  // One classical RK4 step of length h from the accepted state (t_now, x_) in the current
  // regime; d_sine at its end in *ds1, the sine phasors there in *end (for accept()).
  X rk4(double h, double* ds1, std::vector<SinePhasors::Phasor>* end) {
    ++stats_.steps;
    stats_.rhs_evals += 4;
    double dsm = 0.0;
    phasors_.ahead(h, &dsm, ds1, end);
    const bool held = regime_.held();
    switch (m_.lag) {
      case PlantLag::kActuator:
        return held ? rk4_step<PlantLag::kActuator, true>(x_, h, ds_, dsm, ds1)
                    : rk4_step<PlantLag::kActuator, false>(x_, h, ds_, dsm, ds1);
      case PlantLag::kSensor:
        return held ? rk4_step<PlantLag::kSensor, true>(x_, h, ds_, dsm, ds1)
                    : rk4_step<PlantLag::kSensor, false>(x_, h, ds_, dsm, ds1);
      case PlantLag::kNone:
        break;
    }
    return held ? rk4_step<PlantLag::kNone, true>(x_, h, ds_, dsm, ds1)
                : rk4_step<PlantLag::kNone, false>(x_, h, ds_, dsm, ds1);
  }

  void events(const X& x, double ds, double* g) const {
    event_functions(m_, regime_, x.z, x.v, regime_.held() ? a_net(x, ds) : 0.0, g);
  }

  void accept(const X& x1, double ds1, double t1) {
    phasors_.accept(&end_, t1);
    take(x1, ds1);
  }
  void take(const X& x1, double ds1) {
    x_ = x1;
    ds_ = ds1;
    // Without friction (dir = 0) there is no velocity event to arm.
    const bool all_armed =
        (regime_.armed_velocity || regime_.dir == 0) && regime_.armed_ground && regime_.armed_top;
    if (!regime_.held() && !all_armed) arm_events(m_, regime_, x_.z, x_.v, false);
  }

  // Cheap test at the end of a step: can any event function have crossed? The start of a step is
  // always on the regime's own side, so the end alone decides (crossed() then confirms).
  bool may_have_crossed(const X& x1, double ds1) const {
    if (!regime_.held()) {
      return (regime_.dir != 0 && x1.v * regime_.dir <= 0.0) || x1.z < m_.ground || x1.z > m_.top;
    }
    EventKind kind;
    return releases(m_, regime_, a_net(x1, ds1), &kind);
  }

  // Whether g went from g0 to g1 across zero in the direction that counts for the slot. The
  // start side includes 0 (a regime may start on its own boundary, e.g. z' = 0 after release).
  static bool crossed(double g0, double g1, int dir) {
    if (dir > 0) return g0 <= 0.0 && g1 > 0.0;
    if (dir < 0) return g0 >= 0.0 && g1 < 0.0;
    return (g0 <= 0.0 && g1 > 0.0) || (g0 >= 0.0 && g1 < 0.0);
  }

  // The free flight: the common case of a sweep, without lag, step disturbances or more than
  // one sine term. The general path's operations for it (begin_piece, substep,
  // rk4_step<kNone, false>, accept) without its loop over pieces, its dispatch on the lag and the
  // regime, and the phasor buffers, to the same bits
  // (PlantCrossCheck.Rk4FreeFlightPathGivesTheGeneralPathsBits). A substep that may have crossed an
  // event function goes to substep_with_events as in substep().

  // The sample as one substep, from t_ (= t + 0 h) to t_end_s > t_, as free_substeps has it for
  // rk4_substeps = 1. The phasor is accepted last: its re-anchoring calls sin, and nothing then
  // lives across that call.
  void free_step(double t_end_s) {
    command_forcing();  // the regime and the piece are those of the last update_forcing()
    X x1;
    double ds1 = 0.0;
    if (__builtin_expect(!free_trial(t_end_s - t_, &x1, &ds1), 0)) {
      free_step_with_events(t_end_s, x1, ds1);
      return;
    }
    take(x1, ds1);
    t_ = t_end_s;
    publish_for<PlantLag::kNone>();
    phasors_.accept_single(t_end_s);
  }

  [[gnu::noinline]] void free_step_with_events(double t_end_s, const X& x1, double ds1) {
    phasors_.stage_single_end(&end_);
    substep_with_events(t_, t_end_s, x1, ds1);
    t_ = t_end_s;
    publish();
  }

  // rk4_substeps > 1; the substeps after an event that leaves the vehicle held go to the
  // general substep().
  void free_substeps(double t_end_s) {
    command_forcing();
    const double t = t_;
    const double h = (t_end_s - t) / substeps_;
    for (int j = 0; j < substeps_; ++j) {
      const double ta = t + j * h;
      const double tb = j + 1 == substeps_ ? t_end_s : t + (j + 1) * h;
      if (regime_.held()) {
        substep(ta, tb);
        continue;
      }
      if (!(ta < tb)) continue;
      X x1;
      double ds1 = 0.0;
      if (free_trial(tb - ta, &x1, &ds1)) {
        take(x1, ds1);
        phasors_.accept_single(tb);
      } else {
        phasors_.stage_single_end(&end_);
        substep_with_events(ta, tb, x1, ds1);
      }
    }
  }

  // The trial step of length h from the accepted state: rk4() for the free flight. False when
  // it may have crossed an event function.
  bool free_trial(double h, X* x1, double* ds1) {
    double dsm = 0.0;
    phasors_.ahead_single(h, &dsm, ds1);
    ++stats_.steps;
    stats_.rhs_evals += 4;
    *x1 = rk4_step<PlantLag::kNone, false>(x_, h, ds_, dsm, ds1);
    return !may_have_crossed(*x1, *ds1);
  }

  // One substep [ta, tb]. The common case, a step that cannot have crossed any event function,
  // stays small enough to inline into advance_to; the rest is substep_with_events, kept out of
  // line so that the common path does not pay its registers and stack frame.
  void substep(double ta, double tb) {
    if (!(ta < tb)) return;
    double ds1 = 0.0;
    const X x1 = rk4(tb - ta, &ds1, &end_);
    if (!may_have_crossed(x1, ds1)) {
      accept(x1, ds1, tb);
      return;
    }
    substep_with_events(ta, tb, x1, ds1);
  }

  // The substep from ta, whose trial step to tb (x1, ds1) may have crossed an event function:
  // locate the first crossing, redo the step up to it, switch regime, and go on to tb.
  [[gnu::noinline]] void substep_with_events(double ta, double tb, X x1, double ds1) {
    double t = ta;
    for (int n = 0;; ++n) {
      if (n > kMaxEventsPerSubstep) {
        throw Error("RK4 plant: more than " + std::to_string(kMaxEventsPerSubstep) +
                    " events in one substep at t = " + std::to_string(t) + " s");
      }
      const double h = tb - t;
      if (n > 0) {
        ds1 = 0.0;
        x1 = rk4(h, &ds1, &end_);
        if (!may_have_crossed(x1, ds1)) {
          accept(x1, ds1, tb);
          return;
        }
      }
      double g0[kNumEventFunctions], g1[kNumEventFunctions];
      int dirs[kNumEventFunctions];
      events(x_, ds_, g0);
      events(x1, ds1, g1);
      event_directions(m_, regime_, dirs);
      double theta = 2.0;
      int slot = -1;
      for (int s = 0; s < kNumEventFunctions; ++s) {
        if (!crossed(g0[s], g1[s], dirs[s])) continue;
        const double th = locate(h, s, dirs[s]);
        // Contact wins over a simultaneous z' = 0, as in the CVODE plant.
        if (th < theta || (th == theta && s != 0)) {
          theta = th;
          slot = s;
        }
      }
      if (slot < 0) {
        accept(x1, ds1, tb);
        return;
      }
      const double te = theta >= 1.0 ? tb : t + theta * h;
      double dse = 0.0;
      X xe = rk4(te - t, &dse, &end_);
      regime_ = after_event(m_, event_kind(regime_, slot), xe.z, xe.v, a_net(xe, dse));
      arm_events(m_, regime_, xe.z, xe.v, true);
      update_forcing();
      ++stats_.root_events;
      x_ = xe;
      ds_ = dse;
      phasors_.accept(&end_, te);
      t = te;
      if (!(t < tb)) return;
    }
  }

  // Smallest fraction theta of the step h from the accepted state x_ at which event function
  // `slot` has crossed: g(theta) on the crossed side, found by Illinois regula falsi on [0, 1].
  double locate(double h, int slot, int dir) {
    auto g_at = [&](double theta) {
      double ds1 = 0.0;
      const X x = rk4(theta * h, &ds1, &scratch_);
      double g[kNumEventFunctions];
      events(x, ds1, g);
      return g[slot];
    };
    auto on_crossed_side = [dir](double g) { return dir > 0 ? g > 0.0 : g < 0.0; };
    double g_start[kNumEventFunctions];
    events(x_, ds_, g_start);
    double lo = 0.0, hi = 1.0;
    double g_lo = g_start[slot], g_hi = g_at(1.0);
    int side = 0;
    for (int it = 0; it < 200 && hi - lo > 1e-14; ++it) {
      double mid = lo - g_lo * (hi - lo) / (g_hi - g_lo);
      if (!(mid > lo && mid < hi)) mid = 0.5 * (lo + hi);
      const double g_mid = g_at(mid);
      if (on_crossed_side(g_mid)) {
        hi = mid;
        g_hi = g_mid;
        if (side == -1) g_lo *= 0.5;  // Illinois: halve the stale end so the bracket shrinks
        side = -1;
      } else {
        lo = mid;
        g_lo = g_mid;
        if (side == +1) g_hi *= 0.5;
        side = +1;
      }
    }
    return hi;
  }

  void begin_piece(double t) {
    if (has_switches_) d_held_ = d_.held(t);
    update_forcing();
    if (!regime_.held()) return;
    EventKind kind;
    if (releases(m_, regime_, a_net(x_, ds_), &kind)) {
      regime_ = after_event(m_, kind, x_.z, x_.v, a_net(x_, ds_));
      arm_events(m_, regime_, x_.z, x_.v, true);
      update_forcing();
      ++stats_.root_events;
    }
  }

  void publish() {
    switch (m_.lag) {
      case PlantLag::kActuator:
        return publish_for<PlantLag::kActuator>();
      case PlantLag::kSensor:
        return publish_for<PlantLag::kSensor>();
      case PlantLag::kNone:
        break;
    }
    publish_for<PlantLag::kNone>();
  }
  template <PlantLag L>
  void publish_for() {
    state_.t_s = t_;
    state_.z_mm = x_.z;
    state_.zdot_mm_s = x_.v;
    state_.applied_pwm_us = L == PlantLag::kActuator ? x_.lag : u_;
    state_.sensed_z_mm = L == PlantLag::kSensor ? x_.lag : x_.z;
    state_.mode = regime_.mode;
  }

  ModelConstants m_;
  DisturbanceSplit d_;
  SinePhasors phasors_;
  bool has_switches_;  // step terms in d_sys: the held forcing changes at their switching times
  std::vector<SinePhasors::Phasor> end_, scratch_;  // phasors at the end of a trial step
  int substeps_;
  bool free_flight_path_;  // free_step() or free_substeps() apply whenever the regime is free
  bool free_step_path_;    // free_flight_path_ with one substep: free_step()
  double t_ = 0.0;
  double u_ = 0.0;
  double d_held_ = 0.0;
  double ds_ = 0.0;  // d_sine at t_ (carried from one step's end to the next step's start)
  double lag_coeff_ = 0.0;
  double held_accel_ = 0.0;
  double accel_ = 0.0;
  double inv_lag_T_ = 1.0;
  X x_{0.0, 0.0, 0.0};
  Regime regime_;
  PlantState state_;
  IntegratorStats stats_;
};

}  // namespace

std::unique_ptr<Plant> make_rk4_plant(const PlantParams& params, const Disturbance& disturbance,
                                      int substeps) {
  return std::make_unique<Rk4Plant>(params, disturbance, substeps);
}

}  // namespace duav::detail
