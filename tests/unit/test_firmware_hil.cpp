// The harness's own models (firmware/hil/): the pulse meter that reads OC1A, and the sensors
// between the plant and the ADC pins. Expected values are Table 5 of the paper and eq. (1),
// worked out by hand.

#include <gtest/gtest.h>

#ifndef DUAV_NO_FIRMWARE_BUILD

#include "board.hpp"
#include "duav/rig.hpp"
#include "hil_rig.hpp"

namespace {

using duav::hil::PulseMeter;

TEST(PulseMeter, MeasuresWidthAndPeriodFromEdges) {
  PulseMeter meter(16.0);  // 16 MHz: 16 cycles per us
  EXPECT_FALSE(meter.last_pulse_us());
  meter.edge(1000, true);
  meter.edge(1000 + 16 * 1500, false);
  ASSERT_TRUE(meter.last_pulse_us());
  EXPECT_DOUBLE_EQ(*meter.last_pulse_us(), 1500.0);
  EXPECT_FALSE(meter.last_period_us());
  EXPECT_EQ(meter.pulses(), 1);
  meter.edge(1000 + 16 * 2500, true);
  meter.edge(1000 + 16 * 2500 + 16 * 1000 + 1, false);
  EXPECT_DOUBLE_EQ(*meter.last_pulse_us(), 1000.0 + 1.0 / 16.0);
  EXPECT_DOUBLE_EQ(*meter.last_period_us(), 2500.0);
  EXPECT_EQ(*meter.last_fall_cycle(), 1000u + 16u * 3500u + 1u);
  EXPECT_EQ(meter.pulses(), 2);
}

TEST(PulseMeter, IgnoresRepeatedLevelsAndALeadingLow) {
  PulseMeter meter(16.0);
  meter.edge(10, false);  // the pin starts low: not the end of a pulse
  EXPECT_EQ(meter.pulses(), 0);
  meter.edge(100, true);
  meter.edge(200, true);  // simavr may report the same level again
  meter.edge(100 + 16 * 1200, false);
  meter.edge(100 + 16 * 1300, false);
  EXPECT_EQ(meter.pulses(), 1);
  EXPECT_DOUBLE_EQ(*meter.last_pulse_us(), 1200.0);
}

TEST(SensorModel, LaserPinVoltageFollowsTable5ThroughTheDivider) {
  duav::LaserParams laser;  // 200 mm at 0 V, 80 mm/V, on the ground at 200 mm, 1:2 divider
  EXPECT_DOUBLE_EQ(duav::hil::laser_pin_volts(laser, 0.0), 0.0);
  // z = 400 mm: distance 600 mm -> (600 - 200) / 80 = 5 V at the sensor, 2.5 V at the pin.
  EXPECT_DOUBLE_EQ(duav::hil::laser_pin_volts(laser, 400.0), 2.5);
  EXPECT_DOUBLE_EQ(duav::hil::laser_pin_volts(laser, 800.0), 5.0);
  // Out of range the sensor saturates at 0 and 10 V.
  EXPECT_DOUBLE_EQ(duav::hil::laser_pin_volts(laser, -50.0), 0.0);
  EXPECT_DOUBLE_EQ(duav::hil::laser_pin_volts(laser, 900.0), 5.0);
  // Mounted looking down from above: distance shrinks as z grows. z = 200 mm: 800 mm ->
  // (800 - 200) / 80 = 7.5 V at the sensor, 3.75 V at the pin.
  laser.distance_grows_with_altitude = false;
  laser.ground_distance_mm = 1000.0;
  EXPECT_DOUBLE_EQ(duav::hil::laser_pin_volts(laser, 200.0), 3.75);
}

TEST(SensorModel, LoadCellAndThrustOfEquation1) {
  duav::LoadCellParams cell;  // 2 kgf/V, no offset, 1:2 divider
  EXPECT_DOUBLE_EQ(duav::hil::load_pin_volts(cell, 2.0), 0.5);
  EXPECT_DOUBLE_EQ(duav::hil::load_pin_volts(cell, 20.0), 5.0);
  EXPECT_DOUBLE_EQ(duav::hil::load_pin_volts(cell, 30.0), 5.0);  // saturated at 10 V
  duav::PlantParams plant;
  // Hover: b tau_u + c = 0 at tau_u = -c/b, so the thrust carries the weight, m = 2.39 kgf.
  EXPECT_NEAR(duav::hil::thrust_kgf(plant, plant.tau_esc0_us + plant.hover_tau_u_us()), 2.39,
              1e-12);
  // At tau_ESC0 = 1580 us: m (1 + c / g) = 2.39 (1 - 0.442705 / 9806.65).
  EXPECT_NEAR(duav::hil::thrust_kgf(plant, 1580.0), 2.39 * (1.0 - 0.442705 / 9806.65), 1e-12);
}

TEST(SensorModel, TheChipsCodesAreTheOnesTheHostCalibrationExpects) {
  // The harness's sensor physics (pin voltage) and the host's RigCalibration (code <-> z) are
  // written separately; through the chip's ADC they must give the same code for every altitude
  // and load, or HIL flights would carry a calibration error the rig does not have.
  duav::AdcParams adc;
  duav::LaserParams laser;
  duav::LoadCellParams cell;
  const duav::RigCalibration calibration(adc, laser, cell);
  for (double z = -50.0; z <= 900.0; z += 0.0937) {
    ASSERT_EQ(duav::hil::SimulatedBoard::adc_code(duav::hil::laser_pin_volts(laser, z)),
              calibration.laser_code(z))
        << "z = " << z;
  }
  for (double kgf = -1.0; kgf <= 25.0; kgf += 0.00731) {
    ASSERT_EQ(duav::hil::SimulatedBoard::adc_code(duav::hil::load_pin_volts(cell, kgf)),
              calibration.load_code(kgf))
        << kgf << " kgf";
  }
  // The chip's transfer function itself: floor(V * 1024 / 5 V), saturating at 1023.
  EXPECT_EQ(duav::hil::SimulatedBoard::adc_code(2.5), 512);
  EXPECT_EQ(duav::hil::SimulatedBoard::adc_code(2.5 - 1e-9), 511);
  EXPECT_EQ(duav::hil::SimulatedBoard::adc_code(5.0), 1023);
  EXPECT_EQ(duav::hil::SimulatedBoard::adc_code(-0.1), 0);
}

}  // namespace

#else

TEST(FirmwareHarness, NotBuilt) {
  GTEST_SKIP() << "configured with -DDUAV_BUILD_FIRMWARE=OFF: no simavr harness";
}

#endif
