// References: eq. (31) against its printed piecewise formula, and the analytic derivatives of the
// step and sine references.
#include <gtest/gtest.h>

#include <cmath>
#include <thread>
#include <vector>

#include "duav/error.hpp"
#include "duav/reference.hpp"

namespace duav {
namespace {

// Eq. (31) exactly as printed, typed in independently of the waypoint table.
double eq31_printed(double t) {
  if (t < 30) return 10 * t;
  if (t < 60) return 300;
  if (t < 90) return 10 * t - 300;
  if (t < 130) return 600;
  if (t < 160) return (-20.0 / 3.0) * t + (4400.0 / 3.0);
  if (t < 190) return 400;
  if (t < 220) return (-20.0 / 3.0) * t + (5000.0 / 3.0);
  if (t < 250) return 200;
  return (-20.0 / 3.0) * t + (5600.0 / 3.0);  // t < 280
}

// Slopes of the printed cases, mm/s.
double eq31_printed_slope(double t) {
  if (t < 30) return 10;
  if (t < 60) return 0;
  if (t < 90) return 10;
  if (t < 130) return 0;
  if (t < 160) return -20.0 / 3.0;
  if (t < 190) return 0;
  if (t < 220) return -20.0 / 3.0;
  if (t < 250) return 0;
  return -20.0 / 3.0;
}

const std::vector<double> kCorners = {30, 60, 90, 130, 160, 190, 220, 250};

TEST(TrapezoidEq31, MatchesThePrintedFormulaInsideEverySegment) {
  const WaypointReference ref = make_trapezoid_eq31();
  const std::vector<double> starts = {0, 30, 60, 90, 130, 160, 190, 220, 250, 280};
  for (std::size_t i = 0; i + 1 < starts.size(); ++i) {
    for (double fraction : {0.01, 0.25, 0.5, 0.7371, 0.99}) {
      const double t = starts[i] + fraction * (starts[i + 1] - starts[i]);
      const ReferenceSample s = ref.at(t);
      EXPECT_NEAR(s.z_mm, eq31_printed(t), 1e-10) << "t = " << t;
      EXPECT_NEAR(s.zdot_mm_s, eq31_printed_slope(t), 1e-12) << "t = " << t;
      EXPECT_EQ(s.zddot_mm_s2, 0.0) << "t = " << t;
    }
  }
  // Spot values worked out by hand: 10 * 12 = 120; 10 * 75 - 300 = 450; (-20 * 145 + 4400) / 3
  // = 500; (-20 * 205 + 5000) / 3 = 300; (-20 * 265 + 5600) / 3 = 100.
  EXPECT_NEAR(ref.at(12).z_mm, 120, 1e-12);
  EXPECT_NEAR(ref.at(75).z_mm, 450, 1e-12);
  EXPECT_NEAR(ref.at(145).z_mm, 500, 1e-10);
  EXPECT_NEAR(ref.at(205).z_mm, 300, 1e-10);
  EXPECT_NEAR(ref.at(265).z_mm, 100, 1e-10);
}

TEST(TrapezoidEq31, ContinuousAtEveryCornerAndEqualToThePrintedCase) {
  const WaypointReference ref = make_trapezoid_eq31();
  const double eps = 1e-7;
  for (double tc : kCorners) {
    const double left = ref.at(tc - eps).z_mm;
    const double right = ref.at(tc + eps).z_mm;
    const double at = ref.at(tc).z_mm;
    // |slope| <= 10 mm/s, so the values eps either side differ by at most 10 eps.
    EXPECT_NEAR(left, at, 10 * eps + 1e-10) << tc;
    EXPECT_NEAR(right, at, 10 * eps + 1e-10) << tc;
    EXPECT_NEAR(at, eq31_printed(tc), 1e-10) << tc;
    // The printed formula is itself continuous: the case ending at tc meets the next one.
    EXPECT_NEAR(eq31_printed(tc - eps), eq31_printed(tc), 10 * eps + 1e-10) << tc;
    // No impulse at the corner: z_d'' is 0 there too, and z_d' takes the next segment's slope.
    EXPECT_EQ(ref.at(tc).zddot_mm_s2, 0.0);
    EXPECT_NEAR(ref.at(tc).zdot_mm_s, eq31_printed_slope(tc), 1e-12) << tc;
  }
}

// The segment is remembered between queries (a loop asks in increasing time); queries in any
// other order, from a copy, or from several threads must give the printed values all the same.
TEST(TrapezoidEq31, AnyQueryOrderGivesThePrintedValues) {
  const WaypointReference ref = make_trapezoid_eq31();
  std::vector<double> times;
  for (double t = 0.0; t < 280.0; t += 0.37) times.push_back(t);
  for (double tc : kCorners) times.insert(times.end(), {tc, tc - 1e-9, tc + 1e-9});
  // Forward, backward, and a fixed shuffle (a linear congruential walk over the indices).
  std::vector<double> order = times;
  order.insert(order.end(), times.rbegin(), times.rend());
  std::size_t k = 17;
  for (std::size_t i = 0; i < times.size(); ++i) {
    k = (k * 1103515245u + 12345u) % times.size();
    order.push_back(times[k]);
  }
  const WaypointReference copy = ref;
  for (double t : order) {
    EXPECT_NEAR(ref.at(t).z_mm, eq31_printed(t), 1e-10) << "t = " << t;
    EXPECT_NEAR(ref.at(t).zdot_mm_s, eq31_printed_slope(t), 1e-12) << "t = " << t;
    EXPECT_NEAR(copy.at(t).z_mm, eq31_printed(t), 1e-10) << "t = " << t;
  }
  std::vector<std::thread> threads;
  std::vector<int> wrong(2, 0);
  for (int j = 0; j < 2; ++j) {
    threads.emplace_back([&, j] {
      for (int rep = 0; rep < 20; ++rep) {
        for (std::size_t i = 0; i < order.size(); ++i) {
          const double t = j == 0 ? order[i] : order[order.size() - 1 - i];
          if (std::abs(ref.at(t).z_mm - eq31_printed(t)) > 1e-10) ++wrong[j];
        }
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(wrong[0] + wrong[1], 0);
}

TEST(TrapezoidEq31, StartEndAndOutside) {
  const WaypointReference ref = make_trapezoid_eq31();
  EXPECT_EQ(ref.end_time_s(), 280.0);
  EXPECT_EQ(ref.at(0).z_mm, 0.0);
  EXPECT_EQ(ref.at(0).zdot_mm_s, 10.0);
  EXPECT_NEAR(ref.at(280 - 1e-9).z_mm, 0.0, 1e-7);
  for (double t : {-5.0, 280.0, 300.0}) {
    EXPECT_EQ(ref.at(t).z_mm, 0.0) << t;
    EXPECT_EQ(ref.at(t).zdot_mm_s, 0.0) << t;
    EXPECT_EQ(ref.at(t).zddot_mm_s2, 0.0) << t;
  }
}

TEST(TrapezoidEq31, SegmentsAreTheRampsAndHolds) {
  const std::vector<Segment> seg = make_trapezoid_eq31().segments();
  ASSERT_EQ(seg.size(), 9u);
  const char* kinds[] = {"ramp", "hold", "ramp", "hold", "ramp", "hold", "ramp", "hold", "ramp"};
  const double bounds[] = {0, 30, 60, 90, 130, 160, 190, 220, 250, 280};
  for (std::size_t i = 0; i < seg.size(); ++i) {
    EXPECT_EQ(seg[i].kind, kinds[i]) << i;
    EXPECT_EQ(seg[i].start_s, bounds[i]) << i;
    EXPECT_EQ(seg[i].end_s, bounds[i + 1]) << i;
  }
}

TEST(WaypointReference, DerivativeIsTheDerivativeOfTheValue) {
  const WaypointReference ref({{1.0, 5.0}, {3.0, -1.0}, {4.5, -1.0}, {10.0, 10.0}});
  const double h = 1e-6;
  for (double t = 1.01; t < 10.0; t += 0.0931) {
    bool near_corner = false;
    for (double c : {3.0, 4.5}) near_corner |= std::abs(t - c) < 2 * h;
    if (near_corner) continue;
    const double numeric = (ref.at(t + h).z_mm - ref.at(t - h).z_mm) / (2 * h);
    EXPECT_NEAR(ref.at(t).zdot_mm_s, numeric, 1e-6) << t;
  }
  EXPECT_EQ(ref.at(0.0).z_mm, 5.0);  // holds the first value before the first waypoint
  EXPECT_EQ(ref.at(2.0).zdot_mm_s, -3.0);
  EXPECT_EQ(ref.at(5.0).zdot_mm_s, 2.0);
}

TEST(WaypointReference, SingleWaypointIsAHold) {
  const WaypointReference ref({{0.0, 250.0}});
  EXPECT_EQ(ref.at(-1).z_mm, 250.0);
  EXPECT_EQ(ref.at(100).z_mm, 250.0);
  EXPECT_EQ(ref.at(100).zdot_mm_s, 0.0);
  EXPECT_TRUE(ref.segments().empty());
}

TEST(WaypointReference, RejectsBadWaypoints) {
  EXPECT_THROW(WaypointReference({}), InvalidArgument);
  EXPECT_THROW(WaypointReference({{0, 0}, {0, 1}}), InvalidArgument);
  EXPECT_THROW(WaypointReference({{0, 0}, {2, 1}, {1, 1}}), InvalidArgument);
  EXPECT_THROW(WaypointReference({{0, 0}, {1, std::nan("")}}), InvalidArgument);
}

TEST(StepReference, ValuesAndSegments) {
  const StepReference ref(100.0, 250.0, 5.0, 20.0);
  EXPECT_EQ(ref.at(0).z_mm, 100.0);
  EXPECT_EQ(ref.at(4.999).z_mm, 100.0);
  EXPECT_EQ(ref.at(5.0).z_mm, 350.0);
  EXPECT_EQ(ref.at(30.0).z_mm, 350.0);
  EXPECT_EQ(ref.at(5.0).zdot_mm_s, 0.0);
  EXPECT_EQ(ref.at(5.0).zddot_mm_s2, 0.0);
  EXPECT_EQ(ref.end_time_s(), 20.0);
  const auto seg = ref.segments();
  ASSERT_EQ(seg.size(), 2u);
  EXPECT_EQ(seg[0].kind, "hold");
  EXPECT_EQ(seg[1].kind, "step");
  EXPECT_EQ(seg[1].start_s, 5.0);
  EXPECT_EQ(seg[1].end_s, 20.0);
  EXPECT_EQ(StepReference(0, 1, 0, 1).segments().size(), 1u);  // a step at t = 0 has no hold
  EXPECT_THROW(StepReference(0, 1, 5, 5), InvalidArgument);
  EXPECT_THROW(StepReference(0, 1, -1, 5), InvalidArgument);
}

TEST(SineReference, AnalyticDerivatives) {
  // z = 400 + 100 sin(0.5 t + 0.3): z' = 50 cos(.), z'' = -25 sin(.).
  const SineReference ref(400.0, 100.0, 0.5, 0.3, 60.0);
  for (double t : {0.0, 1.0, 7.25, 33.3, 59.9}) {
    const double a = 0.5 * t + 0.3;
    const ReferenceSample s = ref.at(t);
    EXPECT_NEAR(s.z_mm, 400.0 + 100.0 * std::sin(a), 1e-12);
    EXPECT_NEAR(s.zdot_mm_s, 50.0 * std::cos(a), 1e-12);
    EXPECT_NEAR(s.zddot_mm_s2, -25.0 * std::sin(a), 1e-12);
    // and they are the derivatives of the value (central differences)
    const double h = 1e-4;
    if (t > h && t < 60.0 - h) {
      EXPECT_NEAR(s.zdot_mm_s, (ref.at(t + h).z_mm - ref.at(t - h).z_mm) / (2 * h), 1e-6);
      EXPECT_NEAR(s.zddot_mm_s2, (ref.at(t + h).zdot_mm_s - ref.at(t - h).zdot_mm_s) / (2 * h),
                  1e-6);
    }
  }
  // After the end the last value is held.
  const ReferenceSample after = ref.at(70.0);
  EXPECT_NEAR(after.z_mm, 400.0 + 100.0 * std::sin(0.5 * 60.0 + 0.3), 1e-12);
  EXPECT_EQ(after.zdot_mm_s, 0.0);
  EXPECT_EQ(after.zddot_mm_s2, 0.0);
  ASSERT_EQ(ref.segments().size(), 1u);
  EXPECT_EQ(ref.segments()[0].kind, "sine");
  EXPECT_THROW(SineReference(0, 1, -1, 0, 10), InvalidArgument);
  EXPECT_THROW(SineReference(0, 1, 1, 0, 0), InvalidArgument);
}

}  // namespace
}  // namespace duav
