#pragma once
// The phase of a run (idle, armed, running, landing, failsafe, done), as status_t carries it,
// and its name. Plain values shared by the loop, the telemetry records and the rig.

#include <cstdint>

namespace duav {

/// Run phase, as in status_t.
enum class RunPhase : std::uint8_t { kIdle, kArmed, kRunning, kLanding, kFailsafe, kDone };
const char* to_string(RunPhase phase);

}  // namespace duav
