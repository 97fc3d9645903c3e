#pragma once
// Real-time set-up of a thread (one concept; src/serial/realtime.cpp): SCHED_FIFO and locked
// memory for the rig's control loop, duav_emulator and duav_hil.

namespace duav {

/// Runs the calling thread at SCHED_FIFO `priority` (1-99) with all memory locked: page faults
/// and preemption by ordinary processes are what make a real-time tick late. Throws Error with
/// the reason when the machine does not permit it (CAP_SYS_NICE and CAP_IPC_LOCK, or rtprio and
/// memlock limits).
void enter_realtime(int priority);

}  // namespace duav
