// Closed-loop flights of the paper's scenario through the real configs, plant, controllers and
// loop (no files written): each controller flies eq. (31) at its documented sample time without
// diverging, and PID and SMC land near Table 4.

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "duav/config.hpp"
#include "duav/runner.hpp"

namespace duav {
namespace {

const std::string kConfigs = std::string(DUAV_SOURCE_DIR) + "/configs/";

/// Keeps the largest |e| seen after the first ramp has settled.
class ErrorWatch final : public TelemetrySink {
 public:
  void on_run_start(const RunInfo&) override {}
  void on_tick(const TickRecord& t) override {
    if (!std::isfinite(t.error_mm) || !std::isfinite(t.command.pwm_us)) finite = false;
    if (t.t_s > 250.0) late_max_abs_error_mm = std::max(late_max_abs_error_mm, std::fabs(t.error_mm));
  }
  void on_phase(RunPhase, const std::string&, double) override {}
  void on_run_end(const RunSummary&) override {}
  bool finite = true;
  double late_max_abs_error_mm = 0.0;
};

struct Flight {
  RunSummary summary;
  ErrorWatch watch;
};

Flight fly(const std::string& config_name, std::vector<std::string> overrides = {}) {
  const ExperimentConfig cfg = load_config(kConfigs + config_name, overrides);
  auto process = make_simulated_process(cfg);
  auto controller = make_controller(cfg.controller);
  auto reference = make_reference(cfg.reference);
  Experiment exp(*process, *controller, *reference, CommandChain(cfg.actuator),
                 VelocityEstimator(cfg.estimator), make_experiment_options(cfg, RunSettings{}));
  Flight f;
  exp.add_sink(&f.watch);
  f.summary = exp.run(RunInfo{}).summary;
  return f;
}

// Table 4 of the paper.
constexpr double kPaperRmsePid = 12.72049;
constexpr double kPaperRmseSmc = 14.21293;

TEST(ClosedLoop, PidFliesThePaperScenarioNearTable4) {
  const Flight f = fly("sim_pid.yaml");
  EXPECT_EQ(f.summary.outcome, "completed");
  EXPECT_TRUE(f.watch.finite);
  EXPECT_EQ(f.summary.overall.samples, 280000);
  // Near Table 4: within 20 % (docs/reproduction.md explains the remaining difference).
  EXPECT_NEAR(f.summary.overall.rmse_mm, kPaperRmsePid, 0.2 * kPaperRmsePid);
  EXPECT_LT(f.watch.late_max_abs_error_mm, 60.0);
}

TEST(ClosedLoop, SmcFliesThePaperScenarioWithoutDiverging) {
  // Not near Table 4's 14.21 under the reference-prefilter reading: the SMC tracks the filtered
  // reference almost exactly, so its RMSE against eq. (31) is the prefilter's own lag
  // (docs/reproduction.md). Kept visible here rather than hidden in a loose tolerance.
  const Flight f = fly("sim_smc.yaml");
  EXPECT_EQ(f.summary.outcome, "completed");
  EXPECT_TRUE(f.watch.finite);
  EXPECT_LT(f.summary.overall.rmse_mm, kPaperRmseSmc);
  EXPECT_LT(f.watch.late_max_abs_error_mm, 60.0);
}

TEST(ClosedLoop, FsmfcFliesThePaperScenarioWithoutDiverging) {
  const Flight f = fly("sim_fsmfc.yaml");
  EXPECT_EQ(f.summary.outcome, "completed");
  EXPECT_TRUE(f.watch.finite);
  EXPECT_LT(f.summary.overall.rmse_mm, 20.0);
  EXPECT_LT(f.watch.late_max_abs_error_mm, 60.0);
  EXPECT_LT(f.summary.overall.time_saturated_s, 1.0);
}

TEST(ClosedLoop, FsmfcWithAnInLoopLagLosesTheTrajectory) {
  // The reading the docs reject: the 1/(s+1) on the actuator makes the nearly undamped error
  // dynamics of eq. (24) unstable (Routh on s^3 + s^2 + k2).
  const Flight f = fly("sim_fsmfc.yaml", {"plant.lag.placement=actuator"});
  EXPECT_GT(f.summary.overall.rmse_mm, 100.0);
  EXPECT_GT(f.summary.overall.time_saturated_s, 10.0);
}

TEST(ClosedLoop, Rk4AndCvodeAgreeOnTheSameFlight) {
  const Flight cvode = fly("sim_pid.yaml", {"plant.friction_force_N=0"});
  const Flight rk4 = fly("sim_pid.yaml", {"plant.friction_force_N=0", "integrator.method=rk4",
                                          "integrator.rk4_substeps=2"});
  EXPECT_NEAR(rk4.summary.overall.rmse_mm, cvode.summary.overall.rmse_mm, 1e-4);
}

}  // namespace
}  // namespace duav
