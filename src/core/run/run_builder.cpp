// One run built from a validated config (include/duav/run_builder.hpp).

#include "duav/run_builder.hpp"

#include <numeric>
#include <utility>

#include "duav/error.hpp"
#include "duav/pacer.hpp"
#include "duav/plant.hpp"
#include "duav/version.hpp"

namespace duav {

std::unique_ptr<Process> make_simulated_process(const ExperimentConfig& config) {
  auto plant = make_plant(config.plant, Disturbance(config.disturbance), config.integrator);
  return std::make_unique<SimulatedProcess>(
      std::move(plant), config.initial, config.run.sample_time_s, config.noise, config.run.seed);
}

ExperimentOptions make_experiment_options(const ExperimentConfig& config,
                                          const RunOverrides& overrides) {
  ExperimentOptions o;
  o.duration_s = overrides.duration_s.value_or(config.run.duration_s);
  if (overrides.duration_s) {
    // run.duration_s was checked when the config was parsed; --duration is checked here, against
    // the config's sample time, before any output exists.
    if (const auto problem = run_duration_problem(o.duration_s, config.run.sample_time_s)) {
      throw ConfigError("--duration", "", 0, *problem);
    }
  }
  o.realtime_factor = overrides.realtime_factor.value_or(config.run.realtime_factor);
  if (config.plant.lag.placement == LagPlacement::kReference) {
    o.reference_prefilter_time_constant_s = config.plant.lag.time_constant_s;
  }
  o.safety = config.safety;
  o.landing = config.landing;
  // Hover thrust of the descent: the equilibrium of eq. (1), b tau_u + c = 0, on the command's
  // own tau_ESC0 (eq. 30).
  o.hover_pwm_us = hover_pwm_us(config);
  o.b_mm_s2_per_us = config.plant.b_mm_s2_per_us;
  // Each sink keeps its own ticks by their index (the LCM sinks every
  // telemetry_decimation(rate_hz) ticks, the CSV every csv_decimation ticks); the loop hands on
  // only the ticks that at least one of them keeps.
  o.sink_decimation = telemetry_decimation(config.telemetry.rate_hz, config.run.sample_time_s);
  if (config.output.csv)
    o.sink_decimation = std::gcd(o.sink_decimation, config.output.csv_decimation);
  return o;
}

ControllerParams controller_params_for(const ExperimentConfig& config, const Process& process) {
  ControllerParams params = config.controller;
  if (params.kind == ControllerParams::Kind::kExternal) {
    using Timing = ExternalControllerParams::Timing;
    Timing& timing = params.external.timing;
    if (timing == Timing::kAuto)
      timing = process.is_realtime() ? Timing::kDeadline : Timing::kLockstep;
  }
  return params;
}

ConfiguredRun::ConfiguredRun(const ExperimentConfig& config, Process& process,
                             ExperimentOptions options)
    : config_(config),
      process_(process),
      own_controller_(make_controller(controller_params_for(config, process))),
      own_reference_(make_reference(config.reference)),
      experiment_(process, *own_controller_, *own_reference_, CommandChain(config.actuator),
                  VelocityEstimator(config.estimator), std::move(options)) {}

ConfiguredRun::ConfiguredRun(const ExperimentConfig& config, Process& process,
                             Controller& controller, const Reference& reference,
                             ExperimentOptions options)
    : config_(config),
      process_(process),
      experiment_(process, controller, reference, CommandChain(config.actuator),
                  VelocityEstimator(config.estimator), std::move(options)) {}

RunInfo ConfiguredRun::info(std::string run_id) const {
  RunInfo info;
  info.run_id = std::move(run_id);
  info.controller = to_string(config_.controller.kind);
  info.config_text = config_.effective_yaml;
  info.seed = config_.run.seed;
  info.version = kVersion;
  info.sample_time_s = process_.sample_time_s();
  info.utime_is_wall_clock = process_.is_realtime();
  info.start_wall_time_us = wall_clock_us();
  return info;
}

}  // namespace duav
