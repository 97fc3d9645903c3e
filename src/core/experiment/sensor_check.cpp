#include "duav/sensor_check.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace duav {

SensorCheck::SensorCheck(const SensorCheckParams& params, const SensorRange& range,
                         double ground_mm, double sample_time_s, double hover_pwm_us,
                         double b_mm_s2_per_us)
    : p_(params),
      range_(range),
      ground_mm_(ground_mm),
      dt_(sample_time_s),
      hover_pwm_us_(hover_pwm_us),
      b_(b_mm_s2_per_us) {}

SensorFault SensorCheck::update(double z_mm, bool fresh, double pwm_us, double now_s) {
  if (fault_ != SensorFault::kNone) return fault_;
  ++ticks_since_fresh_;
  if (!fresh) {
    // No new reading: nothing to judge; the stretch goes on, and so does the thrust.
    if (have_last_ && stretch_ >= 0) {
      ++stretch_;
      cmd_sum_ += pwm_us;
    }
    return fault_;
  }
  std::ostringstream os;
  if (!std::isfinite(z_mm) || z_mm < range_.min_mm || z_mm > range_.max_mm) {
    os << "implausible altitude reading: " << z_mm << " mm lies outside the sensor's range ["
       << range_.min_mm << ", " << range_.max_mm << "] mm";
    fault_ = SensorFault::kOutOfRange;
  } else if (have_last_ &&
             std::fabs(z_mm - last_z_) >
                 p_.max_speed_mm_s * std::max(dt_ * static_cast<double>(ticks_since_fresh_),
                                              now_s - last_fresh_s_) +
                     p_.noise_band_mm) {
    os << "implausible altitude reading: a jump from " << last_z_ << " to " << z_mm << " mm in "
       << ticks_since_fresh_ << " tick(s), faster than safety.sensor.max_speed_mm_s "
       << p_.max_speed_mm_s;
    fault_ = SensorFault::kJump;
  } else if (!have_last_ || z_mm <= ground_mm_ || std::fabs(z_mm - anchor_z_) > p_.noise_band_mm) {
    // A new stretch: the reading moved (or rests on the ground, where it should not move).
    anchor_z_ = z_mm;
    stretch_ = 0;
    cmd_sum_ = 0.0;
  } else if (stretch_ > 0) {
    // The commands of the stretch so far have acted for stretch_ ticks; this tick's has not.
    const double t = static_cast<double>(stretch_) * dt_;
    const double mean_us = cmd_sum_ / static_cast<double>(stretch_);
    const double a = std::fabs(b_ * (mean_us - hover_pwm_us_)) - p_.unmodelled_accel_mm_s2;
    if (a * t * t / 8.0 > 2.0 * p_.noise_band_mm) {
      os << "implausible altitude reading: frozen within " << p_.noise_band_mm << " mm of "
         << anchor_z_ << " mm for " << stretch_ << " ticks, while the mean command " << mean_us
         << " us drives eq. (1) at " << a + p_.unmodelled_accel_mm_s2 << " mm/s^2";
      fault_ = SensorFault::kFrozen;
    }
  }
  if (fault_ == SensorFault::kNone) {
    ++stretch_;
    cmd_sum_ += pwm_us;
  }
  have_last_ = true;
  last_z_ = z_mm;
  last_fresh_s_ = now_s;
  ticks_since_fresh_ = 0;
  if (fault_ != SensorFault::kNone) reason_ = os.str();
  return fault_;
}

}  // namespace duav
