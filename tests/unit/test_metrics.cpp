// Streaming metrics against hand-computed values on short sequences.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "duav/error.hpp"
#include "duav/metrics.hpp"
#include "duav/reference.hpp"

namespace duav {
namespace {

TEST(MetricAccumulator, EmptyIsAllZero) {
  const MetricValues v = MetricAccumulator{}.values();
  EXPECT_EQ(v.samples, 0);
  EXPECT_EQ(v.rmse_mm, 0.0);
  EXPECT_EQ(v.mae_mm, 0.0);
  EXPECT_EQ(v.duration_s, 0.0);
}

TEST(MetricAccumulator, ThreeSamplesByHand) {
  // t = 0, 0.1, 0.2; e = 1, -2, 3; tau_u = 10, 20, 5; saturated only at the second; dt = 0.1.
  MetricAccumulator m;
  m.add(0.0, 1.0, 10.0, false, 0.1);
  m.add(0.1, -2.0, 20.0, true, 0.1);
  m.add(0.2, 3.0, 5.0, false, 0.1);
  const MetricValues v = m.values();
  EXPECT_EQ(v.samples, 3);
  EXPECT_NEAR(v.duration_s, 0.3, 1e-15);
  EXPECT_NEAR(v.rmse_mm, std::sqrt(14.0 / 3.0), 1e-15);  // (1 + 4 + 9) / 3
  EXPECT_NEAR(v.mae_mm, 2.0, 1e-15);                     // (1 + 2 + 3) / 3
  EXPECT_EQ(v.max_abs_error_mm, 3.0);
  EXPECT_NEAR(v.iae_mm_s, 0.6, 1e-15);               // 6 * 0.1
  EXPECT_NEAR(v.itae_mm_s2, 0.08, 1e-15);            // (0 * 1 + 0.1 * 2 + 0.2 * 3) * 0.1
  EXPECT_NEAR(v.control_effort_us2_s, 52.5, 1e-12);  // (100 + 400 + 25) * 0.1
  EXPECT_NEAR(v.mean_abs_tau_u_us, 35.0 / 3.0, 1e-14);
  EXPECT_EQ(v.chattering_us, 25.0);  // |20 - 10| + |5 - 20|
  EXPECT_NEAR(v.time_saturated_s, 0.1, 1e-15);
}

TEST(MetricAccumulator, ChatteringIsTotalVariation) {
  // A command alternating +-28.57 us (delta_1 / b of the SMC) for 5 samples: 4 jumps of 57.14.
  MetricAccumulator m;
  for (int k = 0; k < 5; ++k) m.add(k * 0.001, 0.0, (k % 2 ? -28.57 : 28.57), false, 0.001);
  EXPECT_NEAR(m.values().chattering_us, 4 * 57.14, 1e-12);
  EXPECT_NEAR(m.values().mean_abs_tau_u_us, 28.57, 1e-12);
}

TEST(MetricAccumulator, SaturationWarningNamesTheShareAboveFivePercent) {
  // 1000 samples of 1/8 s (exact in binary) = 125 s; 50 saturated is exactly 5 %: no warning.
  auto run = [](int saturated) {
    MetricAccumulator a;
    for (int k = 0; k < 1000; ++k) a.add(0.125 * k, 0.0, 0.0, k < saturated, 0.125);
    return a.values();
  };
  EXPECT_EQ(saturation_warning(run(0)), "");
  EXPECT_EQ(saturation_warning(run(50)), "");
  const std::string w = saturation_warning(run(52));
  EXPECT_EQ(w.rfind("saturated 5.2 % of the run (6.50 s of 125.00 s, more than 5 %)", 0), 0u) << w;
  EXPECT_NE(saturation_warning(run(1000)).find("saturated 100.0 %"), std::string::npos);
  EXPECT_EQ(saturation_warning(MetricValues{}), "");  // an empty run is not a limit cycle
}

TEST(MetricAccumulator, NaNErrorPoisonsEveryErrorMetric) {
  MetricAccumulator m;
  m.add(0.0, 5.0, 0.0, false, 0.1);
  m.add(0.1, std::nan(""), 0.0, false, 0.1);
  m.add(0.2, 1.0, 0.0, false, 0.1);
  const MetricValues v = m.values();
  EXPECT_TRUE(std::isnan(v.rmse_mm));
  EXPECT_TRUE(std::isnan(v.mae_mm));
  EXPECT_TRUE(std::isnan(v.max_abs_error_mm));
  EXPECT_TRUE(std::isnan(v.iae_mm_s));
}

TEST(RunMetrics, SamplesGoToTheSegmentContainingT) {
  // [0, 1) hold, [1, 2] ramp (the last segment is closed); t = 2.5 is past it: overall only.
  RunMetrics r({{0.0, 1.0, "hold"}, {1.0, 2.0, "ramp"}});
  const double t[] = {0.0, 0.5, 1.0, 1.5, 2.0, 2.5};
  const double e[] = {1.0, 1.0, 2.0, -2.0, 4.0, 100.0};
  for (int k = 0; k < 6; ++k) r.add(t[k], e[k], 0.0, false, 0.5);
  EXPECT_EQ(r.overall().samples, 6);
  const auto seg = r.per_segment();
  ASSERT_EQ(seg.size(), 2u);
  EXPECT_EQ(seg[0].segment.kind, "hold");
  EXPECT_EQ(seg[0].values.samples, 2);
  EXPECT_EQ(seg[0].values.rmse_mm, 1.0);
  EXPECT_EQ(seg[1].values.samples, 3);
  EXPECT_NEAR(seg[1].values.rmse_mm, std::sqrt(24.0 / 3.0), 1e-15);  // (4 + 4 + 16) / 3
  EXPECT_EQ(seg[1].values.max_abs_error_mm, 4.0);
  // Per-segment ITAE uses time since the segment start: (0 * 2 + 0.5 * 2 + 1 * 4) * 0.5 = 2.5.
  EXPECT_NEAR(seg[1].values.itae_mm_s2, 2.5, 1e-15);
  // Overall: sqrt((1 + 1 + 4 + 4 + 16 + 10000) / 6), ITAE with run time.
  EXPECT_NEAR(r.overall().rmse_mm, std::sqrt(10026.0 / 6.0), 1e-12);
  EXPECT_NEAR(r.overall().itae_mm_s2, (0.5 + 2.0 + 3.0 + 8.0 + 250.0) * 0.5, 1e-12);
}

TEST(RunMetrics, GapsAndTimeBeforeTheFirstSegmentCountOnlyOverall) {
  RunMetrics r({{1.0, 2.0, "a"}, {3.0, 4.0, "b"}});
  for (double t : {0.5, 1.5, 2.5, 3.5, 4.0, 5.0}) r.add(t, 1.0, 0.0, false, 0.5);
  const auto seg = r.per_segment();
  EXPECT_EQ(seg[0].values.samples, 1);  // 1.5
  EXPECT_EQ(seg[1].values.samples, 2);  // 3.5 and 4.0 (closed end of the last segment)
  EXPECT_EQ(r.overall().samples, 6);
}

TEST(RunMetrics, TimeGoingBackFindsTheRightSegment) {
  RunMetrics r({{0.0, 1.0, "a"}, {1.0, 2.0, "b"}, {2.0, 3.0, "c"}});
  r.add(2.5, 1.0, 0.0, false, 0.1);
  r.add(0.5, 1.0, 0.0, false, 0.1);
  const auto seg = r.per_segment();
  EXPECT_EQ(seg[0].values.samples, 1);
  EXPECT_EQ(seg[1].values.samples, 0);
  EXPECT_EQ(seg[2].values.samples, 1);
}

TEST(RunMetrics, Eq31AtOneMillisecondCountsEverySampleOnce) {
  // t = k / 1000 for k = 0..280000: 30 000 samples per 30-s segment, 40 000 in the 40-s hold, and
  // the final sample at t = 280 joins the last ramp.
  const WaypointReference ref = make_trapezoid_eq31();
  RunMetrics r(ref.segments());
  for (int k = 0; k <= 280000; ++k) r.add(k / 1000.0, 1.0, 0.0, false, 0.001);
  const auto seg = r.per_segment();
  ASSERT_EQ(seg.size(), 9u);
  std::int64_t total = 0;
  for (std::size_t i = 0; i < seg.size(); ++i) {
    const double length_s = seg[i].segment.end_s - seg[i].segment.start_s;
    const std::int64_t expected =
        static_cast<std::int64_t>(std::lround(length_s * 1000)) + (i + 1 == seg.size() ? 1 : 0);
    EXPECT_EQ(seg[i].values.samples, expected) << i;
    total += seg[i].values.samples;
  }
  EXPECT_EQ(total, r.overall().samples);
  EXPECT_EQ(r.overall().samples, 280001);
}

TEST(RunMetrics, RejectsOverlappingSegments) {
  EXPECT_THROW(RunMetrics({{0.0, 2.0, "a"}, {1.0, 3.0, "b"}}), InvalidArgument);
  EXPECT_THROW(RunMetrics({{2.0, 1.0, "a"}}), InvalidArgument);
  EXPECT_NO_THROW(RunMetrics({}));
}

}  // namespace
}  // namespace duav
