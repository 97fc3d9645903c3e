// The default plant integrator: SUNDIALS CVODE with root finding for every mode change.
//
// How the zero-order hold is handled (docs/model.md, "Integrators", has the measurements behind
// this choice). The command enters eq. (1) only through the thrust b (p - tau0), and p is the
// output of a linear lag driven by a piecewise-constant input, so the thrust, c, the friction of
// the current mode and the constant/step disturbance terms integrate in closed form over each
// piece (detail::HeldChannel). CVODE integrates what remains, z_rest'' = d_sine(t) (plus the
// sensor lag's share), which does not depend on the command. So:
//   * the ZOH jumps never reach CVODE: no CVodeReInit and no stop at the samples, the method keeps
//     its order and step across sample times, and CVode returns each sample by interpolation;
//   * the total state z = Z_held + z_rest feeds the root functions, which CVODE evaluates only
//     up to each tout (CV_NORMAL), i.e. never beyond the command that is known;
//   * at an event (z' = 0, contact, release) the split is rebased on the total state and CVODE
//     restarts from there (CVodeReInit), which is where the friction direction changes;
//   * CVODE's root checks cost about as much per sample as the rest of the CVode call, so the
//     root functions are registered only while an event is possible: a bound on |z''| over the
//     piece (event_possible) proves, sample by sample, that no event function can reach its
//     threshold. Registering them again needs a restart (CVODE evaluates the root functions at
//     the start of an integration only, CVodeRootInit alone leaves them unset), which is rare:
//     it takes the vehicle coming close to rest or to a stop.

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "duav/error.hpp"
#include "plant_factories.hpp"
#include "plant_model.hpp"

namespace duav::detail {
namespace {

// Adams-Moulton: z_rest'' = d_sine(t) is smooth and not stiff (the only eigenvalues are 0 and
// -1/T of the sensor lag), so the non-stiff family with fixed-point iteration needs no Jacobian.
// The order cap (kCvodeMaxOrder) trades interpolation cost per sample (CVodeGetDky is O(q)
// vector operations and runs every sample) against steps; chosen by bench_plant --sweep.

// A long advance_to (a coarse sample time, a fast disturbance) may need many internal steps.
constexpr long kMaxStepsPerCall = 1000000;
// More events than this within one piece means the regimes chatter on one instant.
constexpr int kMaxEventsPerPiece = 1000;
// Root functions are dropped only when no event is possible within this many piece lengths, so
// that they are not switched on and off from one sample to the next.
constexpr double kRootReleaseHorizon = 20.0;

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
             const IntegratorParams& integrator, int max_order)
      : m_(params), d_(disturbance), n_(m_.lag == PlantLag::kSensor ? 3 : 2) {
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
    check(CVodeSetMaxOrd(mem_, max_order), "CVodeSetMaxOrd");
    check(CVodeSetMaxNumSteps(mem_, kMaxStepsPerCall), "CVodeSetMaxNumSteps");
    if (integrator.max_step_s > 0.0) {
      check(CVodeSetMaxStep(mem_, integrator.max_step_s), "CVodeSetMaxStep");
    }
    roots_on_ = false;  // reset() registers them when an event is possible
    reset(default_state(m_));
  }

  CvodePlant(const CvodePlant&) = delete;
  CvodePlant& operator=(const CvodePlant&) = delete;

  void reset(const PlantState& initial) override {
    check_initial_state(m_, initial);
    t_ = initial.t_s;
    // Before the first advance_to the actuator is taken to be applying what the state says.
    u_ = initial.applied_pwm_us;
    d_held_ = d_.held(t_);
    double z = initial.z_mm;
    double zdot = initial.zdot_mm_s;
    const double lag = m_.lag == PlantLag::kSensor ? initial.sensed_z_mm : initial.applied_pwm_us;
    const double a_net = net_accel(m_, d_, d_held_, initial.applied_pwm_us, t_);
    regime_ = settle(m_, z, zdot, a_net);
    arm_events(m_, regime_, z, zdot, true);
    // Whether root functions are needed from here is decided at the first piece; a reset
    // registers them so that the decision starts from a known state.
    enable_roots(true);
    restart(t_, z, zdot, lag);
    stats_ = IntegratorStats{};  // a new run: the restart above is its start, not a restart
    publish(t_);
  }

  void advance_to(double t_end_s, double commanded_pwm_us) override {
    if (!std::isfinite(t_end_s) || !std::isfinite(commanded_pwm_us)) {
      throw std::invalid_argument("Plant::advance_to: time and PWM must be finite");
    }
    if (t_end_s < t_) {
      throw std::invalid_argument("Plant::advance_to: t_end_s = " + std::to_string(t_end_s) +
                                  " s is before the plant time " + std::to_string(t_) + " s");
    }
    if (t_end_s == t_) return;
    u_ = commanded_pwm_us;
    double t = t_;
    while (t < t_end_s) {
      const double t1 = std::min(t_end_s, d_.next_switch_after(t));
      begin_piece(t, t1);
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
  struct Totals {
    double z, zdot, lag, pwm;
  };

  static int rhs(sunrealtype t, N_Vector y, N_Vector ydot, void* user) {
    const auto* self = static_cast<const CvodePlant*>(user);
    const sunrealtype* x = N_VGetArrayPointer(y);
    sunrealtype* f = N_VGetArrayPointer(ydot);
    if (self->regime_.held()) {
      // The stop or static friction carries whatever the held forcing and d_sine do not.
      for (int i = 0; i < self->n_; ++i) f[i] = 0.0;
      return 0;
    }
    f[0] = x[1];
    f[1] = self->d_.smooth(t);
    if (self->n_ == 3) f[2] = (x[0] - x[2]) / self->m_.lag_T;
    return 0;
  }

  static int roots(sunrealtype t, N_Vector y, sunrealtype* g, void* user) {
    const auto* self = static_cast<const CvodePlant*>(user);
    const Totals tot = self->totals(t, N_VGetArrayPointer(y));
    const double a_net =
        self->regime_.held() ? net_accel(self->m_, self->d_, self->d_held_, tot.pwm, t) : 0.0;
    event_functions(self->m_, self->regime_, tot.z, tot.zdot, a_net, g);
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

  // The held channel at t, memoised: the root functions evaluate it at tout inside CVode, and the
  // missed-event check, the published state and the next piece all need it there again.
  const HeldChannel::Value& held_at(double t) const {
    if (t != memo_t_) {
      memo_ = ch_.at(m_, t);
      memo_t_ = t;
    }
    return memo_;
  }
  void set_channel(const HeldChannel& ch) {
    ch_ = ch;
    memo_t_ = std::numeric_limits<double>::quiet_NaN();
  }

  Totals totals(double t, const sunrealtype* y) const {
    const HeldChannel::Value& h = held_at(t);
    Totals out;
    out.z = h.z + y[0];
    out.zdot = h.v + y[1];
    out.pwm = h.pwm;
    if (m_.lag == PlantLag::kSensor) {
      out.lag = h.lag + y[2];
    } else if (m_.lag == PlantLag::kActuator) {
      out.lag = h.lag;
    } else {
      out.lag = out.z;
    }
    return out;
  }

  // Rebases the split on the total state at t (all of it in the closed-form channel, nothing in
  // CVODE) and restarts CVODE there: the only place the history is discarded.
  void restart(double t, double z, double zdot, double lag) {
    long nst = 0, nfe = 0;
    CVodeGetNumSteps(mem_, &nst);
    CVodeGetNumRhsEvals(mem_, &nfe);
    stats_.steps += nst;
    stats_.rhs_evals += nfe;
    set_channel(start_channel(m_, regime_, t, z, zdot, lag, u_, d_held_));
    N_VConst(0.0, y_);
    check(CVodeReInit(mem_, t, y_), "CVodeReInit");
    if (roots_on_) {
      int dirs[kNumEventFunctions];
      event_directions(m_, regime_, dirs);
      check(CVodeSetRootDirection(mem_, dirs), "CVodeSetRootDirection");
    }
    restarted_at_ = t;
    ++stats_.reinits;
  }

  void enable_roots(bool on) {
    if (on == roots_on_) return;
    if (on) {
      check(CVodeRootInit(mem_, kNumEventFunctions, &CvodePlant::roots), "CVodeRootInit");
    } else {
      check(CVodeRootInit(mem_, 0, nullptr), "CVodeRootInit");
    }
    roots_on_ = on;
  }

  // Whether any event function of the current regime can reach its threshold within `horizon`
  // seconds of t. Rigorous: over the piece |z''| <= |accel| + |lag_gain| + sum |A_i| (the lag
  // term b (p - u) stays between 0 and b (p0 - u)), and a_net moves by at most |lag_gain| plus
  // the sine terms' change.
  bool event_possible(double t, double horizon) const {
    const Totals tot = totals(t, N_VGetArrayPointer(y_));
    if (regime_.held()) {
      const double a = net_accel(m_, d_, d_held_, tot.pwm, t);
      const double da = std::abs(ch_.lag_gain) + d_.smooth_change_bound(horizon);
      const double f = m_.friction;
      switch (regime_.mode) {
        case PlantMode::kStuck:
          return a + da > f || a - da < -f;
        case PlantMode::kOnGround:
          return a + da > f;
        case PlantMode::kAtTopStop:
          return a - da < -f;
        case PlantMode::kFree:
          break;
      }
      return true;
    }
    const double accel = std::abs(ch_.accel) + std::abs(ch_.lag_gain) + d_.smooth_bound();
    const double dv = accel * horizon;
    const double dz = std::abs(tot.zdot) * horizon + 0.5 * accel * horizon * horizon;
    if (regime_.dir != 0 && regime_.dir * tot.zdot <= dv) return true;
    return tot.z - dz <= m_.ground + kContactEventTol_mm ||
           tot.z + dz >= m_.top - kContactEventTol_mm;
  }

  // A new piece: new command (ZOH) or new step-disturbance level. CVODE's remainder is
  // untouched; a held regime whose release condition the jump has already met releases now.
  void begin_piece(double t, double t1) {
    d_held_ = d_.held(t);
    const HeldChannel::Value& h = held_at(t);
    set_channel(start_channel(m_, regime_, t, h.z, h.v, h.lag, u_, d_held_));
    if (regime_.held()) {
      const Totals tot = totals(t, N_VGetArrayPointer(y_));
      EventKind kind;
      if (releases(m_, regime_, net_accel(m_, d_, d_held_, tot.pwm, t), &kind)) {
        apply_event(t, kind, tot);
      }
    }
    const double piece = t1 - t;
    if (!roots_on_) {
      if (event_possible(t, piece)) {
        // Register the root functions and restart here, so that CVODE evaluates them at the
        // start of the integration (rebased split: nothing is lost but the history).
        enable_roots(true);
        const Totals tot = totals(t, N_VGetArrayPointer(y_));
        // Arming was not updated while the roots were off (catch_missed_events skips then).
        if (!regime_.held()) arm_events(m_, regime_, tot.z, tot.zdot, false);
        restart(t, tot.z, tot.zdot, tot.lag);
      }
    } else if (!event_possible(t, kRootReleaseHorizon * piece)) {
      enable_roots(false);
    }
  }

  void apply_event(double t, EventKind kind, Totals tot) {
    const double a_net = net_accel(m_, d_, d_held_, tot.pwm, t);
    regime_ = after_event(m_, kind, tot.z, tot.zdot, a_net);
    arm_events(m_, regime_, tot.z, tot.zdot, true);
    ++stats_.root_events;
    enable_roots(true);  // the state sits on a boundary now: the next event may be close
    restart(t, tot.z, tot.zdot, tot.lag);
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
      // stepped (CV_TOO_CLOSE) and z_rest changes over it by less than rounding.
      if (restarted_at_ == t && t1 - t <= 1e-12 * std::max(1.0, std::abs(t1))) return;
      sunrealtype tret = t;
      const int flag = CVode(mem_, t1, y_, &tret, CV_NORMAL);
      if (flag == CV_ROOT_RETURN) {
        on_root(tret);
        t = tret;
        if (t >= t1) return;
        continue;
      }
      check(flag, "CVode");
      break;
    }
    catch_missed_events(t1);
  }

  void on_root(double t) {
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
    apply_event(t, event_kind(regime_, slot), totals(t, N_VGetArrayPointer(y_)));
  }

  // Root finding can skip a crossing that starts exactly at a restart point (CVODE deactivates
  // a root function that is zero there). Should that ever let the state cross a stop or move
  // against the friction direction, settle it at the next sample instead of going on wrongly.
  // Between CVode calls the event functions are re-armed (see kVelocityEventTol_mm_s): each
  // function changes only where it is positive under both thresholds, so CVODE's stored value
  // keeps its sign.
  void catch_missed_events(double t) {
    // Without root functions event_possible() has proved that nothing could cross.
    if (regime_.held() || !roots_on_) return;
    const Totals tot = totals(t, N_VGetArrayPointer(y_));
    double g[kNumEventFunctions];
    event_functions(m_, regime_, tot.z, tot.zdot, 0.0, g);
    if (g[0] >= 0.0 && g[1] >= 0.0 && g[2] <= 0.0) {
      arm_events(m_, regime_, tot.z, tot.zdot, false);
      return;
    }
    double z = tot.z, zdot = tot.zdot;
    regime_ = settle(m_, z, zdot, net_accel(m_, d_, d_held_, tot.pwm, t));
    arm_events(m_, regime_, z, zdot, true);
    enable_roots(true);
    restart(t, z, zdot, tot.lag);
  }

  void publish(double t) {
    const Totals tot = totals(t, N_VGetArrayPointer(y_));
    state_.t_s = t;
    state_.z_mm = tot.z;
    state_.zdot_mm_s = tot.zdot;
    state_.applied_pwm_us = tot.pwm;
    state_.sensed_z_mm = m_.lag == PlantLag::kSensor ? tot.lag : tot.z;
    state_.mode = regime_.mode;
  }

  ModelConstants m_;
  DisturbanceSplit d_;
  int n_;
  SundialsHandles h_;
  void* mem_ = nullptr;   // = h_.mem
  N_Vector y_ = nullptr;  // = h_.y: initial value for CVODE and output of every CVode call
  std::string last_error_;

  Regime regime_;
  HeldChannel ch_;
  mutable double memo_t_ = std::numeric_limits<double>::quiet_NaN();
  mutable HeldChannel::Value memo_{};
  double u_ = 0.0;
  double d_held_ = 0.0;
  double t_ = 0.0;
  double restarted_at_ = std::numeric_limits<double>::quiet_NaN();
  bool roots_on_ = false;  // root functions registered with CVODE
  PlantState state_;
  IntegratorStats stats_;
};

}  // namespace

std::unique_ptr<Plant> make_cvode_plant(const PlantParams& params, const Disturbance& disturbance,
                                        const IntegratorParams& integrator, int max_order) {
  return std::make_unique<CvodePlant>(params, disturbance, integrator, max_order);
}

}  // namespace duav::detail
