#pragma once
// Streaming tracking metrics: constant memory, one update per control sample. RMSE is the
// figure of Table 4.

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "duav/reference.hpp"

namespace duav {

struct MetricValues {
  std::int64_t samples = 0;
  double duration_s = 0.0;
  double rmse_mm = 0.0;  ///< sqrt(mean e^2), Table 4
  double mae_mm = 0.0;   ///< mean |e|
  double max_abs_error_mm = 0.0;
  double iae_mm_s = 0.0;              ///< sum |e| dt
  double itae_mm_s2 = 0.0;            ///< sum t |e| dt
  double control_effort_us2_s = 0.0;  ///< sum tau_u^2 dt (applied command)
  double mean_abs_tau_u_us = 0.0;
  /// Total variation sum |tau_u[k] - tau_u[k-1]| of the applied command.
  double chattering_us = 0.0;
  double time_saturated_s = 0.0;
};

/// A run whose command sat on a PWM limit for more than this share of its duration is reported
/// as a probable saturation limit cycle (docs/controllers.md, "Metrics"): a tracking loop touches
/// the limits only at the corners of its reference (eq. 31 costs the damped F-SMFC 2.4 % of the
/// run, PID and SMC nothing), a relay limit cycle sits on them (the printed F-SMFC: 76 %).
constexpr double kSaturationWarningShare = 0.05;

/// "saturated X % of the run (N s of M s): ..." when m's time saturated exceeds
/// kSaturationWarningShare of its duration, else "".
std::string saturation_warning(const MetricValues& m);

/// Accumulates one metric set.
class MetricAccumulator {
 public:
  void add(double t_s, double error_mm, double tau_u_applied_us, bool saturated, double dt_s);
  MetricValues values() const;

 private:
  std::int64_t n_ = 0;
  double sum_e2_ = 0, sum_abs_e_ = 0, max_abs_e_ = 0, iae_ = 0, itae_ = 0, effort_ = 0,
         sum_abs_u_ = 0, tv_ = 0, t_sat_ = 0, duration_ = 0;
  double last_u_ = 0;
  bool has_last_u_ = false;
};

inline void MetricAccumulator::add(double t_s, double error_mm, double tau_u_applied_us,
                                   bool saturated, double dt_s) {
  const double abs_e = std::abs(error_mm);
  ++n_;
  sum_e2_ += error_mm * error_mm;
  sum_abs_e_ += abs_e;
  // A NaN error must poison the maximum as it poisons the sums; std::max would drop it.
  if (abs_e > max_abs_e_ || std::isnan(abs_e)) max_abs_e_ = abs_e;
  // Rectangle rule with the sample value held over its interval, as the ZOH loop applies it.
  iae_ += abs_e * dt_s;
  itae_ += t_s * abs_e * dt_s;
  effort_ += tau_u_applied_us * tau_u_applied_us * dt_s;
  sum_abs_u_ += std::abs(tau_u_applied_us);
  if (has_last_u_) tv_ += std::abs(tau_u_applied_us - last_u_);
  last_u_ = tau_u_applied_us;
  has_last_u_ = true;
  if (saturated) t_sat_ += dt_s;
  duration_ += dt_s;
}

struct SegmentMetrics {
  Segment segment;
  MetricValues values;
};

/// Whole-run metrics plus one set per reference segment. A sample belongs to the segment with
/// start <= t < end (the last segment also takes t == end); samples outside every segment count
/// only overall. Per-segment ITAE weights |e| by the time since the segment start.
class RunMetrics {
 public:
  explicit RunMetrics(std::vector<Segment> segments);
  void add(double t_s, double error_mm, double tau_u_applied_us, bool saturated, double dt_s);
  MetricValues overall() const { return overall_.values(); }
  std::vector<SegmentMetrics> per_segment() const;

 private:
  std::vector<Segment> segments_;
  MetricAccumulator overall_;
  std::vector<MetricAccumulator> per_segment_;
  std::size_t cursor_ = 0;
};

}  // namespace duav
