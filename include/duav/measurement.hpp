#pragma once
// One sample of the vehicle as a process reports it each tick (process.hpp): the measured
// altitude, the true state where known (simulation), the applied PWM and the sample's status.
// Plain values, shared by the process, the velocity estimate and the telemetry records.

#include <cstdint>
#include <limits>

namespace duav {

enum class SampleStatus : std::uint8_t {
  kOk,
  kStale,     ///< rig: no new telemetry this tick; the last value is repeated
  kFailsafe,  ///< rig: the device reports failsafe (watchdog or disarm)
};

struct Measurement {
  double t_s = 0.0;
  double z_mm = 0.0;  ///< measured altitude: sensor model, noise and calibration applied
  double z_true_mm = std::numeric_limits<double>::quiet_NaN();       ///< NaN where unknown (rig)
  double zdot_true_mm_s = std::numeric_limits<double>::quiet_NaN();  ///< NaN where unknown (rig)
  double applied_pwm_us = 0.0;  ///< PWM the actuator is applying now
  SampleStatus status = SampleStatus::kOk;
};

}  // namespace duav
