// Compare mode (--compare CONFIG...): runs several controllers on one scenario and writes a
// table like the paper's Table 4 (every metric, one column per run) as Markdown and CSV, then
// the figures of Figs. 9-16 through the plotting tool (scripts/duav_plot.py).
//
// Layout of the output folder (default out/compare):
//   <name>/summary.json, timeseries.csv, run.lcmlog   one folder per config (run.name)
//   comparison.md, comparison.csv                      the table
//   figures/*.png                                      the figures (when the plotter is found)

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/output.hpp"
#include "duav/output_folder.hpp"
#include "duav/runner.hpp"
#include "mode.hpp"

// Set by apps/compare.cmake: where the plotting tool and its Python live in this source tree.
#ifndef DUAV_PLOT_SCRIPT
#define DUAV_PLOT_SCRIPT ""
#endif
#ifndef DUAV_PLOT_PYTHON
#define DUAV_PLOT_PYTHON "python3"
#endif

namespace po = boost::program_options;
namespace fs = std::filesystem;

namespace duav::cli {
namespace {

void add_options(po::options_description& opts) {
  // clang-format off
  opts.add_options()
    ("compare", po::value<std::vector<std::string>>()->multitoken()->value_name("FILE"),
        "run every config FILE on the same scenario (--set, --seed and --duration apply to "
        "all of them)")
    ("no-plots", "write the runs and the table only, no figures")
    ("pdf", "write every figure as PDF as well as PNG");
  // clang-format on
}

struct CompareRun {
  std::string config_path;
  std::string label;  ///< column header: PID, SMC, F-SMFC, or the run name when kinds repeat
  std::string dir;
  ExperimentConfig config;
  ExperimentResult result;
};

const char* display_name(ControllerParams::Kind kind) {
  switch (kind) {
    case ControllerParams::Kind::kPid:
      return "PID";
    case ControllerParams::Kind::kSmc:
      return "SMC";
    case ControllerParams::Kind::kFsmfc:
      return "F-SMFC";
    case ControllerParams::Kind::kExternal:
      return "external";
  }
  return "?";
}

// ---- same scenario? ----------------------------------------------------------------------

/// Structural equality of two YAML trees: maps compare key by key regardless of order, scalars
/// compare as numbers when both parse as one ("0.001" equals "1.0e-3").
bool same_yaml(const YAML::Node& a, const YAML::Node& b) {
  if (!a.IsDefined() || !b.IsDefined()) return a.IsDefined() == b.IsDefined();
  if (a.Type() != b.Type()) return false;
  switch (a.Type()) {
    case YAML::NodeType::Scalar: {
      const std::string sa = a.Scalar(), sb = b.Scalar();
      if (sa == sb) return true;
      char* end_a = nullptr;
      char* end_b = nullptr;
      const double da = std::strtod(sa.c_str(), &end_a);
      const double db = std::strtod(sb.c_str(), &end_b);
      return !sa.empty() && !sb.empty() && *end_a == '\0' && *end_b == '\0' && da == db;
    }
    case YAML::NodeType::Sequence:
      if (a.size() != b.size()) return false;
      for (std::size_t i = 0; i < a.size(); ++i) {
        if (!same_yaml(a[i], b[i])) return false;
      }
      return true;
    case YAML::NodeType::Map: {
      if (a.size() != b.size()) return false;
      for (const auto& kv : a) {
        const std::string key = kv.first.as<std::string>();
        if (!b[key] || !same_yaml(kv.second, b[key])) return false;
      }
      return true;
    }
    default:
      return true;  // both null
  }
}

/// The parts of the config that make up "the same scenario, seed and disturbance". Controller,
/// output and telemetry may differ; so may run.name and the integrator (a numerical method, not
/// part of the experiment: each config picks the one that suits its controller).
std::vector<std::string> scenario_differences(const std::vector<CompareRun>& runs) {
  static const char* const kSections[] = {"plant",     "disturbance", "noise",
                                          "reference", "actuator",    "estimator"};
  static const char* const kRunKeys[] = {"duration_s", "sample_time_s", "seed"};
  std::vector<std::string> differences;
  const YAML::Node first = YAML::Load(runs.front().config.effective_yaml);
  for (std::size_t i = 1; i < runs.size(); ++i) {
    const YAML::Node other = YAML::Load(runs[i].config.effective_yaml);
    for (const char* key : kRunKeys) {
      if (!same_yaml(first["run"][key], other["run"][key])) {
        differences.push_back("run." + std::string(key) + " (" + runs[i].config_path + ")");
      }
    }
    for (const char* section : kSections) {
      if (!same_yaml(first[section], other[section])) {
        differences.push_back(std::string(section) + " (" + runs[i].config_path + ")");
      }
    }
  }
  return differences;
}

// ---- the table -----------------------------------------------------------------------------

struct MetricRow {
  const char* key;  ///< as in summary.json "metrics"
  const char* title;
  const char* unit;
  double MetricValues::*member;
};

const MetricRow kMetricRows[] = {
    {"rmse_mm", "RMSE (Table 4)", "mm", &MetricValues::rmse_mm},
    {"mae_mm", "MAE", "mm", &MetricValues::mae_mm},
    {"max_abs_error_mm", "max abs error", "mm", &MetricValues::max_abs_error_mm},
    {"iae_mm_s", "IAE", "mm s", &MetricValues::iae_mm_s},
    {"itae_mm_s2", "ITAE", "mm s^2", &MetricValues::itae_mm_s2},
    {"control_effort_us2_s", "control effort (sum tau_u^2 dt)", "us^2 s",
     &MetricValues::control_effort_us2_s},
    {"mean_abs_tau_u_us", "mean abs tau_u", "us", &MetricValues::mean_abs_tau_u_us},
    {"chattering_us", "chattering (total variation of tau_u)", "us", &MetricValues::chattering_us},
    {"time_saturated_s", "time saturated", "s", &MetricValues::time_saturated_s},
};

/// Round-trip text of a double, so that the CSV holds exactly summary.json's numbers.
std::string exact(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

/// Six significant digits without an exponent: readable in a Markdown table whatever the scale
/// (an RMSE of 12.7205 mm next to a control effort of 12345678 us^2 s).
std::string readable(double v) {
  if (!std::isfinite(v)) return exact(v);
  if (v == 0.0) return "0";
  const int magnitude = static_cast<int>(std::floor(std::log10(std::fabs(v))));
  const int decimals = std::max(0, 5 - magnitude);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  out.flush();
  if (!out) throw Error("cannot write " + path.string());
}

std::string table_csv(const std::vector<CompareRun>& runs) {
  std::ostringstream os;
  os << "metric,unit";
  for (const auto& r : runs) os << ',' << csv_field(r.label);
  os << "\nconfig,";
  for (const auto& r : runs) os << ',' << csv_field(r.config_path);
  os << "\nrun_name,";
  for (const auto& r : runs) os << ',' << csv_field(r.config.run.name);
  os << "\ncontroller,";
  for (const auto& r : runs) os << ',' << to_string(r.config.controller.kind);
  os << "\noutcome,";
  for (const auto& r : runs) os << ',' << csv_field(r.result.summary.outcome);
  os << "\nsamples,";
  for (const auto& r : runs) os << ',' << r.result.summary.overall.samples;
  for (const MetricRow& row : kMetricRows) {
    os << '\n' << row.key << ',' << csv_field(row.unit);
    for (const auto& r : runs) os << ',' << exact(r.result.summary.overall.*row.member);
  }
  os << '\n';
  return os.str();
}

std::string table_markdown(const std::vector<CompareRun>& runs,
                           const std::vector<std::string>& differences, double duration_s) {
  std::ostringstream os;
  const ExperimentConfig& c0 = runs.front().config;
  os << "# Controller comparison\n\n"
     << "Same scenario for every run: sample time " << c0.run.sample_time_s * 1e3
     << " ms, duration " << duration_s << " s, seed " << c0.run.seed
     << ". Metrics over the whole run, e = z - z_d with the true z and z_d as defined "
        "(eq. 4); RMSE is the figure of Table 4. comparison.csv holds the same numbers to full "
        "precision.\n\n";
  if (!differences.empty()) {
    os << "**Not the same scenario**: the configs differ in";
    for (const auto& d : differences) os << ' ' << d << ';';
    os << "\n\n";
  }
  os << "| metric | unit |";
  for (const auto& r : runs) os << ' ' << r.label << " |";
  os << "\n| --- | --- |";
  for (std::size_t i = 0; i < runs.size(); ++i) os << " ---: |";
  os << '\n';
  for (const MetricRow& row : kMetricRows) {
    os << "| " << row.title << " | " << row.unit << " |";
    for (const auto& r : runs) os << ' ' << readable(r.result.summary.overall.*row.member) << " |";
    os << '\n';
  }
  os << "| outcome | |";
  for (const auto& r : runs) os << ' ' << r.result.summary.outcome << " |";
  os << "\n\nRuns: ";
  for (std::size_t i = 0; i < runs.size(); ++i) {
    os << (i ? ", " : "") << runs[i].label << " `" << runs[i].config_path << "` in `"
       << fs::path(runs[i].dir).filename().string() << "/`";
  }
  os << ".\n";
  return os.str();
}

// ---- figures -------------------------------------------------------------------------------

std::string env_or(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::string(v) : fallback;
}

/// The figures through scripts/duav_plot.py ($DUAV_PLOT, else the source tree's), with the
/// project's Python ($DUAV_PYTHON, else the .venv's). Returns kExitOk, or kExitFailure when the
/// plotter ran and failed. A missing plotter is a warning: the runs and the table stand.
int write_figures(const std::vector<CompareRun>& runs, const fs::path& out_dir, bool pdf,
                  bool quiet) {
  const std::string script = env_or("DUAV_PLOT", DUAV_PLOT_SCRIPT);
  std::string python = env_or("DUAV_PYTHON", DUAV_PLOT_PYTHON);
  if (python.find('/') != std::string::npos && !fs::exists(python)) python = "python3";
  if (script.empty() || !fs::exists(script)) {
    std::cerr
        << "duav_run: warning: plotting tool not found (set DUAV_PLOT to scripts/duav_plot.py);"
           " no figures written\n";
    return kExitOk;
  }
  std::vector<std::string> argv = {python, script, "--output", (out_dir / "figures").string()};
  for (const auto& r : runs) {
    argv.push_back("--label");
    argv.push_back(r.label);
  }
  if (pdf) argv.push_back("--pdf");
  if (quiet) argv.push_back("--quiet");
  for (const auto& r : runs) argv.push_back(r.dir);
  const int rc = run_program(argv);
  if (rc != 0) {
    std::cerr << "duav_run: the plotting tool " << script << " failed"
              << (rc < 0 ? " to start" : " with exit code " + std::to_string(rc)) << "\n";
    return kExitFailure;
  }
  return kExitOk;
}

// ---- the mode ------------------------------------------------------------------------------

int run(const CommonOptions& common, const po::variables_map& vm) {
  const auto paths = vm["compare"].as<std::vector<std::string>>();
  if (paths.empty()) {
    std::cerr << "duav_run: --compare needs at least one CONFIG\n";
    return kExitBadInput;
  }
  if (!common.config.empty()) {
    std::cerr << "duav_run: give the configs to --compare, not --config\n";
    return kExitBadInput;
  }
  RunSettings base;
  base.quiet = true;  // the table is the report; one summary per run would bury it
  if (const int rc = run_settings_from(vm, base); rc != kExitOk) return rc;
  const std::vector<std::string> overrides = overrides_from(common, vm);

  // Every config is loaded and checked before the first run, so that a typo in the third
  // config costs nothing and leaves no output behind.
  std::vector<CompareRun> runs;
  for (const auto& path : paths) {
    CompareRun r;
    r.config_path = path;
    r.config = load_config(path, overrides);
    runs.push_back(std::move(r));
  }
  std::set<ControllerParams::Kind> kinds;
  for (const auto& r : runs) kinds.insert(r.config.controller.kind);
  const bool kinds_unique = kinds.size() == runs.size();
  const fs::path out_dir =
      common.output.empty() ? fs::path("out/compare") : fs::path(common.output);
  std::set<std::string> used;
  for (auto& r : runs) {
    r.label = kinds_unique ? display_name(r.config.controller.kind) : r.config.run.name;
    std::string dir_name = r.config.run.name;
    for (int n = 2; used.count(dir_name); ++n)
      dir_name = r.config.run.name + "_" + std::to_string(n);
    used.insert(dir_name);
    if (!kinds_unique && dir_name != r.config.run.name) r.label = dir_name;
    r.dir = (out_dir / dir_name).string();
  }
  const std::vector<std::string> differences = scenario_differences(runs);
  for (const auto& d : differences) {
    std::cerr << "duav_run: warning: not the same scenario: " << d << " differs from "
              << runs.front().config_path << "\n";
  }

  // The comparison folder is this command's while it runs: its runs' folders, the table and the
  // figures all come from one comparison (each run also claims its own folder).
  const OutputFolder folder = OutputFolder::claim(out_dir.string());
  install_signal_handlers();
  bool any_aborted = false;
  for (auto& r : runs) {
    if (stop_flag().load()) {
      std::cerr << "duav_run: stop requested; the comparison is incomplete\n";
      return kExitFailure;
    }
    RunSettings settings = base;
    settings.output_dir = r.dir;
    auto process = make_simulated_process(r.config);
    r.result = run_experiment(r.config, *process, settings, std::cerr, &stop_flag());
    if (r.result.aborted) {
      any_aborted = true;
      std::cerr << "duav_run: " << r.label << " aborted: " << r.result.summary.outcome << "\n";
    }
    if (!common.quiet) {
      std::cout << "  " << r.label << ": RMSE " << readable(r.result.summary.overall.rmse_mm)
                << " mm (" << r.result.summary.outcome << ", " << r.result.summary.wall_time_s
                << " s)\n";
    }
  }

  write_file(out_dir / "comparison.csv", table_csv(runs));
  const std::string markdown = table_markdown(
      runs, differences, base.duration_s.value_or(runs.front().config.run.duration_s));
  write_file(out_dir / "comparison.md", markdown);
  if (!common.quiet) std::cout << "\n" << markdown;

  int rc = any_aborted ? kExitFailure : kExitOk;
  if (!vm.count("no-plots")) {
    if (write_figures(runs, out_dir, vm.count("pdf") > 0, common.quiet) != kExitOk) {
      rc = kExitFailure;
    }
  }
  if (!common.quiet) std::cout << "  outputs in " << out_dir.string() << "\n";
  return rc;
}

}  // namespace

const Mode kCompareMode{
    "compare",
    "compare",
    "several controllers on one scenario: Table 4 and Figs. 9-16",
    "--compare FILE... [--no-plots] [--pdf] [options]",
    "Runs every config FILE (typically one per controller) on the same scenario, seed and "
    "disturbance, and writes into --output (default out/compare): one folder per config "
    "(<run.name>/summary.json, timeseries.csv, run.lcmlog), comparison.md and comparison.csv "
    "(every metric, one column per run, like the paper's Table 4) and figures/*.png (Figs. "
    "9-16, by scripts/duav_plot.py). Configs that differ in more than controller, output, "
    "telemetry, run.name and integrator get a warning: they are not the same scenario.",
    "--compare configs/sim_{pid,smc,fsmfc}.yaml\n"
    "the paper's comparison (the shell expands the braces); table and figures in out/compare\n"
    "--compare configs/sim_{smc,fsmfc}.yaml -s noise.std_mm=1 -o out/noisy\n"
    "SMC against F-SMFC with 1 mm of measurement noise\n",
    "Compare options",
    add_options,
    run,
    {&kSimulationMode, nullptr}};

}  // namespace duav::cli
