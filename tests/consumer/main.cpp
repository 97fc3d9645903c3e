// A program outside duav, built against an installed duav (find_package(duav)): it loads a config,
// flies the simulated plant through the public loop API with a sink of its own, and prints the
// RMSE that sink computes from the ticks beside the one of the run's summary; then it round-trips
// a generated LCM message. tests/integration/package/test_cmake_consumer.py checks the numbers.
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
    duav::ExperimentOptions options = duav::make_experiment_options(config, settings);
    options.sink_decimation = 1;  // every tick to the sink

    auto process = duav::make_simulated_process(config);
    auto controller = duav::make_controller(config.controller);
    auto reference = duav::make_reference(config.reference);
    duav::Experiment experiment(*process, *controller, *reference,
                                duav::CommandChain(config.actuator),
                                duav::VelocityEstimator(config.estimator), options);
    RmseSink sink;
    experiment.add_sink(&sink);
    duav::RunInfo info;
    info.run_id = "consumer";
    info.controller = duav::to_string(config.controller.kind);
    info.sample_time_s = config.run.sample_time_s;
    const duav::ExperimentResult result = experiment.run(info);

    // A generated LCM type from the installed headers, encoded and decoded.
    duav::state_t out;
    out.utime = 1;
    out.tick = 2;
    out.z_mm = result.summary.overall.rmse_mm;
    std::vector<std::uint8_t> buffer(static_cast<std::size_t>(out.getEncodedSize()));
    out.encode(buffer.data(), 0, static_cast<int>(buffer.size()));
    duav::state_t in;
    const int used = in.decode(buffer.data(), 0, static_cast<int>(buffer.size()));

    std::printf("version %s\n", duav::kVersion);
    std::printf("controller %s\n", info.controller.c_str());
    std::printf("ticks %lld\n", static_cast<long long>(result.summary.ticks));
    std::printf("samples %lld %lld\n", static_cast<long long>(result.summary.overall.samples),
                static_cast<long long>(sink.samples()));
    std::printf("rmse_mm %.17g %.17g\n", result.summary.overall.rmse_mm, sink.rmse_mm());
    std::printf("lcm_roundtrip %d %.17g\n", used == static_cast<int>(buffer.size()) ? 1 : 0,
                in.z_mm);
    return result.aborted ? 1 : 0;
  } catch (const duav::Error& e) {
    std::fprintf(stderr, "duav_consumer: %s\n", e.what());
    return 2;
  }
}
