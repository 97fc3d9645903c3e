#include "duav/pacer.hpp"

#include <cerrno>
#include <cmath>
#include <ctime>

namespace duav {

namespace {
constexpr std::int64_t kNsPerS = 1'000'000'000;

std::int64_t clock_ns(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}
}  // namespace

std::int64_t monotonic_ns() {
  return clock_ns(CLOCK_MONOTONIC);
}
std::int64_t wall_clock_us() {
  return clock_ns(CLOCK_REALTIME) / 1000;
}

std::int64_t wait_until_ns(std::int64_t deadline_ns, std::int64_t spin_ns) {
  const std::int64_t wake_ns = deadline_ns - spin_ns;
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(wake_ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(wake_ns % kNsPerS);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
  std::int64_t now = monotonic_ns();
  while (now < deadline_ns) now = monotonic_ns();
  return now;
}

Pacer::Pacer(double period_s) : period_ns_(std::llround(period_s * 1e9)) {}

void Pacer::start() {
  start_ns_ = monotonic_ns();
  missed_ = 0;
}

double Pacer::wait_for_tick(std::int64_t tick) {
  const std::int64_t deadline = start_ns_ + tick * period_ns_;
  const std::int64_t now = monotonic_ns();
  if (now >= deadline) {
    if (now - deadline > period_ns_ / 2) ++missed_;
    return static_cast<double>(now - deadline) * 1e-9;
  }
  wait_until_ns(deadline);
  return 0.0;
}

double Pacer::elapsed_s() const {
  return static_cast<double>(monotonic_ns() - start_ns_) * 1e-9;
}

}  // namespace duav
