// The zero-order Sugeno system of eq. (27)-(28) with Table 3's membership functions. Every
// expected value is worked out by hand from the triangle formulas in the comments.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "duav/controller.hpp"
#include "duav/error.hpp"
#include "duav/fuzzy.hpp"

namespace duav {
namespace {

constexpr double kTol = 1e-12;

TEST(TriangularMf, DegreesOnBothSidesPeakAndFeet) {
  const TriangularMf mf{0.0, 3.0, 8.0};
  EXPECT_DOUBLE_EQ(mf.degree(-1.0), 0.0);
  EXPECT_DOUBLE_EQ(mf.degree(0.0), 0.0);   // left foot
  EXPECT_NEAR(mf.degree(1.5), 0.5, kTol);  // (1.5 - 0) / (3 - 0)
  EXPECT_DOUBLE_EQ(mf.degree(3.0), 1.0);   // peak
  EXPECT_NEAR(mf.degree(5.5), 0.5, kTol);  // (8 - 5.5) / (8 - 3)
  EXPECT_NEAR(mf.degree(7.0), 0.2, kTol);  // (8 - 7) / 5
  EXPECT_DOUBLE_EQ(mf.degree(8.0), 0.0);   // right foot
  EXPECT_DOUBLE_EQ(mf.degree(100.0), 0.0);
}

TEST(TriangularMf, RightAngledTriangleReachesOneAtItsPeak) {
  const TriangularMf left_right_angle{0.0, 0.0, 4.0};
  EXPECT_DOUBLE_EQ(left_right_angle.degree(0.0), 1.0);
  EXPECT_NEAR(left_right_angle.degree(2.0), 0.5, kTol);
  EXPECT_DOUBLE_EQ(left_right_angle.degree(-1e-9), 0.0);
  const TriangularMf right_right_angle{0.0, 4.0, 4.0};
  EXPECT_DOUBLE_EQ(right_right_angle.degree(4.0), 1.0);
  EXPECT_DOUBLE_EQ(right_right_angle.degree(4.0 + 1e-9), 0.0);
}

// Table 3, k_2: L = (0, 3, 8), M = (5, 10, 20), H = (14, 20, 50); k_M = 12.65, 12.92, 13.15.
class KSchedule : public ::testing::Test {
 protected:
  SugenoSystem k{paper_fsmfc_params().k_schedule};
};

TEST_F(KSchedule, ZeroErrorFiresOnlyTheLowShoulder) {
  // |e| = 0 is the left foot of L: without the shoulder no rule would fire (0/0).
  const SugenoResult r = k.evaluate(0.0);
  ASSERT_EQ(r.degrees.size(), 3u);
  EXPECT_DOUBLE_EQ(r.degrees[0], 1.0);
  EXPECT_DOUBLE_EQ(r.degrees[1], 0.0);
  EXPECT_DOUBLE_EQ(r.degrees[2], 0.0);
  EXPECT_NEAR(r.value, 12.65, kTol);
}

TEST_F(KSchedule, BetweenPeakOfLAndFootOfMOnlyLFires) {
  // |e| = 4: mu_L = (8 - 4) / 5 = 0.8, M starts at 5. One rule: k = k_M1 whatever its degree.
  const SugenoResult r = k.evaluate(4.0);
  EXPECT_NEAR(r.degrees[0], 0.8, kTol);
  EXPECT_DOUBLE_EQ(r.degrees[1], 0.0);
  EXPECT_NEAR(r.value, 12.65, kTol);
}

TEST_F(KSchedule, OverlapOfLAndM) {
  // |e| = 6: mu_L = (8 - 6) / 5 = 0.4, mu_M = (6 - 5) / 5 = 0.2.
  // k = (0.4 * 12.65 + 0.2 * 12.92) / 0.6 = (5.06 + 2.584) / 0.6 = 12.74.
  const SugenoResult r = k.evaluate(6.0);
  EXPECT_NEAR(r.degrees[0], 0.4, kTol);
  EXPECT_NEAR(r.degrees[1], 0.2, kTol);
  EXPECT_DOUBLE_EQ(r.degrees[2], 0.0);
  EXPECT_NEAR(r.value, 12.74, kTol);
}

TEST_F(KSchedule, ExactlyAtPeaks) {
  // At 10: L has ended (8), H has not begun (14): k = k_M2. At 20: M's right foot, H's peak.
  SugenoResult r = k.evaluate(10.0);
  EXPECT_DOUBLE_EQ(r.degrees[0], 0.0);
  EXPECT_DOUBLE_EQ(r.degrees[1], 1.0);
  EXPECT_DOUBLE_EQ(r.degrees[2], 0.0);
  EXPECT_NEAR(r.value, 12.92, kTol);
  r = k.evaluate(3.0);
  EXPECT_DOUBLE_EQ(r.degrees[0], 1.0);
  EXPECT_NEAR(r.value, 12.65, kTol);
  r = k.evaluate(20.0);
  EXPECT_DOUBLE_EQ(r.degrees[1], 0.0);
  EXPECT_DOUBLE_EQ(r.degrees[2], 1.0);
  EXPECT_NEAR(r.value, 13.15, kTol);
}

TEST_F(KSchedule, OverlapOfMAndH) {
  // |e| = 15: mu_M = (20 - 15) / 10 = 1/2, mu_H = (15 - 14) / 6 = 1/6.
  // k = (12.92 / 2 + 13.15 / 6) / (2/3) = (6.46 + 2.191666...) * 1.5 = 12.9775.
  const SugenoResult r = k.evaluate(15.0);
  EXPECT_NEAR(r.degrees[1], 0.5, kTol);
  EXPECT_NEAR(r.degrees[2], 1.0 / 6.0, kTol);
  EXPECT_NEAR(r.value, 12.9775, kTol);
}

TEST_F(KSchedule, BeyondTheLastBreakpointTheHighShoulderHolds) {
  // Above H's peak (20) the shoulder keeps mu_H = 1: at 35 the bare triangle would give 0.5 (the
  // value is k_M3 either way), at 50 and beyond it would give 0 and eq. (28) would be 0/0.
  for (double e : {35.0, 50.0, 60.0, 1e6}) {
    const SugenoResult r = k.evaluate(e);
    EXPECT_DOUBLE_EQ(r.degrees[0], 0.0) << e;
    EXPECT_DOUBLE_EQ(r.degrees[1], 0.0) << e;
    EXPECT_DOUBLE_EQ(r.degrees[2], 1.0) << e;
    EXPECT_NEAR(r.value, 13.15, kTol) << e;
  }
}

// Table 3, delta_2: L = (0, 3, 10), M = (4, 10, 16), H = (14, 20, 50);
// delta_M = 0.003, 0.0035, 0.004 (our choice, evenly spaced over eq. 26's bounds).
class DeltaSchedule : public ::testing::Test {
 protected:
  SugenoSystem d{paper_fsmfc_params().delta_schedule};
};

TEST_F(DeltaSchedule, ZeroError) {
  const SugenoResult r = d.evaluate(0.0);
  EXPECT_DOUBLE_EQ(r.degrees[0], 1.0);
  EXPECT_NEAR(r.value, 0.003, kTol);
}

TEST_F(DeltaSchedule, BetweenBreakpoints) {
  // |e| = 5: mu_L = (10 - 5) / 7 = 5/7, mu_M = (5 - 4) / 6 = 1/6.
  // delta = (5/7 * 3 + 1/6 * 3.5) / (5/7 + 1/6) * 1e-3 = (229/84) / (37/42) * 1e-3 = 229/74 e-3.
  const SugenoResult r = d.evaluate(5.0);
  EXPECT_NEAR(r.degrees[0], 5.0 / 7.0, kTol);
  EXPECT_NEAR(r.degrees[1], 1.0 / 6.0, kTol);
  EXPECT_DOUBLE_EQ(r.degrees[2], 0.0);
  EXPECT_NEAR(r.value, 229.0 / 74.0 * 1e-3, kTol);
}

TEST_F(DeltaSchedule, AtPeaksAndInTheMHOverlap) {
  SugenoResult r = d.evaluate(10.0);  // L's right foot and M's peak
  EXPECT_DOUBLE_EQ(r.degrees[0], 0.0);
  EXPECT_DOUBLE_EQ(r.degrees[1], 1.0);
  EXPECT_NEAR(r.value, 0.0035, kTol);
  r = d.evaluate(15.0);  // mu_M = (16 - 15) / 6 = mu_H = (15 - 14) / 6 = 1/6: the mean
  EXPECT_NEAR(r.degrees[1], 1.0 / 6.0, kTol);
  EXPECT_NEAR(r.degrees[2], 1.0 / 6.0, kTol);
  EXPECT_NEAR(r.value, 0.00375, kTol);
}

TEST_F(DeltaSchedule, BeyondFifty) {
  EXPECT_NEAR(d.evaluate(50.0).value, 0.004, kTol);
  EXPECT_NEAR(d.evaluate(80.0).value, 0.004, kTol);
}

TEST(SugenoSystem, EvaluateIntoMatchesEvaluate) {
  const SugenoSystem k(paper_fsmfc_params().k_schedule);
  double degrees[3];
  for (double e = -5.0; e <= 60.0; e += 0.37) {
    const SugenoResult r = k.evaluate(e);
    const double v = k.evaluate_into(e, degrees);
    EXPECT_EQ(v, r.value);
    for (int n = 0; n < 3; ++n) EXPECT_EQ(degrees[n], r.degrees[n]);
  }
}

TEST(SugenoSystem, OutputStaysWithinTheConsequentsAndIsContinuous) {
  // A weighted average of 12.65..13.15 stays between them; with overlapping triangles the
  // schedule has no jumps, so a small step in e moves k by at most a bounded amount.
  const SugenoSystem k(paper_fsmfc_params().k_schedule);
  double previous = k.evaluate(0.0).value;
  for (double e = 0.0; e <= 60.0; e += 1e-3) {
    const double v = k.evaluate(e).value;
    EXPECT_GE(v, 12.65 - kTol);
    EXPECT_LE(v, 13.15 + kTol);
    // Steepest slope: the L-M overlap, 0.27 over 5..8 mm = 0.09 per mm.
    EXPECT_LT(std::abs(v - previous), 0.09e-3 * 1.01) << e;
    previous = v;
  }
}

TEST(SugenoSystem, WithoutShouldersNoRuleFiresAtZeroAndBeyondTheSupport) {
  SugenoParams p = paper_fsmfc_params().k_schedule;
  p.shoulders = false;
  const SugenoSystem k(p);
  EXPECT_TRUE(std::isnan(k.evaluate(0.0).value));   // left foot of L
  EXPECT_TRUE(std::isnan(k.evaluate(50.0).value));  // right foot of H
  EXPECT_TRUE(std::isnan(k.evaluate(60.0).value));
  // Inside the support the bare triangles give the shouldered answers' neighbours: at 35 only H
  // fires (degree (50 - 35) / 30 = 0.5), so k = k_M3.
  const SugenoResult r = k.evaluate(35.0);
  EXPECT_NEAR(r.degrees[2], 0.5, kTol);
  EXPECT_NEAR(r.value, 13.15, kTol);
}

TEST(SugenoSystem, NonFiniteInputGivesNaN) {
  const SugenoSystem k(paper_fsmfc_params().k_schedule);
  EXPECT_TRUE(std::isnan(k.evaluate(std::nan("")).value));
}

TEST(SugenoSystem, RejectsInconsistentParameters) {
  const SugenoParams good = paper_fsmfc_params().k_schedule;
  EXPECT_NO_THROW(SugenoSystem{good});

  SugenoParams p = good;
  p.outputs.pop_back();
  EXPECT_THROW(SugenoSystem{p}, InvalidArgument);  // 3 functions, 2 outputs

  p = good;
  p.inputs.clear();
  p.outputs.clear();
  EXPECT_THROW(SugenoSystem{p}, InvalidArgument);  // no rules

  p = good;
  p.inputs[1] = {5.0, 25.0, 20.0};  // peak after the right foot
  EXPECT_THROW(SugenoSystem{p}, InvalidArgument);

  p = good;
  std::swap(p.inputs[0], p.inputs[1]);  // not ascending
  EXPECT_THROW(SugenoSystem{p}, InvalidArgument);

  p = good;
  p.inputs[2] = {14.0, 20.0, 19.0};
  EXPECT_THROW(SugenoSystem{p}, InvalidArgument);

  p = good;
  p.inputs[0] = {3.0, 3.0, 3.0};  // zero width
  EXPECT_THROW(SugenoSystem{p}, InvalidArgument);

  p = good;
  p.inputs[1].right = std::nan("");
  EXPECT_THROW(SugenoSystem{p}, InvalidArgument);

  p = good;
  p.outputs[1] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(SugenoSystem{p}, InvalidArgument);
}

}  // namespace
}  // namespace duav
