#include "duav/runner.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>

#include "duav/error.hpp"
#include "duav/lcm_controller_link.hpp"
#include "duav/lcm_sinks.hpp"
#include "duav/output.hpp"
#include "duav/output_folder.hpp"
#include "duav/pacer.hpp"

namespace duav {

bool publishes_live(const TelemetryParams& telemetry, double realtime_factor,
                    bool realtime_process) {
  switch (telemetry.publish) {
    case TelemetryParams::Publish::kAlways:
      return true;
    case TelemetryParams::Publish::kNever:
      return false;
    case TelemetryParams::Publish::kAuto:
      break;
  }
  return realtime_factor > 0.0 || realtime_process || !telemetry.lcm_url.empty();
}

std::string default_output_dir(const ExperimentConfig& config) {
  return "out/" + config.run.name;
}

namespace {

std::string make_run_id(const ExperimentConfig& config) {
  const std::int64_t us = wall_clock_us();
  const std::time_t secs = static_cast<std::time_t>(us / 1000000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", &tm);
  return config.run.name + "-" + stamp + "-s" + std::to_string(config.run.seed);
}

}  // namespace

ExperimentResult run_experiment(const ExperimentConfig& config, Process& process,
                                const RunSettings& settings, std::ostream& log,
                                const std::atomic<bool>* stop_requested) {
  namespace fs = std::filesystem;
  // Everything that can be refused is checked before the folder is touched.
  // An external controller talks over LCM, which the core leaves to duav::telemetry.
  if (config.controller.kind == ControllerParams::Kind::kExternal) enable_external_controllers();
  const ExperimentOptions options = make_experiment_options(config, settings);
  ConfiguredRun run(config, process, options);

  TelemetryParams telemetry = config.telemetry;
  if (settings.lcm_url) telemetry.lcm_url = *settings.lcm_url;

  // The folder is this run's until it returns: a second run into it is refused, and what an
  // earlier run left is gone (or, for a flight, moved aside) before the first file is created.
  const OutputFolder folder = OutputFolder::claim(settings.output_dir);
  if (!folder.moved_to().empty() && !settings.quiet) {
    log << "duav: the earlier run's record in " << settings.output_dir << " was moved to "
        << folder.moved_to() << "\n";
  }
  const fs::path dir(settings.output_dir);
  std::vector<std::unique_ptr<TelemetrySink>> sinks;
  try {
    if (config.output.csv) {
      sinks.push_back(std::make_unique<CsvSink>((dir / "timeseries.csv").string(),
                                                config.output.csv_decimation));
    }
    sinks.push_back(make_lcm_log_writer((dir / "run.lcmlog").string(), telemetry));
  } catch (const Error& e) {
    // An output that cannot be created is an output-path error, and leaves nothing behind.
    sinks.clear();
    std::error_code ec;
    for (const auto& f : run_output_files()) fs::remove(dir / f, ec);
    throw ConfigError(settings.output_dir, "", 0, e.what());
  }
  if (publishes_live(telemetry, options.realtime_factor, process.is_realtime())) {
    sinks.push_back(make_lcm_publisher(telemetry, log));
  }
  // summary.json last, so that it exists only when every other output has been closed. A run
  // that fails still writes it, with "error: ..." as its outcome (Experiment::run).
  sinks.push_back(std::make_unique<SummaryJsonSink>((dir / "summary.json").string()));
  for (auto& s : sinks) run.add_sink(s.get());

  return run.run(run.info(make_run_id(config)), stop_requested);
}

void print_summary_table(std::ostream& out, const RunSummary& s) {
  const MetricValues& m = s.overall;
  const auto flags = out.flags();
  out << std::fixed;
  out << "run " << s.run_id << " (" << s.controller << "): " << s.outcome << "\n";
  out << std::left << std::setw(22) << "  RMSE [mm]" << std::setprecision(4) << m.rmse_mm << "\n"
      << std::setw(22) << "  MAE [mm]" << m.mae_mm << "\n"
      << std::setw(22) << "  max |e| [mm]" << m.max_abs_error_mm << "\n"
      << std::setw(22) << "  IAE [mm s]" << m.iae_mm_s << "\n"
      << std::setw(22) << "  chattering [us]" << m.chattering_us << "\n"
      << std::setw(22) << "  saturated [s]" << m.time_saturated_s << "\n"
      << std::setw(22) << "  simulated [s]" << m.duration_s << "\n"
      << std::setw(22) << "  wall time [s]" << s.wall_time_s << "\n";
  out.flags(flags);
  print_run_warnings(out, s, "  warning: ");
}

void print_run_warnings(std::ostream& out, const RunSummary& s, const std::string& prefix) {
  if (const std::string w = saturation_warning(s.overall); !w.empty()) out << prefix << w << "\n";
}

}  // namespace duav
