#pragma once
// The limits that end a run with the controlled descent (safety: of the config): altitude,
// tracking error, stale telemetry and the altitude sensor's plausibility (sensor_check.hpp).
// Read by config.hpp, enforced by the loop (experiment.hpp).

#include "duav/sensor_check.hpp"

namespace duav {

/// Limits that end the run (controlled descent) when violated. 0 disables a limit.
struct SafetyLimits {
  double max_altitude_mm = 0.0;
  double max_tracking_error_mm = 0.0;
  int max_stale_ticks = 0;  ///< consecutive ticks without fresh telemetry (rig)
  /// Plausibility of the altitude reading, judged for a process that reports its sensor's
  /// range (Process::sensor_range: the rig).
  SensorCheckParams sensor;
};

}  // namespace duav
