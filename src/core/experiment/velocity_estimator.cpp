// The velocity estimate the controllers see (include/duav/velocity_estimator.hpp).

#include "duav/velocity_estimator.hpp"

#include <cmath>

namespace duav {

void VelocityEstimator::reset(double z_mm, double zdot_mm_s) {
  last_z_ = z_mm;
  zhat_ = z_mm;
  estimate_ = zdot_mm_s;
  tau_u_ = 0.0;
}

double VelocityEstimator::update(const Measurement& m, double dt_s) {
  if (params_.source == VelocityEstimatorParams::Source::kObserver) {
    // Predict over the tick with eq. (1) for the held command (exact for constant
    // acceleration), then correct with gains placing both error poles at -w: the error obeys
    // e'' + 2 w e' + w^2 e = 0 to first order in w dt. One code step q moves z' by at most
    // w q / e (at t = 1/w), and the prediction keeps the observer's lag out of the loop
    // (separation principle), unlike a low-pass on z.
    const double w = params_.observer_bandwidth_rad_s;
    const double a = params_.b_mm_s2_per_us * tau_u_ + params_.c_mm_s2;
    zhat_ += estimate_ * dt_s + 0.5 * a * dt_s * dt_s;
    estimate_ += a * dt_s;
    const double r = m.z_mm - zhat_;
    zhat_ += 2.0 * w * dt_s * r;
    estimate_ += w * w * dt_s * r;
    last_z_ = m.z_mm;
    return estimate_;
  }
  zhat_ = m.z_mm;
  if (params_.source == VelocityEstimatorParams::Source::kTrueState &&
      std::isfinite(m.zdot_true_mm_s)) {
    estimate_ = m.zdot_true_mm_s;
    last_z_ = m.z_mm;
    return estimate_;
  }
  const double raw = (m.z_mm - last_z_) / dt_s;
  last_z_ = m.z_mm;
  const double tau = params_.filter_time_constant_s;
  // Exact discretisation of the first-order filter tau v' = raw - v for a held input.
  const double alpha = tau > 0.0 ? 1.0 - std::exp(-dt_s / tau) : 1.0;
  estimate_ += alpha * (raw - estimate_);
  return estimate_;
}

}  // namespace duav
