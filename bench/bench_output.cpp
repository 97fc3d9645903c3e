// bench_output: what writing a run's files costs per row, apart from the simulation. The ticks of
// `duav_run --config configs/sim_pid.yaml` (the paper's 280-s trapezoid at 1 ms) that its CSV
// keeps (every output.csv_decimation-th) are recorded once; then, interleaved over --repeats:
//   csv          CsvSink writing them to timeseries.csv (what duav_run does), per row;
//   to_chars     only the formatting of a row's 30 doubles with std::to_chars (the writer's own);
//   %.17g        only the same formatting with snprintf("%.17g"), the writer before std::to_chars;
//   lcmlog       the LCM log writer (make_lcm_log_writer) logging the same ticks, each as its
//                three messages, until its thread has written the file: wall and process CPU.
// Medians over the repeats. Usage: bench_output [--config FILE] [--repeats N] [--dir DIR]

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "duav/config.hpp"
#include "duav/lcm_sinks.hpp"
#include "duav/output.hpp"
#include "duav/runner.hpp"
#include "duav/telemetry_fields.inc"

namespace {

using namespace duav;

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/// Keeps the ticks the CSV would write.
class Recorder final : public TelemetrySink {
 public:
  explicit Recorder(int decimation) : decimation_(decimation) {}
  void on_run_start(const RunInfo&) override {}
  void on_tick(const TickRecord& t) override {
    if (t.tick % decimation_ == 0) ticks.push_back(t);
  }
  void on_phase(const PhaseEvent&) override {}
  void on_run_end(const RunSummary& s) override { summary = s; }
  std::vector<TickRecord> ticks;
  RunSummary summary;

 private:
  int decimation_;
};

// The doubles of a CSV row: the telemetry field table's columns of type double, in its order.
void add_double(std::vector<double>& v, double x) {
  v.push_back(x);
}
void add_double(std::vector<double>&, bool) {}
void add_double(std::vector<double>&, RunPhase) {}

std::vector<double> row_values(const TickRecord& r) {
  std::vector<double> v;
  v.reserve(csv_columns().size());
#define DUAV_ADD(name, type, record, message, field) add_double(v, r.record);
  DUAV_TELEMETRY_FIELDS(DUAV_ADD)
#undef DUAV_ADD
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  std::string config_path = std::string(DUAV_SOURCE_DIR) + "/configs/sim_pid.yaml";
  int repeats = 11;
  std::string dir = "/tmp/duav_bench_output";
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--config") config_path = argv[i + 1];
    if (a == "--repeats") repeats = std::max(1, std::atoi(argv[i + 1]));
    if (a == "--dir") dir = argv[i + 1];
  }
  std::filesystem::create_directories(dir);
  const ExperimentConfig config = load_config(config_path, {});

  // The run once, its CSV rows recorded.
  auto process = make_simulated_process(config);
  RunSettings settings;
  ExperimentOptions options = make_experiment_options(config, settings);
  options.sink_decimation = 1;
  auto controller = make_controller(config.controller);
  auto reference = make_reference(config.reference);
  Experiment experiment(*process, *controller, *reference, CommandChain(config.actuator),
                        VelocityEstimator(config.estimator), options);
  Recorder recorder(config.output.csv_decimation);
  experiment.add_sink(&recorder);
  RunInfo info;
  info.run_id = "bench";
  info.controller = to_string(config.controller.kind);
  info.sample_time_s = process->sample_time_s();
  experiment.run(info);
  const std::vector<TickRecord>& ticks = recorder.ticks;
  const double rows = static_cast<double>(ticks.size());

  std::vector<double> csv_us, to_chars_us, printf_us, log_wall_us, log_cpu_us;
  std::size_t sink_bytes = 0;
  for (int r = 0; r < repeats; ++r) {
    {
      const double t0 = now_s();
      {
        CsvSink csv(dir + "/timeseries.csv", 1);
        for (const TickRecord& t : ticks) csv.on_tick(t);
        csv.on_run_end(recorder.summary);
      }
      csv_us.push_back((now_s() - t0) / rows * 1e6);
    }
    {
      std::string line;
      const double t0 = now_s();
      for (const TickRecord& t : ticks) {
        line.clear();
        for (double v : row_values(t)) {
          char buf[32];
          line.append(buf, std::to_chars(buf, buf + sizeof buf, v).ptr);
          line += ',';
        }
        sink_bytes += line.size();
      }
      to_chars_us.push_back((now_s() - t0) / rows * 1e6);
    }
    {
      std::string line;
      const double t0 = now_s();
      for (const TickRecord& t : ticks) {
        line.clear();
        for (double v : row_values(t)) {
          char buf[32];
          line.append(buf, static_cast<std::size_t>(std::snprintf(buf, sizeof buf, "%.17g", v)));
          line += ',';
        }
        sink_bytes += line.size();
      }
      printf_us.push_back((now_s() - t0) / rows * 1e6);
    }
    {
      TelemetryParams params = config.telemetry;
      params.rate_hz = 0.0;  // every tick it is handed: the CSV's rows
      const double t0 = now_s(), c0 = cpu_s();
      {
        auto log = make_lcm_log_writer(dir + "/run.lcmlog", params);
        log->on_run_start(info);
        for (const TickRecord& t : ticks) log->on_tick(t);
        log->on_run_end(recorder.summary);
      }  // the thread has written everything when the sink is gone
      log_wall_us.push_back((now_s() - t0) / rows * 1e6);
      log_cpu_us.push_back((cpu_s() - c0) / rows * 1e6);
    }
  }
  const auto csv_size = std::filesystem::file_size(dir + "/timeseries.csv");
  const auto log_size = std::filesystem::file_size(dir + "/run.lcmlog");
  std::printf("%s: %zu rows (1 in %d of %zu ticks), median of %d interleaved repeats\n",
              config_path.c_str(), ticks.size(), config.output.csv_decimation,
              static_cast<std::size_t>(recorder.summary.ticks), repeats);
  std::printf("  csv writer (CsvSink, to a file)      %7.3f us/row  (%.1f MB, %.3f s per run)\n",
              median(csv_us), static_cast<double>(csv_size) / 1e6, median(csv_us) * rows / 1e6);
  std::printf("  format 30 doubles, std::to_chars     %7.3f us/row\n", median(to_chars_us));
  std::printf("  format 30 doubles, snprintf %%.17g    %7.3f us/row\n", median(printf_us));
  std::printf(
      "  lcm log writer (3 messages per row)  %7.3f us/row wall, %.3f us/row process CPU (%.1f "
      "MB)\n",
      median(log_wall_us), median(log_cpu_us), static_cast<double>(log_size) / 1e6);
  if (sink_bytes == 0) std::printf("(nothing formatted)\n");
  return 0;
}
