// Sweep mode (--sweep FILE): a grid or random sample over config keys and seeds, run on a thread
// pool in memory (no per-run files), or emitted as one duav_run command per run (--emit-jobs)
// whose summaries --merge combines. The sweep itself lives in the library (duav/sweep.hpp).
//
// Output folder (default out/<sweep name>): runs.csv, runs.json, stats.csv, stats.json,
// sweep.json; with --emit-jobs the jobs write into <output>/jobs/job-NNNNNN/.

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/output_folder.hpp"
#include "duav/sweep.hpp"
#include "mode.hpp"

namespace po = boost::program_options;
namespace fs = std::filesystem;

namespace duav::cli {
namespace {

void add_options(po::options_description& opts) {
  // clang-format off
  opts.add_options()
    ("sweep", po::value<std::string>()->value_name("FILE"),
        "the sweep file FILE: its configs (the arms), a grid or random sample over config "
        "keys, and seeds (configs/sweeps/*.yaml)")
    ("threads", po::value<Unsigned<unsigned>>()->value_name("N"),
        "worker threads (default: every core)")
    ("max-runs", po::value<Unsigned<std::size_t>>()->value_name("N"),
        "a quick trial: N runs sampled evenly from each arm's runs, so that every arm "
        "(controller) is covered; says how it chose")
    ("emit-jobs", "print one duav_run command per run instead of running them (for GNU "
        "parallel or a job array); each writes DIR/jobs/job-NNNNNN/ under --output DIR")
    ("merge", po::value<std::vector<std::string>>()->multitoken()->value_name("DIR"),
        "combine the summaries of emitted jobs found in each DIR (DIR/job-* or DIR/jobs/job-*) "
        "into the sweep's outputs");
  // clang-format on
}

std::string format_duration(double s) {
  std::ostringstream os;
  if (s >= 3600) {
    os << static_cast<int>(s / 3600) << "h" << std::setw(2) << std::setfill('0')
       << static_cast<int>(std::fmod(s, 3600) / 60) << "m";
  } else if (s >= 60) {
    os << static_cast<int>(s / 60) << "m" << std::setw(2) << std::setfill('0')
       << static_cast<int>(std::fmod(s, 60)) << "s";
  } else {
    os << std::fixed << std::setprecision(1) << s << "s";
  }
  return os.str();
}

void print_table(std::ostream& out, const SweepPlan& plan,
                 const std::vector<SweepResult>& results) {
  const auto groups = sweep_statistics(plan, results);
  const auto& fields = sweep_metric_fields();
  std::size_t rmse = 0;
  while (std::string(fields[rmse].name) != "rmse_mm") ++rmse;
  out << "sweep " << plan.spec.name << ": " << results.size() << " runs\n";
  out << "  " << std::left << std::setw(28) << "group" << std::right << std::setw(7) << "runs"
      << std::setw(7) << "done" << std::setw(12) << "RMSE mean" << std::setw(10) << "std"
      << std::setw(10) << "p5" << std::setw(10) << "median" << std::setw(10) << "p95"
      << std::setw(10) << "max"
      << "  [mm]\n";
  for (const auto& g : groups) {
    // A point that --max-runs left out has no row.
    if (g.point && g.runs == 0) continue;
    const Statistics& s = g.metrics[rmse];
    // Per-point groups show their values instead of the point number.
    std::string label = g.group;
    if (g.point) {
      std::ostringstream os;
      os << "  ";
      for (const SweepRun& r : plan.runs) {
        if (r.arm != g.arm || r.point != *g.point) continue;
        for (std::size_t j = 0; j < r.values.size(); ++j) {
          std::string key = plan.spec.parameters[j].key;
          key = key.substr(key.rfind('.') + 1);
          os << (j ? " " : "") << key << "=" << std::setprecision(6) << r.values[j];
        }
        break;
      }
      label = os.str();
    }
    out << "  " << std::left << std::setw(28) << label << std::right << std::setw(7) << g.runs
        << std::setw(7) << g.completed << std::fixed << std::setprecision(3) << std::setw(12)
        << s.mean << std::setw(10) << s.std << std::setw(10) << s.p5 << std::setw(10) << s.median
        << std::setw(10) << s.p95 << std::setw(10) << s.max << "\n";
    out.unsetf(std::ios::fixed);
  }
}

int run(const CommonOptions& common, const po::variables_map& vm) {
  if (vm.count("seed")) {
    std::cerr << "duav_run: --seed does not apply to --sweep: the sweep file lists the seeds\n";
    return kExitBadInput;
  }
  if (vm.count("emit-jobs") && vm.count("merge")) {
    std::cerr << "duav_run: give --emit-jobs or --merge, not both\n";
    return kExitBadInput;
  }
  std::optional<double> duration_s;
  if (vm.count("duration")) {
    duration_s = vm["duration"].as<double>();
    if (!(*duration_s > 0.0)) {
      std::cerr << "duav_run: --duration must be positive\n";
      return kExitBadInput;
    }
  }
  unsigned threads = 0;
  if (vm.count("threads")) {
    threads = vm["threads"].as<Unsigned<unsigned>>().value;
    if (threads == 0) {
      std::cerr << "duav_run: --threads must be at least 1\n";
      return kExitBadInput;
    }
  }

  SweepSpec spec = load_sweep(vm["sweep"].as<std::string>());
  // --set applies to every run, after the sweep's own overrides; --config adds nothing here.
  if (!common.config.empty()) {
    std::cerr << "duav_run: --config does not apply to --sweep: the sweep file lists the configs\n";
    return kExitBadInput;
  }
  spec.overrides.insert(spec.overrides.end(), common.sets.begin(), common.sets.end());
  SweepPlan plan = expand_sweep(spec);
  if (vm.count("max-runs")) {
    const std::size_t n = vm["max-runs"].as<Unsigned<std::size_t>>().value;
    if (n < plan.arms.size()) {
      std::cerr << "duav_run: --max-runs " << n << " cannot cover the " << plan.arms.size()
                << " configs of sweep " << plan.spec.name << ": give at least " << plan.arms.size()
                << "\n";
      return kExitBadInput;
    }
    plan = sample_sweep(plan, n);
    // Said even with --emit-jobs, whose standard output is the commands.
    if (!common.quiet && !plan.sample.empty()) {
      std::cerr << "sweep " << plan.spec.name << ": --max-runs " << n << " samples " << plan.sample
                << "\n";
    }
  }
  if (duration_s) {
    // --duration against each run's sample time before anything runs (every job checks it again):
    // the first run of each config, and every run that sets run.sample_time_s itself.
    std::vector<bool> arm_checked(plan.arms.size(), false);
    for (const SweepRun& r : plan.runs) {
      bool sets_dt = false;
      for (const auto& o : r.overrides) sets_dt = sets_dt || o.rfind("run.sample_time_s=", 0) == 0;
      if (arm_checked[r.arm] && !sets_dt) continue;
      arm_checked[r.arm] = true;
      const SweepArm& arm = plan.arms[r.arm];
      const double dt =
          parse_config(arm.config_text, arm.config_path, r.overrides).run.sample_time_s;
      if (const auto problem = run_duration_problem(*duration_s, dt)) {
        throw ConfigError("--duration", "", 0, *problem);
      }
    }
  }
  const std::string out_dir = common.output.empty() ? "out/" + plan.spec.name : common.output;

  if (vm.count("emit-jobs")) {
    std::error_code ec;
    const fs::path program = fs::read_symlink("/proc/self/exe", ec);
    const std::string jobs = fs::absolute(fs::path(out_dir) / "jobs").lexically_normal().string();
    for (std::size_t i = 0; i < plan.runs.size(); ++i) {
      std::cout << job_command(plan, i, ec ? std::string("duav_run") : program.string(), jobs,
                               duration_s)
                << "\n";
    }
    if (!common.quiet) {
      std::cerr << "duav_run: " << plan.runs.size()
                << " job commands; then merge with\n  duav_run --sweep "
                << vm["sweep"].as<std::string>() << " --merge " << jobs << " --output " << out_dir
                << "\n";
    }
    return kExitOk;
  }

  // Created and locked before the first run: a bad folder is refused (exit 2) before hours of
  // runs, and a second sweep into it while this one writes is refused too.
  const OutputFolder folder = OutputFolder::claim(out_dir);
  std::vector<SweepResult> results;
  bool interrupted = false;
  if (vm.count("merge")) {
    results = merge_job_summaries(plan, vm["merge"].as<std::vector<std::string>>());
  } else {
    install_signal_handlers();
    SweepOptions opts;
    opts.threads = threads;
    opts.duration_s = duration_s;
    opts.stop = &stop_flag();
    const bool tty = isatty(STDERR_FILENO) != 0;
    const auto start = std::chrono::steady_clock::now();
    auto last_print = start - std::chrono::seconds(10);
    std::size_t last_decile = 0;
    if (!common.quiet) {
      std::cerr << "sweep " << plan.spec.name << ": " << plan.runs.size() << " runs ("
                << (plan.sample.empty() ? "" : "a sample of ") << plan.arms.size() << " configs x "
                << plan.points.size() << " points"
                << (plan.spec.mode == SweepSpec::Mode::kGrid
                        ? " x " + std::to_string(plan.spec.seeds.size()) + " seeds"
                        : std::string(", one seed each"))
                << ") on " << (threads ? threads : std::thread::hardware_concurrency())
                << " threads\n";
      opts.progress = [&](std::size_t done, std::size_t total, const SweepResult&) {
        const auto now = std::chrono::steady_clock::now();
        const double elapsed = std::chrono::duration<double>(now - start).count();
        const double eta = elapsed / static_cast<double>(done) * static_cast<double>(total - done);
        std::ostringstream line;
        line << "  " << done << "/" << total << " (" << (100 * done / total) << " %), "
             << format_duration(elapsed) << " elapsed, eta " << format_duration(eta);
        if (tty) {
          if (done == total || now - last_print > std::chrono::milliseconds(200)) {
            std::cerr << "\r" << line.str() << "\x1b[K" << std::flush;
            last_print = now;
          }
          if (done == total) std::cerr << "\n";
        } else if (done * 10 / total > last_decile || done == total) {
          last_decile = done * 10 / total;
          std::cerr << line.str() << "\n";
        }
      };
    }
    results = run_sweep(plan, opts);
    interrupted = stop_flag().load();
  }
  write_sweep_outputs(out_dir, plan, results);
  if (!common.quiet) {
    print_table(std::cout, plan, results);
    std::cout << "  outputs in " << out_dir << "\n";
  }
  if (interrupted) {
    std::cerr << "duav_run: sweep interrupted: " << results.size() << " of " << plan.runs.size()
              << " runs written\n";
    return kExitFailure;
  }
  return kExitOk;
}

}  // namespace

const Mode kSweepMode{
    "sweep",
    "sweep",
    "parameter sweeps and Monte Carlo studies over configs and seeds",
    "--sweep FILE [--threads N] [--max-runs N] [options]\n"
    "--sweep FILE --emit-jobs [--max-runs N] [options]\n"
    "--sweep FILE --merge DIR... [options]",
    "Runs every run of the sweep FILE in memory on a thread pool (no per-run files) and writes "
    "runs.csv and runs.json (one row per run), stats.csv and stats.json (per arm and per point: "
    "mean, std, percentiles of every metric) and sweep.json into --output (default "
    "out/<sweep name>). --set applies to every run after the sweep's own set:, --duration "
    "shortens every run; --config and --seed do not apply (the file names the configs and the "
    "seeds). Interrupted, it writes the runs finished so far.\n\n"
    "--emit-jobs prints the same runs as one duav_run command each; --merge then combines "
    "their summaries into exactly the outputs of an in-memory sweep.",
    "--sweep configs/sweeps/robustness_b.yaml\n"
    "every run of the study on every core; tables in out/robustness_b\n"
    "--sweep configs/sweeps/robustness_b.yaml --max-runs 30 --duration 60\n"
    "a quick trial: 10 runs of each controller, 60 s each\n"
    "--sweep configs/sweeps/sample_time.yaml --emit-jobs -o st | parallel\n"
    "one process per run (GNU parallel); then --sweep configs/sweeps/sample_time.yaml --merge "
    "st/jobs -o st writes the tables\n",
    "Sweep options",
    add_options,
    run,
    {nullptr, nullptr}};

}  // namespace duav::cli
