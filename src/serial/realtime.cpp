// SCHED_FIFO with locked memory for the processes that keep real time on the rig's side
// (docs/rig.md, "Timing").
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "duav/error.hpp"
#include "duav/realtime.hpp"

namespace duav {

void enter_realtime(int priority) {
  sched_param sp{};
  sp.sched_priority = priority;
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0 || sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
    throw Error("cannot run at SCHED_FIFO priority " + std::to_string(priority) + ": " +
                std::strerror(errno));
  }
}

}  // namespace duav
