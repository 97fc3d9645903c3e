// Running a sweep: one job in memory, every job on the worker pool (thread_pool.hpp),
// statistics, output files, and the emitted job commands with the merge of their summaries
// (include/duav/sweep.hpp).

#include <yaml-cpp/yaml.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <sstream>
#include <thread>

#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/experiment.hpp"
#include "duav/output.hpp"
#include "duav/run_builder.hpp"
#include "duav/sweep.hpp"
#include "sweep_internal.hpp"
#include "thread_pool.hpp"

namespace duav {

namespace fs = std::filesystem;

// ---- one job ---------------------------------------------------------------------------------

namespace {

/// Keeps what summary.json is made of; ignores every tick.
class SummaryCapture final : public TelemetrySink {
 public:
  void on_run_start(const RunInfo& info) override { info_ = info; }
  void on_tick(const TickRecord&) override {}
  void on_phase(const PhaseEvent&) override {}
  void on_run_end(const RunSummary& summary) override { json_ = summary_to_json(info_, summary); }
  const std::string& json() const { return json_; }

 private:
  RunInfo info_;
  std::string json_;
};

}  // namespace

SweepResult run_sweep_job(const SweepPlan& plan, std::size_t index,
                          const std::optional<double>& duration_s, const std::atomic<bool>* stop,
                          std::string* summary_json) {
  const SweepRun& run = plan.runs.at(index);
  const SweepArm& arm = plan.arms.at(run.arm);
  // The emitted job's overrides, so that summary.json echoes the config that job would.
  const ExperimentConfig config =
      parse_config(arm.config_text, arm.config_path, job_overrides(plan, index));

  // The run duav_run --config builds (run_builder.hpp), without its file and bus sinks, so that
  // an emitted job gives the same metrics; a sweep never paces (expand_sweep also sets
  // run.realtime_factor to 0).
  const auto process = make_simulated_process(config);
  RunOverrides overrides;
  overrides.duration_s = duration_s;
  overrides.realtime_factor = 0.0;
  ExperimentOptions options = make_experiment_options(config, overrides);
  // The capture keeps no tick: hand on tick 0 only, so the loop builds no other tick record.
  options.sink_decimation = std::numeric_limits<int>::max();
  ConfiguredRun job(config, *process, options);
  SummaryCapture capture;
  if (summary_json) job.add_sink(&capture);
  const RunInfo info = job.info(plan.spec.name + "/" + job_name(index));
  ExperimentResult r;
  try {
    r = job.run(info, stop);
  } catch (...) {
    // The loop closed its sinks with the "error: ..." outcome before rethrowing.
    if (summary_json) *summary_json = capture.json();
    throw;
  }
  if (summary_json) *summary_json = capture.json();

  SweepResult out;
  out.index = index;
  out.controller = info.controller;
  out.outcome = r.summary.outcome;
  out.completed = !r.aborted;
  out.metrics = r.summary.overall;
  out.ticks = r.summary.ticks;
  out.wall_time_s = r.summary.wall_time_s;
  return out;
}

// ---- the whole sweep -------------------------------------------------------------------------

std::vector<SweepResult> run_sweep(const SweepPlan& plan, const SweepOptions& options) {
  std::vector<std::size_t> jobs = options.jobs;
  if (jobs.empty()) {
    for (const SweepRun& run : plan.runs) jobs.push_back(run.index);
  }
  for (std::size_t j = 0; j < jobs.size(); ++j) {
    if (jobs[j] >= plan.runs.size() || (j > 0 && jobs[j] <= jobs[j - 1])) {
      throw Error("sweep: the jobs to run must be ascending plan indices below " +
                  std::to_string(plan.runs.size()));
    }
  }
  const std::size_t n = jobs.size();
  unsigned threads = options.threads ? options.threads : std::thread::hardware_concurrency();
  threads = static_cast<unsigned>(
      std::min<std::size_t>(std::max(1u, threads), std::max<std::size_t>(n, 1)));

  std::vector<std::optional<SweepResult>> slots(n);
  std::mutex mutex;
  std::size_t done = 0;
  auto stopped = [&] { return options.stop && options.stop->load(); };
  {
    detail::ThreadPool pool(threads);
    const bool write = !options.summaries_dir.empty();
    for (std::size_t slot = 0; slot < n; ++slot) {
      pool.submit([&, slot] {
        if (stopped()) return;
        const std::size_t i = jobs[slot];
        SweepResult r;
        std::string summary;
        try {
          r = run_sweep_job(plan, i, options.duration_s, options.stop, write ? &summary : nullptr);
        } catch (const std::exception& e) {
          // One failing run (e.g. a solver failure at an extreme point) is a result of the
          // sweep, not the end of it.
          r = SweepResult{};
          r.index = i;
          r.controller = plan.arms[plan.runs[i].arm].controller;
          r.outcome = std::string("error: ") + e.what();
          r.completed = false;
        }
        // A run cut short by the stop request says nothing about the point: drop it.
        if (stopped() && !r.completed) return;
        if (write && !summary.empty()) {
          const fs::path dir = fs::path(options.summaries_dir) / job_name(i);
          std::error_code ec;
          fs::create_directories(dir, ec);
          if (ec) throw Error("cannot create " + dir.string() + ": " + ec.message());
          write_file_atomically((dir / "summary.json").string(), summary);
        }
        std::lock_guard<std::mutex> lock(mutex);
        slots[slot] = r;
        ++done;
        if (options.progress) options.progress(done, n, r);
      });
    }
    pool.wait();
  }
  std::vector<SweepResult> results;
  results.reserve(n);
  for (auto& s : slots) {
    if (s) results.push_back(std::move(*s));
  }
  return results;
}

// ---- statistics ------------------------------------------------------------------------------

double percentile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) throw InvalidArgument("percentile of no values");
  if (!(q >= 0.0 && q <= 100.0)) throw InvalidArgument("percentile outside [0, 100]");
  const double pos = q / 100.0 * static_cast<double>(sorted.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  if (lo + 1 >= sorted.size()) return sorted.back();
  const double frac = pos - static_cast<double>(lo);
  return sorted[lo] + frac * (sorted[lo + 1] - sorted[lo]);
}

Statistics describe(std::vector<double> values) {
  if (values.empty()) throw InvalidArgument("statistics of no values");
  for (double v : values) {
    if (std::isnan(v)) throw InvalidArgument("statistics of a NaN value");
  }
  Statistics s;
  s.n = values.size();
  double sum = 0.0;
  for (double v : values) sum += v;
  s.mean = sum / static_cast<double>(s.n);
  if (s.n > 1) {
    // Two passes: the mean first, then the squared deviations from it (no cancellation).
    double ss = 0.0;
    for (double v : values) ss += (v - s.mean) * (v - s.mean);
    s.std = std::sqrt(ss / static_cast<double>(s.n - 1));
  }
  std::sort(values.begin(), values.end());
  s.min = values.front();
  s.max = values.back();
  s.p5 = percentile(values, 5);
  s.p25 = percentile(values, 25);
  s.median = percentile(values, 50);
  s.p75 = percentile(values, 75);
  s.p95 = percentile(values, 95);
  return s;
}

const std::vector<MetricField>& sweep_metric_fields() {
  static const std::vector<MetricField> fields{
      {"duration_s", &MetricValues::duration_s},
      {"rmse_mm", &MetricValues::rmse_mm},
      {"mae_mm", &MetricValues::mae_mm},
      {"max_abs_error_mm", &MetricValues::max_abs_error_mm},
      {"iae_mm_s", &MetricValues::iae_mm_s},
      {"itae_mm_s2", &MetricValues::itae_mm_s2},
      {"control_effort_us2_s", &MetricValues::control_effort_us2_s},
      {"mean_abs_tau_u_us", &MetricValues::mean_abs_tau_u_us},
      {"chattering_us", &MetricValues::chattering_us},
      {"time_saturated_s", &MetricValues::time_saturated_s},
  };
  return fields;
}

namespace {

GroupStatistics group_of(const SweepPlan& plan, const std::vector<const SweepResult*>& members,
                         std::string name, std::size_t arm, std::optional<std::size_t> point) {
  GroupStatistics g;
  g.group = std::move(name);
  g.arm = arm;
  g.point = point;
  g.runs = members.size();
  std::vector<const SweepResult*> done;
  for (const SweepResult* r : members) {
    if (r->completed) {
      done.push_back(r);
    } else if (r->outcome.rfind("error", 0) == 0) {
      ++g.failed;
    } else {
      ++g.aborted;
    }
  }
  g.completed = done.size();
  for (const MetricField& f : sweep_metric_fields()) {
    if (done.empty()) {
      Statistics nan_stats;
      const double nan = std::numeric_limits<double>::quiet_NaN();
      nan_stats.mean = nan_stats.std = nan_stats.min = nan_stats.p5 = nan_stats.p25 =
          nan_stats.median = nan_stats.p75 = nan_stats.p95 = nan_stats.max = nan;
      g.metrics.push_back(nan_stats);
      continue;
    }
    std::vector<double> v;
    v.reserve(done.size());
    for (const SweepResult* r : done) v.push_back(r->metrics.*(f.member));
    g.metrics.push_back(describe(std::move(v)));
  }
  (void)plan;
  return g;
}

}  // namespace

std::vector<GroupStatistics> sweep_statistics(const SweepPlan& plan,
                                              const std::vector<SweepResult>& results) {
  std::vector<GroupStatistics> groups;
  const bool per_point = plan.spec.mode == SweepSpec::Mode::kGrid && plan.points.size() > 1;
  for (std::size_t a = 0; a < plan.arms.size(); ++a) {
    std::vector<const SweepResult*> members;
    for (const SweepResult& r : results) {
      if (plan.runs.at(r.index).arm == a) members.push_back(&r);
    }
    groups.push_back(group_of(plan, members, plan.arms[a].name, a, std::nullopt));
    if (!per_point) continue;
    for (std::size_t p = 0; p < plan.points.size(); ++p) {
      std::vector<const SweepResult*> at_point;
      for (const SweepResult* r : members) {
        if (plan.runs[r->index].point == p) at_point.push_back(r);
      }
      groups.push_back(
          group_of(plan, at_point, plan.arms[a].name + "/point-" + std::to_string(p), a, p));
    }
  }
  return groups;
}

// ---- files -----------------------------------------------------------------------------------

std::string job_name(std::size_t index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "job-%06zu", index);
  return buf;
}

namespace {

std::string num(double v) {
  return std::isnan(v) ? "nan" : format_exact(v);
}

nlohmann::json json_num(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  out.flush();
  if (!out) throw Error("cannot write " + path.string());
}

nlohmann::json stats_json(const Statistics& s) {
  return {{"n", s.n},
          {"mean", json_num(s.mean)},
          {"std", json_num(s.std)},
          {"min", json_num(s.min)},
          {"p5", json_num(s.p5)},
          {"p25", json_num(s.p25)},
          {"median", json_num(s.median)},
          {"p75", json_num(s.p75)},
          {"p95", json_num(s.p95)},
          {"max", json_num(s.max)}};
}

/// The applied values of a per-point group (relative parameters differ between arms).
std::vector<double> point_values(const SweepPlan& plan, const GroupStatistics& g) {
  for (const auto& run : plan.runs) {
    if (run.arm == g.arm && g.point && run.point == *g.point) return run.values;
  }
  return std::vector<double>(plan.spec.parameters.size(), std::numeric_limits<double>::quiet_NaN());
}

}  // namespace

void write_sweep_outputs(const std::string& dir, const SweepPlan& plan,
                         const std::vector<SweepResult>& results) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error("cannot create output folder " + dir + ": " + ec.message());
  const fs::path out(dir);
  const auto& params = plan.spec.parameters;
  const auto& fields = sweep_metric_fields();

  // runs.csv: one row per run, deterministic columns only.
  {
    std::ostringstream os;
    os << "index,job,arm,controller,seed,point";
    for (const auto& p : params) os << "," << csv_field(p.key);
    os << ",outcome,completed,ticks,samples";
    for (const auto& f : fields) os << "," << f.name;
    os << "\n";
    for (const SweepResult& r : results) {
      const SweepRun& run = plan.runs.at(r.index);
      os << r.index << "," << job_name(r.index) << "," << csv_field(plan.arms[run.arm].name) << ","
         << r.controller << "," << run.seed << "," << run.point;
      for (double v : run.values) os << "," << num(v);
      os << "," << csv_field(r.outcome) << "," << (r.completed ? 1 : 0) << "," << r.ticks << ","
         << r.metrics.samples;
      for (const auto& f : fields) os << "," << num(r.metrics.*(f.member));
      os << "\n";
    }
    write_file(out / "runs.csv", os.str());
  }
  // runs.json: the same plus wall times.
  {
    nlohmann::json runs = nlohmann::json::array();
    for (const SweepResult& r : results) {
      const SweepRun& run = plan.runs.at(r.index);
      nlohmann::json values = nlohmann::json::object();
      for (std::size_t j = 0; j < params.size(); ++j) values[params[j].key] = run.values[j];
      nlohmann::json metrics = {{"samples", r.metrics.samples}};
      for (const auto& f : fields) metrics[f.name] = json_num(r.metrics.*(f.member));
      runs.push_back({{"index", r.index},
                      {"job", job_name(r.index)},
                      {"arm", plan.arms[run.arm].name},
                      {"controller", r.controller},
                      {"seed", run.seed},
                      {"point", run.point},
                      {"values", values},
                      {"outcome", r.outcome},
                      {"completed", r.completed},
                      {"ticks", r.ticks},
                      {"wall_time_s", r.wall_time_s},
                      {"metrics", metrics}});
    }
    write_file(out / "runs.json",
               nlohmann::json{{"sweep", plan.spec.name}, {"runs", runs}}.dump(2) + "\n");
  }
  // stats.csv (long format) and stats.json.
  const auto groups = sweep_statistics(plan, results);
  {
    std::ostringstream os;
    os << "group,arm,controller,point";
    for (const auto& p : params) os << "," << csv_field(p.key);
    os << ",runs,completed,aborted,failed,metric,n,mean,std,min,p5,p25,median,p75,p95,max\n";
    for (const auto& g : groups) {
      for (std::size_t m = 0; m < fields.size(); ++m) {
        const Statistics& s = g.metrics[m];
        os << csv_field(g.group) << "," << csv_field(plan.arms[g.arm].name) << ","
           << plan.arms[g.arm].controller << "," << (g.point ? std::to_string(*g.point) : "");
        const std::vector<double> values = point_values(plan, g);
        for (std::size_t j = 0; j < params.size(); ++j) {
          os << "," << (g.point ? num(values[j]) : std::string());
        }
        os << "," << g.runs << "," << g.completed << "," << g.aborted << "," << g.failed << ","
           << fields[m].name << "," << s.n << "," << num(s.mean) << "," << num(s.std) << ","
           << num(s.min) << "," << num(s.p5) << "," << num(s.p25) << "," << num(s.median) << ","
           << num(s.p75) << "," << num(s.p95) << "," << num(s.max) << "\n";
      }
    }
    write_file(out / "stats.csv", os.str());

    nlohmann::json jg = nlohmann::json::array();
    for (const auto& g : groups) {
      nlohmann::json metrics = nlohmann::json::object();
      for (std::size_t m = 0; m < fields.size(); ++m)
        metrics[fields[m].name] = stats_json(g.metrics[m]);
      nlohmann::json e = {{"group", g.group},
                          {"arm", plan.arms[g.arm].name},
                          {"controller", plan.arms[g.arm].controller},
                          {"runs", g.runs},
                          {"completed", g.completed},
                          {"aborted", g.aborted},
                          {"failed", g.failed},
                          {"metrics", metrics}};
      if (g.point) {
        e["point"] = *g.point;
        const std::vector<double> values = point_values(plan, g);
        nlohmann::json jv = nlohmann::json::object();
        for (std::size_t j = 0; j < params.size(); ++j) jv[params[j].key] = values[j];
        e["values"] = jv;
      }
      jg.push_back(e);
    }
    write_file(out / "stats.json",
               nlohmann::json{{"sweep", plan.spec.name}, {"groups", jg}}.dump(2) + "\n");
  }
  // sweep.json: what was run.
  {
    nlohmann::json arms = nlohmann::json::array();
    for (const auto& a : plan.arms) {
      arms.push_back({{"name", a.name},
                      {"controller", a.controller},
                      {"config", a.config_path},
                      {"pinned", a.pin_overrides}});
    }
    nlohmann::json ps = nlohmann::json::array();
    for (const auto& p : params) {
      ps.push_back({{"key", p.key}, {"relative", p.relative}});
    }
    write_file(
        out / "sweep.json",
        nlohmann::json{
            {"sweep", plan.spec.name},
            {"source", plan.spec.source_file},
            {"mode", plan.spec.mode == SweepSpec::Mode::kGrid ? "grid" : "random"},
            {"overrides", plan.spec.overrides},
            {"controller_model", plan.spec.nominal_controller_model ? "nominal" : "follows_plant"},
            {"arms", arms},
            {"parameters", ps},
            {"points", plan.points.size()},
            {"runs_planned", plan.runs.size()},
            {"sample", plan.sample.empty() ? nlohmann::json(nullptr) : nlohmann::json(plan.sample)},
            {"runs_reported", results.size()}}
                .dump(2) +
            "\n");
  }
}

// ---- jobs and merge --------------------------------------------------------------------------

std::string shell_quote(const std::string& s) {
  if (!s.empty() && s.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                        "0123456789_-+=.,/:@%") == std::string::npos) {
    return s;
  }
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::vector<std::string> job_overrides(const SweepPlan& plan, std::size_t index) {
  std::vector<std::string> overrides = plan.runs.at(index).overrides;
  // Output only: no CSV, no bus, a sparse log. None of these reaches the dynamics or metrics.
  for (const char* o : {"output.csv=false", "telemetry.publish=false", "telemetry.rate_hz=1"}) {
    overrides.emplace_back(o);
  }
  return overrides;
}

std::string job_command(const SweepPlan& plan, std::size_t index, const std::string& program,
                        const std::string& jobs_dir, const std::optional<double>& duration_s) {
  const SweepArm& arm = plan.arms.at(plan.runs.at(index).arm);
  std::ostringstream os;
  os << shell_quote(program) << " --config " << shell_quote(arm.config_path);
  for (const auto& o : job_overrides(plan, index)) os << " --set " << shell_quote(o);
  if (duration_s) os << " --duration " << num(*duration_s);
  os << " --output " << shell_quote((fs::path(jobs_dir) / job_name(index)).string()) << " --quiet";
  return os.str();
}

SweepResult result_from_summary(const SweepPlan& plan, std::size_t index,
                                const std::string& summary_json, const std::string& source) {
  const SweepRun& run = plan.runs.at(index);
  const SweepArm& arm = plan.arms.at(run.arm);
  auto fail = [&](const std::string& why) -> Error {
    return Error(source + ": not job " + std::to_string(index) + " of sweep " + plan.spec.name +
                 ": " + why);
  };
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(summary_json);
  } catch (const nlohmann::json::exception& e) {
    throw fail(std::string("unreadable summary.json (") + e.what() + ")");
  }
  SweepResult r;
  try {
    r.index = index;
    if (j.at("seed").get<std::uint64_t>() != run.seed) {
      throw fail("seed " + std::to_string(j.at("seed").get<std::uint64_t>()) + ", expected " +
                 std::to_string(run.seed));
    }
    r.controller = j.at("controller").get<std::string>();
    if (r.controller != arm.controller) {
      throw fail("controller " + r.controller + ", expected " + arm.controller);
    }
    const YAML::Node config = YAML::Load(j.at("config").get<std::string>());
    for (std::size_t k = 0; k < run.values.size(); ++k) {
      const std::string& key = plan.spec.parameters[k].key;
      const auto v = detail::scalar_at(config, key);
      if (!v || *v != run.values[k]) {
        throw fail(key + " is " + (v ? num(*v) : std::string("absent")) + ", expected " +
                   num(run.values[k]));
      }
    }
    // The whole config, so that a job run from another plan (another noise level, an edited
    // arm config) is refused even where seed and swept values agree.
    const std::string expected =
        parse_config(arm.config_text, arm.config_path, job_overrides(plan, index)).effective_yaml;
    const std::string echoed = j.at("config").get<std::string>();
    if (echoed != expected) {
      std::istringstream a(echoed), b(expected);
      std::string la, lb;
      while (std::getline(a, la) && std::getline(b, lb) && la == lb) {
      }
      throw fail("its config differs from this plan's job (it has '" + la + "', the plan '" + lb +
                 "'): a job of another plan or another version of the sweep");
    }
    r.outcome = j.at("outcome").get<std::string>();
    if (r.outcome.find("stop requested") != std::string::npos) {
      throw fail("the run was interrupted (" + r.outcome + "): rerun it");
    }
    r.completed = r.outcome == "completed";
    r.ticks = j.at("ticks").get<std::int64_t>();
    r.wall_time_s = j.at("wall_time_s").get<double>();
    const auto& m = j.at("metrics");
    r.metrics.samples = m.at("samples").get<std::int64_t>();
    for (const MetricField& f : sweep_metric_fields()) {
      r.metrics.*(f.member) = m.at(f.name).is_null() ? std::numeric_limits<double>::quiet_NaN()
                                                     : m.at(f.name).get<double>();
    }
  } catch (const nlohmann::json::exception& e) {
    throw fail(std::string("missing or mistyped field (") + e.what() + ")");
  } catch (const YAML::Exception& e) {
    throw fail("the echoed config is not YAML (" + e.msg + ")");
  }
  return r;
}

JobSummaries collect_job_summaries(const SweepPlan& plan, const std::vector<std::string>& dirs,
                                   const std::vector<std::size_t>& jobs) {
  std::vector<std::size_t> wanted = jobs;
  if (wanted.empty()) {
    for (const SweepRun& run : plan.runs) wanted.push_back(run.index);
  }
  JobSummaries found;
  for (std::size_t index : wanted) {
    const std::string name = job_name(plan.runs.at(index).index);
    std::optional<fs::path> path;
    for (const std::string& d : dirs) {
      for (const fs::path& candidate :
           {fs::path(d) / name / "summary.json", fs::path(d) / "jobs" / name / "summary.json"}) {
        if (!path && fs::is_regular_file(candidate)) path = candidate;
      }
    }
    if (!path) {
      found.missing.push_back(index);
      continue;
    }
    std::ifstream in(*path);
    std::stringstream buf;
    buf << in.rdbuf();
    if (!in) throw Error("cannot read " + path->string());
    try {
      found.results.push_back(result_from_summary(plan, index, buf.str(), path->string()));
    } catch (const Error& e) {
      found.invalid.emplace_back(index, e.what());
    }
  }
  return found;
}

std::string describe_incomplete(const SweepPlan& plan, const JobSummaries& found,
                                const std::vector<std::string>& dirs) {
  std::ostringstream os;
  if (!found.missing.empty()) {
    os << found.missing.size() << " of " << plan.runs.size() << " jobs have no summary.json (";
    for (std::size_t i = 0; i < found.missing.size() && i < 5; ++i) {
      os << (i ? ", " : "") << job_name(found.missing[i]);
    }
    if (found.missing.size() > 5) os << ", ...";
    os << ") in";
    for (const auto& d : dirs) os << " " << d;
    os << "; a job that was killed or never ran leaves none";
  }
  if (!found.invalid.empty()) {
    if (!found.missing.empty()) os << "; and ";
    os << found.invalid.size() << " of " << plan.runs.size()
       << " summaries do not belong to this plan, first " << found.invalid.front().second;
  }
  return os.str();
}

std::vector<SweepResult> merge_job_summaries(const SweepPlan& plan,
                                             const std::vector<std::string>& dirs) {
  JobSummaries found = collect_job_summaries(plan, dirs);
  if (!found.complete()) throw Error(describe_incomplete(plan, found, dirs));
  return std::move(found.results);
}

}  // namespace duav
