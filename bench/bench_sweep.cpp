// Benchmark (a command, not a test): the sweep's thread pool on N runs of the paper's scenario
// (eq. 31, 280 s) at a 10 ms control period, on 1 and on 2 threads. Prints wall time, CPU time,
// runs per second and the speed-up, and checks that both thread counts give identical results.
//
//   bench_sweep [--runs 1000] [--config configs/sim_fsmfc.yaml] [--threads 2] [--repeats 1]
//               [--set key=value ...]
//
// Each run is the config with run.sample_time_s=0.01, 0.5 mm sensing noise and its own seed
// (1..N), so that the runs differ; the integrator is the config's own. --repeats alternates the
// 1-thread and N-thread sweeps that many times and reports the median speed-up.
//
// On a virtual machine the host may not give every virtual CPU a whole core: the time it runs
// something else on our CPUs is the guest's "steal" time (/proc/stat). The benchmark reports it
// for each sweep, as a share of the wall time of all CPUs, so that a speed-up below the thread
// count can be told apart from a loss inside the process (CPU time per run rising).

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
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

/// Steal time of all CPUs in seconds since boot (the 8th value of the "cpu" line of /proc/stat,
/// in USER_HZ ticks); NaN where it cannot be read (not Linux, no /proc).
double steal_seconds() {
  std::ifstream in("/proc/stat");
  std::string cpu;
  double v[8] = {};
  if (!(in >> cpu) || cpu != "cpu") return std::nan("");
  for (double& x : v) {
    if (!(in >> x)) return std::nan("");
  }
  return v[7] / static_cast<double>(sysconf(_SC_CLK_TCK));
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
  int repeats = 1;
  std::string config = source_dir() + "/configs/sim_fsmfc.yaml";
  std::vector<std::string> sets{"run.sample_time_s=0.01", "noise.std_mm=0.5"};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--runs" && i + 1 < argc) {
      runs = std::stoul(argv[++i]);
    } else if (a == "--threads" && i + 1 < argc) {
      threads = static_cast<unsigned>(std::stoul(argv[++i]));
    } else if (a == "--repeats" && i + 1 < argc) {
      repeats = std::max(1, std::stoi(argv[++i]));
    } else if (a == "--config" && i + 1 < argc) {
      config = argv[++i];
    } else if (a == "--set" && i + 1 < argc) {
      sets.push_back(argv[++i]);
    } else {
      std::cerr << "usage: bench_sweep [--runs N] [--threads N] [--repeats N] [--config FILE] "
                   "[--set k=v]...\n";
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

    const double cpus = static_cast<double>(std::max(1u, std::thread::hardware_concurrency()));
    std::vector<std::vector<duav::SweepResult>> results;
    std::vector<double> speedups;
    std::size_t mismatches = 0;
    for (int rep = 0; rep < repeats; ++rep) {
      std::vector<double> walls;
      for (unsigned t : {1u, threads}) {
        duav::SweepOptions opts;
        opts.threads = t;
        const double cpu0 = cpu_seconds();
        const double steal0 = steal_seconds();
        const auto t0 = std::chrono::steady_clock::now();
        results.push_back(duav::run_sweep(plan, opts));
        const double wall =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const double cpu = cpu_seconds() - cpu0;
        const double steal = steal_seconds() - steal0;
        walls.push_back(wall);
        std::printf(
            "  %u thread%s: wall %8.2f s  cpu %8.2f s  %7.1f runs/s  %.2f ms per run, "
            "%.2f ms cpu per run  steal %4.1f %% of %g cpus\n",
            t, t == 1 ? " " : "s", wall, cpu, static_cast<double>(runs) / wall,
            1000.0 * wall / static_cast<double>(runs), 1000.0 * cpu / static_cast<double>(runs),
            100.0 * steal / (wall * cpus), cpus);
      }
      speedups.push_back(walls[0] / walls[1]);
      const auto& a_all = results[results.size() - 2];
      const auto& b_all = results.back();
      for (std::size_t i = 0; i < runs; ++i) {
        const auto& a = a_all[i];
        const auto& b = b_all[i];
        if (a.outcome != b.outcome || a.metrics.rmse_mm != b.metrics.rmse_mm ||
            a.metrics.chattering_us != b.metrics.chattering_us || a.ticks != b.ticks) {
          ++mismatches;
        }
      }
      std::printf("  speed-up %u threads vs 1: %.2fx\n", threads, speedups.back());
    }
    std::vector<double> sorted = speedups;
    std::sort(sorted.begin(), sorted.end());
    std::printf(
        "  median speed-up %u threads vs 1 over %d repeat%s: %.2fx (target >= 1.8x on 2 idle "
        "cores); results %s\n",
        threads, repeats, repeats == 1 ? "" : "s",
        0.5 * (sorted[(sorted.size() - 1) / 2] + sorted[sorted.size() / 2]),
        mismatches ? "DIFFER" : "identical run by run");
    std::cout << "  load average after: " << load_average() << "\n";
    return mismatches ? 1 : 0;
  } catch (const duav::Error& e) {
    std::cerr << "bench_sweep: " << e.what() << "\n";
    return 1;
  }
}
