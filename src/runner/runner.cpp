#include "duav/runner.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <numeric>

#include "duav/error.hpp"
#include "duav/lcm_controller_link.hpp"
#include "duav/lcm_sinks.hpp"
#include "duav/output.hpp"
#include "duav/output_folder.hpp"
#include "duav/pacer.hpp"
#include "duav/version.hpp"

namespace duav {

std::unique_ptr<Process> make_simulated_process(const ExperimentConfig& config) {
  auto plant = make_plant(config.plant, Disturbance(config.disturbance), config.integrator);
  return std::make_unique<SimulatedProcess>(
      std::move(plant), config.initial, config.run.sample_time_s, config.noise, config.run.seed);
}

ExperimentOptions make_experiment_options(const ExperimentConfig& config,
                                          const RunSettings& settings) {
  ExperimentOptions o;
  o.duration_s = settings.duration_s.value_or(config.run.duration_s);
  if (settings.duration_s) {
    // run.duration_s was checked when the config was parsed; --duration is checked here, against
    // the config's sample time, before any output exists.
    if (const auto problem = run_duration_problem(o.duration_s, config.run.sample_time_s)) {
      throw ConfigError("--duration", "", 0, *problem);
    }
  }
  o.realtime_factor = settings.realtime_factor.value_or(config.run.realtime_factor);
  if (config.plant.lag.placement == LagPlacement::kReference) {
    o.reference_prefilter_time_constant_s = config.plant.lag.time_constant_s;
  }
  o.safety = config.safety;
  o.landing = config.landing;
  // Hover thrust of the descent: the equilibrium of eq. (1), b tau_u + c = 0, on the command's
  // own tau_ESC0 (eq. 30).
  o.hover_pwm_us = config.actuator.tau_esc0_us + config.plant.hover_tau_u_us();
  o.b_mm_s2_per_us = config.plant.b_mm_s2_per_us;
  // Each sink keeps its own ticks by their index (the LCM sinks every
  // telemetry_decimation(rate_hz) ticks, the CSV every csv_decimation ticks); the loop hands on
  // only the ticks that at least one of them keeps.
  o.sink_decimation = telemetry_decimation(config.telemetry.rate_hz, config.run.sample_time_s);
  if (config.output.csv)
    o.sink_decimation = std::gcd(o.sink_decimation, config.output.csv_decimation);
  return o;
}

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
  const ExperimentOptions options = make_experiment_options(config, settings);
  ControllerParams controller_params = config.controller;
  if (controller_params.kind == ControllerParams::Kind::kExternal) {
    enable_external_controllers();
    // An external controller keeps the rig's clock; in simulation the run waits for it.
    using Timing = ExternalControllerParams::Timing;
    Timing& timing = controller_params.external.timing;
    if (timing == Timing::kAuto)
      timing = process.is_realtime() ? Timing::kDeadline : Timing::kLockstep;
  }
  auto controller = make_controller(controller_params);
  auto reference = make_reference(config.reference);
  Experiment experiment(process, *controller, *reference, CommandChain(config.actuator),
                        VelocityEstimator(config.estimator), options);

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
  for (auto& s : sinks) experiment.add_sink(s.get());

  RunInfo info;
  info.run_id = make_run_id(config);
  info.controller = to_string(config.controller.kind);
  info.config_text = config.effective_yaml;
  info.seed = config.run.seed;
  info.version = kVersion;
  info.sample_time_s = process.sample_time_s();
  info.utime_is_wall_clock = process.is_realtime();
  info.start_wall_time_us = wall_clock_us();
  return experiment.run(info, stop_requested);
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
