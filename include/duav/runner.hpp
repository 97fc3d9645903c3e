#pragma once
// One run of duav_run: the run of a config (run_builder.hpp) with its output sinks
// (timeseries.csv, summary.json, run.lcmlog, the LCM bus) in its output folder, and the table
// printed after it. The CLI only parses and calls this.

#include <atomic>
#include <memory>
#include <optional>
#include <ostream>
#include <string>

#include "duav/config.hpp"
#include "duav/experiment.hpp"
#include "duav/process.hpp"
#include "duav/run_builder.hpp"

namespace duav {

/// The command line's settings of one run: the overrides of the run itself (--duration,
/// --realtime: RunOverrides), and where and how its outputs go.
struct RunSettings : RunOverrides {
  std::string output_dir;              ///< created if missing
  std::optional<std::string> lcm_url;  ///< --lcm-url; overrides telemetry.lcm_url
  bool quiet = false;
};

/// Whether a run publishes live on the LCM bus. telemetry.publish true or false decides; auto
/// (the default) publishes only when someone can watch the run: when it is paced to the wall
/// clock (`realtime_factor` > 0: --realtime or run.realtime_factor, or a real-time process such
/// as the rig) or when a bus is named (telemetry.lcm_url, which --lcm-url sets). An unpaced
/// simulation runs hundreds of times faster than real time: no one can follow it live and the bus
/// could carry only a few per cent of its messages, so by default it only writes run.lcmlog, which
/// has them all (docs/telemetry.md, "When a run publishes").
bool publishes_live(const TelemetryParams& telemetry, double realtime_factor,
                    bool realtime_process);

/// Runs the experiment against `process`, writing every output into settings.output_dir.
/// `log` receives warnings (e.g. an unreachable LCM bus). Throws duav::Error on failure.
ExperimentResult run_experiment(const ExperimentConfig& config, Process& process,
                                const RunSettings& settings, std::ostream& log,
                                const std::atomic<bool>* stop_requested = nullptr);

/// The output folder used when none is given: out/<name>.
std::string default_output_dir(const ExperimentConfig& config);

/// The short table printed at the end of a run.
void print_summary_table(std::ostream& out, const RunSummary& summary);
/// One line per warning about the run (saturation_warning of metrics.hpp), each after `prefix`.
/// print_summary_table ends with them; with --quiet the modes print them to stderr.
void print_run_warnings(std::ostream& out, const RunSummary& summary, const std::string& prefix);

}  // namespace duav
