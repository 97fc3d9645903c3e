// Reaction-curve tuning: Table 1 against Table 3, the classic Ziegler-Nichols table by hand, the
// FOPDT fits against analytic responses and a simulated FOPDT plant, and the step test on the
// duav plant against the analytic second-order response of the stabilised vehicle.

#include <gtest/gtest.h>

#include <cmath>
#include <deque>
#include <random>

#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/experiment.hpp"
#include "duav/plant.hpp"
#include "duav/tuning.hpp"

namespace duav {
namespace {

TEST(Table1, GivesTable3GainsAtPaperLAndT) {
  // Table 3: L = 1.5 s, T = 13.8 s, K_p = 2.809, K_I = 0.118, K_D = 4.858 (three decimals).
  const PidGains g = ziegler_nichols_table1(1.5, 13.8);
  EXPECT_NEAR(g.kp, 2.809, 0.0005);
  EXPECT_NEAR(g.ki, 0.118, 0.0005);
  EXPECT_NEAR(g.kd, 4.858, 0.0005);
}

TEST(ClassicZieglerNichols, MatchesTheTableByHand) {
  // K = 2 mm/us, L = 1.5 s, T = 13.8 s: a = K L / T = 0.2173913.
  const FopdtModel m{0.0, 2.0, 1.5, 13.8};
  const PidGains pid = ziegler_nichols_classic(m, ZnController::kPID);
  EXPECT_NEAR(pid.kp, 1.2 * 13.8 / 3.0, 1e-12);  // 5.52
  EXPECT_NEAR(pid.ki, 5.52 / 3.0, 1e-12);        // T_i = 2 L = 3 s
  EXPECT_NEAR(pid.kd, 5.52 * 0.75, 1e-12);       // T_d = L / 2
  const PidGains pi = ziegler_nichols_classic(m, ZnController::kPI);
  EXPECT_NEAR(pi.kp, 4.14, 1e-12);
  EXPECT_NEAR(pi.ki, 4.14 / 5.0, 1e-12);  // T_i = L / 0.3 = 5 s
  EXPECT_EQ(pi.kd, 0.0);
  const PidGains p = ziegler_nichols_classic(m, ZnController::kP);
  EXPECT_NEAR(p.kp, 4.6, 1e-12);
  EXPECT_THROW(ziegler_nichols_classic({0.0, 2.0, 0.0, 13.8}), Error);
  // The stabiliser adds to the gains it shares with the PID.
  StabiliserParams s;
  s.kp_us_per_mm = 1.0;
  s.kd_us_s_per_mm = 15.0;
  const PidGains t = tuned_pid_gains(pid, s);
  EXPECT_NEAR(t.kp, 6.52, 1e-12);
  EXPECT_NEAR(t.ki, pid.ki, 1e-15);
  EXPECT_NEAR(t.kd, 4.14 + 15.0, 1e-12);
}

StepResponse analytic_fopdt(const FopdtModel& m, double du, double t_step, double t_end, double dt,
                            double noise, std::uint64_t seed) {
  StepResponse r;
  r.t_step_s = t_step;
  r.du = du;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, noise);
  for (double t = 0.0; t <= t_end + 1e-9; t += dt) {
    r.t_s.push_back(t);
    r.y.push_back(m.response(t, t_step, du) + (noise > 0 ? g(rng) : 0.0));
  }
  return r;
}

TEST(FopdtFit, TangentAndLeastSquaresRecoverAnExactResponse) {
  const FopdtModel truth{12.0, 2.0, 1.5, 13.8};
  const StepResponse d = analytic_fopdt(truth, 5.0, 10.0, 200.0, 0.01, 0.0, 0);
  TangentParams tp;
  tp.slope_half_window_s = 0.1;
  const FopdtFit tan = fit_fopdt_tangent(d, tp);
  // The steepest point is at the kink t_step + L, but the slope is a line fit over +-w, which is
  // steepest just after the kink, centred at L + w: slope (1/T) e^{-w/T} (1 + w^2 / (10 T^2)) to
  // second order. Hence T e^{w/T} / (1 + w^2/(10 T^2)) for T and L - w^2 / (2 T) for L.
  const double w = 0.1, T = 13.8;
  EXPECT_NEAR(tan.model.y0, 12.0, 1e-12);
  EXPECT_NEAR(tan.model.gain_K, 2.0, 2.0 * 1e-4);  // settled to exp(-188/13.8)
  EXPECT_NEAR(tan.model.delay_L_s, 1.5 - w * w / (2 * T), 2e-3);
  EXPECT_NEAR(tan.model.time_constant_T_s, T * std::exp(w / T) / (1 + w * w / (10 * T * T)), 2e-3);
  const FopdtFit lsq = fit_fopdt_least_squares(d, tan.model);
  EXPECT_NEAR(lsq.model.y0, 12.0, 1e-8);
  EXPECT_NEAR(lsq.model.gain_K, 2.0, 1e-8);
  EXPECT_NEAR(lsq.model.delay_L_s, 1.5, 1e-6);
  EXPECT_NEAR(lsq.model.time_constant_T_s, 13.8, 1e-6);
  EXPECT_LT(lsq.rmse, 1e-8);
}

TEST(FopdtFit, LeastSquaresErrorBarsHoldUnderNoise) {
  const FopdtModel truth{0.0, 2.0, 1.5, 13.8};
  int inside = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    // Noise of 1 % of the 10 mm change.
    const StepResponse d = analytic_fopdt(truth, 5.0, 10.0, 150.0, 0.05, 0.1, seed);
    TangentParams tp;
    tp.slope_half_window_s = 1.0;  // noise needs a wider slope window
    const FopdtFit tan = fit_fopdt_tangent(d, tp);
    const FopdtFit lsq = fit_fopdt_least_squares(d, tan.model);
    const double z[3] = {(lsq.model.gain_K - 2.0) / lsq.std_error.gain_K,
                         (lsq.model.delay_L_s - 1.5) / lsq.std_error.delay_L_s,
                         (lsq.model.time_constant_T_s - 13.8) / lsq.std_error.time_constant_T_s};
    for (double v : z) {
      EXPECT_LT(std::fabs(v), 4.5) << "seed " << seed;
      inside += std::fabs(v) < 1.0;
    }
    EXPECT_NEAR(lsq.model.delay_L_s, 1.5, 0.1);
    EXPECT_NEAR(lsq.model.time_constant_T_s, 13.8, 0.3);
    // The tangent method is rougher, but in the right place: noise-free it would give
    // L = 1.46 s and T = 13.8 e^{1/13.8} = 14.84 s with this window; noise steepens the steepest
    // slope seen by a few percent.
    EXPECT_NEAR(tan.model.delay_L_s, 1.46, 0.6);
    EXPECT_NEAR(tan.model.time_constant_T_s, 14.84, 2.0);
  }
  // About 68 % of the 60 z-scores lie within one sigma (binomial: 41 +- 3.6).
  EXPECT_GT(inside, 28);
  EXPECT_LT(inside, 54);
}

TEST(FopdtFit, RejectsAnIntegratingResponse) {
  StepResponse d;
  d.t_step_s = 5.0;
  d.du = 1.0;
  for (int k = 0; k < 2000; ++k) {
    const double t = 0.05 * k;
    d.t_s.push_back(t);
    d.y.push_back(t > 5.0 ? 0.5 * (t - 5.0) * (t - 5.0) : 0.0);  // eq. (1) in open loop
  }
  try {
    fit_fopdt_tangent(d);
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("has not settled"), std::string::npos) << e.what();
  }
  d.y.assign(d.y.size(), 3.0);
  EXPECT_THROW(fit_fopdt_tangent(d), Error);  // no response at all
}

/// A first-order-plus-dead-time process K e^{-Ls} / (T s + 1) from tau_u to z, sampled under a
/// zero-order hold and advanced exactly: the delayed input changes once inside a sample where L
/// is not a whole number of samples, and each piece decays exponentially.
class FopdtProcess final : public Process {
 public:
  FopdtProcess(FopdtModel m, double dt, double tau_esc0) : m_(m), dt_(dt), tau_esc0_(tau_esc0) {
    const double samples = m.delay_L_s / dt;
    whole_ = static_cast<int>(std::floor(samples));
    frac_ = samples - whole_;
  }
  Measurement start() override {
    k_ = 0;
    x_ = 0.0;
    past_.assign(static_cast<std::size_t>(whole_ + 2), 0.0);
    return measure();
  }
  Measurement step(double pwm_us) override {
    past_.push_front(pwm_us - tau_esc0_);
    past_.pop_back();
    // Over [k dt, (k+1) dt] the process sees u[k - whole - 1] for frac*dt, then u[k - whole].
    const double u_old = past_[static_cast<std::size_t>(whole_ + 1)];
    const double u_new = past_[static_cast<std::size_t>(whole_)];
    advance(u_old, frac_ * dt_);
    advance(u_new, (1.0 - frac_) * dt_);
    ++k_;
    return measure();
  }
  void safe_stop() noexcept override {}
  double sample_time_s() const override { return dt_; }
  Counters counters() const override { return {}; }
  bool is_realtime() const override { return false; }

 private:
  void advance(double u, double h) {
    const double target = m_.gain_K * u;
    x_ = target + (x_ - target) * std::exp(-h / m_.time_constant_T_s);
  }
  Measurement measure() const {
    Measurement m;
    m.t_s = k_ * dt_;
    m.z_mm = m_.y0 + x_;
    m.z_true_mm = m.z_mm;
    return m;
  }
  FopdtModel m_;
  double dt_, tau_esc0_;
  int whole_ = 0;
  double frac_ = 0.0;
  std::int64_t k_ = 0;
  double x_ = 0.0;
  std::deque<double> past_;
};

TEST(StepTest, RecoversKLTOfASimulatedFopdtPlant) {
  const FopdtModel truth{50.0, 0.8, 1.537, 13.8};  // L not a multiple of the sample time
  StepTestSpec spec = parse_step_test_spec("{}", "built-in", ".");
  spec.test.duration_s = 150.0;
  spec.test.step_time_s = 20.0;
  spec.test.step_us = 25.0;
  spec.test.stabiliser.kp_us_per_mm = 0.0;  // a self-regulating process: open loop
  spec.test.stabiliser.kd_us_s_per_mm = 0.0;
  spec.test.stabiliser.lift_time_s = 1.0;
  spec.test.prior.c_mm_s2 = 0.0;  // no hover feed-forward
  FopdtProcess process(truth, 0.01, 1580.0);
  auto controller = make_step_test_controller(spec.test);
  IdentificationExperimentParams ramp;
  ramp.duration_s = spec.test.duration_s;
  ramp.stabiliser = spec.test.stabiliser;
  const WaypointReference ref(identification_waypoints(ramp, 50.0));
  ExperimentOptions opts;
  opts.duration_s = spec.test.duration_s;
  Experiment experiment(process, *controller, ref, CommandChain(ActuatorLimits{}),
                        VelocityEstimator({}), opts);
  IdentificationRecorder recorder;
  experiment.add_sink(&recorder);
  ASSERT_FALSE(experiment.run(RunInfo{}).aborted);
  const TuningResult r = tune_from_step_test(recorder.data(), spec);
  ASSERT_TRUE(r.least_squares) << r.least_squares_error;
  // Exact data: least squares to high precision (the held input moves at sample instants, which
  // the continuous model ignores: an error far below the sample time).
  EXPECT_NEAR(r.least_squares->model.gain_K, 0.8, 1e-6);
  EXPECT_NEAR(r.least_squares->model.delay_L_s, 1.537, 1e-3);
  EXPECT_NEAR(r.least_squares->model.time_constant_T_s, 13.8, 1e-3);
  // The tangent method, with its slope window of +-0.5 s (see TangentAndLeastSquares...), and
  // its final value the mean of the last 10 s, 0.01 % short of settled.
  EXPECT_NEAR(r.tangent.model.gain_K, 0.8, 2e-4);
  EXPECT_NEAR(r.tangent.model.delay_L_s, 1.537, 0.02);
  EXPECT_NEAR(r.tangent.model.time_constant_T_s, 13.8 * std::exp(0.5 / 13.8), 0.02);
  // The gains follow from the fitted model by each rule.
  const PidGains t1 = ziegler_nichols_table1(r.model().delay_L_s, r.model().time_constant_T_s);
  EXPECT_DOUBLE_EQ(r.table1.kp, t1.kp);
  EXPECT_NEAR(r.classic_rule.kp, 1.2 * 13.8 / (0.8 * 1.537), 0.01);
  EXPECT_DOUBLE_EQ(r.classic_total.kp, r.classic_rule.kp);  // no stabiliser
}

TEST(StepTest, StabilisedDuavPlantMatchesItsSecondOrderResponse) {
  // Without friction, noise or disturbance, the PD-stabilised eq. (1) is
  //   z'' + b kd z' + b kp z = b du,
  // whose static gain is 1/kp and whose tangent at the inflection point is known in closed form:
  // poles p1 < p2 (magnitudes), inflection at t* = ln(p2/p1)/(p2 - p1).
  const ExperimentConfig cfg = parse_config(R"(
run: {sample_time_s: 0.005, duration_s: 250}
reference: {type: hold, z_mm: 0}
plant: {friction_force_N: 0.0}
integrator: {method: rk4, rk4_substeps: 4}
controller: {type: pid}
)",
                                            "test", {});
  StepTestSpec spec = parse_step_test_spec("{}", "built-in", ".");
  spec.test.duration_s = 250.0;
  spec.test.step_time_s = 100.0;
  spec.test.step_us = 40.0;
  spec.test.stabiliser.velocity_filter_time_constant_s = 0.0;  // plain backward difference
  complete_from_config(spec, cfg);
  auto plant = make_plant(cfg.plant, Disturbance(cfg.disturbance), cfg.integrator);
  SimulatedProcess process(std::move(plant), cfg.initial, cfg.run.sample_time_s, cfg.noise, 1);
  auto controller = make_step_test_controller(spec.test);
  IdentificationExperimentParams ramp;
  ramp.duration_s = spec.test.duration_s;
  ramp.stabiliser = spec.test.stabiliser;
  const WaypointReference ref(identification_waypoints(ramp, 0.0));
  ExperimentOptions opts;
  opts.duration_s = spec.test.duration_s;
  opts.reference_prefilter_time_constant_s = 1.0;
  Experiment experiment(process, *controller, ref, CommandChain(cfg.actuator),
                        VelocityEstimator(cfg.estimator), opts);
  IdentificationRecorder recorder;
  experiment.add_sink(&recorder);
  ASSERT_FALSE(experiment.run(RunInfo{}).aborted);
  const TuningResult r = tune_from_step_test(recorder.data(), spec);

  const double b = cfg.plant.b_mm_s2_per_us, kp = spec.test.stabiliser.kp_us_per_mm,
               kd = spec.test.stabiliser.kd_us_s_per_mm;
  EXPECT_NEAR(r.tangent.model.gain_K, 1.0 / kp, 0.01 / kp);
  const double disc = std::sqrt(b * kd * b * kd - 4.0 * b * kp);
  const double p1 = 0.5 * (b * kd - disc), p2 = 0.5 * (b * kd + disc);
  const double ts = std::log(p2 / p1) / (p2 - p1);
  // Unit step response y = 1 - (p2 e^{-p1 t} - p1 e^{-p2 t}) / (p2 - p1), slope at t*.
  const double y = 1.0 - (p2 * std::exp(-p1 * ts) - p1 * std::exp(-p2 * ts)) / (p2 - p1);
  const double slope = p1 * p2 * (std::exp(-p1 * ts) - std::exp(-p2 * ts)) / (p2 - p1);
  const double L = ts - y / slope, T = 1.0 / slope;
  EXPECT_NEAR(r.tangent.model.delay_L_s, L, 0.05 * L) << "analytic L " << L;
  EXPECT_NEAR(r.tangent.model.time_constant_T_s, T, 0.03 * T) << "analytic T " << T;
  ASSERT_TRUE(r.least_squares) << r.least_squares_error;
  // A first-order model fitted to a second-order response: close, not exact.
  EXPECT_GT(r.least_squares->model.delay_L_s, 0.0);
  EXPECT_NEAR(r.least_squares->model.gain_K, 1.0 / kp, 0.02 / kp);
}

TEST(StepTestSpec, RejectsBadKeys) {
  auto key_of = [](const std::string& text) {
    try {
      parse_step_test_spec(text, "spec.yaml", ".");
    } catch (const ConfigError& e) {
      return e.key();
    }
    return std::string("<none>");
  };
  EXPECT_EQ(key_of("step_test: {step_us: 0}\n"), "step_test.step_us");
  EXPECT_EQ(key_of("step_test: {duration_s: 50, step_time_s: 60}\n"), "step_test.step_time_s");
  EXPECT_EQ(key_of("fit: {settled_fraction: 2}\n"), "fit.settled_fraction");
  EXPECT_EQ(key_of("nonsense: 1\n"), "nonsense");
  EXPECT_EQ(key_of("step_test: {step_us: 30}\n"), "<none>");
}

}  // namespace
}  // namespace duav
