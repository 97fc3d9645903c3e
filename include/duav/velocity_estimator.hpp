#pragma once
// The velocity (and, for the observer, altitude) estimate the controllers see, and its
// parameters (estimator: of the config). A part of the loop (experiment.hpp).

#include "duav/measurement.hpp"

namespace duav {

/// Velocity (and, for the observer, altitude) for the controllers: the rig measures only z, so
/// by default simulation uses the same estimate (a filtered backward difference of the measured
/// altitude). kObserver runs the Luenberger observer of eq. (1), z'' = b tau_u + c, on the
/// applied command: it hands the controller z and z' estimates whose response to one ADC code is
/// set by observer_bandwidth_rad_s, not by the code (docs/controllers.md, "The damped law on a
/// 10-bit altimeter").
struct VelocityEstimatorParams {
  enum class Source { kDifference, kTrueState, kObserver };
  Source source = Source::kDifference;
  double filter_time_constant_s = 0.0;  ///< first-order filter on the difference; 0 = none
  /// kObserver: both observer poles at -observer_bandwidth_rad_s (critically damped).
  double observer_bandwidth_rad_s = 0.0;
  double b_mm_s2_per_us = 0.024674;  ///< kObserver: b and c of eq. (1), from the plant config
  double c_mm_s2 = -0.442705;
};

class VelocityEstimator {
 public:
  explicit VelocityEstimator(VelocityEstimatorParams params) : params_(params) {}
  void reset(double z_mm, double zdot_mm_s);
  double update(const Measurement& m, double dt_s);
  /// The altitude for the controller after the last update or reset: the observer's estimate,
  /// else the measurement itself.
  double altitude_mm() const { return zhat_; }
  /// The command applied from this tick on (tau_u of eq. 1), held until the next update.
  void on_applied(double tau_u_us) { tau_u_ = tau_u_us; }

 private:
  VelocityEstimatorParams params_;
  double last_z_ = 0.0, estimate_ = 0.0, zhat_ = 0.0, tau_u_ = 0.0;
};

}  // namespace duav
