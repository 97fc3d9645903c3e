// The experiment loop against a scripted process: it must not care what the process is, keep
// the command chain's order, land on a stop request or a safety violation, and safe-stop the
// process before an exception leaves it.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <ctime>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "duav/experiment.hpp"
#include "duav/pacer.hpp"
#include "duav/reference.hpp"

namespace duav {
namespace {

// Eq. (1) with a held command: z(t) = z0 + v0 t + (b tau + c) t^2 / 2. Started on the true state,
// the observer's prediction is exact for it, so every correction is zero and the estimates are
// the closed form at every tick, whatever the bandwidth.
TEST(VelocityObserver, FollowsEq1ExactlyFromTheTrueState) {
  VelocityEstimatorParams p;
  p.source = VelocityEstimatorParams::Source::kObserver;
  p.observer_bandwidth_rad_s = 3.0;
  VelocityEstimator est(p);
  const double b = p.b_mm_s2_per_us, c = p.c_mm_s2, tau = 100.0, dt = 0.002;
  const double z0 = 10.0, v0 = 5.0, a = b * tau + c;
  est.reset(z0, v0);
  est.on_applied(tau);
  for (int k = 1; k <= 500; ++k) {
    const double t = k * dt;
    Measurement m;
    m.z_mm = z0 + v0 * t + 0.5 * a * t * t;
    const double v = est.update(m, dt);
    ASSERT_NEAR(v, v0 + a * t, 1e-9) << k;
    ASSERT_NEAR(est.altitude_mm(), m.z_mm, 1e-9) << k;
  }
}

// One code step q on the reading of a vehicle at rest in hover: the velocity estimate peaks near
// w q / e at t = 1/w (critically damped error, h(t) = q w^2 t exp(-w t)) and the altitude
// estimate settles on the new reading.
TEST(VelocityObserver, OneCodeStepMovesTheVelocityByAtMostWqOverE) {
  VelocityEstimatorParams p;
  p.source = VelocityEstimatorParams::Source::kObserver;
  p.observer_bandwidth_rad_s = 3.0;
  VelocityEstimator est(p);
  const double hover_tau = -p.c_mm_s2 / p.b_mm_s2_per_us, q = 0.78125, dt = 0.002;
  est.reset(50.0, 0.0);
  est.on_applied(hover_tau);
  double peak = 0.0, t_peak = 0.0;
  Measurement m;
  m.z_mm = 50.0 + q;
  for (int k = 1; k <= 5000; ++k) {
    const double v = est.update(m, dt);
    if (v > peak) peak = v, t_peak = k * dt;
  }
  const double w = p.observer_bandwidth_rad_s;
  EXPECT_NEAR(peak, w * q / std::exp(1.0), 0.01 * w * q);
  EXPECT_NEAR(t_peak, 1.0 / w, 0.02);
  EXPECT_NEAR(est.altitude_mm(), 50.0 + q, 1e-6);
}

/// A process whose altitude follows the PWM it is sent: z = (pwm - 1580) mm.
class ScriptedProcess final : public Process {
 public:
  explicit ScriptedProcess(double dt) : dt_(dt) {}
  Measurement start() override {
    t_ = 0.0;
    return measure(1580.0);
  }
  Measurement step(double pwm_us) override {
    sent.push_back(pwm_us);
    if (throw_at >= 0 && static_cast<int>(sent.size()) == throw_at) {
      throw std::runtime_error("link exploded");
    }
    t_ += dt_;
    return measure(pwm_us);
  }
  void safe_stop() noexcept override { ++safe_stops; }
  double sample_time_s() const override { return dt_; }
  Counters counters() const override { return {{"steps", static_cast<std::int64_t>(sent.size())}}; }
  bool is_realtime() const override { return false; }
  bool lands_after_run() const override { return lands; }
  std::optional<SensorRange> sensor_range() const override { return range; }

  std::vector<double> sent;
  bool lands = false;
  bool on_ground = false;            ///< z = 0 whatever the PWM: a vehicle resting on the ground
  std::optional<SensorRange> range;  ///< judged by the loop when given
  std::optional<double> frozen_z;    ///< the reading, whatever the PWM
  int safe_stops = 0;
  int throw_at = -1;
  SampleStatus status = SampleStatus::kOk;

 private:
  Measurement measure(double pwm) {
    Measurement m;
    m.t_s = t_;
    m.z_mm = frozen_z ? *frozen_z : on_ground ? 0.0 : pwm - 1580.0;
    m.z_true_mm = m.z_mm;
    m.applied_pwm_us = pwm;
    m.status = status;
    return m;
  }
  double dt_;
  double t_ = 0.0;
};

/// Asks for a fixed tau_u and records what it saw.
class ConstantController final : public Controller {
 public:
  explicit ConstantController(double tau_u) : tau_u_(tau_u) {}
  const char* name() const override { return "constant"; }
  void reset() override { inputs.clear(); }
  double update(const ControllerInput& in) override {
    inputs.push_back(in);
    return tau_u_;
  }
  void on_applied(double applied) override { applied_.push_back(applied); }
  const ControllerTelemetry& telemetry() const override { return telemetry_; }
  std::vector<ControllerInput> inputs;
  std::vector<double> applied_;
  double tau_u_;

 private:
  ControllerTelemetry telemetry_;
};

class RecordingSink final : public TelemetrySink {
 public:
  void on_run_start(const RunInfo&) override { ++starts; }
  void on_tick(const TickRecord& t) override { ticks.push_back(t); }
  void on_phase(const PhaseEvent& e) override {
    phases.push_back(e.phase);
    messages.push_back(e.message);
  }
  void on_run_end(const RunSummary& s) override { summary = s; }
  int starts = 0;
  std::vector<TickRecord> ticks;
  std::vector<RunPhase> phases;
  std::vector<std::string> messages;
  RunSummary summary;
};

std::int64_t counter_of(const Counters& c, const std::string& name) {
  for (const auto& [k, v] : c) {
    if (k == name) return v;
  }
  ADD_FAILURE() << "no counter " << name;
  return -1;
}

ExperimentOptions options(double duration) {
  ExperimentOptions o;
  o.duration_s = duration;
  return o;
}

TEST(Experiment, RunsTheRequestedNumberOfTicksThroughTheChain) {
  ScriptedProcess process(0.01);
  ConstantController controller(700.0);  // 1580 + 700 saturates at 2000
  WaypointReference ref({{0.0, 0.0}, {1.0, 0.0}});
  ActuatorLimits lim;
  lim.max_rate_us_per_s = 10000.0;  // 100 us per 10 ms tick
  Experiment exp(process, controller, ref, CommandChain(lim), VelocityEstimator({}), options(1.0));
  RecordingSink sink;
  exp.add_sink(&sink);
  const ExperimentResult r = exp.run(RunInfo{});
  EXPECT_FALSE(r.aborted);
  EXPECT_EQ(r.summary.outcome, "completed");
  ASSERT_EQ(process.sent.size(), 100u);  // every command is held for one period: [0, 1 s]
  EXPECT_EQ(sink.ticks.size(), 100u);
  // Rate limit after saturation: 1680, 1780, ... 2000, then held.
  EXPECT_DOUBLE_EQ(process.sent[0], 1680.0);
  EXPECT_DOUBLE_EQ(process.sent[3], 1980.0);
  EXPECT_DOUBLE_EQ(process.sent[4], 2000.0);
  EXPECT_DOUBLE_EQ(process.sent[50], 2000.0);
  EXPECT_DOUBLE_EQ(controller.applied_[0], 100.0);
  EXPECT_TRUE(sink.ticks[10].command.saturated);
  EXPECT_EQ(sink.phases.front(), RunPhase::kRunning);
  EXPECT_EQ(sink.phases.back(), RunPhase::kDone);
  EXPECT_EQ(sink.summary.ticks, 100);
  EXPECT_EQ(process.safe_stops, 1);  // before the counters are read
}

TEST(Experiment, ControllerSeesMeasurementReferenceAndDifferenceVelocity) {
  ScriptedProcess process(0.01);
  ConstantController controller(50.0);
  WaypointReference ref({{0.0, 0.0}, {1.0, 10.0}});  // 10 mm/s ramp
  Experiment exp(process, controller, ref, CommandChain(ActuatorLimits{}), VelocityEstimator({}),
                 options(0.1));
  exp.run(RunInfo{});
  ASSERT_EQ(controller.inputs.size(), 10u);
  EXPECT_DOUBLE_EQ(controller.inputs[0].z_mm, 0.0);
  EXPECT_DOUBLE_EQ(controller.inputs[0].zdot_mm_s, 0.0);
  EXPECT_DOUBLE_EQ(controller.inputs[1].z_mm, 50.0);
  EXPECT_NEAR(controller.inputs[1].zdot_mm_s, 50.0 / 0.01, 1e-9);
  EXPECT_NEAR(controller.inputs[2].zdot_mm_s, 0.0, 1e-9);
  EXPECT_NEAR(controller.inputs[5].ref.z_mm, 0.5, 1e-12);
  EXPECT_NEAR(controller.inputs[5].ref.zdot_mm_s, 10.0, 1e-12);
  EXPECT_NEAR(controller.inputs[5].t_s, 0.05, 1e-12);
}

TEST(Experiment, MetricsUseEveryTickAndSinksTheDecimatedOnes) {
  ScriptedProcess process(0.01);
  ConstantController controller(2.0);  // z = 2 mm from tick 1 on, reference 0
  WaypointReference ref({{0.0, 0.0}, {1.0, 0.0}});
  ExperimentOptions o = options(1.0);
  o.sink_decimation = 10;
  Experiment exp(process, controller, ref, CommandChain(ActuatorLimits{}), VelocityEstimator({}),
                 o);
  RecordingSink sink;
  exp.add_sink(&sink);
  const ExperimentResult r = exp.run(RunInfo{});
  EXPECT_EQ(sink.ticks.size(), 10u);
  EXPECT_EQ(r.summary.overall.samples, 100);
  // 99 of 100 samples have e = 2: RMSE = 2 sqrt(0.99).
  EXPECT_NEAR(r.summary.overall.rmse_mm, 2.0 * std::sqrt(0.99), 1e-12);
}

TEST(Experiment, StopRequestFliesTheDescentAndSafeStops) {
  ScriptedProcess process(0.01);
  process.on_ground = true;
  ConstantController controller(300.0);
  WaypointReference ref({{0.0, 0.0}, {10.0, 0.0}});
  ExperimentOptions o = options(10.0);
  o.landing.touchdown_time_s = 0.05;  // 5 ticks on the ground
  Experiment exp(process, controller, ref, CommandChain(ActuatorLimits{}), VelocityEstimator({}),
                 o);
  RecordingSink sink;
  exp.add_sink(&sink);
  std::atomic<bool> stop{true};
  const ExperimentResult r = exp.run(RunInfo{}, &stop);
  EXPECT_TRUE(r.aborted);
  EXPECT_NE(r.summary.outcome.find("stop requested"), std::string::npos);
  // Stopped before the first command, on the ground: the descent holds its
  // floor, hover - 300 us, for 4 ticks and sends the ESC minimum with the 5th, then safe_stop.
  ASSERT_EQ(process.sent.size(), 5u);
  for (int k = 0; k < 4; ++k) EXPECT_DOUBLE_EQ(process.sent[k], o.hover_pwm_us - 300.0) << k;
  EXPECT_DOUBLE_EQ(process.sent.back(), 1000.0);
  EXPECT_EQ(process.safe_stops, 1);
  EXPECT_NE(std::find(sink.phases.begin(), sink.phases.end(), RunPhase::kLanding),
            sink.phases.end());
  // Every descent tick is recorded, with what was sent.
  ASSERT_EQ(sink.ticks.size(), 5u);
  EXPECT_EQ(sink.ticks.back().phase, RunPhase::kLanding);
  EXPECT_DOUBLE_EQ(sink.ticks.back().command.pwm_us, 1000.0);
  EXPECT_EQ(r.summary.ticks, 5);
  EXPECT_EQ(counter_of(r.summary.counters, "landing_ticks"), 5);
  EXPECT_EQ(counter_of(r.summary.counters, "landing_touchdown"), 1);
}

TEST(Experiment, ACompletedRunLandsOnlyAProcessThatMustLand) {
  WaypointReference ref({{0.0, 0.0}, {0.1, 0.0}});
  ExperimentOptions o = options(0.1);
  o.landing.touchdown_time_s = 0.03;
  {
    // A simulation: the run's 10 ticks and nothing after them.
    ScriptedProcess process(0.01);
    ConstantController controller(0.0);
    Experiment exp(process, controller, ref, CommandChain(ActuatorLimits{}), VelocityEstimator({}),
                   o);
    const ExperimentResult r = exp.run(RunInfo{});
    EXPECT_EQ(r.summary.outcome, "completed");
    EXPECT_EQ(process.sent.size(), 10u);
    EXPECT_EQ(r.summary.ticks, 10);
    for (const auto& [k, v] : r.summary.counters) EXPECT_EQ(k.find("landing_"), std::string::npos);
  }
  {
    // A rig: the run, then the descent (3 ticks on the ground), then safe_stop.
    ScriptedProcess process(0.01);
    process.lands = true;
    process.on_ground = true;
    ConstantController controller(0.0);
    Experiment exp(process, controller, ref, CommandChain(ActuatorLimits{}), VelocityEstimator({}),
                   o);
    RecordingSink sink;
    exp.add_sink(&sink);
    const ExperimentResult r = exp.run(RunInfo{});
    EXPECT_EQ(r.summary.outcome, "completed");
    EXPECT_FALSE(r.aborted);
    ASSERT_EQ(process.sent.size(), 13u);
    EXPECT_DOUBLE_EQ(process.sent.back(), 1000.0);
    EXPECT_EQ(r.summary.ticks, 13);
    EXPECT_EQ(r.summary.overall.samples, 10);  // the metrics are the run's
    ASSERT_EQ(sink.ticks.size(), 13u);
    EXPECT_EQ(sink.ticks[9].phase, RunPhase::kRunning);
    EXPECT_EQ(sink.ticks[10].phase, RunPhase::kLanding);
    EXPECT_EQ(sink.ticks[10].tick, 10);
    EXPECT_EQ(counter_of(r.summary.counters, "landing_ticks"), 3);
    EXPECT_EQ(process.safe_stops, 1);
  }
}

TEST(Experiment, AFrozenReadingIsAFailsafeAndTheDescentFliesBlindToItsTimeout) {
  // The rig's reading stuck at 50 mm while the controller commands 400 us above hover: no
  // motion under eq. (1) explains it after 190 ticks (test_sensor_check). The descent then
  // cannot believe the sensor: the floor until landing.max_duration_s (0.5 s = 50 ticks), the
  // last the ESC minimum.
  ScriptedProcess process(0.01);
  process.range = SensorRange{-1.0, 799.0};
  process.frozen_z = 50.0;
  ExperimentOptions o = options(10.0);
  ConstantController controller(o.hover_pwm_us + 400.0 - 1580.0);
  WaypointReference ref({{0.0, 50.0}, {10.0, 50.0}});
  o.landing.max_duration_s = 0.5;
  Experiment exp(process, controller, ref, CommandChain(ActuatorLimits{}), VelocityEstimator({}),
                 o);
  RecordingSink sink;
  exp.add_sink(&sink);
  const ExperimentResult r = exp.run(RunInfo{});
  EXPECT_TRUE(r.aborted);
  EXPECT_NE(r.summary.outcome.find("frozen"), std::string::npos) << r.summary.outcome;
  EXPECT_NE(std::find(sink.phases.begin(), sink.phases.end(), RunPhase::kFailsafe),
            sink.phases.end());
  // Ticks 0-189 sent the controller's command; 50 descent ticks follow.
  ASSERT_EQ(process.sent.size(), 240u);
  EXPECT_NEAR(process.sent[189], o.hover_pwm_us + 400.0, 1e-9);
  for (std::size_t k = 190; k < 239; ++k) EXPECT_DOUBLE_EQ(process.sent[k], o.hover_pwm_us - 300);
  EXPECT_DOUBLE_EQ(process.sent.back(), 1000.0);
  EXPECT_EQ(counter_of(r.summary.counters, "landing_touchdown"), 0);
}

TEST(Experiment, ASimulationsReadingIsNotJudged) {
  // No sensor range (a simulation): the same frozen reading runs to the end.
  ScriptedProcess process(0.01);
  process.frozen_z = 50.0;
  ConstantController controller(400.0);
  WaypointReference ref({{0.0, 50.0}, {3.0, 50.0}});
  Experiment exp(process, controller, ref, CommandChain(ActuatorLimits{}), VelocityEstimator({}),
                 options(3.0));
  EXPECT_EQ(exp.run(RunInfo{}).summary.outcome, "completed");
}

TEST(Experiment, TrackingErrorLimitAborts) {
  ScriptedProcess process(0.01);
  ConstantController controller(100.0);  // z jumps to 100 mm
  WaypointReference ref({{0.0, 0.0}, {10.0, 0.0}});
  ExperimentOptions o = options(10.0);
  o.safety.max_tracking_error_mm = 50.0;
  Experiment exp(process, controller, ref, CommandChain(ActuatorLimits{}), VelocityEstimator({}),
                 o);
  const ExperimentResult r = exp.run(RunInfo{});
  EXPECT_TRUE(r.aborted);
  EXPECT_NE(r.summary.outcome.find("tracking error"), std::string::npos);
  EXPECT_DOUBLE_EQ(process.sent.back(), 1000.0);
}

TEST(Experiment, FailsafeFromTheDeviceAborts) {
  ScriptedProcess process(0.01);
  process.status = SampleStatus::kFailsafe;
  ConstantController controller(0.0);
  WaypointReference ref({{0.0, 0.0}, {10.0, 0.0}});
  Experiment exp(process, controller, ref, CommandChain(ActuatorLimits{}), VelocityEstimator({}),
                 options(10.0));
  RecordingSink sink;
  exp.add_sink(&sink);
  const ExperimentResult r = exp.run(RunInfo{});
  EXPECT_TRUE(r.aborted);
  EXPECT_NE(std::find(sink.phases.begin(), sink.phases.end(), RunPhase::kFailsafe),
            sink.phases.end());
}

TEST(Experiment, NonFiniteCommandNeverReachesTheActuator) {
  ScriptedProcess process(0.01);
  ConstantController controller(std::nan(""));
  WaypointReference ref({{0.0, 0.0}, {10.0, 0.0}});
  Experiment exp(process, controller, ref, CommandChain(ActuatorLimits{}), VelocityEstimator({}),
                 options(10.0));
  const ExperimentResult r = exp.run(RunInfo{});
  EXPECT_TRUE(r.aborted);
  for (double pwm : process.sent) EXPECT_TRUE(std::isfinite(pwm));
  EXPECT_NE(r.summary.outcome.find("non-finite"), std::string::npos);
}

/// Records how many safe stops the process had seen when the run's end reached the sink.
class EndOrderSink final : public TelemetrySink {
 public:
  explicit EndOrderSink(const ScriptedProcess& p, bool throw_at_end = false)
      : process_(p), throw_at_end_(throw_at_end) {}
  void on_run_start(const RunInfo&) override {}
  void on_tick(const TickRecord&) override {}
  void on_phase(const PhaseEvent& e) override { phases.push_back(e.phase); }
  void on_run_end(const RunSummary& s) override {
    summary = s;
    safe_stops_at_end = process_.safe_stops;
    ++ends;
    if (throw_at_end_) throw std::runtime_error("disk full");
  }
  std::vector<RunPhase> phases;
  RunSummary summary;
  int safe_stops_at_end = -1;
  int ends = 0;

 private:
  const ScriptedProcess& process_;
  bool throw_at_end_;
};

TEST(Experiment, ExceptionSafeStopsFirstThenRethrows) {
  ScriptedProcess process(0.01);
  process.throw_at = 5;
  ConstantController controller(10.0);
  WaypointReference ref({{0.0, 0.0}, {10.0, 0.0}});
  Experiment exp(process, controller, ref, CommandChain(ActuatorLimits{}), VelocityEstimator({}),
                 options(10.0));
  EndOrderSink sink(process);
  exp.add_sink(&sink);
  EXPECT_THROW(exp.run(RunInfo{}), std::runtime_error);
  EXPECT_EQ(process.safe_stops, 1);
  // The outputs are closed after the safe stop, with the failure and the counters.
  EXPECT_EQ(sink.ends, 1);
  EXPECT_EQ(sink.safe_stops_at_end, 1);
  EXPECT_EQ(sink.summary.outcome, "error: link exploded");
  ASSERT_EQ(sink.summary.counters.size(), 1u);
  EXPECT_EQ(sink.summary.counters[0], (std::pair<std::string, std::int64_t>{"steps", 5}));
  // Ticks 0-3 completed; the fifth step (tick 4) threw.
  EXPECT_EQ(sink.summary.ticks, 4);
  EXPECT_EQ(sink.summary.overall.samples, 5);
  ASSERT_FALSE(sink.phases.empty());
  EXPECT_EQ(sink.phases.back(), RunPhase::kDone);
}

TEST(Experiment, ASinkFailingAtTheEndOfAFailedRunHidesNeitherTheErrorNorTheOtherSinks) {
  ScriptedProcess process(0.01);
  process.throw_at = 3;
  ConstantController controller(10.0);
  WaypointReference ref({{0.0, 0.0}, {10.0, 0.0}});
  Experiment exp(process, controller, ref, CommandChain(ActuatorLimits{}), VelocityEstimator({}),
                 options(10.0));
  EndOrderSink failing(process, true);
  EndOrderSink after(process);
  exp.add_sink(&failing);
  exp.add_sink(&after);
  try {
    exp.run(RunInfo{});
    FAIL() << "expected the process's exception";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "link exploded");
  }
  EXPECT_EQ(failing.ends, 1);
  EXPECT_EQ(after.ends, 1);
  EXPECT_EQ(after.summary.outcome, "error: link exploded");
}

TEST(VelocityEstimatorTest, FilteredDifferenceConvergesToTheSlope) {
  VelocityEstimatorParams p;
  p.filter_time_constant_s = 0.05;
  VelocityEstimator est(p);
  est.reset(0.0, 0.0);
  Measurement m;
  double v = 0.0;
  for (int k = 1; k <= 200; ++k) {
    m.z_mm = 10.0 * 0.01 * k;  // 10 mm/s
    v = est.update(m, 0.01);
    if (k == 1) {
      EXPECT_NEAR(v, 10.0 * (1.0 - std::exp(-0.2)), 1e-12);
    }
  }
  EXPECT_NEAR(v, 10.0, 1e-9);
}

TEST(ReferencePrefilterTest, RampResponseIsExact) {
  // T x' = r - x with r = s t, x(0) = 0:  x = s (t - T (1 - exp(-t/T))), x' = s (1 - exp(-t/T)).
  const double T = 1.0, slope = 10.0, dt = 0.01;
  ReferencePrefilter f(T);
  ReferenceSample out = f.start({0.0, slope, 0.0});
  EXPECT_DOUBLE_EQ(out.z_mm, 0.0);
  for (int k = 1; k <= 300; ++k) {
    const double t = k * dt;
    out = f.update({slope * t, slope, 0.0}, dt);
  }
  const double t = 3.0;
  EXPECT_NEAR(out.z_mm, slope * (t - T * (1.0 - std::exp(-t / T))), 1e-10);
  EXPECT_NEAR(out.zdot_mm_s, slope * (1.0 - std::exp(-t / T)), 1e-10);
  EXPECT_NEAR(out.zddot_mm_s2, slope / T * std::exp(-t / T), 1e-10);
}

TEST(ReferencePrefilterTest, SmoothsTheTrapezoidCorner) {
  // Through the corner of eq. (31) at t = 30 s the filtered velocity is continuous and the
  // acceleration finite: just after the corner x' = 10 (1 - e^-30) e^-(t-30) -> ~10 mm/s.
  ReferencePrefilter f(1.0);
  const WaypointReference ref = make_trapezoid_eq31();
  const double dt = 0.001;
  ReferenceSample out = f.start(ref.at(0.0));
  double before = 0.0;
  for (int k = 1; k <= 30001; ++k) {
    out = f.update(ref.at(k * dt), dt);
    if (k == 29999) before = out.zdot_mm_s;
  }
  EXPECT_NEAR(before, 10.0, 1e-6);
  EXPECT_NEAR(out.zdot_mm_s, 10.0 * std::exp(-0.001), 1e-6);
  EXPECT_NEAR(out.zddot_mm_s2, -10.0 * std::exp(-0.001), 1e-6);
}

}  // namespace
}  // namespace duav

namespace duav {
namespace {

// wait_until_ns (the rig loop's and the pacer's wait): never returns before its deadline, with
// or without a spin, and returns at once for a deadline already past. The spin shows as CPU
// time: a 20-ms spin cannot be spent asleep (a quarter of it, to allow for preemption on a busy
// machine; a pure sleep uses next to none).
TEST(WaitUntil, NeverEarlyWithOrWithoutSpinAndSpinsOnTheCpu) {
  for (std::int64_t spin_ns : {std::int64_t{0}, std::int64_t{300'000}}) {
    for (int i = 0; i < 20; ++i) {
      const std::int64_t deadline = monotonic_ns() + 1'000'000;
      const std::int64_t woke = wait_until_ns(deadline, spin_ns);
      EXPECT_GE(woke, deadline) << "spin " << spin_ns;
      EXPECT_LE(woke, monotonic_ns());
    }
  }
  const std::int64_t called = monotonic_ns();
  EXPECT_LT(wait_until_ns(called - 1'000'000'000, 0) - called, 500'000'000);

  auto thread_cpu_ns = [] {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
  };
  const std::int64_t cpu0 = thread_cpu_ns();
  wait_until_ns(monotonic_ns() + 25'000'000, 20'000'000);
  EXPECT_GT(thread_cpu_ns() - cpu0, 5'000'000);
}

}  // namespace
}  // namespace duav
