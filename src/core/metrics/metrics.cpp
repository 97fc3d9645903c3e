// Streaming tracking metrics. See include/duav/metrics.hpp.
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include "duav/error.hpp"
#include "duav/metrics.hpp"

namespace duav {

std::string saturation_warning(const MetricValues& m) {
  if (!(m.duration_s > 0.0) || !(m.time_saturated_s > kSaturationWarningShare * m.duration_s)) {
    return "";
  }
  char text[200];
  std::snprintf(text, sizeof text,
                "saturated %.1f %% of the run (%.2f s of %.2f s, more than %.0f %%): the command "
                "sits on its PWM limits, a saturation limit cycle rather than tracking",
                100.0 * m.time_saturated_s / m.duration_s, m.time_saturated_s, m.duration_s,
                100.0 * kSaturationWarningShare);
  return text;
}

MetricValues MetricAccumulator::values() const {
  MetricValues v;
  v.samples = n_;
  v.duration_s = duration_;
  if (n_ == 0) return v;
  const double n = static_cast<double>(n_);
  v.rmse_mm = std::sqrt(sum_e2_ / n);
  v.mae_mm = sum_abs_e_ / n;
  v.max_abs_error_mm = max_abs_e_;
  v.iae_mm_s = iae_;
  v.itae_mm_s2 = itae_;
  v.control_effort_us2_s = effort_;
  v.mean_abs_tau_u_us = sum_abs_u_ / n;
  v.chattering_us = tv_;
  v.time_saturated_s = t_sat_;
  return v;
}

RunMetrics::RunMetrics(std::vector<Segment> segments)
    : segments_(std::move(segments)), per_segment_(segments_.size()) {
  for (std::size_t i = 0; i < segments_.size(); ++i) {
    const Segment& s = segments_[i];
    if (!(std::isfinite(s.start_s) && std::isfinite(s.end_s) && s.start_s <= s.end_s)) {
      throw InvalidArgument("RunMetrics: segment " + std::to_string(i + 1) +
                            " needs finite start <= end");
    }
    if (i > 0 && s.start_s < segments_[i - 1].end_s) {
      throw InvalidArgument("RunMetrics: segment " + std::to_string(i + 1) +
                            " overlaps or precedes the previous one");
    }
  }
}

void RunMetrics::add(double t_s, double error_mm, double tau_u_applied_us, bool saturated,
                     double dt_s) {
  overall_.add(t_s, error_mm, tau_u_applied_us, saturated, dt_s);
  if (segments_.empty()) return;
  // The usual sample: inside the segment of the last one (then the search below would not move
  // the cursor and would find it containing t).
  if (const Segment& s = segments_[cursor_]; t_s >= s.start_s && t_s < s.end_s) {
    per_segment_[cursor_].add(t_s - s.start_s, error_mm, tau_u_applied_us, saturated, dt_s);
    return;
  }
  if (!std::isfinite(t_s)) return;

  // Segments are [start, end) except the last, which is closed so that the sample at the end of
  // the reference (t = 280 s for eq. 31) still belongs to it. The cursor follows time; for the
  // usual monotone time it moves at most one step per sample.
  const std::size_t last = segments_.size() - 1;
  auto contains = [&](std::size_t i) {
    const Segment& s = segments_[i];
    return t_s >= s.start_s && (t_s < s.end_s || (i == last && t_s <= s.end_s));
  };
  while (cursor_ < last && t_s >= segments_[cursor_].end_s) ++cursor_;
  while (cursor_ > 0 && t_s < segments_[cursor_].start_s) --cursor_;
  if (!contains(cursor_)) return;  // before the first, in a gap, or past the last segment

  // Per-segment ITAE weights by time since the segment start: a hold after a ramp is scored as
  // its own transient, not by how late in the run it happens.
  per_segment_[cursor_].add(t_s - segments_[cursor_].start_s, error_mm, tau_u_applied_us, saturated,
                            dt_s);
}

std::vector<SegmentMetrics> RunMetrics::per_segment() const {
  std::vector<SegmentMetrics> out;
  out.reserve(segments_.size());
  for (std::size_t i = 0; i < segments_.size(); ++i) {
    out.push_back({segments_[i], per_segment_[i].values()});
  }
  return out;
}

}  // namespace duav
