#pragma once
// What the identification fit returns (fit_plant_model, identification_fit.hpp): the estimates
// of eq. (1)-(2) and of the named rig-effect terms, each with its standard error, the terms the
// data could not identify with the reason, the covariance, and the fit's quality and curve.

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "duav/identification_fit_params.hpp"

namespace duav {

struct Estimate {
  double value = 0.0;
  double std_error = 0.0;
};

/// One parameter of a rig-effect term (the ground effect has two) with its significance: a
/// two-sided test of "the parameter is 0" at the 5 % level, |value / std_error| > 1.96 (the t
/// distribution with this many degrees of freedom is the normal one to 1e-3).
struct TermEstimate {
  FitParams::Term term = FitParams::Term::kThrustCurvature;
  std::string name;  ///< the config key it fills, e.g. "curvature_mm_s2_per_us2"
  double value = 0.0, std_error = 0.0;
  /// Linear terms: the standard error as a change of z'' at the edge of the rig's envelope
  /// (FitParams::term_resolution_mm_s2), mm/s^2; NaN for the nonlinear parameters, whose test is
  /// the relative standard error.
  double resolution_mm_s2 = 0.0;
  double t_ratio() const { return std_error > 0.0 ? value / std_error : 0.0; }
  bool significant() const { return std::fabs(t_ratio()) > 1.96; }
};

/// A named term the data cannot identify, with the reason (the fit was redone without it).
struct RefusedTerm {
  FitParams::Term term = FitParams::Term::kMotorLag;
  std::string reason;
};

/// d(t) = sine sin(w t) + cosine cos(w t), in mm/s^2, one per fitted frequency.
struct DisturbanceEstimate {
  double frequency_rad_s = 0.0;
  Estimate sine_mm_s2, cosine_mm_s2;
};

struct Stretch {
  std::size_t first = 0, last = 0;    ///< sample indices, inclusive
  int direction = 0;                  ///< sign of z'
  double z0_mm = 0.0, v0_mm_s = 0.0;  ///< fitted initial conditions
};

/// A symmetric matrix, row-major.
struct Covariance {
  std::size_t size = 0;
  std::vector<double> values;
  double operator()(std::size_t i, std::size_t j) const { return values[i * size + j]; }
  std::size_t rows() const { return size; }
};

struct IdentificationResult {
  Estimate b_mm_s2_per_us;
  Estimate c_mm_s2;
  Estimate friction_accel_mm_s2;  ///< F = fbar_b / m; std_error 0 when fixed
  bool friction_estimated = true;
  std::vector<DisturbanceEstimate> disturbance;
  std::vector<TermEstimate> terms;   ///< the parameters of the identified FitParams::terms
  std::vector<RefusedTerm> refused;  ///< the named terms the data could not identify
  /// Covariance of (b, c, F, A_sin1, A_cos1, ..., terms) in parameter_names' order (the F row and
  /// column are zero when F is fixed).
  Covariance covariance;
  std::vector<std::string> parameter_names;
  double residual_std_mm = 0.0;        ///< sqrt(RSS / dof)
  double noise_std_estimate_mm = 0.0;  ///< from second differences of z, independent of the fit
  std::size_t samples_used = 0;
  std::size_t dof = 0;
  double condition_number = 0.0;    ///< of the column-scaled reduced regressor (Jacobian) matrix
  int gauss_newton_iterations = 0;  ///< 0: the model is linear in its parameters
  std::vector<Stretch> stretches;
  /// Per sample: the fitted z (NaN outside the stretches) and the stretch index (-1 outside).
  std::vector<double> fitted_z_mm;
  std::vector<int> stretch_of_sample;
  std::vector<double> velocity_estimate_mm_s;

  /// fbar_b [N] of eq. (2) for a known mass: F [mm/s^2] * m [kg] / 1000.
  Estimate friction_force_N(double mass_kg) const;
  /// The estimate of a term's parameter by its config key, or nullptr.
  const TermEstimate* term(const std::string& name) const;
};

}  // namespace duav
