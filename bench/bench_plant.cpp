// bench_plant: cost and accuracy of the plant integrators on the paper's closed loop (issue 2,
// "Speed"). The 280-s trapezoid of eq. (31) with d_sys = 0.5 sin t (eq. 29), flown by each
// controller at a 1-ms sample time, on
//   exact   the exact discretisation (make_exact_linear_plant), the reference for the errors;
//   cvode   make_plant() with CVODE (the product default);
//   arkode  make_plant() with ARKODE's explicit Runge-Kutta (integrator.method: arkode);
//   rk4     make_plant() with fixed-step RK4;
// each also through duav's experiment loop (duav::Experiment, what duav_run and the sweeps run:
// velocity estimator, every metric of summary.json per segment, safety checks), which does more
// per sample than the loop below and the Python baseline;
// and, for the PID loop, on bare loops written out by hand with the same settings:
//   hand rk4           a plain RK4 loop on (z, z', p);
//   inline loop        bench/python_rk4_loop.py in C++, one function without duav's classes
//                      (PID, lag none, 1 substep only), with sin calls or a sine phasor;
//   bare split         the CVODE problem of the plant (closed-form held forcing, CVODE on the
//                      sine remainder), one CVode call per sample, no mode logic;
//   bare split+roots   the same with the plant's three root functions;
//   textbook tstop     CVODE on the full state, CVodeSetStopTime at every sample, history kept;
//   textbook reinit    CVODE on the full state, CVodeReInit at every sample.
// Friction is 0 and the stops are out of reach so that the exact reference applies; --events
// adds a run with the default friction and stops (no exact reference there).
//
// Times are the best of --repeats runs, wall clock and process CPU time (the machine is shared).
// Controllers: pid, smc, fsmfc with their defaults, and pid-noaw, Table 3's PID without
// anti-windup. Integrators are judged on loops that are continuous functions of the state; a loop
// that switches on exact comparisons (a saturating relay such as the F-SMFC's limit cycle)
// amplifies differences at rounding level into different trajectories.

#include <arkode/arkode_erkstep.h>
#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "../src/core/plant/plant_factories.hpp"
#include "duav/command_chain.hpp"
#include "duav/controller.hpp"
#include "duav/experiment.hpp"
#include "duav/plant.hpp"
#include "duav/plant_exact.hpp"
#include "duav/process.hpp"
#include "duav/reference.hpp"
#include "duav/telemetry.hpp"

namespace {

using namespace duav;

struct Options {
  std::string controllers = "pid,smc,fsmfc";
  std::string lag = "actuator";
  double rtol = IntegratorParams{}.rtol, atol = IntegratorParams{}.atol;
  double sample_time_s = 1e-3;
  double duration_s = 280.0;
  int repeats = 3;
  int rk4_substeps = 1;
  bool baselines = true;
  bool textbook = true;
  bool sweep = false;
  bool events = false;
  int pairs = 0;     // --pairs N: the interleaved-pair comparisons instead of the table
  std::string only;  // comma list of row kinds (exact, cvode, rk4, experiment, hand, inline, bare,
                     // textbook)
  bool runs(const std::string& kind) const {
    return only.empty() || ("," + only + ",").find("," + kind + ",") != std::string::npos;
  }
};

double cpu_now() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
double wall_now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Result {
  double wall_s = 1e300, cpu_s = 1e300;
  double rmse_mm = 0.0;
  std::int64_t saturated = 0;  // samples at which the command chain clipped the command
  std::vector<double> z;  // true altitude at every sample, for the deviation from the exact run
  IntegratorStats stats;
  bool has_stats = false;
};

std::unique_ptr<Controller> make_controller(const std::string& name) {
  if (name == "pid") return make_pid(PidParams{});
  if (name == "pid-noaw") {
    PidParams p;
    p.anti_windup = AntiWindup::kNone;
    return make_pid(p);
  }
  if (name == "smc") return make_smc(SmcParams{});
  if (name == "fsmfc") return make_fsmfc(paper_fsmfc_params());
  throw std::invalid_argument("unknown controller " + name);
}

// The closed loop of the experiment (Experiment::run): measure, difference for z', control,
// command chain, ZOH over one sample. advance(t_end, pwm) integrates and returns the measured
// altitude; true(r) the true one (they differ behind a sensor lag). Errors use the true z.
template <class Advance, class True>
Result closed_loop(const Options& o, Controller& ctl, Advance&& advance, True&& true_z,
                   bool keep_z) {
  const WaypointReference ref = make_trapezoid_eq31();
  CommandChain chain{ActuatorLimits{}};
  const double dt = o.sample_time_s;
  const auto n = static_cast<std::int64_t>(std::llround(o.duration_s / dt));
  Result r;
  if (keep_z) r.z.reserve(static_cast<std::size_t>(n));
  ctl.reset();
  chain.reset(ActuatorLimits{}.tau_esc0_us);
  double z = 0.0, zt = 0.0, last_z = 0.0, sum_e2 = 0.0;
  for (std::int64_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * dt;
    const ReferenceSample rs = ref.at(t);
    const double zdot = k == 0 ? 0.0 : (z - last_z) / dt;
    last_z = z;
    const double tau_u = ctl.update(ControllerInput{t, dt, z, zdot, rs});
    const CommandOutput cmd = chain.process(tau_u, dt);
    ctl.on_applied(cmd.tau_u_applied_us);
    if (cmd.saturated) ++r.saturated;
    const double e = zt - rs.z_mm;
    sum_e2 += e * e;
    if (keep_z) r.z.push_back(zt);
    z = advance(static_cast<double>(k + 1) * dt, cmd.pwm_us);
    zt = true_z(z);
  }
  r.rmse_mm = std::sqrt(sum_e2 / static_cast<double>(n));
  return r;
}

// Best of `repeats` runs of make_run(false) (each builds a fresh plant and controller); the
// trajectory for the error columns comes from one more, untimed run, make_run(true). The timed
// runs compute what the Python loop computes, no recording of every sample.
Result timed(const Options& o, const std::function<Result(bool record)>& make_run, int repeats) {
  double best_wall = 1e300, best_cpu = 1e300;
  for (int i = 0; i < repeats; ++i) {
    const double w0 = wall_now(), c0 = cpu_now();
    make_run(false);
    best_wall = std::min(best_wall, wall_now() - w0);
    best_cpu = std::min(best_cpu, cpu_now() - c0);
  }
  Result best = make_run(true);
  best.wall_s = best_wall;
  best.cpu_s = best_cpu;
  (void)o;
  return best;
}

PlantParams reference_plant(const Options& o) {
  PlantParams p;
  p.friction_force_N = 0.0;
  // Out of reach: the exact reference has no stops, and the loop starts by sinking below 0.
  p.ground_z_mm = -1e9;
  p.top_stop_z_mm = 1e9;
  if (o.lag == "actuator") {
    p.lag.placement = LagPlacement::kActuator;
  } else if (o.lag == "sensor") {
    p.lag.placement = LagPlacement::kSensor;
  } else if (o.lag == "none") {
    p.lag.placement = LagPlacement::kNone;
  } else {
    throw std::invalid_argument("--lag must be actuator, sensor or none");
  }
  return p;
}

Disturbance paper_disturbance() {
  DisturbanceTerm d;
  d.kind = DisturbanceTerm::Kind::kSine;
  d.amplitude_mm_s2 = 0.5;  // eq. (29)
  d.frequency_rad_s = 1.0;
  return Disturbance({d});
}

Result run_plant(const Options& o, const std::string& controller,
                 const std::function<std::unique_ptr<Plant>()>& make, int repeats) {
  Result last_stats;
  Result r = timed(
      o,
      [&](bool record) {
        auto plant = make();
        plant->reset(PlantState{});
        auto ctl = make_controller(controller);
        Plant* p = plant.get();
        Result res = closed_loop(
            o, *ctl,
            [p](double t, double pwm) {
              p->advance_to(t, pwm);
              return p->state().sensed_z_mm;
            },
            [p](double) { return p->state().z_mm; }, record);
        res.stats = p->stats();
        res.has_stats = true;
        return res;
      },
      repeats);
  return r;
}

// Records the true altitude at every tick of the running phase, for the error columns.
class TrajectorySink final : public TelemetrySink {
 public:
  explicit TrajectorySink(std::vector<double>* z) : z_(z) {}
  void on_run_start(const RunInfo&) override {}
  void on_tick(const TickRecord& tick) override {
    if (tick.phase == RunPhase::kRunning) z_->push_back(tick.meas.z_true_mm);
  }
  void on_phase(const PhaseEvent&) override {}
  void on_run_end(const RunSummary&) override {}

 private:
  std::vector<double>* z_;
};

// The same run through duav::Experiment with a SimulatedProcess around the plant, without noise
// and without sinks (as a sweep runs it); the recording run adds the trajectory sink.
Result run_experiment(const Options& o, const std::string& controller,
                      const std::function<std::unique_ptr<Plant>()>& make, int repeats) {
  return timed(
      o,
      [&](bool record) {
        SimulatedProcess process(make(), PlantState{}, o.sample_time_s, NoiseParams{}, 1);
        auto ctl = make_controller(controller);
        const WaypointReference ref = make_trapezoid_eq31();
        ExperimentOptions options;
        options.duration_s = o.duration_s;
        Experiment experiment(process, *ctl, ref, CommandChain(ActuatorLimits{}),
                              VelocityEstimator(VelocityEstimatorParams{}), options);
        Result r;
        TrajectorySink sink(&r.z);
        if (record) experiment.add_sink(&sink);
        const ExperimentResult out = experiment.run(RunInfo{});
        r.rmse_mm = out.summary.overall.rmse_mm;
        r.saturated = std::llround(out.summary.overall.time_saturated_s / o.sample_time_s);
        r.stats = process.plant().stats();
        r.has_stats = true;
        return r;
      },
      repeats);
}

// ------------------------------------------------------------------------------------------
// Bare loops, written out by hand for the paper's plant (b, c, tau0 of eq. 1, d = 0.5 sin t).

constexpr double kB = 0.024674, kC = -0.442705, kTau0 = 1580.0, kT = 1.0;

Result hand_rk4(const Options& o, Controller& ctl, bool actuator_lag, bool record) {
  double z = 0.0, v = 0.0, p = kTau0;
  const int m = o.rk4_substeps;
  return closed_loop(
      o, ctl,
      [&, t = 0.0](double t_end, double u) mutable {
        auto f = [&](double ts, double zz, double vv, double pp, double* d) {
          (void)zz;
          d[0] = vv;
          d[1] = kB * ((actuator_lag ? pp : u) - kTau0) + kC + 0.5 * std::sin(ts);
          d[2] = actuator_lag ? (u - pp) / kT : 0.0;
        };
        const double h = (t_end - t) / m;
        for (int j = 0; j < m; ++j) {
          const double ts = t + j * h;
          double k1[3], k2[3], k3[3], k4[3];
          f(ts, z, v, p, k1);
          f(ts + 0.5 * h, z + 0.5 * h * k1[0], v + 0.5 * h * k1[1], p + 0.5 * h * k1[2], k2);
          f(ts + 0.5 * h, z + 0.5 * h * k2[0], v + 0.5 * h * k2[1], p + 0.5 * h * k2[2], k3);
          f(ts + h, z + h * k3[0], v + h * k3[1], p + h * k3[2], k4);
          z += h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]);
          v += h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]);
          p += h / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]);
        }
        t = t_end;
        return z;
      },
      [](double z_measured) { return z_measured; }, record);
}

// The plain-Python loop of bench/python_rk4_loop.py written out in C++ as one function: the
// paper's plant without lag, eq. (31) searched forward, Table 3's PID with conditional
// anti-windup, the PWM clamp and one RK4 step per sample, no duav class and no virtual call.
// It is the yardstick for what the abstractions of the product path cost. The sine of eq. (29)
// is either called three times a step, as the Python loop does, or carried as a rotating
// phasor, as the RK4 plant does. Only for the PID of Table 3 on the lag-free plant.
Result inline_loop(const Options& o, bool phasors, bool record) {
  // The same numbers as the product's defaults (Table 3, the PWM range, eq. 31's corners), read
  // once into locals; nothing of duav is called inside the loop.
  const PidParams pid;
  const double kKp = pid.kp_us_per_mm, kKi = pid.ki_us_per_mm_s, kKd = pid.kd_us_s_per_mm;
  const ActuatorLimits limits;
  const double kPwmMin = limits.pwm_min_us, kPwmMax = limits.pwm_max_us;
  const std::vector<Waypoint> corners = make_trapezoid_eq31().points();
  std::vector<double> corner_t, corner_z;
  for (const Waypoint& w : corners) {
    corner_t.push_back(w.t_s);
    corner_z.push_back(w.z_mm);
  }
  const double* kCornerT = corner_t.data();
  const double* kCornerZ = corner_z.data();
  const int last_segment = static_cast<int>(corners.size()) - 2;
  const double dt = o.sample_time_s;
  const auto n = static_cast<std::int64_t>(std::llround(o.duration_s / dt));
  Result r;
  if (record) r.z.reserve(static_cast<std::size_t>(n));
  double z = 0.0, v = 0.0, last_z = 0.0, integral = 0.0, sum_e2 = 0.0, t_plant = 0.0;
  int saturation = 0, seg = 0;
  double ph_s = 0.0, ph_c = 1.0;  // sin and cos of t_plant
  const double turn_s = std::sin(0.5 * dt), turn_c = std::cos(0.5 * dt);
  for (std::int64_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * dt;
    while (seg < last_segment && t >= kCornerT[seg + 1]) ++seg;
    double zd = kCornerZ[seg + 1], zd_dot = 0.0;
    if (t < kCornerT[seg + 1]) {
      zd_dot = (kCornerZ[seg + 1] - kCornerZ[seg]) / (kCornerT[seg + 1] - kCornerT[seg]);
      zd = kCornerZ[seg] + zd_dot * (t - kCornerT[seg]);
    }
    const double zdot = k == 0 ? 0.0 : (z - last_z) / dt;
    last_z = z;
    const double e = z - zd, edot = zdot - zd_dot, step = e * dt;
    if (!(saturation * (-kKi * step) > 0.0)) integral += step;
    double pwm = kTau0 - (kKp * e + kKi * integral + kKd * edot);
    saturation = pwm > kPwmMax ? 1 : (pwm < kPwmMin ? -1 : 0);
    pwm = std::min(std::max(pwm, kPwmMin), kPwmMax);
    if (saturation != 0) ++r.saturated;
    sum_e2 += e * e;
    if (record) r.z.push_back(z);
    const double h = static_cast<double>(k + 1) * dt - t_plant;
    const double a0 = kB * (pwm - kTau0) + kC;
    double d0, dm, d1;
    if (phasors) {
      // The loop's step is dt to rounding, so one rotation through dt/2 serves every step.
      const double ms = ph_s * turn_c + ph_c * turn_s, mc = ph_c * turn_c - ph_s * turn_s;
      const double es = ms * turn_c + mc * turn_s, ec = mc * turn_c - ms * turn_s;
      d0 = 0.5 * ph_s;
      dm = 0.5 * ms;
      d1 = 0.5 * es;
      ph_s = es;
      ph_c = ec;
    } else {
      d0 = 0.5 * std::sin(t_plant);
      dm = 0.5 * std::sin(t_plant + 0.5 * h);
      d1 = 0.5 * std::sin(t_plant + h);
    }
    // The stages exactly as the Python loop writes them (k1z = v; k3v = k2v, the same time).
    const double k1z = v, k1v = a0 + d0;
    const double k2z = v + 0.5 * h * k1v, k2v = a0 + dm;
    const double k3z = v + 0.5 * h * k2v, k3v = a0 + dm;
    const double k4z = v + h * k3v, k4v = a0 + d1;
    z += h / 6.0 * (k1z + 2.0 * k2z + 2.0 * k3z + k4z);
    v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    t_plant += h;
  }
  r.rmse_mm = std::sqrt(sum_e2 / static_cast<double>(n));
  r.stats.steps = n;
  r.stats.rhs_evals = 4 * n;
  return r;
}

struct Cvode {
  SUNContext ctx = nullptr;
  N_Vector y = nullptr;
  void* mem = nullptr;
  SUNNonlinearSolver nls = nullptr;
  SUNMatrix A = nullptr;
  SUNLinearSolver ls = nullptr;
  Cvode(int n, CVRhsFn f, void* user, const Options& o, bool adams, int max_order) {
    SUNContext_Create(nullptr, &ctx);
    y = N_VNew_Serial(n, ctx);
    N_VConst(0.0, y);
    mem = CVodeCreate(adams ? CV_ADAMS : CV_BDF, ctx);
    CVodeInit(mem, f, 0.0, y);
    CVodeSetUserData(mem, user);
    CVodeSStolerances(mem, o.rtol, o.atol);
    if (adams) {
      nls = SUNNonlinSol_FixedPoint(y, 0, ctx);
      CVodeSetNonlinearSolver(mem, nls);
    } else {
      A = SUNDenseMatrix(n, n, ctx);
      ls = SUNLinSol_Dense(y, A, ctx);
      CVodeSetLinearSolver(mem, ls, A);
    }
    if (max_order > 0) CVodeSetMaxOrd(mem, max_order);
    CVodeSetMaxNumSteps(mem, 1000000);
  }
  ~Cvode() {
    CVodeFree(&mem);
    if (nls) SUNNonlinSolFree(nls);
    if (ls) SUNLinSolFree(ls);
    if (A) SUNMatDestroy(A);
    N_VDestroy(y);
    SUNContext_Free(&ctx);
  }
  void run_to(double t) {
    sunrealtype tret = 0.0;
    int flag;
    while ((flag = CVode(mem, t, y, &tret, CV_NORMAL)) == CV_ROOT_RETURN) {
    }
    if (flag < 0) throw std::runtime_error("CVode failed with flag " + std::to_string(flag));
  }
  IntegratorStats stats() const {
    long nst = 0, nfe = 0;
    CVodeGetNumSteps(mem, &nst);
    CVodeGetNumRhsEvals(mem, &nfe);
    IntegratorStats s;
    s.steps = nst;
    s.rhs_evals = nfe;
    return s;
  }
};

// The held forcing of one sample in closed form (as detail::HeldChannel, written out).
struct Held {
  double t0 = 0.0, z0 = 0.0, v0 = 0.0, p0 = kTau0, u = kTau0;
  bool actuator = true;
  void at(double t, double* z, double* v, double* p) const {
    const double tau = t - t0;
    if (actuator) {
      const double x = tau / kT, om = -std::expm1(-x);
      const double a = kB * (u - kTau0) + kC, g = kB * (p0 - u);
      *p = u + (p0 - u) * (1.0 - om);
      *v = v0 + a * tau + g * kT * om;
      *z = z0 + v0 * tau + 0.5 * a * tau * tau + g * kT * kT * (x - om);
    } else {
      const double a = kB * (u - kTau0) + kC;
      *p = u;
      *v = v0 + a * tau;
      *z = z0 + v0 * tau + 0.5 * a * tau * tau;
    }
  }
};

struct SplitData {
  Held held;
};

int split_rhs(sunrealtype t, N_Vector y, N_Vector yd, void*) {
  const sunrealtype* x = N_VGetArrayPointer(y);
  sunrealtype* f = N_VGetArrayPointer(yd);
  f[0] = x[1];
  f[1] = 0.5 * std::sin(t);
  return 0;
}

int split_roots(sunrealtype t, N_Vector y, sunrealtype* g, void* user) {
  const auto* d = static_cast<const SplitData*>(user);
  const sunrealtype* x = N_VGetArrayPointer(y);
  double z, v, p;
  d->held.at(t, &z, &v, &p);
  g[0] = 1.0;  // the plant's z' = 0 slot: inactive without friction
  g[1] = z + x[0] + 1e9;
  g[2] = z + x[0] - 1e9;
  return 0;
}

Result bare_split(const Options& o, Controller& ctl, bool actuator_lag, bool roots,
                  IntegratorStats* stats, bool record) {
  SplitData data;
  data.held.actuator = actuator_lag;
  Cvode cv(2, split_rhs, &data, o, true, 5);
  if (roots) {
    CVodeRootInit(cv.mem, 3, split_roots);
    int dirs[3] = {0, -1, +1};
    CVodeSetRootDirection(cv.mem, dirs);
  }
  const sunrealtype* y = N_VGetArrayPointer(cv.y);
  double t_prev = 0.0;
  Result r = closed_loop(
      o, ctl,
      [&](double t_end, double u) {
        double z, v, p;
        data.held.at(t_prev, &z, &v, &p);  // the held parts at the start of this sample
        data.held = Held{t_prev, z, v, p, u, actuator_lag};
        t_prev = t_end;
        cv.run_to(t_end);
        data.held.at(t_end, &z, &v, &p);
        return z + y[0];
      },
      [](double z_measured) { return z_measured; }, record);
  *stats = cv.stats();
  return r;
}

struct FullData {
  double u = kTau0;
  bool actuator = true;
};

int full_rhs(sunrealtype t, N_Vector y, N_Vector yd, void* user) {
  const auto* d = static_cast<const FullData*>(user);
  const sunrealtype* x = N_VGetArrayPointer(y);
  sunrealtype* f = N_VGetArrayPointer(yd);
  f[0] = x[1];
  f[1] = kB * ((d->actuator ? x[2] : d->u) - kTau0) + kC + 0.5 * std::sin(t);
  f[2] = d->actuator ? (d->u - x[2]) / kT : 0.0;
  return 0;
}

Result textbook(const Options& o, Controller& ctl, bool actuator_lag, bool reinit,
                IntegratorStats* stats, bool record) {
  FullData data;
  data.actuator = actuator_lag;
  Cvode cv(3, full_rhs, &data, o, true, 0);
  sunrealtype* y = N_VGetArrayPointer(cv.y);
  y[2] = kTau0;
  CVodeReInit(cv.mem, 0.0, cv.y);
  IntegratorStats acc;
  double t_prev = 0.0;
  Result r = closed_loop(
      o, ctl,
      [&](double t_end, double u) {
        data.u = u;
        if (reinit) {
          const IntegratorStats s = cv.stats();
          acc.steps += s.steps;
          acc.rhs_evals += s.rhs_evals;
          ++acc.reinits;
          CVodeReInit(cv.mem, t_prev, cv.y);
        }
        t_prev = t_end;
        CVodeSetStopTime(cv.mem, t_end);
        cv.run_to(t_end);
        return y[0];
      },
      [](double z_measured) { return z_measured; }, record);
  const IntegratorStats s = cv.stats();
  acc.steps += s.steps;
  acc.rhs_evals += s.rhs_evals;
  *stats = acc;
  return r;
}

// ------------------------------------------------------------------------------------------

double max_deviation(const Result& a, const Result& exact) {
  double m = 0.0;
  for (std::size_t i = 0; i < std::min(a.z.size(), exact.z.size()); ++i) {
    m = std::max(m, std::abs(a.z[i] - exact.z[i]));
  }
  return m;
}

void header() {
  std::printf("%-8s %-22s %8s %8s %9s %9s %6s %7s %14s %10s %10s %9s\n", "ctl", "integrator",
              "wall_s", "cpu_s", "steps/smp", "rhs/smp", "events", "reinits", "rmse_mm", "|d rmse|",
              "max|dz|mm", "saturated");
}

void row(const Options& o, const std::string& ctl, const std::string& what, const Result& r,
         const Result* exact) {
  const double n = o.duration_s / o.sample_time_s;
  std::printf("%-8s %-22s %8.4f %8.4f %9.4f %9.4f %6lld %7lld %14.9f %10.2e %10.2e %9lld\n",
              ctl.c_str(), what.c_str(), r.wall_s, r.cpu_s, static_cast<double>(r.stats.steps) / n,
              static_cast<double>(r.stats.rhs_evals) / n,
              static_cast<long long>(r.stats.root_events), static_cast<long long>(r.stats.reinits),
              r.rmse_mm, exact ? std::abs(r.rmse_mm - exact->rmse_mm) : 0.0,
              exact ? max_deviation(r, *exact) : 0.0, static_cast<long long>(r.saturated));
  std::fflush(stdout);
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= s.size()) {
    const std::size_t comma = s.find(',', start);
    out.push_back(s.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

void usage() {
  std::printf(
      "usage: bench_plant [--controllers pid,smc,fsmfc] [--lag actuator|sensor|none]\n"
      "                   [--rtol X] [--atol X] [--repeats N] [--rk4-substeps N]\n"
      "                   [--duration S] [--sample-time S] [--no-baselines] [--no-textbook]\n"
      "                   [--sweep] [--events] [--pairs N] [--only "
      "exact,cvode,arkode,rk4,experiment,hand,inline,\n"
      "                   bare,textbook,effects]\n");
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      return argv[++i];
    };
    if (a == "--controllers") {
      o.controllers = value();
    } else if (a == "--lag") {
      o.lag = value();
    } else if (a == "--rtol") {
      o.rtol = std::stod(value());
    } else if (a == "--atol") {
      o.atol = std::stod(value());
    } else if (a == "--repeats") {
      o.repeats = std::max(1, std::stoi(value()));
    } else if (a == "--rk4-substeps") {
      o.rk4_substeps = std::max(1, std::stoi(value()));
    } else if (a == "--duration") {
      o.duration_s = std::stod(value());
    } else if (a == "--sample-time") {
      o.sample_time_s = std::stod(value());
    } else if (a == "--no-baselines") {
      o.baselines = false;
    } else if (a == "--no-textbook") {
      o.textbook = false;
    } else if (a == "--sweep") {
      o.sweep = true;
    } else if (a == "--only") {
      o.only = value();
    } else if (a == "--pairs") {
      o.pairs = std::max(1, std::stoi(value()));
    } else if (a == "--events") {
      o.events = true;
    } else if (a == "--help" || a == "-h") {
      usage();
      std::exit(0);
    } else {
      usage();
      throw std::invalid_argument("unknown option " + a);
    }
  }
  return o;
}

// --pairs N: A and B run alternately N times (A first in even pairs, B first in odd ones), one
// timed run each; prints the median CPU time of each and the median [quartiles] of the per-pair
// ratios B / A, and the load average.
double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto i = static_cast<std::size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1.0 - f) + v[i + 1] * f : v[i];
}

void pair_runs(const Options& o, const std::string& name_a, const std::function<Result()>& a,
               const std::string& name_b, const std::function<Result()>& b) {
  std::vector<double> ca, cb, ratio;
  for (int k = 0; k < o.pairs; ++k) {
    double cpu[2];
    for (int j = 0; j < 2; ++j) {
      const bool run_a = (j == 0) == (k % 2 == 0);
      const double c0 = cpu_now();
      (run_a ? a : b)();
      cpu[run_a ? 0 : 1] = cpu_now() - c0;
    }
    ca.push_back(cpu[0]);
    cb.push_back(cpu[1]);
    ratio.push_back(cpu[1] / cpu[0]);
  }
  double load[1] = {0.0};
  if (getloadavg(load, 1) != 1) load[0] = -1.0;
  std::printf("%-30s %8.4f s | %-30s %8.4f s | ratio %.2fx [%.2f, %.2f] | %d pairs, load %.1f\n",
              name_a.c_str(), quantile(ca, 0.5), name_b.c_str(), quantile(cb, 0.5),
              quantile(ratio, 0.5), quantile(ratio, 0.25), quantile(ratio, 0.75), o.pairs, load[0]);
  std::fflush(stdout);
}

PlantParams every_effect(const PlantParams& plant) {
  // Every rig effect on (docs/model.md, "Rig effects"), weak enough that the loop still tracks.
  PlantParams all = plant;
  all.effects.thrust.kind = ThrustMap::Kind::kPolynomial;
  all.effects.thrust.coefficients = {plant.c_mm_s2, plant.b_mm_s2_per_us, 1e-6};
  all.effects.motor_lag_time_constant_s = 0.02;
  all.effects.drag_linear_per_s = 1e-3;
  all.effects.drag_quadratic_per_mm = 1e-5;
  all.ground_z_mm = 0.0;  // the ground effect needs a ground (z starts there)
  all.effects.ground_effect = true;
  all.effects.rotor_height_at_z0_mm = 1e4;
  return all;
}

// The comparisons of docs/performance.md "Plant and integrators", PID of Table 3, as
// interleaved pairs: RK4 plant against the inline loop (lag none), every effect against the
// linear model on RK4, and ARKODE against CVODE.
void run_pairs(const Options& o, const PlantParams& plant, const Disturbance& dist) {
  IntegratorParams cv;
  cv.rtol = o.rtol;
  cv.atol = o.atol;
  IntegratorParams ark = cv;
  ark.method = IntegratorMethod::kArkode;
  IntegratorParams rk;
  rk.method = IntegratorMethod::kRk4;
  rk.rk4_substeps = o.rk4_substeps;
  auto plant_run = [&](const PlantParams& p, const IntegratorParams& i) {
    return [&o, p, i, &dist] {
      auto pl = make_plant(p, dist, i);
      pl->reset(PlantState{});
      auto ctl = make_controller("pid");
      Plant* q = pl.get();
      return closed_loop(
          o, *ctl,
          [q](double t, double pwm) {
            q->advance_to(t, pwm);
            return q->state().sensed_z_mm;
          },
          [q](double) { return q->state().z_mm; }, false);
    };
  };
  std::printf("# %g s at %g s, PID, lag %s; CPU seconds, medians of interleaved pairs\n",
              o.duration_s, o.sample_time_s, o.lag.c_str());
  if (o.lag == "none" && o.rk4_substeps == 1 && o.runs("inline")) {
    pair_runs(
        o, "inline loop, sin", [&] { return inline_loop(o, false, false); }, "rk4 plant",
        plant_run(plant, rk));
  }
  if (o.runs("effects")) {
    pair_runs(o, "rk4 linear", plant_run(plant, rk), "rk4 every effect",
              plant_run(every_effect(plant), rk));
  }
  if (o.runs("cvode") || o.runs("arkode")) {
    pair_runs(o, "cvode", plant_run(plant, cv), "arkode", plant_run(plant, ark));
  }
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const Options o = parse(argc, argv);
    const PlantParams plant = reference_plant(o);
    const Disturbance dist = paper_disturbance();
    const bool actuator = o.lag == "actuator";
    std::printf(
        "# 280-s eq. (31) loop, d = 0.5 sin t, dt = %g s, lag %s, rtol %g, atol %g, "
        "friction 0, stops out of reach; best of %d\n",
        o.sample_time_s, o.lag.c_str(), o.rtol, o.atol, o.repeats);
    if (o.pairs > 0) {
      run_pairs(o, plant, dist);
      return 0;
    }
    header();
    IntegratorParams cv;
    cv.rtol = o.rtol;
    cv.atol = o.atol;
    IntegratorParams rk;
    rk.method = IntegratorMethod::kRk4;
    rk.rk4_substeps = o.rk4_substeps;
    for (const std::string& c : split_list(o.controllers)) {
      const Result exact = run_plant(
          o, c, [&] { return make_exact_linear_plant(plant, dist); }, 1);
      row(o, c, "exact (expm)", exact, nullptr);
      Result rcv, rrk;
      if (o.runs("cvode")) {
        rcv = run_plant(
            o, c, [&] { return make_plant(plant, dist, cv); }, o.repeats);
        row(o, c, "cvode (plant)", rcv, &exact);
      }
      if (o.runs("arkode")) {
        const Result r = run_plant(
            o, c, [&] { return detail::make_arkode_plant(plant, dist, cv); }, o.repeats);
        row(o, c, "arkode (plant)", r, &exact);
      }
      if (o.runs("rk4")) {
        rrk = run_plant(
            o, c, [&] { return make_plant(plant, dist, rk); }, o.repeats);
        row(o, c, "rk4 x" + std::to_string(o.rk4_substeps) + " (plant)", rrk, &exact);
      }
      if (o.runs("effects")) {
        // Every rig effect on (docs/model.md, "Rig effects"), weak enough that the loop still
        // tracks: the cost of the general model against the linear one, on the same loop. The
        // error columns are against the exact linear solution, i.e. what the effects change.
        const PlantParams all = every_effect(plant);
        for (int pass = 0; pass < 2; ++pass) {  // interleaved: linear, all effects, twice
          const Result lin = run_plant(
              o, c, [&] { return make_plant(plant, dist, rk); }, o.repeats);
          row(o, c, "rk4 x" + std::to_string(o.rk4_substeps) + " linear", lin, &exact);
          const Result eff = run_plant(
              o, c, [&] { return make_plant(all, dist, rk); }, o.repeats);
          row(o, c, "rk4 x" + std::to_string(o.rk4_substeps) + " all effects", eff, &exact);
          std::printf("#   rk4 all effects / linear: cpu %.2fx\n", eff.cpu_s / lin.cpu_s);
          if (o.runs("cvode")) {
            const Result ceff = run_plant(
                o, c, [&] { return make_plant(all, dist, cv); }, o.repeats);
            row(o, c, "cvode all effects", ceff, &eff);
          }
        }
      }
      if (o.runs("experiment")) {
        if (o.runs("cvode")) {
          const Result r = run_experiment(
              o, c, [&] { return make_plant(plant, dist, cv); }, o.repeats);
          row(o, c, "cvode (experiment)", r, &exact);
        }
        if (o.runs("rk4")) {
          const Result r = run_experiment(
              o, c, [&] { return make_plant(plant, dist, rk); }, o.repeats);
          row(o, c, "rk4 x" + std::to_string(o.rk4_substeps) + " (experiment)", r, &exact);
        }
      }
      if (o.sweep && o.runs("cvode")) {
        // Further CVODE options at the default tolerance: fused N_Vector operations, BDF.
        for (int variant = 0; variant < 3; ++variant) {
          detail::CvodeTuning tuning;
          tuning.fused_ops = variant == 1;
          tuning.bdf = variant == 2;
          const Result r = run_plant(
              o, c, [&] { return detail::make_cvode_plant(plant, dist, cv, tuning); }, o.repeats);
          row(o, c,
              variant == 0   ? "cvode adams"
              : variant == 1 ? "cvode adams fused"
                             : "cvode bdf",
              r, &exact);
        }
      }
      if (o.sweep && o.runs("arkode")) {
        // ARKODE's explicit RK: embedded table, tolerance, and whether a restart keeps the step.
        const std::pair<int, const char*> tables[] = {{ARKODE_VERNER_8_5_6, "verner 8-5-6"},
                                                      {ARKODE_DORMAND_PRINCE_7_4_5, "dopri 7-4-5"},
                                                      {ARKODE_FEHLBERG_13_7_8, "fehlberg 13-7-8"},
                                                      {ARKODE_ZONNEVELD_5_3_4, "zonneveld 5-3-4"}};
        for (const auto& [table, table_name] : tables) {
          for (double tol : {1e-8, 1e-10, 1e-12}) {
            for (bool keep : {true, false}) {
              IntegratorParams s = cv;
              s.rtol = s.atol = tol;
              detail::ArkodeTuning tuning;
              tuning.table = table;
              tuning.keep_step = keep;
              const Result r = run_plant(
                  o, c, [&] { return detail::make_arkode_plant(plant, dist, s, tuning); },
                  o.repeats);
              char name[96];
              std::snprintf(name, sizeof name, "ark %s %.0e%s", table_name, tol,
                            keep ? "" : " h0=est");
              row(o, c, name, r, &exact);
            }
          }
        }
      }
      if (o.sweep && o.runs("cvode")) {
        // The CVODE plant's SUNDIALS options (detail::CvodeTuning): Adams order cap, first step
        // after a restart (fraction of the sample; 0 = CVODE's estimate), stop time at the
        // samples, and tolerances.
        for (int q : {2, 3, 5}) {
          for (double h0 : {0.0, 1.0, 0.1}) {
            for (bool stop : {true, false}) {
              for (double tol : {1e-8, 1e-10, 1e-12}) {
                IntegratorParams s = cv;
                s.rtol = s.atol = tol;
                detail::CvodeTuning tuning;
                tuning.max_order = q;
                tuning.init_step_fraction = h0;
                tuning.stop_at_samples = stop;
                const Result r = run_plant(
                    o, c, [&] { return detail::make_cvode_plant(plant, dist, s, tuning); },
                    o.repeats);
                char name[96];
                std::snprintf(name, sizeof name, "cvode q<=%d h0 %.1f %s tol %.0e", q, h0,
                              stop ? "tstop" : "free ", tol);
                row(o, c, name, r, &exact);
              }
            }
          }
        }
      }
      if (o.baselines && c.rfind("pid", 0) == 0 && o.runs("hand")) {
        // The loop without a plant (z held at 0): controller, reference, command chain. Every
        // row above includes this floor.
        Result r = timed(
            o,
            [&](bool) {
              auto ctl = make_controller(c);
              return closed_loop(
                  o, *ctl, [](double, double) { return 0.0; }, [](double z) { return z; }, false);
            },
            o.repeats);
        row(o, c, "harness only (no plant)", r, nullptr);
      }
      if (o.baselines && c.rfind("pid", 0) == 0 && o.lag != "sensor" && o.runs("hand")) {
        Result r = timed(
            o,
            [&](bool record) {
              auto ctl = make_controller(c);
              return hand_rk4(o, *ctl, actuator, record);
            },
            o.repeats);
        r.stats.steps = static_cast<std::int64_t>(std::llround(o.duration_s / o.sample_time_s)) *
                        o.rk4_substeps;
        r.stats.rhs_evals = 4 * r.stats.steps;
        row(o, c, "hand rk4 x" + std::to_string(o.rk4_substeps), r, &exact);
        if (o.runs("rk4")) {
          std::printf("#   rk4 plant / hand rk4: cpu %.2fx, wall %.2fx\n", rrk.cpu_s / r.cpu_s,
                      rrk.wall_s / r.wall_s);
        }
      }
      if (o.baselines && c == "pid" && o.lag == "none" && o.rk4_substeps == 1 && o.runs("inline")) {
        for (bool phasors : {false, true}) {
          const Result r = timed(
              o, [&](bool record) { return inline_loop(o, phasors, record); }, o.repeats);
          row(o, c, phasors ? "inline loop, phasors" : "inline loop, sin", r, &exact);
          if (o.runs("rk4")) {
            std::printf("#   rk4 plant / inline loop, %s: cpu %.2fx\n", phasors ? "phasors" : "sin",
                        rrk.cpu_s / r.cpu_s);
          }
        }
      }
      if (o.baselines && c.rfind("pid", 0) == 0 && o.lag != "sensor" && o.runs("bare")) {
        for (bool roots : {false, true}) {
          IntegratorStats st;
          Result b = timed(
              o,
              [&](bool record) {
                auto ctl = make_controller(c);
                return bare_split(o, *ctl, actuator, roots, &st, record);
              },
              o.repeats);
          b.stats = st;
          row(o, c, roots ? "bare split+roots" : "bare split", b, &exact);
          if (o.runs("cvode")) {
            std::printf("#   cvode plant / %s: cpu %.2fx, wall %.2fx\n",
                        roots ? "bare split+roots" : "bare split", rcv.cpu_s / b.cpu_s,
                        rcv.wall_s / b.wall_s);
          }
        }
      }
      if (o.baselines && c.rfind("pid", 0) == 0 && o.lag != "sensor" && o.textbook &&
          o.runs("textbook")) {
        {
          for (bool reinit : {false, true}) {
            IntegratorStats st;
            Result b = timed(
                o,
                [&](bool record) {
                  auto ctl = make_controller(c);
                  return textbook(o, *ctl, actuator, reinit, &st, record);
                },
                1);
            b.stats = st;
            row(o, c, reinit ? "textbook reinit" : "textbook tstop", b, &exact);
          }
        }
      }
      if (o.events) {
        PlantParams with_events = plant;
        const PlantParams defaults;
        with_events.friction_force_N = defaults.friction_force_N;
        with_events.ground_z_mm = defaults.ground_z_mm;
        with_events.top_stop_z_mm = defaults.top_stop_z_mm;
        const Result e1 = run_plant(
            o, c, [&] { return make_plant(with_events, dist, cv); }, o.repeats);
        row(o, c, "cvode friction+stops", e1, nullptr);
        const Result e2 = run_plant(
            o, c, [&] { return make_plant(with_events, dist, rk); }, o.repeats);
        row(o, c, "rk4 friction+stops", e2, nullptr);
        std::printf("#   max|z_cvode - z_rk4| with friction and stops: %.3e mm\n",
                    max_deviation(e1, e2));
      }
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_plant: %s\n", e.what());
    return 1;
  }
}
