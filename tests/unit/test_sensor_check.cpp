// Plausibility of the altitude reading (include/duav/sensor_check.hpp) in virtual time: each
// check fires at the tick computed by hand, and not before.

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
    const SensorFault f = c.update(z(k), true, u(k), k * kDt);
    if (f != SensorFault::kNone) {
      if (fault) *fault = f;
      return k;
    }
  }
  return -1;
}

constexpr double kHover = 1597.94;
constexpr double kB = 0.024674;

SensorCheck check() {
  return SensorCheck(SensorCheckParams{}, kRange, 5.0, kDt, kHover, kB);
}

TEST(SensorCheck, AFrozenReadingUnderThrustFiresWhenNoMotionCanExplainIt) {
  // 400 us above hover: eq. (1) drives a = 0.024674 x 400 - 1 (unmodelled) = 8.8696 mm/s^2.
  // No motion stays within the 4-mm band (2 x 2 mm) longer than T with a T^2 / 8 = 4:
  // T = sqrt(32 / 8.8696) = 1.8994 s, so the 190th tick after the stretch began.
  SensorCheck c = check();
  SensorFault f{};
  EXPECT_EQ(first_fault(
                c, 1000, [](int) { return 50.0; }, [](int) { return kHover + 400.0; }, &f),
            190);
  EXPECT_EQ(f, SensorFault::kFrozen);
  EXPECT_NE(c.reason().find("frozen"), std::string::npos) << c.reason();
  // The same below hover: the vehicle must be falling.
  SensorCheck down = check();
  EXPECT_EQ(first_fault(
                down, 1000, [](int) { return 50.0; }, [](int) { return kHover - 400.0; }),
            190);
}

TEST(SensorCheck, AHoverThatChattersIsNotFrozen) {
  // A sliding-mode command swinging 1000 us about hover while the vehicle holds (mean: hover):
  // nothing to explain, never a fault; nor a command within the unmodelled 1 mm/s^2 (40 us).
  SensorCheck chatter = check();
  EXPECT_EQ(first_fault(
                chatter, 3000, [](int) { return 50.0; },
                [](int k) { return k % 2 ? kHover + 500.0 : kHover - 500.0; }),
            -1);
  SensorCheck near = check();
  EXPECT_EQ(first_fault(
                near, 3000, [](int) { return 50.0; }, [](int) { return kHover + 40.0; }),
            -1);
}

TEST(SensorCheck, AReadingThatMovesOrRestsOnTheGroundIsNotFrozen) {
  const auto thrust = [](int) { return kHover + 400.0; };
  // Moving by more than the 2-mm band every 150 ticks restarts the stretch before 190.
  SensorCheck moving = check();
  EXPECT_EQ(first_fault(
                moving, 1000, [](int k) { return 50.0 + 2.1 * (k / 150); }, thrust),
            -1);
  // On the ground (at or below 5 mm) a still reading is what is expected.
  SensorCheck ground = check();
  EXPECT_EQ(first_fault(
                ground, 1000, [](int) { return 0.390625; }, thrust),
            -1);
}

TEST(SensorCheck, OutOfRangeFiresAtTheFirstSuchReading) {
  SensorCheck c = check();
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
  SensorCheck ok = check();
  EXPECT_EQ(first_fault(
                ok, 3, [](int k) { return k == 0 ? 50.0 : 56.99; }, [](int) { return 1600.0; }),
            -1);
  SensorCheck c = check();
  SensorFault f{};
  EXPECT_EQ(first_fault(
                c, 3, [](int k) { return k == 0 ? 50.0 : 57.01; }, [](int) { return 1600.0; }, &f),
            1);
  EXPECT_EQ(f, SensorFault::kJump);
  // Two stale ticks in between: three ticks of motion allowed, 17 mm.
  SensorCheck gap = check();
  EXPECT_EQ(gap.update(50.0, true, 1600.0, 0.00), SensorFault::kNone);
  EXPECT_EQ(gap.update(50.0, false, 1600.0, 0.01), SensorFault::kNone);
  EXPECT_EQ(gap.update(50.0, false, 1600.0, 0.02), SensorFault::kNone);
  EXPECT_EQ(gap.update(66.9, true, 1600.0, 0.03), SensorFault::kNone);
  EXPECT_EQ(gap.update(84.0, true, 1600.0, 0.04), SensorFault::kJump);
  // Once a fault, always that fault.
  EXPECT_EQ(gap.update(84.0, true, 1600.0, 0.05), SensorFault::kJump);
  // A host held off the CPU for 0.5 s works off its ticks at once: the clock says how long
  // the vehicle had to move (500 mm/s x 0.5 s + 2 mm), not the tick count.
  SensorCheck paused = check();
  EXPECT_EQ(paused.update(50.0, true, 1600.0, 10.0), SensorFault::kNone);
  EXPECT_EQ(paused.update(20.0, true, 1600.0, 10.5), SensorFault::kNone);
  EXPECT_EQ(paused.update(20.0, true, 1600.0, 10.5), SensorFault::kNone);
  EXPECT_EQ(paused.update(35.0, true, 1600.0, 10.5), SensorFault::kJump);
}

}  // namespace
}  // namespace duav
