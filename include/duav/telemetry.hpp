#pragma once
// What the experiment loop reports, and the interface of everything that consumes it: the CSV
// writer, summary.json, the LCM publisher and the LCM log file.

#include <cstdint>
#include <string>
#include <vector>

#include "duav/command_chain.hpp"
#include "duav/controller_telemetry.hpp"
#include "duav/counters.hpp"
#include "duav/measurement.hpp"
#include "duav/metrics.hpp"
#include "duav/reference.hpp"
#include "duav/run_phase.hpp"

namespace duav {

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

/// A change of run phase, as in status_t.
struct PhaseEvent {
  RunPhase phase = RunPhase::kRunning;
  std::string message;  ///< why the phase changed
  double t_s = 0.0;     ///< experiment time of the change
  /// The controller's counters at the change (Controller::counters(): an external controller's
  /// missed ticks, late and rejected replies; empty for a built-in one).
  Counters controller_counters;
};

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
  virtual void on_phase(const PhaseEvent& event) = 0;
  virtual void on_run_end(const RunSummary& summary) = 0;
};

}  // namespace duav
