// The one way a run is built from a config (include/duav/run_builder.hpp): the loop's options
// read from the config against hand-computed values, the external controller's clock chosen by
// the process, and a sweep point that is, bit for bit, the duav_run of the same config, with
// every sink and every tick shown to them, through an abort and the descent after it.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/run_builder.hpp"
#include "duav/runner.hpp"
#include "duav/sweep.hpp"

namespace duav {
namespace {

namespace fs = std::filesystem;
const std::string kConfigs = std::string(DUAV_SOURCE_DIR) + "/configs";

TEST(RunBuilder, OptionsAreTheConfigsKeysAndTheCommandLinesOverrides) {
  const ExperimentConfig cfg = load_config(
      kConfigs + "/sim_pid.yaml",
      {"plant.b_mm_s2_per_us=0.025", "plant.c_mm_s2=-0.5", "actuator.tau_esc0_us=1500",
       "plant.lag.placement=reference", "plant.lag.time_constant_s=0.5", "telemetry.rate_hz=250",
       "output.csv_decimation=6", "safety.max_altitude_mm=900", "run.realtime_factor=2"});
  const ExperimentOptions o = make_experiment_options(cfg, RunOverrides{});
  EXPECT_EQ(o.duration_s, 280.0);
  EXPECT_EQ(o.realtime_factor, 2.0);
  // Hover of eq. (1): b tau_u + c = 0 gives tau_u = 0.5 / 0.025 = 20 us above the command's
  // tau_ESC0 (eq. 30).
  EXPECT_DOUBLE_EQ(o.hover_pwm_us, 1520.0);
  EXPECT_EQ(o.b_mm_s2_per_us, 0.025);
  EXPECT_EQ(o.reference_prefilter_time_constant_s, 0.5);
  EXPECT_EQ(o.safety.max_altitude_mm, 900.0);
  // 250 Hz at 1 ms is every 4th tick, the CSV every 6th: the loop hands on every gcd = 2nd.
  EXPECT_EQ(o.sink_decimation, 2);
  // Without the CSV, the log's every 4th.
  const ExperimentConfig no_csv =
      load_config(kConfigs + "/sim_pid.yaml", {"telemetry.rate_hz=250", "output.csv=false"});
  EXPECT_EQ(make_experiment_options(no_csv, RunOverrides{}).sink_decimation, 4);
  // The filter acts only as a prefilter.
  EXPECT_EQ(make_experiment_options(no_csv, RunOverrides{}).reference_prefilter_time_constant_s,
            0.0);

  RunOverrides overrides;
  overrides.duration_s = 2.5;
  overrides.realtime_factor = 0.0;
  const ExperimentOptions cut = make_experiment_options(cfg, overrides);
  EXPECT_EQ(cut.duration_s, 2.5);
  EXPECT_EQ(cut.realtime_factor, 0.0);
  // Shorter than one 1 ms tick: refused, naming the flag.
  overrides.duration_s = 0.0004;
  try {
    make_experiment_options(cfg, overrides);
    ADD_FAILURE() << "a --duration under one tick was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("--duration"), std::string::npos) << e.what();
  }
}

/// A process that keeps wall-clock time, as the rig does; it is never started.
class WallClockProcess final : public Process {
 public:
  Measurement start() override { return {}; }
  Measurement step(double) override { return {}; }
  void safe_stop() noexcept override {}
  double sample_time_s() const override { return 0.01; }
  Counters counters() const override { return {}; }
  bool is_realtime() const override { return true; }
};

TEST(RunBuilder, TheDescentHoversAtTheThrustMapsHoverNotEquationOnes) {
  // A curved rig (A = c + b x + a_2 x^2, x = p - tau_ESC0) hovers where the quadratic is zero:
  // x = (-b + sqrt(b^2 - 4 a_2 c)) / (2 a_2) = 16.80 us, 1.14 us below eq. (1)'s -c/b = 17.94 us.
  // The descent (and the rig's safe stop) must hold about that PWM, not eq. (1)'s.
  const double a2 = 1e-4;
  const ExperimentConfig cfg =
      load_config(kConfigs + "/sim_pid.yaml",
                  {"plant.effects.thrust_map={model: quadratic, curvature_mm_s2_per_us2: 1.0e-4}"});
  const double b = 0.024674, c = -0.442705;
  const double x = (-b + std::sqrt(b * b - 4.0 * a2 * c)) / (2.0 * a2);
  EXPECT_NEAR(hover_pwm_us(cfg), 1580.0 + x, 1e-9);
  EXPECT_GT(1580.0 - c / b - hover_pwm_us(cfg), 1.1);
  EXPECT_NEAR(make_experiment_options(cfg, RunOverrides{}).hover_pwm_us, 1580.0 + x, 1e-9);
  EXPECT_NEAR(cfg.hardware.hover_pwm_us, 1580.0 + x, 1e-9);
}

TEST(RunBuilder, AnExternalControllerWaitsInSimulationAndKeepsTheRigsClock) {
  using Timing = ExternalControllerParams::Timing;
  const ExperimentConfig cfg = load_config(kConfigs + "/sim_offboard_pid.yaml", {});
  ASSERT_EQ(cfg.controller.external.timing, Timing::kAuto);
  const auto simulated = make_simulated_process(cfg);
  const WallClockProcess rig;
  EXPECT_EQ(controller_params_for(cfg, *simulated).external.timing, Timing::kLockstep);
  EXPECT_EQ(controller_params_for(cfg, rig).external.timing, Timing::kDeadline);
  // A timing the config names is kept.
  const ExperimentConfig lockstep =
      load_config(kConfigs + "/sim_offboard_pid.yaml", {"controller.external.timing=lockstep"});
  EXPECT_EQ(controller_params_for(lockstep, rig).external.timing, Timing::kLockstep);
  // Built-in controllers pass through unchanged.
  const ExperimentConfig pid = load_config(kConfigs + "/sim_pid.yaml", {});
  EXPECT_EQ(controller_params_for(pid, rig).kind, ControllerParams::Kind::kPid);
}

// A step to 300 mm against a 250 mm altitude limit: every run climbs through the limit, aborts
// in the air and flies the descent, whose hover thrust comes from the swept c (eq. 1). 10 ms,
// RK4, with sensing noise, so that the seed matters too.
const char* kAbortingSweep = R"(
name: aborting
configs: [sim_pid.yaml, sim_fsmfc_damped.yaml]
set: [run.sample_time_s=0.01, integrator.method=rk4, noise.std_mm=0.5, run.duration_s=20,
      reference.type=step, reference.z0_mm=0, reference.height_mm=300, reference.t_step_s=1,
      reference.end_s=20, safety.max_altitude_mm=250]
seeds: [3]
parameters:
  - {key: plant.c_mm_s2, values: [-0.442705, -0.35]}
)";

TEST(RunBuilder, ASweepPointIsTheDuavRunOfItsConfigBitForBit) {
  // run_sweep_job keeps only the summary and hands the loop's sinks no tick after the first;
  // run_experiment writes timeseries.csv and run.lcmlog of every tick and summary.json. Both
  // build the run with ConfiguredRun, so the sinks are all that differs, and they must not reach
  // the dynamics, the metrics or the descent.
  const SweepPlan plan = expand_sweep(parse_sweep(kAbortingSweep, "aborting.yaml", kConfigs));
  ASSERT_EQ(plan.runs.size(), 4u);
  const fs::path dir =
      fs::temp_directory_path() / ("duav_test_run_builder_" + std::to_string(::getpid()));
  for (std::size_t index = 0; index < plan.runs.size(); ++index) {
    const SweepRun& run = plan.runs[index];
    std::vector<std::string> overrides = run.overrides;
    for (const char* o : {"output.csv=true", "output.csv_decimation=1", "telemetry.rate_hz=0",
                          "telemetry.publish=false"}) {
      overrides.push_back(o);
    }
    const ExperimentConfig cfg = parse_config(plan.arms[run.arm].config_text, "x", overrides);
    RunSettings settings;
    settings.output_dir = (dir / job_name(index)).string();
    settings.quiet = true;
    auto process = make_simulated_process(cfg);
    std::ostringstream log;
    const ExperimentResult full = run_experiment(cfg, *process, settings, log);
    const SweepResult point = run_sweep_job(plan, index, std::nullopt);

    // Every run aborts at the limit and lands: the descent's ticks are in the count.
    EXPECT_TRUE(full.aborted) << full.summary.outcome;
    EXPECT_NE(full.summary.outcome.find("altitude"), std::string::npos) << full.summary.outcome;
    EXPECT_FALSE(point.completed);
    EXPECT_EQ(point.outcome, full.summary.outcome);
    EXPECT_EQ(point.controller, full.summary.controller);
    EXPECT_EQ(point.ticks, full.summary.ticks) << "job " << index;
    for (const MetricField& f : sweep_metric_fields()) {
      EXPECT_EQ(point.metrics.*(f.member), full.summary.overall.*(f.member))
          << f.name << " job " << index;
    }
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace duav
