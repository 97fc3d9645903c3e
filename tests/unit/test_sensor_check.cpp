// Plausibility of the altitude reading (include/duav/sensor_check.hpp) in virtual time: each
// check fires at the tick computed by hand, and not before; the rig's laser range by hand.

#include <gtest/gtest.h>

#include "duav/sensor_check.hpp"

namespace duav {
namespace {

constexpr double kDt = 0.01;
const SensorRange kRange{-0.390625, 799.21875};  // the rig's laser, RigProcess::sensor_range

/// Ticks until the first fault (or -1 within `n` ticks) for readings z(k) and commands u(k).
template <class Z, class U>
int first_fault(SensorCheck& c, int n, Z z, U u, SensorFault* fault = nullptr) {
  for (int k = 0; k < n; ++k) {
    const SensorFault f = c.update(z(k), true, u(k));
    if (f != SensorFault::kNone) {
      if (fault) *fault = f;
      return k;
    }
  }
  return -1;
}

TEST(SensorCheck, FrozenReadingWhileTheCommandMovesFiresAfterExactlyTheFrozenTime) {
  // frozen_time_s 1 s = 100 readings after the stretch's first; the command ramps 3 us a tick,
  // so its span passes 200 us at tick 67, before the stretch is long enough.
  SensorCheck c(SensorCheckParams{}, kRange, 5.0, kDt);
  EXPECT_EQ(c.frozen_ticks(), 100);
  SensorFault f{};
  EXPECT_EQ(first_fault(
                c, 1000, [](int) { return 50.0; }, [](int k) { return 1600.0 + 3 * k; }, &f),
            100);
  EXPECT_EQ(f, SensorFault::kFrozen);
  EXPECT_NE(c.reason().find("frozen"), std::string::npos) << c.reason();
}

TEST(SensorCheck, FrozenWaitsForTheCommandToMove) {
  // The command holds for 150 ticks, then steps by 250 us: the fault comes with the step.
  SensorCheck c(SensorCheckParams{}, kRange, 5.0, kDt);
  EXPECT_EQ(first_fault(
                c, 1000, [](int) { return 50.0; }, [](int k) { return k < 150 ? 1600.0 : 1850.0; }),
            150);
  // A command spanning less than 200 us never makes a still reading a fault (a hover).
  SensorCheck hover(SensorCheckParams{}, kRange, 5.0, kDt);
  EXPECT_EQ(
      first_fault(
          hover, 1000, [](int) { return 50.0; }, [](int k) { return 1600.0 + (k % 2) * 199.0; }),
      -1);
}

TEST(SensorCheck, AReadingThatMovesOrRestsOnTheGroundIsNotFrozen) {
  const auto swing = [](int k) { return 1300.0 + (k % 50) * 10.0; };  // 490 us of span
  // Moving by more than the 2-mm band every 50 ticks restarts the stretch.
  SensorCheck moving(SensorCheckParams{}, kRange, 5.0, kDt);
  EXPECT_EQ(first_fault(
                moving, 1000, [](int k) { return 50.0 + 2.1 * (k / 50); }, swing),
            -1);
  // On the ground (at or below 5 mm) a still reading is what is expected.
  SensorCheck ground(SensorCheckParams{}, kRange, 5.0, kDt);
  EXPECT_EQ(first_fault(
                ground, 1000, [](int) { return 0.390625; }, swing),
            -1);
}

TEST(SensorCheck, OutOfRangeFiresAtTheFirstSuchReading) {
  SensorCheck c(SensorCheckParams{}, kRange, 5.0, kDt);
  SensorFault f{};
  // 799.61 mm: the saturated code of the laser's far end, at the top of a slow climb.
  EXPECT_EQ(first_fault(
                c, 100, [](int k) { return k < 10 ? 796.0 + 0.3 * k : 799.609375; },
                [](int) { return 1600.0; }, &f),
            10);
  EXPECT_EQ(f, SensorFault::kOutOfRange);
}

TEST(SensorCheck, AJumpNoMotionCanMakeFiresAtOnce) {
  // At most 500 mm/s x 0.01 s + 2 mm = 7 mm between consecutive fresh readings.
  SensorCheck ok(SensorCheckParams{}, kRange, 5.0, kDt);
  EXPECT_EQ(first_fault(
                ok, 3, [](int k) { return k == 0 ? 50.0 : 56.99; }, [](int) { return 1600.0; }),
            -1);
  SensorCheck c(SensorCheckParams{}, kRange, 5.0, kDt);
  SensorFault f{};
  EXPECT_EQ(first_fault(
                c, 3, [](int k) { return k == 0 ? 50.0 : 57.01; }, [](int) { return 1600.0; }, &f),
            1);
  EXPECT_EQ(f, SensorFault::kJump);
  // Two stale ticks in between: three ticks of motion allowed, 17 mm.
  SensorCheck gap(SensorCheckParams{}, kRange, 5.0, kDt);
  EXPECT_EQ(gap.update(50.0, true, 1600.0), SensorFault::kNone);
  EXPECT_EQ(gap.update(50.0, false, 1600.0), SensorFault::kNone);
  EXPECT_EQ(gap.update(50.0, false, 1600.0), SensorFault::kNone);
  EXPECT_EQ(gap.update(66.9, true, 1600.0), SensorFault::kNone);
  EXPECT_EQ(gap.update(84.0, true, 1600.0), SensorFault::kJump);
  // Once a fault, always that fault.
  EXPECT_EQ(gap.update(84.0, true, 1600.0), SensorFault::kJump);
}

}  // namespace
}  // namespace duav
