#pragma once
// The telemetry: section of the config: the rate, channel prefix and bus of the LCM sinks
// (lcm_sinks.hpp), when a run publishes live, and the decimation the rate gives.

#include <algorithm>
#include <cmath>
#include <string>

namespace duav {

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

}  // namespace duav
