// Sensor calibration of the rig (docs/rig.md, "Calibration"): ADC counts <-> volts <-> altitude
// and thrust, with the numbers of Table 5 as defaults.
#include <algorithm>
#include <cmath>

#include "duav/rig_calibration.hpp"

namespace duav {

RigCalibration::RigCalibration(AdcParams adc, LaserParams laser, LoadCellParams load_cell)
    : adc_(adc), laser_(laser), load_cell_(load_cell) {}

namespace {
double full_scale_codes(const AdcParams& adc) {
  return std::ldexp(1.0, adc.bits);
}
}  // namespace

double RigCalibration::adc_volts(std::uint16_t code) const {
  return (static_cast<double>(code) + 0.5) * adc_.reference_v / full_scale_codes(adc_);
}

std::uint16_t RigCalibration::adc_code(double adc_volts) const {
  const double codes = full_scale_codes(adc_);
  const double code = std::floor(adc_volts * codes / adc_.reference_v);
  return static_cast<std::uint16_t>(std::clamp(code, 0.0, codes - 1.0));
}

double RigCalibration::laser_volts(std::uint16_t code) const {
  return adc_volts(code) / laser_.adc.divider_ratio;
}

double RigCalibration::z_mm(std::uint16_t laser_code) const {
  const double distance_mm = laser_.mm_at_zero_v + laser_.mm_per_v * laser_volts(laser_code);
  const double sign = laser_.distance_grows_with_altitude ? 1.0 : -1.0;
  return sign * (distance_mm - laser_.ground_distance_mm);
}

double RigCalibration::laser_pin_volts(double z_mm) const {
  const double sign = laser_.distance_grows_with_altitude ? 1.0 : -1.0;
  const double distance_mm = laser_.ground_distance_mm + sign * z_mm;
  const double sensor_v =
      std::clamp((distance_mm - laser_.mm_at_zero_v) / laser_.mm_per_v, 0.0, laser_.output_max_v);
  return sensor_v * laser_.adc.divider_ratio;
}

std::uint16_t RigCalibration::laser_code(double z_mm) const {
  return adc_code(laser_pin_volts(z_mm));
}

double RigCalibration::load_kgf(std::uint16_t load_code) const {
  const double volts = adc_volts(load_code) / load_cell_.adc.divider_ratio;
  return (volts - load_cell_.zero_v) * load_cell_.kgf_per_v;
}

double RigCalibration::load_pin_volts(double load_kgf) const {
  const double sensor_v =
      std::clamp(load_cell_.zero_v + load_kgf / load_cell_.kgf_per_v, 0.0, load_cell_.output_max_v);
  return sensor_v * load_cell_.adc.divider_ratio;
}

std::uint16_t RigCalibration::load_code(double load_kgf) const {
  return adc_code(load_pin_volts(load_kgf));
}

double RigCalibration::z_resolution_mm() const {
  return adc_.reference_v / full_scale_codes(adc_) / laser_.adc.divider_ratio * laser_.mm_per_v;
}

}  // namespace duav
