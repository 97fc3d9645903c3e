// Fixed-step classical RK4 on the declared state of the plant model (plant_model.hpp), for
// sweeps. Each control sample is cut into rk4_substeps equal substeps (and at step-disturbance
// switching times), so the zero-order-held command is constant over every RK4 step and the
// method keeps its fourth order. The integrator calls PlantModel::rhs and the model's event
// functions only; it does not know which terms the model has.
//
// Events are resolved per substep: a substep whose end has crossed an event function is redone up
// to the crossing, located by regula falsi (Illinois) on the RK4 solution as a function of the
// step length, and finished in the new regime. So friction and contact are not smeared either,
// but the event time is that of the RK4 solution, not of the exact one (docs/model.md).

#include <cmath>
#include <limits>
#include <string>

#include "duav/error.hpp"
#include "plant_factories.hpp"
#include "plant_model.hpp"

namespace duav::detail {
namespace {

// More events than this inside one substep means the regimes chatter on the same instant.
constexpr int kMaxEventsPerSubstep = 64;

// N: the size of the model's declared state (2 to kMaxStates), a template parameter so that the
// stage loops have a fixed length; the factory picks it from the layout once.
template <int N>
class Rk4Plant final : public Plant {
 public:
  Rk4Plant(const PlantParams& params, const Disturbance& disturbance, int substeps)
      : model_(params, disturbance),
        m_(model_.constants()),
        has_switches_(model_.next_switch_after(-std::numeric_limits<double>::infinity()) !=
                      std::numeric_limits<double>::infinity()),
        substeps_(substeps) {
    reset(default_state(m_));
  }

  void reset(const PlantState& initial) override {
    check_initial_state(m_, initial);
    t_ = initial.t_s;
    u_ = initial.applied_pwm_us;
    in_ = model_.input(u_, t_);
    x_ = model_.pack(initial);
    d_ = model_.disturbance(t_, in_);
    regime_ = settle(m_, x_[0], x_[1], model_.rest_accel(x_.data(), in_, d_));
    arm_events(m_, regime_, x_[0], x_[1], true);
    stats_ = IntegratorStats{};
    publish();
  }

  void advance_to(double t_end_s, double commanded_pwm_us) override {
    check_advance(t_, t_end_s, commanded_pwm_us);
    if (t_end_s == t_) return;
    u_ = commanded_pwm_us;
    double t = t_;
    while (t < t_end_s) {
      const double t1 = has_switches_ ? std::min(t_end_s, model_.next_switch_after(t)) : t_end_s;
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

  const PlantState& state() const override { return state_; }
  IntegratorStats stats() const override { return stats_; }

 private:
  // A new piece: the command (ZOH) and, where a step term switches, the held level of d_sys.
  // A held regime whose release condition the jump has met releases here.
  void begin_piece(double t) {
    in_.u = u_;
    if (has_switches_) {
      in_ = model_.input(u_, t);
      d_ = model_.disturbance(t, in_);
    }
    if (!regime_.held()) return;
    EventKind kind;
    const double a = model_.rest_accel(x_.data(), in_, d_);
    if (releases(m_, regime_, a, &kind)) {
      regime_ = after_event(m_, kind, x_[0], x_[1], a);
      arm_events(m_, regime_, x_[0], x_[1], true);
      ++stats_.root_events;
    }
  }

  // One classical RK4 step of length h from the accepted state (ta, x_) in the current regime;
  // d_sys at its end in *d1.
  StateVector rk4(double ta, double h, double* d1) {
    ++stats_.steps;
    stats_.rhs_evals += 4;
    const double hh = 0.5 * h;
    const double dm = model_.disturbance(ta + hh, in_);
    *d1 = model_.disturbance(ta + h, in_);
    // Only the first N slots are used; rhs writes exactly those of k.
    double k1[N], k2[N], k3[N], k4[N];
    StateVector y{};
    model_.rhs(x_.data(), in_, d_, regime_, k1);
    for (int i = 0; i < N; ++i) y[i] = x_[i] + hh * k1[i];
    model_.rhs(y.data(), in_, dm, regime_, k2);
    for (int i = 0; i < N; ++i) y[i] = x_[i] + hh * k2[i];
    model_.rhs(y.data(), in_, dm, regime_, k3);
    for (int i = 0; i < N; ++i) y[i] = x_[i] + h * k3[i];
    model_.rhs(y.data(), in_, *d1, regime_, k4);
    const double s = h / 6.0;
    for (int i = 0; i < N; ++i) {
      y[i] = x_[i] + s * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    return y;
  }

  void events(const StateVector& x, double d, double* g) const {
    model_.events(x.data(), in_, d, regime_, g);
  }

  void accept(const StateVector& x1, double d1) {
    x_ = x1;
    d_ = d1;
    if (!regime_.held()) arm_events(m_, regime_, x_[0], x_[1], false);
  }

  // Cheap test at the end of a step: can any event function have crossed? The start of a step is
  // always on the regime's own side, so the end alone decides (crossed() then confirms).
  bool may_have_crossed(const StateVector& x1, double d1) const {
    if (!regime_.held()) {
      return (regime_.dir != 0 && x1[1] * regime_.dir <= 0.0) || x1[0] < m_.ground ||
             x1[0] > m_.top;
    }
    EventKind kind;
    return releases(m_, regime_, model_.rest_accel(x1.data(), in_, d1), &kind);
  }

  // Whether g went from g0 to g1 across zero in the direction that counts for the slot. The
  // start side includes 0 (a regime may start on its own boundary, e.g. z' = 0 after release).
  static bool crossed(double g0, double g1, int dir) {
    if (dir > 0) return g0 <= 0.0 && g1 > 0.0;
    if (dir < 0) return g0 >= 0.0 && g1 < 0.0;
    return (g0 <= 0.0 && g1 > 0.0) || (g0 >= 0.0 && g1 < 0.0);
  }

  void substep(double ta, double tb) {
    if (!(ta < tb)) return;
    double d1 = 0.0;
    const StateVector x1 = rk4(ta, tb - ta, &d1);
    if (!may_have_crossed(x1, d1)) {
      accept(x1, d1);
      return;
    }
    substep_with_events(ta, tb, x1, d1);
  }

  // The substep from ta, whose trial step to tb (x1, d1) may have crossed an event function:
  // locate the first crossing, redo the step up to it, switch regime, and go on to tb.
  [[gnu::noinline]] void substep_with_events(double ta, double tb, StateVector x1, double d1) {
    double t = ta;
    for (int n = 0;; ++n) {
      if (n > kMaxEventsPerSubstep) {
        throw Error("RK4 plant: more than " + std::to_string(kMaxEventsPerSubstep) +
                    " events in one substep at t = " + std::to_string(t) + " s");
      }
      const double h = tb - t;
      if (n > 0) {
        x1 = rk4(t, h, &d1);
        if (!may_have_crossed(x1, d1)) {
          accept(x1, d1);
          return;
        }
      }
      double g0[kNumEventFunctions], g1[kNumEventFunctions];
      int dirs[kNumEventFunctions];
      events(x_, d_, g0);
      events(x1, d1, g1);
      event_directions(m_, regime_, dirs);
      double theta = 2.0;
      int slot = -1;
      for (int s = 0; s < kNumEventFunctions; ++s) {
        if (!crossed(g0[s], g1[s], dirs[s])) continue;
        const double th = locate(t, h, s, dirs[s]);
        // Contact wins over a simultaneous z' = 0, as in the CVODE plant.
        if (th < theta || (th == theta && s != 0)) {
          theta = th;
          slot = s;
        }
      }
      if (slot < 0) {
        accept(x1, d1);
        return;
      }
      const double te = theta >= 1.0 ? tb : t + theta * h;
      double de = 0.0;
      StateVector xe = rk4(t, te - t, &de);
      regime_ = after_event(m_, event_kind(regime_, slot), xe[0], xe[1],
                            model_.rest_accel(xe.data(), in_, de));
      arm_events(m_, regime_, xe[0], xe[1], true);
      ++stats_.root_events;
      x_ = xe;
      d_ = de;
      t = te;
      if (!(t < tb)) return;
    }
  }

  // Smallest fraction theta of the step h from the accepted state (t, x_) at which event function
  // `slot` has crossed: g(theta) on the crossed side, found by Illinois regula falsi on [0, 1].
  double locate(double t, double h, int slot, int dir) {
    auto g_at = [&](double theta) {
      double d1 = 0.0;
      const StateVector x = rk4(t, theta * h, &d1);
      double g[kNumEventFunctions];
      events(x, d1, g);
      return g[slot];
    };
    auto on_crossed_side = [dir](double g) { return dir > 0 ? g > 0.0 : g < 0.0; };
    double g_start[kNumEventFunctions];
    events(x_, d_, g_start);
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

  void publish() { state_ = model_.unpack(t_, x_.data(), u_, regime_.mode); }

  PlantModel model_;
  const ModelConstants& m_;
  bool has_switches_;  // step terms in d_sys: the held level changes at their switching times
  int substeps_;
  double t_ = 0.0;
  double u_ = 0.0;
  PieceInput in_;
  double d_ = 0.0;  // d_sys at the accepted time (carried from one step's end to the next start)
  StateVector x_{};
  Regime regime_;
  PlantState state_;
  IntegratorStats stats_;
};

}  // namespace

std::unique_ptr<Plant> make_rk4_plant(const PlantParams& params, const Disturbance& disturbance,
                                      int substeps) {
  switch (PlantModel(params, disturbance).layout().size) {
    case 2:
      return std::make_unique<Rk4Plant<2>>(params, disturbance, substeps);
    case 3:
      return std::make_unique<Rk4Plant<3>>(params, disturbance, substeps);
    case 4:
      return std::make_unique<Rk4Plant<4>>(params, disturbance, substeps);
    default:
      static_assert(kMaxStates == 5, "one case per state size");
      return std::make_unique<Rk4Plant<5>>(params, disturbance, substeps);
  }
}

}  // namespace duav::detail
