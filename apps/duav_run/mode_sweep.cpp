// Sweep mode (--sweep FILE): a grid or random sample over config keys and seeds, run on a thread
// pool in memory (no per-run files), or emitted as one duav_run command per run (--emit-jobs,
// for GNU parallel) or as a Slurm job array (--emit-slurm) whose summaries --merge combines. The
// sweep itself lives in the library (duav/sweep.hpp); docs/cluster.md is the user's guide.
//
// Output folder (default out/<sweep name>): runs.csv, runs.json, stats.csv, stats.json,
// sweep.json; the jobs write into <output>/jobs/job-NNNNNN/; --emit-slurm writes the scripts
// into <output>/slurm/.

#include <unistd.h>

#include <sys/stat.h>

#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/output.hpp"
#include "duav/output_folder.hpp"
#include "duav/sweep.hpp"
#include "duav/version.hpp"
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
    ("emit-slurm", "write a Slurm job array into DIR/slurm/ under --output DIR (submit.sh "
        "submits it and a dependent --merge; docs/cluster.md)")
    ("chunk-size", po::value<Unsigned<std::size_t>>()->value_name("N"),
        "with --emit-slurm or --chunk: runs per array task (default 5000)")
    ("chunk", po::value<Unsigned<std::size_t>>()->value_name("K"),
        "run chunk K (runs K*N to K*N+N-1, N the chunk size) into DIR/jobs/, skipping the runs "
        "that already have a valid summary.json (what an array task does)")
    ("plan-sha256", po::value<std::string>()->value_name("HASH"),
        "with --chunk or --merge: refuse unless the plan's fingerprint is HASH (the scripts of "
        "--emit-slurm pass the one they were written for)")
    ("merge", po::value<std::vector<std::string>>()->multitoken()->value_name("DIR"),
        "combine the summaries of emitted jobs found in each DIR (DIR/job-* or DIR/jobs/job-*) "
        "into the sweep's outputs");
  // clang-format on
}

// Runs per array task. A task costs a fixed 0.4-2.5 s of a CPU slot beyond its runs on the
// single-node Slurm of the tests (dispatch, the batch step, duav_run reading the sweep;
// docs/performance.md), and the cheapest real runs, the robustness study's (280 s at 10 ms,
// RK4), cost about 10 ms of CPU: 5000 of them compute for about 50 s, so the fixed cost is 1-5 %
// of a task. The shipped 1 ms CVODE configs (about 80 ms a run) make 7-minute tasks. A killed
// task loses only its runs in flight (each run has its own summary), so large chunks cost
// nothing on failure; docs/cluster.md says when to choose smaller ones.
constexpr std::size_t kDefaultChunkSize = 5000;

std::string absolute(const std::string& path) {
  return fs::absolute(fs::path(path)).lexically_normal().string();
}

std::string this_program() {
  std::error_code ec;
  const fs::path program = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("duav_run") : program.string();
}

/// The part of a sweep's command line that defines its plan (for the scripts' own calls).
std::string plan_arguments(const std::string& sweep_file, const std::vector<std::string>& sets,
                           const std::optional<double>& duration_s, const po::variables_map& vm) {
  std::ostringstream os;
  os << shell_quote(this_program()) << " --sweep " << shell_quote(absolute(sweep_file));
  for (const auto& s : sets) os << " --set " << shell_quote(s);
  if (duration_s) os << " --duration " << format_exact(*duration_s);
  if (vm.count("max-runs"))
    os << " --max-runs " << vm["max-runs"].as<Unsigned<std::size_t>>().value;
  return os.str();
}

void write_executable(const fs::path& path, const std::string& text) {
  write_file_atomically(path.string(), text);
  ::chmod(path.c_str(), 0755);
}

/// <output>/slurm/: array.sbatch (one chunk per task), merge.sbatch (--merge, after every task
/// succeeded), submit.sh (both, with the dependency), plan.json (provenance) and logs/.
void emit_slurm(const std::string& out_dir, const SweepPlan& plan, const std::string& sweep_file,
                const std::vector<std::string>& sets, const std::optional<double>& duration_s,
                std::size_t chunk, unsigned threads, const po::variables_map& vm, bool quiet) {
  const fs::path out = absolute(out_dir);
  const fs::path slurm = out / "slurm";
  std::error_code ec;
  fs::create_directories(slurm / "logs", ec);
  if (ec) throw Error("cannot create " + (slurm / "logs").string() + ": " + ec.message());
  fs::create_directories(out / "jobs", ec);
  if (ec) throw Error("cannot create " + (out / "jobs").string() + ": " + ec.message());
  const std::size_t tasks = (plan.runs.size() + chunk - 1) / chunk;
  const std::string fingerprint = plan_sha256(plan, duration_s);
  const std::string base = plan_arguments(sweep_file, sets, duration_s, vm);
  std::ostringstream provenance;
  provenance << "# duav " << kVersion << ", sweep " << plan.spec.name << ": " << plan.runs.size()
             << " runs in " << tasks << " array tasks of " << chunk << " runs\n"
             << "# sweep file " << absolute(sweep_file) << "\n"
             << "#   sha256 " << plan.spec.source_sha256 << "\n"
             << "# plan sha256 " << fingerprint
             << " (the sweep, its configs, every run's overrides)\n";

  std::ostringstream array;
  array << "#!/bin/bash\n"
        << provenance.str()
        << "# One task runs one chunk; runs that already have a valid summary are skipped, so a\n"
        << "# task (or the whole array) can be submitted again. Submit through submit.sh.\n"
        << "#SBATCH --job-name=duav-" << plan.spec.name << "\n"
        << "#SBATCH --array=0-" << tasks - 1 << "\n"
        << "#SBATCH --ntasks=1\n"
        << "#SBATCH --cpus-per-task=" << threads << "\n"
        << "#SBATCH --output=" << (slurm / "logs").string() << "/task-%A_%a.out\n"
        << "set -euo pipefail\n"
        << "exec " << base << " --chunk \"${SLURM_ARRAY_TASK_ID:?submit with submit.sh}\""
        << " --chunk-size " << chunk << " --threads \"${SLURM_CPUS_PER_TASK:-" << threads << "}\""
        << " --plan-sha256 " << fingerprint << " --output " << shell_quote(out.string()) << "\n";
  write_executable(slurm / "array.sbatch", array.str());

  std::ostringstream merge;
  merge << "#!/bin/bash\n"
        << provenance.str()
        << "# Merges the jobs into the sweep's outputs; submit.sh runs it after every task\n"
        << "# succeeded (afterok). `bash merge.sbatch` works outside Slurm too.\n"
        << "#SBATCH --job-name=duav-" << plan.spec.name << "-merge\n"
        << "#SBATCH --ntasks=1\n"
        << "#SBATCH --cpus-per-task=1\n"
        << "#SBATCH --kill-on-invalid-dep=yes\n"
        << "#SBATCH --output=" << (slurm / "logs").string() << "/merge-%j.out\n"
        << "set -euo pipefail\n"
        << "exec " << base << " --merge " << shell_quote((out / "jobs").string())
        << " --plan-sha256 " << fingerprint << " --output " << shell_quote(out.string()) << "\n";
  write_executable(slurm / "merge.sbatch", merge.str());

  const std::string here = shell_quote(slurm.string());
  std::ostringstream submit;
  submit << "#!/bin/bash\n"
         << provenance.str()
         << "# Submits the job array and the merge, which runs when every task succeeded:\n"
         << "#   bash submit.sh                      every task\n"
         << "#   bash submit.sh --tasks 3,17         only these (what a failed merge names)\n"
         << "#   bash submit.sh ... --partition=p --time=2:00:00 --account=a\n"
         << "#                                       further options go to both sbatch calls\n"
         << "set -euo pipefail\n"
         << "tasks=()\n"
         << "if [[ \"${1:-}\" == --tasks ]]; then tasks=(\"--array=${2:?--tasks LIST}\"); shift 2; "
            "fi\n"
         << "array=$(sbatch --parsable \"${tasks[@]}\" \"$@\" " << here << "/array.sbatch)\n"
         << "array=${array%%;*}\n"
         << "merge=$(sbatch --parsable --dependency=afterok:\"$array\" \"$@\" " << here
         << "/merge.sbatch)\n"
         << "merge=${merge%%;*}\n"
         << "echo \"duav: submitted array job $array and merge job $merge (logs in "
         << slurm.string() << "/logs)\"\n";
  write_executable(slurm / "submit.sh", submit.str());

  nlohmann::json j = {{"sweep", plan.spec.name},
                      {"sweep_file", absolute(sweep_file)},
                      {"sweep_sha256", plan.spec.source_sha256},
                      {"duav_version", kVersion},
                      {"plan_sha256", fingerprint},
                      {"runs", plan.runs.size()},
                      {"chunk_size", chunk},
                      {"tasks", tasks},
                      {"threads_per_task", threads},
                      {"set", sets}};
  if (duration_s) j["duration_s"] = *duration_s;
  write_file_atomically((slurm / "plan.json").string(), j.dump(2) + "\n");
  if (!quiet) {
    std::cerr << "duav_run: " << plan.runs.size() << " runs in " << tasks << " array tasks of "
              << chunk << " runs, scripts in " << slurm.string() << "; submit with\n  bash "
              << (slurm / "submit.sh").string() << "\n";
    if (tasks > 1000) {
      std::cerr << "duav_run: warning: " << tasks << " tasks exceed Slurm's default MaxArraySize "
                << "(1001); raise --chunk-size\n";
    }
  }
}

/// The Slurm scripts' plan.json beside a merge's output, if there is one.
std::optional<nlohmann::json> slurm_plan(const std::string& out_dir) {
  const fs::path path = fs::path(out_dir) / "slurm" / "plan.json";
  std::ifstream in(path);
  if (!in) return std::nullopt;
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw Error(path.string() + ": unreadable (" + e.what() + ")");
  }
}

/// The array tasks (chunks) that hold these jobs, as Slurm's --array list ("1,4").
std::string task_list(const std::vector<std::size_t>& jobs, std::size_t chunk) {
  std::vector<std::size_t> tasks;
  for (std::size_t j : jobs) {
    if (tasks.empty() || tasks.back() != j / chunk) tasks.push_back(j / chunk);
  }
  std::string list;
  for (std::size_t t : tasks) list += (list.empty() ? "" : ",") + std::to_string(t);
  return list;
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
  if (vm.count("emit-jobs") + vm.count("emit-slurm") + vm.count("merge") + vm.count("chunk") > 1) {
    std::cerr << "duav_run: give one of --emit-jobs, --emit-slurm, --chunk and --merge\n";
    return kExitBadInput;
  }
  if (vm.count("chunk-size") && !vm.count("emit-slurm") && !vm.count("chunk")) {
    std::cerr << "duav_run: --chunk-size goes with --emit-slurm or --chunk\n";
    return kExitBadInput;
  }
  if (vm.count("plan-sha256") && !vm.count("merge") && !vm.count("chunk")) {
    std::cerr << "duav_run: --plan-sha256 goes with --chunk or --merge\n";
    return kExitBadInput;
  }
  const std::size_t chunk = vm.count("chunk-size")
                                ? vm["chunk-size"].as<Unsigned<std::size_t>>().value
                                : kDefaultChunkSize;
  if (chunk == 0) {
    std::cerr << "duav_run: --chunk-size must be at least 1\n";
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
  // A chunk of a script's plan was validated when the script was written (--plan-sha256 below
  // proves it is that plan); a chunk run by hand is validated as any sweep.
  SweepPlan plan = expand_sweep(spec, !(vm.count("chunk") && vm.count("plan-sha256")));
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
  if (vm.count("plan-sha256")) {
    const std::string expected = vm["plan-sha256"].as<std::string>();
    const std::string actual = plan_sha256(plan, duration_s);
    if (actual != expected) {
      std::cerr << "duav_run: " << vm["sweep"].as<std::string>()
                << " now gives another plan (sha256 " << actual
                << ") than the one the scripts were written for (" << expected
                << "): the sweep file, one of its configs or duav changed since; restore them, or "
                   "emit the sweep again into a new output folder\n";
      return kExitBadInput;
    }
  }

  if (vm.count("emit-slurm")) {
    emit_slurm(out_dir, plan, vm["sweep"].as<std::string>(), common.sets, duration_s, chunk,
               threads ? threads : 1, vm, common.quiet);
    return kExitOk;
  }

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

  if (vm.count("chunk")) {
    install_signal_handlers();
    const std::size_t k = vm["chunk"].as<Unsigned<std::size_t>>().value;
    const std::size_t first = k * chunk;
    if (first >= plan.runs.size()) {
      std::cerr << "duav_run: chunk " << k << " is past the plan's " << plan.runs.size()
                << " runs (chunks of " << chunk << ")\n";
      return kExitBadInput;
    }
    const std::size_t last = std::min(first + chunk, plan.runs.size());
    std::vector<std::size_t> range;
    for (std::size_t i = first; i < last; ++i) range.push_back(i);
    const std::string jobs = (fs::path(out_dir) / "jobs").string();
    const JobSummaries have = collect_job_summaries(plan, {jobs}, range);
    SweepOptions opts;
    opts.threads = threads ? threads : 1;
    opts.duration_s = duration_s;
    opts.stop = &stop_flag();
    opts.summaries_dir = jobs;
    opts.jobs = have.missing;
    for (const auto& [index, why] : have.invalid) opts.jobs.push_back(index);
    std::sort(opts.jobs.begin(), opts.jobs.end());
    if (!common.quiet) {
      std::cerr << "duav_run: chunk " << k << " (" << job_name(first) << " to "
                << job_name(last - 1) << "): " << have.results.size()
                << " runs have a valid summary and are skipped, " << opts.jobs.size()
                << " to run on " << opts.threads << " threads\n";
    }
    const auto start = std::chrono::steady_clock::now();
    const std::vector<SweepResult> ran =
        opts.jobs.empty() ? std::vector<SweepResult>{} : run_sweep(plan, opts);
    if (!common.quiet) {
      // The process's CPU time too: on a shared node the wall time says little about the cost.
      std::cerr << "duav_run: chunk " << k << ": " << ran.size() << " runs in " << std::fixed
                << std::setprecision(2)
                << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()
                << " s, " << static_cast<double>(std::clock()) / CLOCKS_PER_SEC
                << " s of CPU since duav_run started\n";
    }
    if (ran.size() < opts.jobs.size()) {
      std::cerr << "duav_run: chunk " << k << " interrupted: " << ran.size() << " of "
                << opts.jobs.size() << " runs written; run it again to finish\n";
      return kExitFailure;
    }
    // The task succeeded only if every run of its chunk now has a valid summary (a run that
    // threw before its experiment started leaves none).
    const JobSummaries after = collect_job_summaries(plan, {jobs}, range);
    if (!after.complete()) {
      std::cerr << "duav_run: chunk " << k << ": " << describe_incomplete(plan, after, {jobs})
                << "\n";
      return kExitFailure;
    }
    return kExitOk;
  }

  // Created and locked before the first run: a bad folder is refused (exit 2) before hours of
  // runs, and a second sweep into it while this one writes is refused too. A merge claims it
  // once its jobs have been checked, so that a refused merge leaves no folder behind.
  std::optional<OutputFolder> folder;
  std::vector<SweepResult> results;
  bool interrupted = false;
  if (vm.count("merge")) {
    const auto dirs = vm["merge"].as<std::vector<std::string>>();
    const auto slurm = slurm_plan(out_dir);
    if (slurm && slurm->value("plan_sha256", "") != plan_sha256(plan, duration_s)) {
      throw Error((fs::path(out_dir) / "slurm" / "plan.json").string() +
                  " was written for another plan (sha256 " + slurm->value("plan_sha256", "?") +
                  ", sweep file sha256 " + slurm->value("sweep_sha256", "?") + ") than " +
                  vm["sweep"].as<std::string>() + " gives now (sha256 " +
                  plan_sha256(plan, duration_s) + ", sweep file sha256 " + plan.spec.source_sha256 +
                  "): refusing to merge jobs of another plan");
    }
    JobSummaries found = collect_job_summaries(plan, dirs);
    if (!found.complete()) {
      std::string why = describe_incomplete(plan, found, dirs);
      if (slurm) {
        std::vector<std::size_t> redo = found.missing;
        for (const auto& [index, reason] : found.invalid) redo.push_back(index);
        std::sort(redo.begin(), redo.end());
        const std::string submit =
            (fs::absolute(out_dir) / "slurm" / "submit.sh").lexically_normal().string();
        why += "; they belong to array task(s) " +
               task_list(redo, slurm->value("chunk_size", std::size_t{1})) +
               "; resubmit them (and the merge) with\n  bash " + submit + " --tasks " +
               task_list(redo, slurm->value("chunk_size", std::size_t{1}));
      } else {
        why +=
            "; rerun those jobs (GNU parallel: the same command with --resume-failed, "
            "docs/cluster.md)";
      }
      throw Error(why);
    }
    folder.emplace(OutputFolder::claim(out_dir));
    results = std::move(found.results);
  } else {
    folder.emplace(OutputFolder::claim(out_dir));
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
    "--sweep FILE --emit-slurm [--chunk-size N] [--threads N] [options]\n"
    "--sweep FILE --merge DIR... [options]",
    "Runs every run of the sweep FILE in memory on a thread pool (no per-run files) and writes "
    "runs.csv and runs.json (one row per run), stats.csv and stats.json (per arm and per point: "
    "mean, std, percentiles of every metric) and sweep.json into --output (default "
    "out/<sweep name>). --set applies to every run after the sweep's own set:, --duration "
    "shortens every run; --config and --seed do not apply (the file names the configs and the "
    "seeds). Interrupted, it writes the runs finished so far.\n\n"
    "--emit-jobs prints the same runs as one duav_run command each; --emit-slurm writes a Slurm "
    "job array of chunks of them; --merge then combines their summaries into exactly the outputs "
    "of an in-memory sweep, and names the jobs that are missing (docs/cluster.md).",
    "--sweep configs/sweeps/robustness_b.yaml\n"
    "every run of the study on every core; tables in out/robustness_b\n"
    "--sweep configs/sweeps/robustness_b.yaml --max-runs 40 --duration 60\n"
    "a quick trial: 10 runs of each of the four controllers, 60 s each\n"
    "--sweep configs/sweeps/sample_time.yaml --emit-jobs -o st | parallel\n"
    "one process per run through GNU parallel (as docs/cluster.md gives it: mkdir -p st first, "
    "and parallel -j 2 --joblog st/joblog --resume to resume); then --sweep "
    "configs/sweeps/sample_time.yaml --merge st/jobs -o st writes the tables\n"
    "--sweep configs/sweeps/robustness_b.yaml --emit-slurm -o /scratch/rb\n"
    "a Slurm job array and its merge; submit with bash /scratch/rb/slurm/submit.sh\n",
    "Sweep options",
    add_options,
    run,
    {nullptr, nullptr}};

}  // namespace duav::cli
