// The controlled descent (include/duav/descent.hpp) in virtual time: the law against values
// computed by hand, exact tick counts for the touchdown and the timeout, and a closed loop on
// eq. (1) that lands without a climb and within the sink-rate limit.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "duav/descent.hpp"

namespace duav {
namespace {

constexpr double kDt = 0.01;
constexpr double kHover = 1597.94;

DescentVehicle vehicle() {
  return DescentVehicle{kHover, 1000.0, 2000.0, kDt};
}

TEST(Descent, TicksOfTheKeys) {
  const Descent d(LandingParams{}, vehicle());
  EXPECT_EQ(d.touchdown_ticks(), 50);  // 0.5 s at 0.01 s
  EXPECT_EQ(d.max_ticks(), 6000);      // 60 s
}

TEST(Descent, OnTheGroundItLandsAfterExactlyTheTouchdownTime) {
  Descent d(LandingParams{}, vehicle());
  d.start(0.0);
  for (int k = 1; k <= 49; ++k) {
    const DescentCommand c = d.update(0.4, true);
    ASSERT_FALSE(c.done) << k;
    // v = 0: u = hover + 20 (-30 - 0) = hover - 600, held at the floor hover - 300.
    EXPECT_DOUBLE_EQ(c.pwm_us, kHover - 300.0) << k;
  }
  const DescentCommand c = d.update(0.4, true);  // the 50th tick on the ground
  EXPECT_TRUE(c.done);
  EXPECT_EQ(c.end, DescentEnd::kLanded);
  EXPECT_DOUBLE_EQ(c.pwm_us, 1000.0);
  EXPECT_EQ(d.ticks(), 50);
  // Done stays done.
  EXPECT_TRUE(d.update(0.4, true).done);
  EXPECT_EQ(d.ticks(), 50);
}

TEST(Descent, TheTouchdownCountsTrustedReadingsOnly) {
  LandingParams p;
  p.touchdown_time_s = 0.05;  // 5 readings
  Descent d(p, vehicle());
  d.start(0.0);
  for (int k = 0; k < 4; ++k) EXPECT_FALSE(d.update(0.0, true).done);
  EXPECT_FALSE(d.update(0.0, false).done);  // stale: no evidence, neither counted nor reset
  EXPECT_TRUE(d.update(0.0, true).done);    // the 5th trusted reading on the ground
  EXPECT_EQ(d.ticks(), 6);
  // A trusted reading above the touchdown altitude restarts the count.
  Descent e(p, vehicle());
  e.start(0.0);
  for (int k = 0; k < 4; ++k) EXPECT_FALSE(e.update(0.0, true).done);
  EXPECT_FALSE(e.update(6.0, true).done);
  for (int k = 0; k < 4; ++k) EXPECT_FALSE(e.update(0.0, true).done);
  EXPECT_TRUE(e.update(0.0, true).done);
  EXPECT_EQ(e.ticks(), 10);
}

TEST(Descent, WithoutATouchdownItEndsAtTheTimeout) {
  LandingParams p;
  p.max_duration_s = 1.0;  // 100 ticks
  Descent d(p, vehicle());
  d.start(0.0);
  for (int k = 1; k < 100; ++k) {
    const DescentCommand c = d.update(250.0, true);  // a reading that never moves
    ASSERT_FALSE(c.done) << k;
    EXPECT_DOUBLE_EQ(c.pwm_us, kHover - 300.0);  // v = 0: the floor
  }
  const DescentCommand c = d.update(250.0, true);
  EXPECT_TRUE(c.done);
  EXPECT_EQ(c.end, DescentEnd::kTimeout);
  EXPECT_DOUBLE_EQ(c.pwm_us, 1000.0);
}

TEST(Descent, TheLawByHand) {
  // velocity_window_s 0.2 = 20 ticks; the initial velocity fills the window's history.
  Descent d(LandingParams{}, vehicle());
  d.start(-10.0);
  DescentCommand c = d.update(100.0, true);
  // v = -10: u = hover + 20 (-30 + 10) = hover - 400 -> the floor.
  EXPECT_DOUBLE_EQ(c.zdot_mm_s, -10.0);
  EXPECT_DOUBLE_EQ(c.pwm_us, kHover - 300.0);
  // Sinking at 25 mm/s for 20 ticks: the window then holds only that, v = -25:
  // u = hover + 20 (-30 + 25) = hover - 100.
  double z = 100.0;
  for (int k = 0; k < 20; ++k) c = d.update(z -= 0.25, true);
  EXPECT_NEAR(c.zdot_mm_s, -25.0, 1e-9);
  EXPECT_NEAR(c.pwm_us, kHover - 100.0, 1e-7);
  // Sinking at 34 mm/s (faster than the limit): u = hover + 20 x 4 = hover + 80, allowed up to
  // the brake's hover + 100.
  for (int k = 0; k < 20; ++k) c = d.update(z -= 0.34, true);
  EXPECT_NEAR(c.zdot_mm_s, -34.0, 1e-9);
  EXPECT_NEAR(c.pwm_us, kHover + 80.0, 1e-7);
  // At 50 mm/s: hover + 400, held at hover + 100.
  for (int k = 0; k < 20; ++k) c = d.update(z -= 0.5, true);
  EXPECT_NEAR(c.pwm_us, kHover + 100.0, 1e-9);
  // An untrusted reading: the floor, whatever the velocity said.
  c = d.update(z, false);
  EXPECT_DOUBLE_EQ(c.pwm_us, kHover - 300.0);
}

TEST(Descent, NeverAboveHoverThrustWhileClimbing) {
  // A vehicle still climbing when the descent starts (a failsafe at full thrust): at every
  // upward velocity, and at every sink slower than the limit, the thrust stays below hover.
  for (double v0 : {0.0, 5.0, 50.0, 300.0, -29.9}) {
    Descent d(LandingParams{}, vehicle());
    d.start(v0);
    double z = 300.0;
    for (int k = 0; k < 40; ++k) {
      const DescentCommand c = d.update(z, true);
      EXPECT_LE(c.pwm_us, kHover) << v0;
      EXPECT_GE(c.pwm_us, kHover - 300.0) << v0;
      z += v0 * kDt;
    }
  }
}

TEST(Descent, ClosedLoopOnEquationOneLandsWithoutAClimb) {
  // z'' = b (u - hover) (eq. 1 with c folded into the hover thrust), the ground at z = 0, the
  // reading quantised to the ADC's 0.78 mm and 100 Hz; from 80 mm, climbing at 40 mm/s, as after
  // a failsafe at full thrust.
  constexpr double b = 0.024674;
  constexpr double lsb = 0.78125;
  Descent d(LandingParams{}, vehicle());
  d.start(40.0);
  double z = 80.0, v = 40.0, z_top = z, fastest_sink = 0.0;
  DescentCommand c;
  int k = 0;
  for (; k < 6000; ++k) {
    const double reading = (std::floor(z / lsb) + 0.5) * lsb;
    c = d.update(reading, true);
    if (c.done) break;
    const double a = b * (c.pwm_us - kHover);
    // Exact for the held command over one tick.
    z += v * kDt + 0.5 * a * kDt * kDt;
    v += a * kDt;
    if (z <= 0.0) {
      z = 0.0;
      v = 0.0;
    }
    z_top = std::max(z_top, z);
    fastest_sink = std::min(fastest_sink, v);
  }
  ASSERT_TRUE(c.done);
  EXPECT_EQ(c.end, DescentEnd::kLanded);
  EXPECT_DOUBLE_EQ(z, 0.0);
  // The climb stops as fast as the floor decelerates it: v^2 / (2 b 300) = 1600 / 14.8 =
  // 108 mm at most; the thrust below hover from the first tick keeps it within that.
  EXPECT_LE(z_top - 80.0, 40.0 * 40.0 / (2.0 * b * 300.0) + 1e-6);
  // The sink never much exceeds the limit (the brake acts above it).
  EXPECT_GE(fastest_sink, -30.0 * 1.25);
  RecordProperty("descent_ticks", k);
  RecordProperty("climb_mm", std::to_string(z_top - 80.0));
}

}  // namespace
}  // namespace duav
