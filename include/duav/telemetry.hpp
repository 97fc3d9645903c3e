#pragma once
// What the experiment loop reports, and the interface of everything that consumes it: the CSV
// writer, summary.json, the LCM publisher and the LCM log file.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "duav/command_chain.hpp"
#include "duav/controller.hpp"
#include "duav/metrics.hpp"
#include "duav/process.hpp"
#include "duav/reference.hpp"

namespace duav {

/// Run phase, as in status_t.
enum class RunPhase : std::uint8_t { kIdle, kArmed, kRunning, kLanding, kFailsafe, kDone };
const char* to_string(RunPhase phase);

/// Everything known about one control tick.
struct TickRecord {
  std::int64_t tick = 0;
  double t_s = 0.0;               ///< experiment time (simulated time, or rig time since start)
  std::int64_t wall_time_us = 0;  ///< wall clock (microseconds since the Unix epoch)
  ReferenceSample ref;            ///< the reference as defined (e.g. eq. 31)
  ReferenceSample tracked;        ///< what the controller tracks: ref after the optional prefilter
  Measurement meas;
  double zdot_estimate_mm_s = 0.0;
  /// Tracking error as the metrics judge it: z - z_d with the true z where known (simulation),
  /// else the measured z (rig); z_d as defined, not prefiltered.
  double error_mm = 0.0;
  double control_error_mm = 0.0;  ///< what the controller sees: measured z - tracked z_d
  CommandOutput command;
  ControllerTelemetry gains;
  RunPhase phase = RunPhase::kRunning;
};

struct RunInfo {
  std::string run_id;
  std::string controller;
  std::string config_text;  ///< the effective configuration, as YAML
  std::uint64_t seed = 0;
  std::string version;
  double sample_time_s = 0.0;
  /// utime of every message: false = experiment time (simulation), true = wall clock (rig).
  bool utime_is_wall_clock = false;
  std::int64_t start_wall_time_us = 0;
};

/// telemetry: section of the config.
struct TelemetryParams {
  double rate_hz = 0.0;        ///< publish (and log) rate; 0 = every control tick
  std::string channel_prefix;  ///< prepended to every channel: "" gives DUAV_STATE, ...
  std::string lcm_url;         ///< empty: $LCM_DEFAULT_URL, else LCM's default
  /// telemetry.publish: when a run publishes live on the LCM bus (run.lcmlog is always written).
  enum class Publish {
    kAuto,    ///< "auto": only when someone can watch it (see publishes_live in runner.hpp)
    kAlways,  ///< "true": every run, an unpaced one too (it drops what the bus cannot take)
    kNever,   ///< "false": the log file only
  };
  Publish publish = Publish::kAuto;
};

/// Every how many control ticks telemetry.rate_hz publishes (and logs): tick k is sent when
/// k % decimation == 0. The rate is rounded to a whole divisor of the control rate (300 Hz at
/// 1 ms sends every 3rd tick, 333 Hz); 0 (or no known sample time) sends every tick.
inline int telemetry_decimation(double rate_hz, double sample_time_s) {
  if (!(rate_hz > 0.0) || !(sample_time_s > 0.0)) return 1;
  return std::max(1, static_cast<int>(std::lround(1.0 / (rate_hz * sample_time_s))));
}

/// Final result of a run, as in summary.json and summary_t.
struct RunSummary {
  std::string run_id;
  std::string controller;
  MetricValues overall;
  std::vector<SegmentMetrics> segments;
  Counters counters;
  RunPhase final_phase = RunPhase::kDone;
  std::string outcome;  ///< "completed", or what stopped the run
  double wall_time_s = 0.0;
  std::int64_t ticks = 0;
};

/// A consumer of the loop's events. The loop may hand on_tick every tick or only some
/// (ExperimentOptions::sink_decimation); a sink that keeps fewer decides by TickRecord::tick, so
/// that its rows are the same whichever ticks it is shown.
class TelemetrySink {
 public:
  virtual ~TelemetrySink() = default;
  virtual void on_run_start(const RunInfo& info) = 0;
  virtual void on_tick(const TickRecord& tick) = 0;
  virtual void on_phase(RunPhase phase, const std::string& message, double t_s) = 0;
  virtual void on_run_end(const RunSummary& summary) = 0;
};

}  // namespace duav
