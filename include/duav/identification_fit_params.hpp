#pragma once
// The settings of the identification fit (fit_plant_model, identification_fit.hpp): which
// parameters it estimates beside eq. (1)'s b and c (friction, known disturbance frequencies, the
// rig-effect terms an experiment names) and how it selects the data.

#include <string>
#include <vector>

namespace duav {

struct FitParams {
  enum class Friction {
    kEstimate,  ///< F is a parameter
    kFixed,     ///< F = fixed_friction_accel_mm_s2, known
  };
  Friction friction = Friction::kEstimate;
  double fixed_friction_accel_mm_s2 = 0.0;
  /// Half-width of the centred local line fit that estimates z' for the direction test (and the
  /// quadratic drag's regressor).
  double velocity_half_window_s = 0.5;
  /// The direction counts as known where |z'| exceeds this many standard errors of its estimate
  /// and min_speed_mm_s.
  double sign_confidence = 5.0;
  double min_speed_mm_s = 0.2;
  double min_stretch_s = 2.0;     ///< shorter stretches are dropped
  double ground_z_mm = 0.0;       ///< samples within contact_margin_mm of either stop are
  double top_stop_z_mm = 1000.0;  ///< dropped (the contact forces are not in eq. 1)
  double contact_margin_mm = 10.0;
  /// Known frequencies of a periodic d_sys (eq. 3; eq. 29 has 1 rad/s): each adds a sine and a
  /// cosine amplitude to the fit, so that the disturbance does not bias b, c and F.
  std::vector<double> disturbance_frequencies_rad_s;
  /// Rig effects (docs/model.md, "Rig effects") to fit beside b, c and F:
  ///   kThrustCurvature  a_2 of A(p) = c + b tau_u + a_2 tau_u^2            (linear)
  ///   kDragLinear       k_1 of D = k_1 z' + k_2 z'|z'|                     (linear)
  ///   kDragQuadratic    k_2 of D, regressor from the smoothed z' estimate  (linear)
  ///   kGroundEffect     R and h_0 of G(z) = 1 / (1 - (R / 4 (z + h_0))^2)  (nonlinear)
  ///   kMotorLag         T_m of T_m p' = tau_u - p                          (nonlinear)
  /// The nonlinear ones make the fit a separable nonlinear least-squares problem (Gauss-Newton);
  /// docs/model.md, "Identifying them".
  enum class Term { kThrustCurvature, kDragLinear, kDragQuadratic, kGroundEffect, kMotorLag };
  std::vector<Term> terms;
  /// The identifiability test of a named term (docs/model.md, "Identifying them"). A linear
  /// term (a_2, k_1, k_2) is refused when its standard error changes z'' by more than
  /// term_resolution_mm_s2 somewhere in the rig's envelope: |tau_u| up to the actuator's range,
  /// |z'| up to envelope_speed_mm_s. A nonlinear one (R, h_0, T_m) is refused when its standard
  /// error exceeds nonlinear_relative_std_error of its estimate, beyond which the linearised
  /// error bar does not describe it.
  double term_resolution_mm_s2 = 0.5;  ///< the amplitude of the paper's d_sys, eq. (29)
  double envelope_speed_mm_s = 50.0;   ///< five times eq. (31)'s fastest ramp, 10 mm/s
  double tau_u_min_us = -580.0;        ///< the actuator's range less tau_ESC0 (the paper's
  double tau_u_max_us = 420.0;         ///< 1000-2000 us about 1580 us); set from the config
  double nonlinear_relative_std_error = 0.5;
};

/// The experiment-file name of a term ("thrust_curvature", "drag_quadratic", ...).
const char* term_key(FitParams::Term term);

}  // namespace duav
