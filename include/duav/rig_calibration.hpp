#pragma once
// The rig's sensor calibration (one concept): raw ADC counts -> volts at the sensor -> altitude
// and thrust, both ways (Table 5), with the parameters of each analog channel. Plain maths, no
// I/O: the host (RigProcess), the emulator and duav_hil share it, and the config reader fills
// its parameters from the hardware: section.

#include <cstdint>

namespace duav {

/// One analog input: sensor output (0-10 V) through a resistive divider into the AVR's ADC.
struct AdcChannelParams {
  double divider_ratio = 0.5;  ///< V_adc / V_sensor; 0.5 maps the sensors' 0-10 V onto 0-5 V
};

/// Table 5: laser sensor, 200-1000 mm over 0-10 V.
struct LaserParams {
  AdcChannelParams adc;
  double mm_at_zero_v = 200.0;  ///< distance reading at 0 V (Table 5: range starts at 200 mm)
  double mm_per_v = 80.0;       ///< (1000 - 200) mm / 10 V, Table 5
  /// Laser distance when the vehicle rests on the ground, i.e. at z = 0 of eq. (30).
  double ground_distance_mm = 200.0;
  /// true: the laser looks up at the vehicle (distance grows with z); false: it looks down.
  bool distance_grows_with_altitude = true;
  double output_max_v = 10.0;  ///< the sensor's output saturates at 0 and at this voltage
};

/// Table 5: load cell, 20 kgf at 10 V.
struct LoadCellParams {
  AdcChannelParams adc;
  double kgf_per_v = 2.0;  ///< 20 kgf / 10 V
  double zero_v = 0.0;     ///< output with no load (tare)
  double output_max_v = 10.0;
};

/// The ADC: 10 bits on the ATmega2560, referenced to AVcc.
struct AdcParams {
  int bits = 10;
  double reference_v = 5.0;
};

/// Conversions between ADC counts and physical quantities, both ways (the emulator needs the
/// inverse to produce the counts a real sensor would).
class RigCalibration {
 public:
  RigCalibration(AdcParams adc, LaserParams laser, LoadCellParams load_cell);
  /// The ADC of the ATmega2560 truncates: code = floor(V_in * 2^bits / V_ref) (datasheet, ADC
  /// conversion result). The centre of a code's interval is therefore (code + 0.5) LSB.
  double adc_volts(std::uint16_t code) const;
  std::uint16_t adc_code(double adc_volts) const;
  double laser_volts(std::uint16_t code) const;  ///< at the sensor, before the divider
  double z_mm(std::uint16_t laser_code) const;
  /// Volts at the ADC pin for altitude z: the laser's output for that distance (Table 5,
  /// clipped to 0-output_max_v) through the divider. What the simulated rigs (duav_emulator,
  /// duav_hil) put on the ADC.
  double laser_pin_volts(double z_mm) const;
  /// The code a laser would produce at altitude z: adc_code(laser_pin_volts(z)).
  std::uint16_t laser_code(double z_mm) const;
  double load_kgf(std::uint16_t load_code) const;
  /// Volts at the ADC pin for a load (output clipped to 0-output_max_v), through the divider.
  double load_pin_volts(double load_kgf) const;
  std::uint16_t load_code(double load_kgf) const;
  /// Altitude change of one ADC code.
  double z_resolution_mm() const;
  const AdcParams& adc() const { return adc_; }

 private:
  AdcParams adc_;
  LaserParams laser_;
  LoadCellParams load_cell_;
};

}  // namespace duav
