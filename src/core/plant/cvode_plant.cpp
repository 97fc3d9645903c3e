// The default plant integrator: SUNDIALS CVODE on the whole declared state of the plant model
// (plant_model.hpp), with root finding for every mode change. The integrator calls
// PlantModel::rhs and the model's event functions only; it does not know which terms the model
// has.
//
// The zero-order-held command is a discontinuity of the right-hand side at every sample where it
// changes (and d_sys jumps where a step term switches). A multistep method must not carry its
// history across such a jump (its interpolating polynomial would span it), so the plant restarts
// CVODE there (CVodeReInit), and only there: a sample whose command and held disturbance equal the
// previous ones continues without a restart. Each piece ends at a stop time
// (CVodeSetStopTime), so no step is taken beyond the command that is known, and each restart
// starts with the piece length as its first step (CVodeSetInitStep) instead of CVODE's own
// estimate; docs/model.md has the measurements behind both and behind the order and tolerances.
//
// Events are CVODE's root finding: three functions with crossing directions
// (CVodeSetRootDirection), the model's event_functions. At an event the state is projected as the
// regime requires (contact: onto the stop, z' = 0; velocity zero: z' = 0) and CVODE restarts.

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "duav/error.hpp"
#include "plant_factories.hpp"
#include "plant_model.hpp"

namespace duav::detail {
namespace {

// Adams-Moulton with fixed-point iteration: the plant is not stiff (its eigenvalues are 0, the
// lags' -1/T and the drag's -dD/dv, all far below 1/sample), so no Jacobian is needed.

// A long advance_to (a coarse sample time, a fast disturbance) may need many internal steps.
constexpr long kMaxStepsPerCall = 1000000;
// More events than this within one piece means the regimes chatter on one instant.
constexpr int kMaxEventsPerPiece = 1000;

// Owns the SUNDIALS objects; a member so that a throwing constructor still frees them.
struct SundialsHandles {
  SUNContext ctx = nullptr;
  N_Vector y = nullptr;
  void* mem = nullptr;
  SUNNonlinearSolver nls = nullptr;
  SundialsHandles() = default;
  SundialsHandles(const SundialsHandles&) = delete;
  SundialsHandles& operator=(const SundialsHandles&) = delete;
  ~SundialsHandles() {
    if (mem != nullptr) CVodeFree(&mem);
    if (nls != nullptr) SUNNonlinSolFree(nls);
    if (y != nullptr) N_VDestroy(y);
    if (ctx != nullptr) SUNContext_Free(&ctx);
  }
};

class CvodePlant final : public Plant {
 public:
  CvodePlant(const PlantParams& params, const Disturbance& disturbance,
             const IntegratorParams& integrator, const CvodeTuning& tuning)
      : model_(params, disturbance),
        m_(model_.constants()),
        n_(model_.layout().size),
        tuning_(tuning),
        has_switches_(model_.next_switch_after(-std::numeric_limits<double>::infinity()) !=
                      std::numeric_limits<double>::infinity()) {
    check(SUNContext_Create(nullptr, &h_.ctx), "SUNContext_Create");
    h_.y = N_VNew_Serial(n_, h_.ctx);
    if (h_.y == nullptr) throw SolverError("CVODE: cannot allocate the state vector", CV_MEM_FAIL);
    y_ = h_.y;
    N_VConst(0.0, y_);
    h_.mem = CVodeCreate(CV_ADAMS, h_.ctx);
    if (h_.mem == nullptr) throw SolverError("CVODE: CVodeCreate failed", CV_MEM_FAIL);
    mem_ = h_.mem;
    check(CVodeSetErrHandlerFn(mem_, &CvodePlant::on_error, this), "CVodeSetErrHandlerFn");
    check(CVodeInit(mem_, &CvodePlant::rhs, 0.0, y_), "CVodeInit");
    check(CVodeSetUserData(mem_, this), "CVodeSetUserData");
    check(CVodeSStolerances(mem_, integrator.rtol, integrator.atol), "CVodeSStolerances");
    h_.nls = SUNNonlinSol_FixedPoint(y_, 0, h_.ctx);
    if (h_.nls == nullptr) throw SolverError("CVODE: cannot create the fixed-point solver", -1);
    check(CVodeSetNonlinearSolver(mem_, h_.nls), "CVodeSetNonlinearSolver");
    check(CVodeSetMaxOrd(mem_, tuning_.max_order), "CVodeSetMaxOrd");
    check(CVodeSetMaxNumSteps(mem_, kMaxStepsPerCall), "CVodeSetMaxNumSteps");
    if (integrator.max_step_s > 0.0) {
      check(CVodeSetMaxStep(mem_, integrator.max_step_s), "CVodeSetMaxStep");
    }
    check(CVodeRootInit(mem_, kNumEventFunctions, &CvodePlant::roots), "CVodeRootInit");
    reset(default_state(m_));
  }

  CvodePlant(const CvodePlant&) = delete;
  CvodePlant& operator=(const CvodePlant&) = delete;

  void reset(const PlantState& initial) override {
    check_initial_state(m_, initial);
    t_ = initial.t_s;
    in_ = model_.input(initial.applied_pwm_us, t_);
    StateVector x = model_.pack(initial);
    const double a = model_.rest_accel(x.data(), in_, model_.disturbance(t_, in_));
    regime_ = settle(m_, x[0], x[1], a);
    arm_events(m_, regime_, x[0], x[1], true);
    double* y = N_VGetArrayPointer(y_);
    for (int i = 0; i < n_; ++i) y[i] = x[static_cast<std::size_t>(i)];
    restart(t_, 0.0);         // drops the last run's history and counters
    restart_pending_ = true;  // the first piece starts CVODE again, with its first step
    stats_ = IntegratorStats{};
    publish(t_);
  }

  void advance_to(double t_end_s, double commanded_pwm_us) override {
    if (!std::isfinite(t_end_s) || !std::isfinite(commanded_pwm_us)) {
      throw InvalidArgument("Plant::advance_to: time and PWM must be finite");
    }
    if (t_end_s < t_) {
      throw InvalidArgument("Plant::advance_to: t_end_s = " + std::to_string(t_end_s) +
                            " s is before the plant time " + std::to_string(t_) + " s");
    }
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
    IntegratorStats s = stats_;
    long nst = 0, nfe = 0;
    CVodeGetNumSteps(mem_, &nst);
    CVodeGetNumRhsEvals(mem_, &nfe);
    s.steps += nst;
    s.rhs_evals += nfe;
    return s;
  }

 private:
  static int rhs(sunrealtype t, N_Vector y, N_Vector ydot, void* user) {
    const auto* self = static_cast<const CvodePlant*>(user);
    const PlantModel& model = self->model_;
    model.rhs(N_VGetArrayPointer(y), self->in_, model.disturbance(t, self->in_), self->regime_,
              N_VGetArrayPointer(ydot));
    return 0;
  }

  static int roots(sunrealtype t, N_Vector y, sunrealtype* g, void* user) {
    const auto* self = static_cast<const CvodePlant*>(user);
    const PlantModel& model = self->model_;
    model.events(N_VGetArrayPointer(y), self->in_, model.disturbance(t, self->in_), self->regime_,
                 g);
    return 0;
  }

  static void on_error(int code, const char* module, const char* function, char* msg, void* user) {
    auto* self = static_cast<CvodePlant*>(user);
    // Warnings (code > 0) are not failures; keep the last error for the SolverError message.
    if (code < 0) {
      self->last_error_ = std::string(module ? module : "CVODE") +
                          "::" + (function ? function : "?") + ": " + (msg ? msg : "");
    }
  }

  void check(int flag, const char* what) {
    if (flag < 0) {
      std::string message = std::string("CVODE: ") + what + " failed";
      if (!last_error_.empty()) message += " (" + last_error_ + ")";
      throw SolverError(message, flag);
    }
  }

  double* y() { return N_VGetArrayPointer(y_); }

  // Restarts CVODE at t from y_ (the only place its history is dropped), with the first step
  // `h0` (0: CVODE's estimate).
  void restart(double t, double h0) {
    long nst = 0, nfe = 0;
    CVodeGetNumSteps(mem_, &nst);
    CVodeGetNumRhsEvals(mem_, &nfe);
    stats_.steps += nst;
    stats_.rhs_evals += nfe;
    check(CVodeReInit(mem_, t, y_), "CVodeReInit");
    int dirs[kNumEventFunctions];
    event_directions(m_, regime_, dirs);
    check(CVodeSetRootDirection(mem_, dirs), "CVodeSetRootDirection");
    if (h0 > 0.0) check(CVodeSetInitStep(mem_, h0), "CVodeSetInitStep");
    restarted_at_ = t;
    restart_pending_ = false;
    ++stats_.reinits;
  }

  double first_step(double t, double t1) const {
    return tuning_.init_step_fraction > 0.0 ? tuning_.init_step_fraction * (t1 - t) : 0.0;
  }

  // A new piece: a new command (ZOH) or a new step-disturbance level is a jump of the right-hand
  // side, so CVODE restarts; a held regime whose release condition the jump has met releases now.
  void begin_piece(double t, double t1, const PieceInput& in) {
    const bool jump = in.u != in_.u || in.d_held != in_.d_held;
    in_ = in;
    if (jump && regime_.held()) {
      EventKind kind;
      const double a = model_.rest_accel(y(), in_, model_.disturbance(t, in_));
      if (releases(m_, regime_, a, &kind)) apply_event(t, kind, a);
    }
    if (jump || restart_pending_) restart(t, first_step(t, t1));
    if (tuning_.stop_at_samples) check(CVodeSetStopTime(mem_, t1), "CVodeSetStopTime");
  }

  // Projects the state for an event of `kind` and enters the new regime; the caller restarts.
  void apply_event(double /*t*/, EventKind kind, double a_rest) {
    double* x = y();
    regime_ = after_event(m_, kind, x[0], x[1], a_rest);
    arm_events(m_, regime_, x[0], x[1], true);
    ++stats_.root_events;
  }

  void integrate_piece(double t0, double t1) {
    double t = t0;
    for (int events = 0;; ++events) {
      if (events > kMaxEventsPerPiece) {
        throw Error("CVODE plant: more than " + std::to_string(kMaxEventsPerPiece) +
                    " events between t = " + std::to_string(t0) + " s and " + std::to_string(t1) +
                    " s: the friction/contact regimes chatter");
      }
      // Right after a restart CVODE needs a first step; an interval at rounding level cannot be
      // stepped (CV_TOO_CLOSE) and the state changes over it by less than rounding.
      if (restarted_at_ == t && t1 - t <= 1e-12 * std::max(1.0, std::abs(t1))) return;
      sunrealtype tret = t;
      const int flag = CVode(mem_, t1, y_, &tret, CV_NORMAL);
      if (flag == CV_ROOT_RETURN) {
        on_root(tret, t1);
        t = tret;
        if (t >= t1) return;
        if (tuning_.stop_at_samples) check(CVodeSetStopTime(mem_, t1), "CVodeSetStopTime");
        continue;
      }
      check(flag, "CVode");
      break;
    }
    catch_missed_events(t1);
  }

  void on_root(double t, double t1) {
    int found[kNumEventFunctions] = {0, 0, 0};
    check(CVodeGetRootInfo(mem_, found), "CVodeGetRootInfo");
    // Contact wins over a simultaneous z' = 0 (the stop decides where the vehicle rests).
    int slot = -1;
    for (int s : {1, 2, 0}) {
      if (found[s] != 0) {
        slot = s;
        break;
      }
    }
    if (slot < 0) return;
    apply_event(t, event_kind(regime_, slot),
                model_.rest_accel(y(), in_, model_.disturbance(t, in_)));
    restart(t, first_step(t, t1));
  }

  // Root finding can skip a crossing that starts exactly at a restart point (CVODE deactivates
  // a root function that is zero there). Should that ever let the state cross a stop or move
  // against the friction direction, settle it at the end of the piece instead of going on
  // wrongly. Between CVode calls the event functions are re-armed (see kVelocityEventTol_mm_s):
  // each function changes only where it is positive under both thresholds, so CVODE's stored
  // value keeps its sign.
  void catch_missed_events(double t) {
    if (regime_.held()) return;
    double* x = y();
    double g[kNumEventFunctions];
    event_functions(m_, regime_, x[0], x[1], 0.0, g);
    if (g[0] >= 0.0 && g[1] >= 0.0 && g[2] <= 0.0) {
      arm_events(m_, regime_, x[0], x[1], false);
      return;
    }
    regime_ = settle(m_, x[0], x[1], model_.rest_accel(x, in_, model_.disturbance(t, in_)));
    arm_events(m_, regime_, x[0], x[1], true);
    restart_pending_ = true;
  }

  void publish(double t) { state_ = model_.unpack(t, N_VGetArrayPointer(y_), in_.u, regime_.mode); }

  PlantModel model_;
  const ModelConstants& m_;
  int n_;
  CvodeTuning tuning_;
  bool has_switches_;
  SundialsHandles h_;
  void* mem_ = nullptr;   // = h_.mem
  N_Vector y_ = nullptr;  // = h_.y: initial value for CVODE and output of every CVode call
  std::string last_error_;

  Regime regime_;
  PieceInput in_;
  double t_ = 0.0;
  double restarted_at_ = std::numeric_limits<double>::quiet_NaN();
  bool restart_pending_ = true;
  PlantState state_;
  IntegratorStats stats_;
};

}  // namespace

std::unique_ptr<Plant> make_cvode_plant(const PlantParams& params, const Disturbance& disturbance,
                                        const IntegratorParams& integrator,
                                        const CvodeTuning& tuning) {
  return std::make_unique<CvodePlant>(params, disturbance, integrator, tuning);
}

}  // namespace duav::detail
