#pragma once
// LCM telemetry: the experiment loop's events as duav LCM messages (lcmtypes/*.lcm), published on
// a bus and/or written to an LCM event log. Both sinks send exactly the same messages:
//   on_run_start -> run_info_t on <prefix>DUAV_RUN_INFO (once)
//   on_tick      -> state_t, command_t, gains_t on <prefix>DUAV_STATE, _COMMAND, _GAINS
//   on_phase     -> status_t on <prefix>DUAV_STATUS
//   on_run_end   -> summary_t on <prefix>DUAV_SUMMARY
// utime of every message is the experiment time in microseconds, round(t_s * 1e6), or the wall
// clock when RunInfo::utime_is_wall_clock (the rig). on_tick keeps the ticks whose index is a
// multiple of telemetry_decimation(params.rate_hz, RunInfo::sample_time_s), whichever ticks it is
// handed. Each sink encodes and sends on a thread of its own: on_tick only copies the record into
// a lock-free ring. See docs/telemetry.md, "How publishing is built".

#include <memory>
#include <ostream>
#include <string>

#include "duav/telemetry.hpp"
#include "duav/telemetry_params.hpp"

// The C handle of an LCM instance (lcm/lcm.h); a repeated identical typedef is legal C++.
typedef struct _lcm_t lcm_t;

namespace duav {

/// Channel names without the prefix.
inline constexpr const char* kChannelState = "DUAV_STATE";
inline constexpr const char* kChannelCommand = "DUAV_COMMAND";
inline constexpr const char* kChannelGains = "DUAV_GAINS";
inline constexpr const char* kChannelStatus = "DUAV_STATUS";
inline constexpr const char* kChannelRunInfo = "DUAV_RUN_INFO";
inline constexpr const char* kChannelSummary = "DUAV_SUMMARY";

/// The URL a publisher with these params connects to: params.lcm_url, else $LCM_DEFAULT_URL,
/// else LCM's own default (udpm://239.255.76.67:7667?ttl=0).
std::string resolve_lcm_url(const TelemetryParams& params);

/// Publishes every event on the bus (channels prefix + DUAV_STATE, ...). When the bus cannot be
/// reached it writes ONE warning to `warnings` saying how to fix it (the multicast route on lo:
/// `sudo ip route add 224.0.0.0/4 dev lo` / `?ttl=0`) and then silently drops messages; never
/// throws for that. `warnings` must outlive the sink: a bus that fails later in the run (e.g. the
/// route is removed) gets its one warning then. With params.publish == kNever the sink publishes
/// nothing; kAuto is the caller's to resolve (run_experiment asks publishes_live), here it
/// publishes.
std::unique_ptr<TelemetrySink> make_lcm_publisher(const TelemetryParams& params,
                                                  std::ostream& warnings);

/// Publishes on an LCM instance the caller owns and keeps alive longer than the sink (e.g. a
/// memq:// instance in a test, or one the application also subscribes on). Ignores
/// params.lcm_url and params.publish.
std::unique_ptr<TelemetrySink> make_lcm_publisher(lcm_t* lcm, const TelemetryParams& params);

/// Writes the same events to an LCM event log file (LCM's log format) whether or not a bus
/// exists. The event timestamp of each entry is the message's utime, so lcm-logplayer replays a
/// simulation at its simulated pace. Throws duav::Error if the file cannot be created.
std::unique_ptr<TelemetrySink> make_lcm_log_writer(const std::string& path,
                                                   const TelemetryParams& params);

}  // namespace duav
