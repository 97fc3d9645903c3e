#pragma once
// The identification fit: b, c and fbar_b of eq. (1)-(2), and the rig-effect terms an experiment
// names, from a logged experiment, by least squares in the *position* domain (no numerical
// differentiation of noisy z).
//
// Within a stretch of data where the vehicle is airborne and moves in one direction (sign s of
// z' known and constant), the model of docs/model.md,
//
//   z'' = G(z) (g + c + b p + a_2 p^2) - g - k_1 z' - k_2 z'|z'| - s F + d(t)
//
// (p = tau_u, or tau_u behind the motor lag T_m; G = 1 without ground effect; F = fbar_b / m)
// integrates twice from the stretch's start k0 to
//
//   z_k = z0 + v0 (t_k - t_k0) + sum_j theta_j X_jk + Y_k + e_k
//
// where each linear parameter theta_j (b, c, F, a_2, k_1, k_2 and the sine and cosine amplitudes
// of each known d_sys frequency) has for regressor X_j the double integral of what multiplies it
// in z'' (exact for the zero-order-held command: U'' = tau_u; the integral of the measured z for
// k_1; the smoothed z' estimate for k_2), Y the double integral of g (G - 1), and e_k the
// measurement noise (d_s of eq. 3). The nuisance (z0, v0) of every stretch is projected out
// (Frisch-Waugh-Lovell). Without ground effect and motor lag that is ordinary least squares,
// solved by QR; R, h_0 and T_m enter X and Y nonlinearly, and the fit is then separable
// nonlinear least squares solved by Gauss-Newton on the full parameter vector (the linear part
// re-solved at every step). Standard errors are sigma^2 (J'J)^-1 with J the Jacobian (X itself
// when linear) and sigma^2 = RSS / (N - p - 2 J_s), J_s stretches: valid for white measurement
// noise. c and F are separable only across stretches of both directions, b from c only if tau_u
// varies; where the data cannot separate them the fit throws duav::Error saying which and why.
// A named rig-effect term the data do not resolve (FitParams::term_resolution_fraction) is
// refused: dropped from the fit, with the reason in IdentificationResult::refused.

#include <vector>

#include "duav/identification_data.hpp"
#include "duav/identification_fit_params.hpp"
#include "duav/identification_result.hpp"

namespace duav {

/// The least-squares fit described at the top of this header. Throws duav::Error when the data
/// cannot identify b, c and F (no usable stretch, constant tau_u, one direction only, rank
/// deficiency), naming the cause.
IdentificationResult fit_plant_model(const IdentificationData& data, const FitParams& params);

/// Robust estimate of white measurement noise: the median absolute second difference of z,
/// which for smooth motion is the noise's, scaled for a Gaussian (6 sigma^2 per difference).
/// 0 for noise-free quantised data, whose error is not white.
double estimate_noise_std_mm(const std::vector<double>& z_mm);

}  // namespace duav
