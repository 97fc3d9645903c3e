#pragma once
// Parameter sweeps and Monte Carlo studies: a sweep file names one or more experiment configs
// (the "arms", typically one per controller), overrides that apply to every run, and a grid or a
// random sample over any dotted config keys (the same keys --set accepts). Every run is an
// independent simulation, deterministic given its config and seed, so runs can execute on a
// thread pool in any order, or as separate `duav_run` processes (--emit-jobs) whose summaries
// are merged afterwards with identical results.
//
// Sweep file (YAML), keys:
//   name: robustness_b                 # output folder out/<name>
//   configs: [../sim_pid.yaml, ...]    # the arms, relative to the sweep file
//   set: [run.sample_time_s=0.01]      # overrides for every run, before the swept values
//   controller_model: nominal          # nominal | follows_plant (see SweepSpec)
//   mode: grid                         # grid | random
//   samples: 200                       # random: number of draws
//   random_seed: 1                     # random: seeds the draws (not the runs)
//   seeds: {first: 1, count: 10}       # or a list; grid: every point with every seed;
//                                      # random: draw i runs with seed i (count = samples)
//   parameters:
//     - {key: plant.b_mm_s2_per_us, values: [0.02, 0.025]}          # grid
//     - {key: plant.c_mm_s2, linspace: [-0.5, -0.4, 5]}             # grid: from, to, count
//     - {key: plant.b_mm_s2_per_us, uniform: [0.8, 1.2], relative: true}   # random
//     - {key: noise.std_mm, normal: [1.0, 0.1]}                     # random: mean, std
//     - {key: plant.friction_force_N, log_uniform: [1e-4, 1e-2]}    # random
//     - {key: run.sample_time_s, choice: [0.001, 0.01]}             # random: uniform pick
//   relative: true multiplies the value found at `key` in each arm's config by the draw.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "duav/metrics.hpp"

namespace duav {

// ---------------------------------------------------------------------------------------------
// The sweep file.

struct SweepParameter {
  enum class Kind { kValues, kUniform, kNormal, kLogUniform, kChoice };
  std::string
      key;  ///< dotted config key, e.g. plant.b_mm_s2_per_us or disturbance.0.amplitude_mm_s2
  Kind kind = Kind::kValues;
  std::vector<double> values;  ///< kValues (grid) and kChoice (random)
  double a = 0.0, b = 0.0;     ///< kUniform/kLogUniform: [a, b]; kNormal: mean a, std b
  bool relative = false;       ///< values are factors of the arm config's value at `key`
};

struct SweepSpec {
  enum class Mode { kGrid, kRandom };
  std::string name = "sweep";
  std::string source_file;                ///< for messages and the job commands
  std::string source_sha256;              ///< of the sweep file's bytes (load_sweep; provenance)
  std::vector<std::string> config_paths;  ///< absolute (resolved against the sweep file)
  std::vector<std::string> overrides;     ///< applied to every run, before the swept values
  /// True (controller_model: nominal): every run pins controller.model.* to the arm config's
  /// plant values after `overrides`, so that perturbing plant.* perturbs the plant only and the
  /// controller keeps its nominal model (otherwise the model follows the plant, config.hpp).
  bool nominal_controller_model = true;
  Mode mode = Mode::kGrid;
  std::size_t samples = 0;        ///< kRandom
  std::uint64_t random_seed = 1;  ///< kRandom: the draws
  std::vector<std::uint64_t> seeds{1};
  std::vector<SweepParameter> parameters;
};

/// Parses a sweep file. Relative config paths resolve against the file's folder. Throws
/// ConfigError naming file, key and line.
SweepSpec load_sweep(const std::string& path);
SweepSpec parse_sweep(const std::string& yaml_text, const std::string& source_name,
                      const std::string& base_dir);

// ---------------------------------------------------------------------------------------------
// Expansion into runs.

struct SweepArm {
  std::string config_path;
  std::string config_text;  ///< read once; every run parses it with its own overrides
  std::string name;         ///< run.name of the config
  std::string controller;   ///< pid, smc or fsmfc
  std::vector<std::string> pin_overrides;  ///< controller.model.* = the arm's nominal plant
};

/// One point of the parameter space: the value of every swept key.
struct SweepPoint {
  std::vector<double> values;  ///< one per SweepSpec::parameters entry, before `relative`
};

struct SweepRun {
  std::size_t index = 0;  ///< position in the plan; job id
  std::size_t arm = 0;
  std::size_t point = 0;
  std::uint64_t seed = 0;
  std::vector<double> values;          ///< the swept values as applied (after `relative`)
  std::vector<std::string> overrides;  ///< everything after the arm's config: spec, pins, values
};

struct SweepPlan {
  SweepSpec spec;
  std::vector<SweepArm> arms;
  std::vector<SweepPoint> points;
  std::vector<SweepRun> runs;  ///< arm-major, then point, then seed
  /// How sample_sweep chose the runs ("" when the plan holds every run of the spec).
  std::string sample;
};

/// The points of a spec, before `relative` scaling: the grid in order (last parameter fastest),
/// or `samples` draws seeded by random_seed, reproducible on every platform.
std::vector<SweepPoint> sweep_points(const SweepSpec& spec);

/// Reads every arm config, draws or enumerates the points and lists the runs. Every (arm, point)
/// combination is parsed once here, so that a bad key or an out-of-range draw is reported before
/// anything runs (ConfigError names the point). validate = false skips that check, for a process
/// that runs a part of a plan already validated when it was emitted (plan_sha256 proves it is
/// the same plan): on a 3600-run plan the check costs about half a second per process.
SweepPlan expand_sweep(const SweepSpec& spec, bool validate = true);

/// The fingerprint of everything that determines a plan's jobs: the duav version, the sweep's
/// name, every arm's config text, every run's overrides, and the --duration truncation.
/// SHA-256 hex; equal fingerprints mean identical jobs.
std::string plan_sha256(const SweepPlan& plan, const std::optional<double>& duration_s);

/// At most max_runs runs of the plan that cover every arm (duav_run --sweep --max-runs): the
/// runs are shared out among the arms as evenly as they go (the first arms get one more when
/// max_runs is not a multiple of the arm count), and each arm's share is spread evenly over its
/// runs in plan order, run floor(j * m / q) for j = 0..q-1 of an arm with m runs and a share of q,
/// so that the sample spans the arm's points and seeds rather than taking its first ones. The
/// chosen runs keep their order and are numbered 0, 1, ... (their job ids), and plan.sample says
/// how they were chosen. The same plan and max_runs always give the same sample, so --emit-jobs
/// and --merge agree. A max_runs of at least the plan's size returns it unchanged. Throws
/// duav::InvalidArgument when max_runs is smaller than the arm count (no sample covers them).
SweepPlan sample_sweep(const SweepPlan& plan, std::size_t max_runs);

/// `value` printed so that it parses back to the same double (17 significant digits).
std::string format_exact(double value);
/// "key=value" with the value as format_exact prints it.
std::string format_override(const std::string& key, double value);

// ---------------------------------------------------------------------------------------------
// Running.

/// What one run produced. Everything but wall_time_s is a deterministic function of the run.
struct SweepResult {
  std::size_t index = 0;
  std::string controller;
  std::string outcome;  ///< "completed", "aborted: ...", or "error: ..." (the run threw)
  bool completed = false;
  MetricValues metrics;
  std::int64_t ticks = 0;
  double wall_time_s = 0.0;
};

struct SweepOptions {
  unsigned threads = 0;                     ///< 0 = std::thread::hardware_concurrency()
  std::optional<double> duration_s;         ///< truncates every run (as duav_run --duration)
  const std::atomic<bool>* stop = nullptr;  ///< stops dispatching; running jobs land
  /// Called after each run, from the worker that ran it (serialised by run_sweep).
  std::function<void(std::size_t done, std::size_t total, const SweepResult&)> progress;
  /// The plan indices to run, ascending (a chunk of a job array); empty = every run.
  std::vector<std::size_t> jobs;
  /// Non-empty: each run that lands (not cut short by `stop`) writes its summary.json into
  /// <summaries_dir>/<job_name>/, as the emitted job would, so that --merge reads it.
  std::string summaries_dir;
};

/// Runs one job in memory: its config is parsed, the simulated process and the experiment loop
/// built, and no file is written. Throws what the run throws. With `summary_json`, it receives
/// the summary.json the emitted job (job_command) would write, also when the run throws.
SweepResult run_sweep_job(const SweepPlan& plan, std::size_t index,
                          const std::optional<double>& duration_s,
                          const std::atomic<bool>* stop = nullptr,
                          std::string* summary_json = nullptr);

/// Runs every job of the plan (or options.jobs) on a thread pool. Results come back in plan
/// order, whatever the thread count; a run that throws duav::Error becomes an "error: ..." row.
/// Jobs not started because of `stop` are absent (the vector is shorter only then). A summary
/// that cannot be written (options.summaries_dir) throws once the pool has drained.
std::vector<SweepResult> run_sweep(const SweepPlan& plan, const SweepOptions& options);

// ---------------------------------------------------------------------------------------------
// Statistics.

struct Statistics {
  std::size_t n = 0;
  double mean = 0.0;
  double std = 0.0;  ///< sample standard deviation (n - 1); 0 for n < 2
  double min = 0.0, p5 = 0.0, p25 = 0.0, median = 0.0, p75 = 0.0, p95 = 0.0, max = 0.0;
};

/// Percentile q in [0, 100] of sorted values by linear interpolation between closest ranks
/// (position q/100 * (n - 1); numpy's default). Throws duav::InvalidArgument when empty.
double percentile(const std::vector<double>& sorted, double q);
/// NaN-free input required; throws duav::InvalidArgument when empty.
Statistics describe(std::vector<double> values);

/// The metrics a sweep reports, in column order: name and accessor.
struct MetricField {
  const char* name;
  double MetricValues::*member;
};
const std::vector<MetricField>& sweep_metric_fields();

/// Statistics of one group of runs over every metric of sweep_metric_fields().
struct GroupStatistics {
  std::string group;  ///< "<arm name>" or "<arm name>/point-<i>"
  std::size_t arm = 0;
  std::optional<std::size_t> point;  ///< set for per-point groups (grid sweeps with > 1 point)
  std::size_t runs = 0, completed = 0, aborted = 0, failed = 0;
  std::vector<Statistics> metrics;  ///< over the completed runs, one per sweep_metric_fields()
};

/// One group per arm, plus one per (arm, point) when a grid has more than one point.
std::vector<GroupStatistics> sweep_statistics(const SweepPlan& plan,
                                              const std::vector<SweepResult>& results);

// ---------------------------------------------------------------------------------------------
// Files and jobs.

/// Writes runs.csv, runs.json, stats.csv, stats.json and sweep.json into `dir` (created).
/// runs.csv and stats.* hold deterministic values only; wall times are in runs.json.
void write_sweep_outputs(const std::string& dir, const SweepPlan& plan,
                         const std::vector<SweepResult>& results);

/// Folder name of job `index` ("job-000042").
std::string job_name(std::size_t index);

/// `s` as one POSIX shell word: as it is when it holds only safe characters, else single-quoted.
std::string shell_quote(const std::string& s);

/// The overrides of job `index` on its arm's config: the run's, then the output-only ones of an
/// emitted job (no CSV, no bus, a sparse log), which reach neither the dynamics nor the metrics.
std::vector<std::string> job_overrides(const SweepPlan& plan, std::size_t index);

/// One shell command that runs job `index` as a separate duav_run process writing its
/// summary.json into <jobs_dir>/<job_name>. `program` is the duav_run to call.
std::string job_command(const SweepPlan& plan, std::size_t index, const std::string& program,
                        const std::string& jobs_dir, const std::optional<double>& duration_s);

/// The result of job `index` from its summary.json, checked against the plan: seed, controller,
/// every swept value, and then the whole echoed config against the job's (so that a job of
/// another plan, e.g. the sweep file edited since, is refused), and a run cut short by a signal
/// is not a result. Throws duav::Error saying why it does not belong.
SweepResult result_from_summary(const SweepPlan& plan, std::size_t index,
                                const std::string& summary_json, const std::string& source);

/// What the job folders of a plan hold: the valid results, the jobs without a summary.json, and
/// the summaries that result_from_summary refused (with why).
struct JobSummaries {
  std::vector<SweepResult> results;  ///< plan order
  std::vector<std::size_t> missing;
  std::vector<std::pair<std::size_t, std::string>> invalid;
  bool complete() const { return missing.empty() && invalid.empty(); }
};

/// Looks for <dir>/<job_name>/summary.json or <dir>/jobs/<job_name>/summary.json of each job
/// (`jobs`, or every job of the plan when empty) in any of `dirs`, the first found winning.
JobSummaries collect_job_summaries(const SweepPlan& plan, const std::vector<std::string>& dirs,
                                   const std::vector<std::size_t>& jobs = {});

/// The message for an incomplete collection: how many jobs are missing and refused, the first
/// of each, and why.
std::string describe_incomplete(const SweepPlan& plan, const JobSummaries& found,
                                const std::vector<std::string>& dirs);

/// collect_job_summaries over every job; throws duav::Error (describe_incomplete) unless every
/// job has a valid summary.
std::vector<SweepResult> merge_job_summaries(const SweepPlan& plan,
                                             const std::vector<std::string>& dirs);

}  // namespace duav
