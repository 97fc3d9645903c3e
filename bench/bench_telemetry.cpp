// What LCM telemetry costs the experiment loop: the paper's scenario (section 4, eq. 31, 280 s at
// a 1 ms sample time) run with telemetry off, with run.lcmlog only, and with run.lcmlog plus
// publishing on the bus, every tick (telemetry.rate_hz = 0) unless --rate-hz says otherwise. A
// command, not a test: run it through bench/bench_telemetry.sh, which gives it a private bus with
// a listening lcm-sink. It reports wall time, the CPU time of the loop's own thread (what the
// control loop pays) and the CPU time of the whole process (the publishing threads included).
//
//   bench_telemetry [--config configs/sim_fsmfc.yaml] [--duration S] [--repeats N]
//                   [--rate-hz HZ] [--lcm-url URL] [--log-dir DIR]

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <time.h>

#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/experiment.hpp"
#include "duav/lcm_sinks.hpp"
#include "duav/runner.hpp"

namespace {

enum class Telemetry { kOff, kLogOnly, kLogAndPublish };

const char* label(Telemetry t) {
  switch (t) {
    case Telemetry::kOff:
      return "off";
    case Telemetry::kLogOnly:
      return "run.lcmlog only";
    case Telemetry::kLogAndPublish:
      return "run.lcmlog + bus";
  }
  return "?";
}

struct Options {
  std::string config = "configs/sim_fsmfc.yaml";
  double duration_s = 0.0;  // 0: the config's (280 s for the paper scenario)
  int repeats = 3;
  std::string lcm_url;
  double rate_hz = 0.0;  // telemetry.rate_hz: 0 = every tick
  std::string log_dir = std::filesystem::temp_directory_path().string();
};

struct Timing {
  double wall_s = 0.0;
  double loop_cpu_s = 0.0;     // CPU time of the thread that runs the control loop
  double process_cpu_s = 0.0;  // CPU time of every thread, the publishing threads included
  std::int64_t ticks = 0;
  std::string notes;  // what the publisher reported (dropped messages)
};

double cpu_seconds(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

Timing run_once(const duav::ExperimentConfig& config, const Options& opt, Telemetry telemetry) {
  auto process = duav::make_simulated_process(config);
  auto controller = duav::make_controller(config.controller);
  auto reference = duav::make_reference(config.reference);
  duav::RunSettings settings;
  if (opt.duration_s > 0.0) settings.duration_s = opt.duration_s;
  settings.realtime_factor = 0.0;  // as fast as possible: the cost is what we measure
  duav::Experiment experiment(
      *process, *controller, *reference, duav::CommandChain(config.actuator),
      duav::VelocityEstimator(config.estimator), duav::make_experiment_options(config, settings));

  duav::TelemetryParams params = config.telemetry;
  if (!opt.lcm_url.empty()) params.lcm_url = opt.lcm_url;
  std::vector<std::unique_ptr<duav::TelemetrySink>> sinks;
  if (telemetry != Telemetry::kOff) {
    sinks.push_back(duav::make_lcm_log_writer(opt.log_dir + "/bench_telemetry.lcmlog", params));
  }
  std::ostringstream notes;
  if (telemetry == Telemetry::kLogAndPublish) {
    sinks.push_back(duav::make_lcm_publisher(params, notes));
  }
  for (auto& s : sinks) experiment.add_sink(s.get());

  duav::RunInfo info;
  info.run_id = "bench";
  info.controller = duav::to_string(config.controller.kind);
  info.config_text = config.effective_yaml;
  info.seed = config.run.seed;
  info.sample_time_s = process->sample_time_s();

  const auto start = std::chrono::steady_clock::now();
  const double loop_cpu_start = cpu_seconds(CLOCK_THREAD_CPUTIME_ID);
  const double process_cpu_start = cpu_seconds(CLOCK_PROCESS_CPUTIME_ID);
  const duav::ExperimentResult result = experiment.run(info);
  const double loop_cpu_end = cpu_seconds(CLOCK_THREAD_CPUTIME_ID);
  sinks.clear();  // closing the log and joining the publishing threads is part of the cost
  const double process_cpu_end = cpu_seconds(CLOCK_PROCESS_CPUTIME_ID);
  const auto end = std::chrono::steady_clock::now();
  return {std::chrono::duration<double>(end - start).count(), loop_cpu_end - loop_cpu_start,
          process_cpu_end - process_cpu_start, result.summary.ticks, notes.str()};
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

Options parse(int argc, char** argv) {
  Options opt;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw duav::Error(arg + " needs a value");
      return argv[++i];
    };
    if (arg == "--config") {
      opt.config = value();
    } else if (arg == "--duration") {
      opt.duration_s = std::stod(value());
    } else if (arg == "--repeats") {
      opt.repeats = std::max(1, std::stoi(value()));
    } else if (arg == "--rate-hz") {
      opt.rate_hz = std::stod(value());
    } else if (arg == "--lcm-url") {
      opt.lcm_url = value();
    } else if (arg == "--log-dir") {
      opt.log_dir = value();
    } else {
      throw duav::Error("unknown option " + arg + " (see the comment at the top of " __FILE__ ")");
    }
  }
  return opt;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const Options opt = parse(argc, argv);
    const duav::ExperimentConfig config =
        duav::load_config(opt.config, {"telemetry.rate_hz=" + std::to_string(opt.rate_hz)});
    std::printf("bench_telemetry: %s, sample time %.4g s, telemetry.rate_hz %g (%s), %d repeats\n",
                opt.config.c_str(), config.run.sample_time_s, opt.rate_hz,
                opt.rate_hz > 0.0 ? "decimated" : "every tick", opt.repeats);
    std::printf("LCM URL %s\n", duav::resolve_lcm_url(config.telemetry).c_str());

    const Telemetry variants[] = {Telemetry::kOff, Telemetry::kLogOnly, Telemetry::kLogAndPublish};
    // Interleaved repeats, so that a change of machine load hits every variant alike.
    std::vector<std::vector<Timing>> runs(3);
    for (int r = 0; r < opt.repeats; ++r) {
      for (int v = 0; v < 3; ++v) runs[v].push_back(run_once(config, opt, variants[v]));
    }
    auto column = [&](int v, double Timing::*field) {
      std::vector<double> values;
      for (const Timing& t : runs[v]) values.push_back(t.*field);
      return median(values);
    };
    const std::int64_t ticks = runs[0].front().ticks;
    std::printf("\nmedians of %d runs, %lld ticks each; overhead relative to telemetry off\n",
                opt.repeats, static_cast<long long>(ticks));
    std::printf("%-18s %9s %9s %10s %9s %12s %9s %10s\n", "telemetry", "wall [s]", "overhead",
                "loop [us]", "overhead", "process [s]", "overhead", "ticks/s");
    for (int v = 0; v < 3; ++v) {
      const double wall = column(v, &Timing::wall_s);
      const double loop = column(v, &Timing::loop_cpu_s);
      const double cpu = column(v, &Timing::process_cpu_s);
      const double wall0 = column(0, &Timing::wall_s);
      const double loop0 = column(0, &Timing::loop_cpu_s);
      const double cpu0 = column(0, &Timing::process_cpu_s);
      std::printf("%-18s %9.3f %8.1f%% %10.2f %8.1f%% %12.3f %8.1f%% %10.0f\n", label(variants[v]),
                  wall, 100.0 * (wall / wall0 - 1.0), 1e6 * loop / static_cast<double>(ticks),
                  100.0 * (loop / loop0 - 1.0), cpu, 100.0 * (cpu / cpu0 - 1.0),
                  static_cast<double>(ticks) / wall);
    }
    std::printf(
        "loop [us]: CPU time per tick of the control-loop thread; process: CPU time of "
        "all threads\n");
    for (const Timing& t : runs[2]) {
      if (!t.notes.empty()) std::printf("publisher: %s", t.notes.c_str());
    }
    std::printf("target: run.lcmlog + bus overhead <= 30 %%\n");
    std::filesystem::remove(opt.log_dir + "/bench_telemetry.lcmlog");
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "bench_telemetry: " << e.what() << "\n";
    return 1;
  }
}
