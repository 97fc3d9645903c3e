#include "duav/descent.hpp"

#include <algorithm>
#include <cmath>

namespace duav {

const char* to_string(DescentEnd end) {
  switch (end) {
    case DescentEnd::kFlying:
      return "flying";
    case DescentEnd::kLanded:
      return "landed";
    case DescentEnd::kTimeout:
      return "timeout";
  }
  return "?";
}

namespace {
std::int64_t ticks_of(double seconds, double dt) {
  // 1e-9: 0.2 s at 0.01 s is 20 ticks, not 20.000000000000004 rounded up to 21.
  return std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(seconds / dt - 1e-9)));
}
}  // namespace

Descent::Descent(const LandingParams& params, const DescentVehicle& vehicle)
    : p_(params),
      v_(vehicle),
      window_(ticks_of(params.velocity_window_s, vehicle.sample_time_s)),
      touchdown_ticks_(ticks_of(params.touchdown_time_s, vehicle.sample_time_s)),
      max_ticks_(ticks_of(params.max_duration_s, vehicle.sample_time_s)),
      history_(static_cast<std::size_t>(window_ + 1), 0.0) {}

void Descent::start(double zdot_mm_s) {
  primed_ = false;
  zdot0_ = std::isfinite(zdot_mm_s) ? zdot_mm_s : 0.0;
  ticks_ = 0;
  ground_run_ = 0;
  end_ = DescentEnd::kFlying;
}

DescentCommand Descent::update(double z_mm, bool trusted) {
  DescentCommand c;
  const double dt = v_.sample_time_s;
  trusted = trusted && std::isfinite(z_mm);
  double v = zdot0_;
  if (!primed_ && trusted) {
    // Until the window holds real samples, its past is the one the initial velocity implies.
    for (std::int64_t j = 0; j <= window_; ++j) {
      history_[static_cast<std::size_t>(j)] = z_mm - zdot0_ * static_cast<double>(window_ - j) * dt;
    }
    head_ = static_cast<std::size_t>(window_);  // the newest sample
    last_trusted_z_ = z_mm;
    primed_ = true;
  } else if (primed_) {
    if (trusted) last_trusted_z_ = z_mm;
    head_ = (head_ + 1) % history_.size();
    history_[head_] = last_trusted_z_;  // an untrusted tick holds the last trusted altitude
  }
  if (primed_) {
    const double oldest = history_[(head_ + 1) % history_.size()];
    v = (history_[head_] - oldest) / (static_cast<double>(window_) * dt);
  }
  c.zdot_mm_s = v;

  if (end_ != DescentEnd::kFlying) {
    c.pwm_us = v_.pwm_min_us;
    c.done = true;
    c.end = end_;
    return c;
  }
  ++ticks_;
  // Fresh readings at the ground count, one above it restarts the count; a tick without a
  // reading to believe (stale, implausible) is no evidence either way.
  if (trusted) ground_run_ = z_mm <= p_.touchdown_altitude_mm ? ground_run_ + 1 : 0;
  if (ground_run_ >= touchdown_ticks_) {
    end_ = DescentEnd::kLanded;
  } else if (ticks_ >= max_ticks_) {
    end_ = DescentEnd::kTimeout;
  }
  if (end_ != DescentEnd::kFlying) {
    c.pwm_us = v_.pwm_min_us;
    c.done = true;
    c.end = end_;
    return c;
  }

  const double hover = v_.hover_pwm_us;
  const double lo = std::max(v_.pwm_min_us, hover - p_.floor_below_hover_us);
  double hi = hover;
  if (v < -p_.sink_rate_mm_s) hi = hover + p_.brake_above_hover_us;
  hi = std::max(lo, std::min(v_.pwm_max_us, hi));
  const double u = hover + p_.velocity_gain_us_per_mm_s * (-p_.sink_rate_mm_s - v);
  c.pwm_us = trusted ? std::clamp(u, lo, hi) : lo;
  return c;
}

}  // namespace duav
