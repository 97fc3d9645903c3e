// A program outside duav, built against an installed duav (find_package(duav)): it loads a config,
// flies the simulated plant through the public loop API with a sink of its own, and prints the
// RMSE that sink computes from the ticks beside the one of the run's summary; it flies a process
// of its own, a vehicle held on the ground (z = 0), whose RMSE against the first ramp of eq. (31)
// has a closed form; and it round-trips a generated LCM message.
// tests/integration/package/test_cmake_consumer.py checks the numbers.
//   duav_consumer CONFIG DURATION_S
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/experiment.hpp"
#include "duav/runner.hpp"
#include "duav/state_t.hpp"
#include "duav/telemetry.hpp"
#include "duav/version.hpp"

namespace {

// sqrt(mean e^2) over the running ticks, as Table 4's RMSE.
class RmseSink : public duav::TelemetrySink {
 public:
  void on_run_start(const duav::RunInfo&) override {}
  void on_tick(const duav::TickRecord& r) override {
    if (r.phase != duav::RunPhase::kRunning) return;
    sum_sq_ += r.error_mm * r.error_mm;
    ++n_;
  }
  void on_phase(duav::RunPhase, const std::string&, double) override {}
  void on_run_end(const duav::RunSummary&) override {}
  double rmse_mm() const { return std::sqrt(sum_sq_ / static_cast<double>(n_)); }
  std::int64_t samples() const { return n_; }

 private:
  double sum_sq_ = 0.0;
  std::int64_t n_ = 0;
};

// The vehicle bolted to the ground: z = z' = 0 whatever the command, so e = -z_d at every tick.
class GroundedProcess : public duav::Process {
 public:
  explicit GroundedProcess(double sample_time_s) : dt_(sample_time_s) {}
  duav::Measurement start() override {
    tick_ = 0;
    return measure(0.0);
  }
  duav::Measurement step(double pwm_us) override {
    ++tick_;
    return measure(pwm_us);
  }
  void safe_stop() noexcept override {}
  double sample_time_s() const override { return dt_; }
  duav::Counters counters() const override { return {{"grounded_steps", tick_}}; }
  bool is_realtime() const override { return false; }

 private:
  duav::Measurement measure(double pwm_us) const {
    duav::Measurement m;
    m.t_s = static_cast<double>(tick_) * dt_;
    m.z_mm = 0.0;
    m.z_true_mm = 0.0;
    m.zdot_true_mm_s = 0.0;
    m.applied_pwm_us = pwm_us;
    return m;
  }
  double dt_;
  std::int64_t tick_ = 0;
};

struct Flight {
  duav::RunSummary summary;
  bool aborted;
  double sink_rmse_mm;
  std::int64_t sink_samples;
};

Flight fly(const duav::ExperimentConfig& config, duav::Process& process,
           duav::ExperimentOptions options) {
  options.sink_decimation = 1;  // every tick to the sink
  auto controller = duav::make_controller(config.controller);
  auto reference = duav::make_reference(config.reference);
  duav::Experiment experiment(process, *controller, *reference, duav::CommandChain(config.actuator),
                              duav::VelocityEstimator(config.estimator), options);
  RmseSink sink;
  experiment.add_sink(&sink);
  duav::RunInfo info;
  info.run_id = "consumer";
  info.controller = duav::to_string(config.controller.kind);
  info.sample_time_s = config.run.sample_time_s;
  const duav::ExperimentResult result = experiment.run(info);
  return {result.summary, result.aborted, sink.rmse_mm(), sink.samples()};
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: duav_consumer CONFIG DURATION_S\n");
    return 2;
  }
  try {
    const duav::ExperimentConfig config = duav::load_config(argv[1], {});
    duav::RunSettings settings;
    settings.duration_s = std::atof(argv[2]);
    const duav::ExperimentOptions options = duav::make_experiment_options(config, settings);

    auto simulated = duav::make_simulated_process(config);
    const Flight flight = fly(config, *simulated, options);

    // On the ground the tracking error is the reference itself: no safety limit may land it.
    GroundedProcess grounded(config.run.sample_time_s);
    duav::ExperimentOptions held = options;
    held.safety = duav::SafetyLimits{};
    const Flight ground = fly(config, grounded, held);

    // A generated LCM type from the installed headers, encoded and decoded.
    duav::state_t out;
    out.utime = 1;
    out.tick = 2;
    out.z_mm = flight.summary.overall.rmse_mm;
    std::vector<std::uint8_t> buffer(static_cast<std::size_t>(out.getEncodedSize()));
    out.encode(buffer.data(), 0, static_cast<int>(buffer.size()));
    duav::state_t in;
    const int used = in.decode(buffer.data(), 0, static_cast<int>(buffer.size()));

    std::printf("version %s\n", duav::kVersion);
    std::printf("controller %s\n", duav::to_string(config.controller.kind));
    std::printf("ticks %lld\n", static_cast<long long>(flight.summary.ticks));
    std::printf("samples %lld %lld\n", static_cast<long long>(flight.summary.overall.samples),
                static_cast<long long>(flight.sink_samples));
    std::printf("rmse_mm %.17g %.17g\n", flight.summary.overall.rmse_mm, flight.sink_rmse_mm);
    std::printf("grounded_samples %lld %lld\n",
                static_cast<long long>(ground.summary.overall.samples),
                static_cast<long long>(ground.sink_samples));
    std::printf("grounded_rmse_mm %.17g %.17g\n", ground.summary.overall.rmse_mm,
                ground.sink_rmse_mm);
    std::printf("lcm_roundtrip %d %.17g\n", used == static_cast<int>(buffer.size()) ? 1 : 0,
                in.z_mm);
    return flight.aborted || ground.aborted ? 1 : 0;
  } catch (const duav::Error& e) {
    std::fprintf(stderr, "duav_consumer: %s\n", e.what());
    return 2;
  }
}
