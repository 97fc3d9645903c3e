// Closed-loop flights of the paper's scenario through the real configs, plant, controllers and
// loop (no files written): each controller flies eq. (31) for 280 s at its documented sample time
// (1 ms, configs/sim_*.yaml) without diverging, PID and SMC land near Table 4, and the F-SMFC
// behaves as docs/reproduction.md explains (a bounded, saturated limit cycle without the 1/(s+1),
// smooth tracking behind it as a prefilter, divergence with it in the loop).

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "duav/config.hpp"
#include "duav/run_builder.hpp"

namespace duav {
namespace {

const std::string kConfigs = std::string(DUAV_SOURCE_DIR) + "/configs/";

/// Keeps the largest |e| seen on the last ramp, long after the first corner.
class ErrorWatch final : public TelemetrySink {
 public:
  void on_run_start(const RunInfo&) override {}
  void on_tick(const TickRecord& t) override {
    if (!std::isfinite(t.error_mm) || !std::isfinite(t.command.pwm_us)) finite = false;
    if (t.t_s > 250.0)
      late_max_abs_error_mm = std::max(late_max_abs_error_mm, std::fabs(t.error_mm));
  }
  void on_phase(const PhaseEvent&) override {}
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
  ConfiguredRun run(cfg, *process, make_experiment_options(cfg, RunOverrides{}));
  Flight f;
  run.add_sink(&f.watch);
  f.summary = run.run(RunInfo{}).summary;
  return f;
}

void expect_a_complete_flight(const Flight& f) {
  EXPECT_EQ(f.summary.outcome, "completed");
  EXPECT_TRUE(f.watch.finite);
  EXPECT_EQ(f.summary.overall.samples, 280000);  // 280 s at the configs' 1 ms
}

// Table 4 of the paper (simulation RMSE, mm).
constexpr double kPaperRmsePid = 12.72049;
constexpr double kPaperRmseSmc = 14.21293;
// "Near Table 4": within 10 % (the report's "close"). The paper gives neither its sample time,
// its friction nor its noise; docs/reproduction.md sweeps them, and its friction sweep alone
// moves the PID by more than the 5.5 % that separates it from Table 4 here (SMC: +5.5 %), so a
// closer band would test duav's assumed fbar_b = 0.0005 N, not the loop.
constexpr double kNearTable4 = 0.10;

TEST(ClosedLoop, PaperConfigsReadThe1OverSPlus1AsNoFilter) {
  // The reading docs/model.md documents (chosen knowing Table 4); the code default agrees, so a
  // config without the key means the same.
  for (const char* name : {"sim_pid.yaml", "sim_smc.yaml", "sim_fsmfc.yaml"}) {
    EXPECT_EQ(load_config(kConfigs + name, {}).plant.lag.placement, LagPlacement::kNone) << name;
  }
  EXPECT_EQ(LagParams{}.placement, LagPlacement::kNone);
}

TEST(ClosedLoop, PidFliesThePaperScenarioNearTable4) {
  const Flight f = fly("sim_pid.yaml");
  expect_a_complete_flight(f);
  EXPECT_NEAR(f.summary.overall.rmse_mm, kPaperRmsePid, kNearTable4 * kPaperRmsePid);
  EXPECT_LT(f.watch.late_max_abs_error_mm, 60.0);
  EXPECT_EQ(f.summary.overall.time_saturated_s, 0.0);  // a linear loop, as its poles predict
}

TEST(ClosedLoop, SmcFliesThePaperScenarioNearTable4AndBehindThePid) {
  const Flight smc = fly("sim_smc.yaml");
  expect_a_complete_flight(smc);
  EXPECT_NEAR(smc.summary.overall.rmse_mm, kPaperRmseSmc, kNearTable4 * kPaperRmseSmc);
  EXPECT_LT(smc.watch.late_max_abs_error_mm, 60.0);
  // Table 4's order of the two: the SMC's slow surface (1/k_1 = 7.9 s) after each corner costs
  // more than the PID's lag.
  EXPECT_GT(smc.summary.overall.rmse_mm, fly("sim_pid.yaml").summary.overall.rmse_mm);
}

TEST(ClosedLoop, FsmfcFliesThePaperScenarioInABoundedLimitCycle) {
  // The printed law has undamped error dynamics e'' + k_2 e = 0 (docs/controllers.md, "Stability
  // of F-SMFC as printed"); without a prefilter the corners of eq. (31) excite that mode and the
  // PWM limits cap it: a relay limit cycle, saturated most of the run, that still follows the
  // trapezoid within about a centimetre. Its RMSE jumps by several mm with the sample time, the
  // integrator or the friction, so it is only bounded here; docs/reproduction.md ("Which numbers
  // are reproduced") shows why it says nothing about Table 4's 11.27.
  const Flight f = fly("sim_fsmfc.yaml");
  expect_a_complete_flight(f);
  EXPECT_LT(f.summary.overall.rmse_mm, 20.0);
  EXPECT_LT(f.summary.overall.max_abs_error_mm, 40.0);
  EXPECT_LT(f.watch.late_max_abs_error_mm, 40.0);
  EXPECT_GT(f.summary.overall.time_saturated_s, 60.0);  // the limit cycle, not a tracking loop
}

/// RMSE against eq. (31) of a vehicle that follows z_d through 1/(s+1) exactly, at the samples
/// t = k ms the metrics use. Eq. (31)'s corners lie on whole seconds, so z_d is linear within
/// each sample and T x' = z_d - x has the closed form x(t) = z_d(t) - v T + (x0 - z_d0 + v T)
/// e^(-(t - t0)/T) for slope v.
double prefilter_rmse_mm() {
  constexpr std::array<double, 10> kCornerT = {0, 30, 60, 90, 130, 160, 190, 220, 250, 280};
  constexpr std::array<double, 10> kCornerZ = {0, 300, 300, 600, 600, 400, 400, 200, 200, 0};
  auto z_d = [&](double t) {
    std::size_t i = 1;
    while (i + 1 < kCornerT.size() && t > kCornerT[i]) ++i;
    const double v = (kCornerZ[i] - kCornerZ[i - 1]) / (kCornerT[i] - kCornerT[i - 1]);
    return kCornerZ[i - 1] + v * (t - kCornerT[i - 1]);
  };
  const double dt = 0.001, T = 1.0, decay = std::exp(-dt / T);
  double x = 0.0, sum_e2 = 0.0;
  const int n = 280000;
  for (int k = 0; k < n; ++k) {
    const double t0 = k * dt, r0 = z_d(t0);
    sum_e2 += (x - r0) * (x - r0);
    const double v = (z_d(t0 + dt) - r0) / dt;
    x = z_d(t0 + dt) - v * T + (x - r0 + v * T) * decay;
  }
  return std::sqrt(sum_e2 / n);
}

TEST(ClosedLoop, BehindThePrefilterSmcAndFsmfcMeasureTheFilter) {
  // The documented alternative reading (plant.lag.placement: reference): both sliding-mode
  // controllers then track the filtered z_d to well under 0.1 mm, so their RMSE against eq. (31)
  // is the filter's own lag, whatever the controller, and the F-SMFC hardly saturates.
  const double filter_rmse_mm = prefilter_rmse_mm();
  EXPECT_NEAR(filter_rmse_mm, 5.869, 0.01);  // ramps lag v T: 10 and 6.7 mm, plus the corners
  const Flight smc = fly("sim_smc.yaml", {"plant.lag.placement=reference"});
  const Flight fsmfc = fly("sim_fsmfc.yaml", {"plant.lag.placement=reference"});
  for (const Flight* f : {&smc, &fsmfc}) {
    expect_a_complete_flight(*f);
    EXPECT_NEAR(f->summary.overall.rmse_mm, filter_rmse_mm, 0.05);
  }
  EXPECT_LT(fsmfc.summary.overall.time_saturated_s, 1.0);
}

TEST(ClosedLoop, FsmfcWithAnInLoopLagLosesTheTrajectory) {
  // The 1/(s+1) on the actuator makes the nearly undamped error dynamics of eq. (24) unstable
  // (Routh on s^3 + s^2 + k2), contradicting the paper's Figs. 9-16.
  const Flight f = fly("sim_fsmfc.yaml", {"plant.lag.placement=actuator"});
  EXPECT_GT(f.summary.overall.rmse_mm, 100.0);
  EXPECT_GT(f.summary.overall.time_saturated_s, 10.0);
}

TEST(ClosedLoop, DampedFsmfcTracksThePaperScenarioWithoutALimitCycle) {
  // The damped reading (docs/controllers.md, "Readings of the F-SMFC surface") against the
  // paper's qualitative claims, on the same scenario as the printed law: no saturation limit cycle
  // (the PWM touches its limits at the corners of eq. 31 only: under 5 % of the run), less
  // chattering than the SMC, and a smaller RMSE than PID and SMC flown here.
  const Flight damped = fly("sim_fsmfc_damped.yaml");
  const Flight printed = fly("sim_fsmfc.yaml");
  const Flight pid = fly("sim_pid.yaml");
  const Flight smc = fly("sim_smc.yaml");
  expect_a_complete_flight(damped);
  const MetricValues& m = damped.summary.overall;
  EXPECT_LT(m.time_saturated_s, 0.05 * 280.0);
  EXPECT_LT(m.chattering_us, smc.summary.overall.chattering_us);
  EXPECT_LT(m.chattering_us, 0.2 * printed.summary.overall.chattering_us);
  EXPECT_LT(m.rmse_mm, pid.summary.overall.rmse_mm);
  EXPECT_LT(m.rmse_mm, smc.summary.overall.rmse_mm);
  EXPECT_LT(damped.watch.late_max_abs_error_mm, 10.0);
}

TEST(ClosedLoop, DampedFsmfcStaysStableWithTheLagInTheLoopAtTenMilliseconds) {
  // Routh on s^2 (s + 1) + lambda s + k2 holds for lambda = 2 k2 (T_L = 1 s): the 1/(s+1) on the
  // actuator or the sensor, sampled at 10 ms, leaves the damped reading bounded and on the
  // trajectory, where the printed law leaves it (FsmfcWithAnInLoopLagLosesTheTrajectory). The loop
  // is lightly damped there (-0.18 +- 5.0j at 10 ms), so the corners saturate it for a while.
  for (const char* placement : {"actuator", "sensor"}) {
    const Flight f = fly("sim_fsmfc_damped.yaml", {std::string("plant.lag.placement=") + placement,
                                                   "run.sample_time_s=0.01"});
    EXPECT_EQ(f.summary.outcome, "completed");
    EXPECT_TRUE(f.watch.finite);
    EXPECT_LT(f.summary.overall.rmse_mm, 10.0) << placement;
    EXPECT_LT(f.watch.late_max_abs_error_mm, 20.0) << placement;
  }
  const Flight printed =
      fly("sim_fsmfc.yaml", {"plant.lag.placement=actuator", "run.sample_time_s=0.01"});
  EXPECT_GT(printed.summary.overall.rmse_mm, 100.0);
}

TEST(ClosedLoop, Rk4AndCvodeAgreeOnTheSameFlight) {
  const Flight cvode = fly("sim_pid.yaml", {"plant.friction_force_N=0"});
  const Flight rk4 = fly("sim_pid.yaml", {"plant.friction_force_N=0", "integrator.method=rk4",
                                          "integrator.rk4_substeps=2"});
  EXPECT_NEAR(rk4.summary.overall.rmse_mm, cvode.summary.overall.rmse_mm, 1e-4);
}

}  // namespace
}  // namespace duav
