#pragma once
// Fixed-rate pacing with absolute deadlines (clock_nanosleep on CLOCK_MONOTONIC with
// TIMER_ABSTIME), so that a late tick does not shift every later one.

#include <cstdint>

namespace duav {

class Pacer {
 public:
  /// period_s of wall time per tick; starts counting at the first call to start().
  explicit Pacer(double period_s);
  void start();
  /// Sleeps until the deadline of tick `tick` (start + tick * period). Returns how late the
  /// caller already was, in seconds (0 when the deadline was still ahead).
  double wait_for_tick(std::int64_t tick);
  /// Monotonic time since start(), in seconds.
  double elapsed_s() const;
  std::int64_t missed_deadlines() const { return missed_; }

 private:
  std::int64_t period_ns_;
  std::int64_t start_ns_ = 0;
  std::int64_t missed_ = 0;
};

/// CLOCK_MONOTONIC in nanoseconds.
std::int64_t monotonic_ns();
/// Waits for the CLOCK_MONOTONIC deadline: sleeps (clock_nanosleep, TIMER_ABSTIME) until
/// deadline - spin_ns, then polls the clock up to the deadline, which absorbs a late timer
/// wake-up of up to spin_ns at the price of that much busy CPU (hardware.spin_wait_us,
/// docs/rig.md "Timing"). Returns the clock read that ended the wait, >= the deadline.
std::int64_t wait_until_ns(std::int64_t deadline_ns, std::int64_t spin_ns = 0);
/// CLOCK_REALTIME in microseconds since the Unix epoch.
std::int64_t wall_clock_us();

}  // namespace duav
