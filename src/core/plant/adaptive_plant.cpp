// The hybrid plant on an adaptive integrator with root finding (CVODE by default, or ARKODE's
// explicit Runge-Kutta): the whole declared state of the plant model (plant_model.hpp), with an
// event for every mode change. The plant calls PlantModel::rhs and the model's event functions
// only (through PieceProblem); it does not know which terms the model has, and it does not know
// which integrator it drives (adaptive_plant.hpp, Stepper).
//
// The zero-order-held command is a discontinuity of the right-hand side at every sample where it
// changes (and d_sys jumps where a step term switches). No method may carry information across
// such a jump (a multistep method's interpolating polynomial would span it; a one-step method's
// FSAL stage would be the old right-hand side), so the plant restarts the integrator there, and
// only there: a sample whose command and held disturbance equal the previous ones continues
// without a restart. Each piece ends at a stop time, so no step is taken beyond the command that
// is known; docs/model.md "Integrators" has the measurements behind the options.
//
// Events are the integrator's root finding: three functions with crossing directions, the
// model's event_functions. At an event the state is projected as the regime requires (contact:
// onto the stop, z' = 0; velocity zero: z' = 0) and the integrator restarts.

#include "adaptive_plant.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "duav/error.hpp"
#include "plant_factories.hpp"

namespace duav::detail {
namespace {

// More events than this within one piece means the regimes chatter on one instant.
constexpr int kMaxEventsPerPiece = 1000;

class AdaptivePlant final : public Plant {
 public:
  AdaptivePlant(const PlantParams& params, const Disturbance& disturbance,
                const StepperFactory& make, double init_step_fraction, bool stop_at_samples)
      : model_(params, disturbance),
        m_(model_.constants()),
        init_step_fraction_(init_step_fraction),
        stop_at_samples_(stop_at_samples),
        has_switches_(model_.next_switch_after(-std::numeric_limits<double>::infinity()) !=
                      std::numeric_limits<double>::infinity()) {
    p_.model = &model_;
    stepper_ = make(&p_, model_.layout().size);
    reset(default_state(m_));
  }

  AdaptivePlant(const AdaptivePlant&) = delete;
  AdaptivePlant& operator=(const AdaptivePlant&) = delete;

  void reset(const PlantState& initial) override {
    check_initial_state(m_, initial);
    t_ = initial.t_s;
    p_.in = model_.input(initial.applied_pwm_us, t_);
    StateVector x = model_.pack(initial);
    const double a = model_.rest_accel(x.data(), p_.in, model_.disturbance(t_, p_.in));
    p_.regime = settle(m_, x[0], x[1], a);
    arm_events(m_, p_.regime, x[0], x[1], true);
    double* y = stepper_->state();
    for (int i = 0; i < model_.layout().size; ++i) y[i] = x[static_cast<std::size_t>(i)];
    restart(t_, 0.0);         // drops the last run's history
    restart_pending_ = true;  // the first piece starts the integrator again, with its first step
    base_ = stepper_->counters();
    events_ = 0;
    publish(t_);
  }

  void advance_to(double t_end_s, double commanded_pwm_us) override {
    check_advance(t_, t_end_s, commanded_pwm_us);
    if (t_end_s == t_) return;
    double t = t_;
    while (t < t_end_s) {
      const double t1 = has_switches_ ? std::min(t_end_s, model_.next_switch_after(t)) : t_end_s;
      begin_piece(t, t1, model_.input(commanded_pwm_us, t));
      integrate_piece(t, t1);
      t = t1;
    }
    t_ = t_end_s;
    publish(t_);
  }

  const PlantState& state() const override { return state_; }

  IntegratorStats stats() const override {
    const IntegratorStats c = stepper_->counters();
    IntegratorStats s;
    s.steps = c.steps - base_.steps;
    s.rhs_evals = c.rhs_evals - base_.rhs_evals;
    s.reinits = c.reinits - base_.reinits;
    s.root_events = events_;
    return s;
  }

 private:
  double* y() { return stepper_->state(); }

  // Restarts the integrator at t from y() (the only place its history is dropped), with the
  // first step `h0` (0: the integrator's choice).
  void restart(double t, double h0) {
    int dirs[kNumEventFunctions];
    event_directions(m_, p_.regime, dirs);
    stepper_->restart(t, h0, dirs);
    restarted_at_ = t;
    restart_pending_ = false;
  }

  double first_step(double t, double t1) const {
    return init_step_fraction_ > 0.0 ? init_step_fraction_ * (t1 - t) : 0.0;
  }

  // A new piece: a new command (ZOH) or a new step-disturbance level is a jump of the right-hand
  // side, so the integrator restarts; a held regime whose release condition the jump has met
  // releases now.
  void begin_piece(double t, double t1, const PieceInput& in) {
    const bool jump = in.u != p_.in.u || in.d_held != p_.in.d_held;
    p_.in = in;
    if (jump && p_.regime.held()) {
      EventKind kind;
      const double a = model_.rest_accel(y(), p_.in, model_.disturbance(t, p_.in));
      if (releases(m_, p_.regime, a, &kind)) apply_event(kind, a);
    }
    if (jump || restart_pending_) restart(t, first_step(t, t1));
    if (stop_at_samples_) stepper_->set_stop_time(t1);
  }

  // Projects the state for an event of `kind` and enters the new regime; the caller restarts.
  void apply_event(EventKind kind, double a_rest) {
    double* x = y();
    p_.regime = after_event(m_, kind, x[0], x[1], a_rest);
    arm_events(m_, p_.regime, x[0], x[1], true);
    ++events_;
  }

  void integrate_piece(double t0, double t1) {
    double t = t0;
    for (int events = 0;; ++events) {
      if (events > kMaxEventsPerPiece) {
        throw Error(std::string(stepper_->name()) + " plant: more than " +
                    std::to_string(kMaxEventsPerPiece) +
                    " events between t = " + std::to_string(t0) + " s and " + std::to_string(t1) +
                    " s: the friction/contact regimes chatter");
      }
      // Right after a restart the integrator needs a first step; an interval at rounding level
      // cannot be stepped (CV_TOO_CLOSE) and the state changes over it by less than rounding.
      if (restarted_at_ == t && t1 - t <= 1e-12 * std::max(1.0, std::abs(t1))) return;
      double tret = t;
      if (stepper_->evolve(t1, &tret) == Stepper::Outcome::kRoot) {
        on_root(tret, t1);
        t = tret;
        if (t >= t1) return;
        if (stop_at_samples_) stepper_->set_stop_time(t1);
        continue;
      }
      break;
    }
    catch_missed_events(t1);
  }

  void on_root(double t, double t1) {
    int found[kNumEventFunctions] = {0, 0, 0};
    stepper_->root_info(found);
    // Contact wins over a simultaneous z' = 0 (the stop decides where the vehicle rests).
    int slot = -1;
    for (int s : {1, 2, 0}) {
      if (found[s] != 0) {
        slot = s;
        break;
      }
    }
    if (slot < 0) return;
    apply_event(event_kind(p_.regime, slot),
                model_.rest_accel(y(), p_.in, model_.disturbance(t, p_.in)));
    restart(t, first_step(t, t1));
  }

  // Root finding can skip a crossing that starts exactly at a restart point (the integrator
  // deactivates a root function that is zero there). Should that ever let the state cross a stop
  // or move against the friction direction, settle it at the end of the piece instead of going
  // on wrongly. Between integrator calls the event functions are re-armed (see
  // kVelocityEventTol_mm_s): each function changes only where it is positive under both
  // thresholds, so the integrator's stored value keeps its sign.
  void catch_missed_events(double t) {
    if (p_.regime.held()) return;
    double* x = y();
    double g[kNumEventFunctions];
    event_functions(m_, p_.regime, x[0], x[1], 0.0, g);
    if (g[0] >= 0.0 && g[1] >= 0.0 && g[2] <= 0.0) {
      arm_events(m_, p_.regime, x[0], x[1], false);
      return;
    }
    p_.regime = settle(m_, x[0], x[1], model_.rest_accel(x, p_.in, model_.disturbance(t, p_.in)));
    arm_events(m_, p_.regime, x[0], x[1], true);
    restart_pending_ = true;
  }

  void publish(double t) { state_ = model_.unpack(t, stepper_->state(), p_.in.u, p_.regime.mode); }

  PlantModel model_;
  const ModelConstants& m_;
  double init_step_fraction_;
  bool stop_at_samples_;
  bool has_switches_;
  PieceProblem p_;  // the piece's input and regime, which the stepper's callbacks read
  std::unique_ptr<Stepper> stepper_;

  double t_ = 0.0;
  double restarted_at_ = std::numeric_limits<double>::quiet_NaN();
  bool restart_pending_ = true;
  IntegratorStats base_;  // the stepper's counters at the last reset()
  std::int64_t events_ = 0;
  PlantState state_;
};

}  // namespace

std::unique_ptr<Plant> make_adaptive_plant(const PlantParams& params,
                                           const Disturbance& disturbance,
                                           const StepperFactory& make, double init_step_fraction,
                                           bool stop_at_samples) {
  return std::make_unique<AdaptivePlant>(params, disturbance, make, init_step_fraction,
                                         stop_at_samples);
}

std::unique_ptr<Plant> make_cvode_plant(const PlantParams& params, const Disturbance& disturbance,
                                        const IntegratorParams& integrator,
                                        const CvodeTuning& tuning) {
  return make_adaptive_plant(
      params, disturbance,
      [&](PieceProblem* p, int n) { return make_cvode_stepper(p, n, integrator, tuning); },
      tuning.init_step_fraction, tuning.stop_at_samples);
}

std::unique_ptr<Plant> make_arkode_plant(const PlantParams& params, const Disturbance& disturbance,
                                         const IntegratorParams& integrator,
                                         const ArkodeTuning& tuning) {
  return make_adaptive_plant(
      params, disturbance,
      [&](PieceProblem* p, int n) { return make_arkode_stepper(p, n, integrator, tuning); }, 0.0,
      tuning.stop_at_samples);
}

}  // namespace duav::detail
