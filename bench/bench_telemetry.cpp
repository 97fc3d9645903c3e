// What LCM telemetry costs the experiment loop: the paper's scenario (section 4, eq. 31, 280 s at
// a 1 ms sample time) run with telemetry off, with run.lcmlog only, and with run.lcmlog plus
// publishing on the bus, every tick (telemetry.rate_hz = 0) unless --rate-hz says otherwise, and
// as a control with telemetry off beside a thread that only spins. A command, not a test: run it
// through bench/bench_telemetry.sh, which gives it a private bus with a listening lcm-sink. It
// reports wall time, the CPU time of the loop's own thread (what the control loop pays) and the
// CPU time of the whole process (the log and bus threads included), as medians and minimums of
// interleaved repeats, and what on_tick alone costs the calling thread.
//
//   bench_telemetry [--config configs/sim_fsmfc.yaml] [--duration S] [--repeats N]
//                   [--rate-hz HZ] [--lcm-url URL] [--log-dir DIR]

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <time.h>

#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/experiment.hpp"
#include "duav/lcm_sinks.hpp"
#include "duav/runner.hpp"

namespace {

// kBusyNeighbour is a control, not telemetry: telemetry off, and a thread that only spins beside
// the loop for the length of the run. It shows what any second busy thread costs the loop thread
// on this machine (shared caches, memory, and in a VM perhaps a shared physical core), which the
// log thread costs too whatever it does.
enum class Telemetry { kOff, kBusyNeighbour, kLogOnly, kLogAndPublish };

const char* label(Telemetry t) {
  switch (t) {
    case Telemetry::kOff:
      return "off";
    case Telemetry::kBusyNeighbour:
      return "off + busy thread";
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
  int repeats = 5;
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
  if (telemetry == Telemetry::kLogOnly || telemetry == Telemetry::kLogAndPublish) {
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

  std::atomic<bool> stop_spinning{false};
  std::thread neighbour;
  if (telemetry == Telemetry::kBusyNeighbour) {
    neighbour = std::thread([&stop_spinning] {
      std::uint64_t x = 1;
      while (!stop_spinning.load(std::memory_order_relaxed)) {
        for (int i = 0; i < 1000; ++i) x = x * 6364136223846793005ull + 1442695040888963407ull;
      }
      volatile std::uint64_t sink = x;  // keeps the work
      (void)sink;
    });
  }

  const auto start = std::chrono::steady_clock::now();
  const double loop_cpu_start = cpu_seconds(CLOCK_THREAD_CPUTIME_ID);
  const double process_cpu_start = cpu_seconds(CLOCK_PROCESS_CPUTIME_ID);
  const duav::ExperimentResult result = experiment.run(info);
  const double loop_cpu_end = cpu_seconds(CLOCK_THREAD_CPUTIME_ID);
  sinks.clear();  // closing the log and joining the publishing threads is part of the cost
  const double process_cpu_end = cpu_seconds(CLOCK_PROCESS_CPUTIME_ID);
  const auto end = std::chrono::steady_clock::now();
  if (neighbour.joinable()) {
    stop_spinning.store(true);
    neighbour.join();
  }
  return {std::chrono::duration<double>(end - start).count(), loop_cpu_end - loop_cpu_start,
          process_cpu_end - process_cpu_start, result.summary.ticks, notes.str()};
}

/// The loop thread's cost of on_tick alone: `ticks` copies of one record handed to the sinks in a
/// tight loop, no simulation around them (what the sinks cost, without their effect on the
/// caches and cores the simulation shares with the sinks' threads). `ticks` must fit the log
/// writer's queue, or this measures waiting for the disk.
double sink_call_cpu_us(const duav::ExperimentConfig& config, const Options& opt,
                        Telemetry telemetry, std::int64_t ticks) {
  duav::TelemetryParams params = config.telemetry;
  if (!opt.lcm_url.empty()) params.lcm_url = opt.lcm_url;
  std::vector<std::unique_ptr<duav::TelemetrySink>> sinks;
  sinks.push_back(duav::make_lcm_log_writer(opt.log_dir + "/bench_telemetry.lcmlog", params));
  std::ostringstream notes;
  if (telemetry == Telemetry::kLogAndPublish)
    sinks.push_back(duav::make_lcm_publisher(params, notes));
  duav::RunInfo info;
  info.run_id = "bench";
  info.controller = duav::to_string(config.controller.kind);
  info.sample_time_s = config.run.sample_time_s;
  for (auto& s : sinks) s->on_run_start(info);
  duav::TickRecord rec;
  const double start = cpu_seconds(CLOCK_THREAD_CPUTIME_ID);
  for (std::int64_t k = 0; k < ticks; ++k) {
    rec.tick = k;
    rec.t_s = static_cast<double>(k) * info.sample_time_s;
    for (auto& s : sinks) s->on_tick(rec);
  }
  const double end = cpu_seconds(CLOCK_THREAD_CPUTIME_ID);
  return 1e6 * (end - start) / static_cast<double>(ticks);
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

    const Telemetry variants[] = {Telemetry::kOff, Telemetry::kBusyNeighbour, Telemetry::kLogOnly,
                                  Telemetry::kLogAndPublish};
    constexpr int kVariants = 4;
    // Interleaved repeats, so that a change of machine load hits every variant alike.
    std::vector<std::vector<Timing>> runs(kVariants);
    for (int r = 0; r < opt.repeats; ++r) {
      for (int v = 0; v < kVariants; ++v) runs[v].push_back(run_once(config, opt, variants[v]));
    }
    const std::int64_t ticks = runs[0].front().ticks;
    // Absolute columns: medians over the repeats. Overheads: the median, and the quartiles, of
    // each repeat's ratio to the telemetry-off run of the same repeat; the variants of a repeat
    // run one after the other, so a change of machine load between repeats cancels out.
    auto values = [&](int v, double Timing::*field) {
      std::vector<double> out;
      for (const Timing& t : runs[v]) out.push_back(t.*field);
      return out;
    };
    auto overhead = [&](int v, double Timing::*field) {
      std::vector<double> pct;
      for (int r = 0; r < opt.repeats; ++r) {
        pct.push_back(100.0 * (runs[v][r].*field / runs[0][r].*field - 1.0));
      }
      std::sort(pct.begin(), pct.end());
      const auto at = [&](double q) {
        return pct[static_cast<std::size_t>(std::lround(q * static_cast<double>(pct.size() - 1)))];
      };
      char text[48];
      std::snprintf(text, sizeof text, "%+6.1f%% [%+.0f, %+.0f]", at(0.5), at(0.25), at(0.75));
      return std::string(text);
    };
    std::printf(
        "\n%d repeats, %lld ticks each. Medians; overhead against telemetry off in the same "
        "repeat: median [quartiles]\n",
        opt.repeats, static_cast<long long>(ticks));
    std::printf("%-18s %9s %-22s %10s %-22s %11s %-22s\n", "telemetry", "wall [s]", " overhead",
                "loop [us]", " overhead", "process [s]", " overhead");
    for (int v = 0; v < kVariants; ++v) {
      std::printf("%-18s %9.3f %-22s %10.3f %-22s %11.3f %-22s\n", label(variants[v]),
                  median(values(v, &Timing::wall_s)), overhead(v, &Timing::wall_s).c_str(),
                  1e6 * median(values(v, &Timing::loop_cpu_s)) / static_cast<double>(ticks),
                  overhead(v, &Timing::loop_cpu_s).c_str(),
                  median(values(v, &Timing::process_cpu_s)),
                  overhead(v, &Timing::process_cpu_s).c_str());
    }
    {
      std::vector<double> added;
      for (int r = 0; r < opt.repeats; ++r) {
        added.push_back(1e6 * (runs[3][r].loop_cpu_s - runs[0][r].loop_cpu_s) /
                        static_cast<double>(ticks));
      }
      const double added_us = median(added);
      const double period_us = 1e6 * config.run.sample_time_s;
      std::printf(
          "paced in real time (--realtime, the rig): the %.3f us per tick that run.lcmlog + bus "
          "add to the loop thread are %.3f %% of the %.0f us period\n",
          added_us, 100.0 * added_us / period_us, period_us);
    }
    std::printf(
        "loop [us]: CPU time per tick of the control-loop thread; process: CPU time of all "
        "threads (the log and bus threads included; the busy thread's too)\n");
    for (const Timing& t : runs[3]) {
      long long dropped = 0, total = 0;
      const std::size_t at = t.notes.find("keep up with the run: ");
      if (at != std::string::npos &&
          std::sscanf(t.notes.c_str() + at, "keep up with the run: %lld of %lld", &dropped,
                      &total) == 2) {
        std::printf("bus: %lld of %lld messages published, %lld dropped (run.lcmlog has all)\n",
                    total - dropped, total, dropped);
      } else if (!t.notes.empty()) {
        std::printf("publisher: %s", t.notes.c_str());
      } else {
        std::printf("bus: every message published\n");
      }
    }
    for (Telemetry t : {Telemetry::kLogOnly, Telemetry::kLogAndPublish}) {
      std::vector<double> us;
      for (int r = 0; r < 5 * opt.repeats; ++r) {
        us.push_back(sink_call_cpu_us(config, opt, t, 10000));
      }
      std::printf("on_tick alone (no simulation, 10000 ticks), %s: %.3f us per tick (median)\n",
                  label(t), median(us));
    }
    std::printf("target: overhead <= 30 %% at every tick (issue 3)\n");
    std::filesystem::remove(opt.log_dir + "/bench_telemetry.lcmlog");
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "bench_telemetry: " << e.what() << "\n";
    return 1;
  }
}
