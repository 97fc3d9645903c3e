// Benchmark (a command, not a test): the sweep's thread pool on N runs of the paper's scenario
// (eq. 31, 280 s) at a 10 ms control period, on 1 and on 2 threads. Prints wall time, CPU time,
// runs per second and the speed-up, and checks that both thread counts give identical results.
//
//   bench_sweep [--runs 1000] [--config configs/sim_fsmfc.yaml] [--threads 2]
//               [--set key=value ...]
//
// Each run is the config with run.sample_time_s=0.01, 0.5 mm sensing noise and its own seed
// (1..N), so that the runs differ; the integrator is the config's own.

#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#include "duav/error.hpp"
#include "duav/sweep.hpp"

namespace {

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

/// The source tree, from this file's path as the build passed it (CMake passes absolute paths).
std::string source_dir() {
  const std::string self = __FILE__;
  const auto cut = self.rfind("/bench/");
  return cut == std::string::npos ? "." : self.substr(0, cut);
}

std::string load_average() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

}  // namespace

int main(int argc, char** argv) {
  std::size_t runs = 1000;
  unsigned threads = 2;
  std::string config = source_dir() + "/configs/sim_fsmfc.yaml";
  std::vector<std::string> sets{"run.sample_time_s=0.01", "noise.std_mm=0.5"};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--runs" && i + 1 < argc) {
      runs = std::stoul(argv[++i]);
    } else if (a == "--threads" && i + 1 < argc) {
      threads = static_cast<unsigned>(std::stoul(argv[++i]));
    } else if (a == "--config" && i + 1 < argc) {
      config = argv[++i];
    } else if (a == "--set" && i + 1 < argc) {
      sets.push_back(argv[++i]);
    } else {
      std::cerr << "usage: bench_sweep [--runs N] [--threads N] [--config FILE] [--set k=v]...\n";
      return 2;
    }
  }
  try {
    duav::SweepSpec spec;
    spec.name = "bench_sweep";
    spec.source_file = "bench_sweep";
    spec.config_paths = {config};
    spec.overrides = sets;
    spec.seeds.clear();
    for (std::size_t i = 0; i < runs; ++i) spec.seeds.push_back(i + 1);
    const duav::SweepPlan plan = duav::expand_sweep(spec);

    std::cout << "bench_sweep: " << plan.runs.size() << " runs of " << config << " (";
    for (const auto& s : sets) std::cout << " " << s;
    std::cout << " ), " << std::thread::hardware_concurrency() << " hardware threads, load average "
              << load_average() << "\n";

    std::vector<std::vector<duav::SweepResult>> results;
    std::vector<double> walls;
    for (unsigned t : {1u, threads}) {
      duav::SweepOptions opts;
      opts.threads = t;
      const double cpu0 = cpu_seconds();
      const auto t0 = std::chrono::steady_clock::now();
      results.push_back(duav::run_sweep(plan, opts));
      const double wall =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const double cpu = cpu_seconds() - cpu0;
      walls.push_back(wall);
      std::printf("  %u thread%s: wall %8.2f s  cpu %8.2f s  %7.1f runs/s  %.2f ms per run\n", t,
                  t == 1 ? " " : "s", wall, cpu, static_cast<double>(runs) / wall,
                  1000.0 * wall / static_cast<double>(runs));
    }
    std::size_t mismatches = 0;
    for (std::size_t i = 0; i < runs; ++i) {
      const auto& a = results[0][i];
      const auto& b = results[1][i];
      if (a.outcome != b.outcome || a.metrics.rmse_mm != b.metrics.rmse_mm ||
          a.metrics.chattering_us != b.metrics.chattering_us || a.ticks != b.ticks) {
        ++mismatches;
      }
    }
    std::printf("  speed-up %u threads vs 1: %.2fx (target >= 1.8x on 2 idle cores); results %s\n",
                threads, walls[0] / walls[1], mismatches ? "DIFFER" : "identical run by run");
    std::cout << "  load average after: " << load_average() << "\n";
    return mismatches ? 1 : 0;
  } catch (const duav::Error& e) {
    std::cerr << "bench_sweep: " << e.what() << "\n";
    return 1;
  }
}
