#include "duav/sensor_check.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace duav {

SensorCheck::SensorCheck(const SensorCheckParams& params, const SensorRange& range,
                         double ground_mm, double sample_time_s)
    : p_(params),
      range_(range),
      ground_mm_(ground_mm),
      dt_(sample_time_s),
      // 1e-9: 1 s at 0.01 s is 100 ticks, not 101.
      frozen_ticks_(std::max<std::int64_t>(
          1, static_cast<std::int64_t>(std::ceil(params.frozen_time_s / sample_time_s - 1e-9)))) {}

SensorFault SensorCheck::update(double z_mm, bool fresh, double pwm_us) {
  if (fault_ != SensorFault::kNone) return fault_;
  ++ticks_since_fresh_;
  if (!fresh) {
    // No new reading: nothing to judge; the command still counts for the frozen stretch.
    if (stretch_ > 0) {
      cmd_min_ = std::min(cmd_min_, pwm_us);
      cmd_max_ = std::max(cmd_max_, pwm_us);
    }
    return fault_;
  }
  std::ostringstream os;
  if (!std::isfinite(z_mm) || z_mm < range_.min_mm || z_mm > range_.max_mm) {
    os << "implausible altitude reading: " << z_mm << " mm lies outside the sensor's range ["
       << range_.min_mm << ", " << range_.max_mm << "] mm";
    fault_ = SensorFault::kOutOfRange;
  } else if (have_last_ && std::fabs(z_mm - last_z_) >
                               p_.max_speed_mm_s * dt_ * static_cast<double>(ticks_since_fresh_) +
                                   p_.noise_band_mm) {
    os << "implausible altitude reading: a jump from " << last_z_ << " to " << z_mm << " mm in "
       << ticks_since_fresh_ << " tick(s), faster than safety.sensor.max_speed_mm_s "
       << p_.max_speed_mm_s;
    fault_ = SensorFault::kJump;
  } else {
    if (!have_last_ || z_mm <= ground_mm_ || std::fabs(z_mm - anchor_z_) > p_.noise_band_mm) {
      // A new stretch: the reading moved (or rests on the ground, where it should not move).
      anchor_z_ = z_mm;
      stretch_ = 0;
      cmd_min_ = cmd_max_ = pwm_us;
    } else {
      ++stretch_;
      cmd_min_ = std::min(cmd_min_, pwm_us);
      cmd_max_ = std::max(cmd_max_, pwm_us);
      if (stretch_ >= frozen_ticks_ && cmd_max_ - cmd_min_ >= p_.frozen_command_span_us) {
        os << "implausible altitude reading: frozen within " << p_.noise_band_mm << " mm of "
           << anchor_z_ << " mm for " << stretch_ << " readings while the command moved "
           << cmd_max_ - cmd_min_ << " us";
        fault_ = SensorFault::kFrozen;
      }
    }
  }
  have_last_ = true;
  last_z_ = z_mm;
  ticks_since_fresh_ = 0;
  if (fault_ != SensorFault::kNone) reason_ = os.str();
  return fault_;
}

}  // namespace duav
