// The harness's own models (firmware/hil/): the pulse meter that reads OC1A, and the chip's ADC
// against the host's calibration. (The sensors' pin voltages, the load cell's thrust and the ESC
// are the emulator's, tested in test_serial.cpp and test_serial_emulator.cpp.)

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

TEST(SensorModel, TheChipsCodesAreTheOnesTheHostCalibrationExpects) {
  // The harness puts RigCalibration's pin voltages on the simulated chip, whose ADC model
  // (SimulatedBoard::adc_code, from the datasheet) is written separately from the host's
  // (RigCalibration::adc_code): they must agree on the code for every altitude and load, or HIL
  // flights would carry a calibration error the rig does not have.
  const duav::RigCalibration calibration(duav::AdcParams{}, duav::LaserParams{},
                                         duav::LoadCellParams{});
  for (double z = -50.0; z <= 900.0; z += 0.0937) {
    ASSERT_EQ(duav::hil::SimulatedBoard::adc_code(calibration.laser_pin_volts(z)),
              calibration.laser_code(z))
        << "z = " << z;
  }
  for (double kgf = -1.0; kgf <= 25.0; kgf += 0.00731) {
    ASSERT_EQ(duav::hil::SimulatedBoard::adc_code(calibration.load_pin_volts(kgf)),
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
