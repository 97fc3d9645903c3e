// Names of the run phases (include/duav/run_phase.hpp), as status_t and summary.json print them.

#include "duav/run_phase.hpp"

namespace duav {

const char* to_string(RunPhase phase) {
  switch (phase) {
    case RunPhase::kIdle:
      return "idle";
    case RunPhase::kArmed:
      return "armed";
    case RunPhase::kRunning:
      return "running";
    case RunPhase::kLanding:
      return "landing";
    case RunPhase::kFailsafe:
      return "failsafe";
    case RunPhase::kDone:
      return "done";
  }
  return "?";
}

}  // namespace duav
