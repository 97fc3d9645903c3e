#pragma once
// What the experiment loop reports, and the interface of everything that consumes it: the CSV
// writer, summary.json, the LCM publisher and the LCM log file.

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
  double t_s = 0.0;
  ReferenceSample ref;
  Measurement meas;
  double zdot_estimate_mm_s = 0.0;
  double error_mm = 0.0;  ///< e = z_measured - z_d (what the controller sees)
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

class TelemetrySink {
 public:
  virtual ~TelemetrySink() = default;
  virtual void on_run_start(const RunInfo& info) = 0;
  virtual void on_tick(const TickRecord& tick) = 0;
  virtual void on_phase(RunPhase phase, const std::string& message, double t_s) = 0;
  virtual void on_run_end(const RunSummary& summary) = 0;
};

}  // namespace duav
