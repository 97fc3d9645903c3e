#pragma once
// One run built from a validated config: the simulated process, the loop's options, the
// controller, the reference, the command chain and the velocity estimator, wired into an
// Experiment in one place. duav_run (runner.hpp, which adds the output files and the bus), the
// sweeps (sweep.hpp, which keep only the summary), the identification and tuning modes and the
// tests all build their runs here, so a sweep point and `duav_run --config` of the same config
// are the same run by construction.
//
// Layer: above the experiment loop and the config, below the runner and the analysis modes.

#include <atomic>
#include <memory>
#include <optional>
#include <string>

#include "duav/config.hpp"
#include "duav/experiment.hpp"
#include "duav/process.hpp"

namespace duav {

/// What the command line may change of a config's run. Each is checked against the config by
/// make_experiment_options.
struct RunOverrides {
  std::optional<double> duration_s;       ///< truncates the run (--duration)
  std::optional<double> realtime_factor;  ///< --realtime; overrides run.realtime_factor
};

/// The simulated plant of the config, sampled at run.sample_time_s.
std::unique_ptr<Process> make_simulated_process(const ExperimentConfig& config);

/// Options of the experiment loop from the config and the overrides. A --duration the config's
/// sample time cannot count is a ConfigError naming --duration. sink_decimation is the coarsest
/// that still hands every sink of the config its ticks (the LCM log's telemetry.rate_hz and the
/// CSV's output.csv_decimation); a caller with sinks of its own sets it again.
ExperimentOptions make_experiment_options(const ExperimentConfig& config,
                                          const RunOverrides& overrides);

/// The config's controller as `process` flies it: an external controller with timing auto keeps
/// the rig's clock (deadline) on a real-time process and waits for the reply (lockstep) in
/// simulation.
ControllerParams controller_params_for(const ExperimentConfig& config, const Process& process);

/// One run of a config against a process, built once. Add the sinks, then run.
class ConfiguredRun {
 public:
  /// The config's controller (controller_params_for) and reference.
  ConfiguredRun(const ExperimentConfig& config, Process& process, ExperimentOptions options);
  /// A controller and reference of the caller's (the identification and tuning modes fly a relay
  /// or a fixed step), with the config's command chain and estimator. Both must outlive the run.
  ConfiguredRun(const ExperimentConfig& config, Process& process, Controller& controller,
                const Reference& reference, ExperimentOptions options);
  ConfiguredRun(const ConfiguredRun&) = delete;
  ConfiguredRun& operator=(const ConfiguredRun&) = delete;

  void add_sink(TelemetrySink* sink) { experiment_.add_sink(sink); }

  /// The run's description for its sinks: `run_id`, the config's controller, effective YAML and
  /// seed, this build's version, and the process's sample time and clock.
  RunInfo info(std::string run_id) const;

  ExperimentResult run(const RunInfo& info, const std::atomic<bool>* stop_requested = nullptr) {
    return experiment_.run(info, stop_requested);
  }

 private:
  const ExperimentConfig& config_;
  const Process& process_;
  std::unique_ptr<Controller> own_controller_;  ///< empty when the caller brings one
  std::unique_ptr<Reference> own_reference_;
  Experiment experiment_;
};

}  // namespace duav
