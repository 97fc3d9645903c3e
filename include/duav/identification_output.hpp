#pragma once
// The outputs of duav_run --identify: the plant_identified.yaml section, identification.csv and
// identification.json, and the truth of a simulated experiment to compare the estimates with.

#include <optional>
#include <string>
#include <vector>

#include "duav/config.hpp"
#include "duav/counters.hpp"
#include "duav/identification_data.hpp"
#include "duav/identification_result.hpp"

namespace duav {

/// A `plant:` YAML section holding the identified b, c and fbar_b (mass as given) and the
/// identified rig-effect terms as plant.effects, commented with the standard errors, the
/// significance tests and the refused terms, for a config.
std::string identified_plant_yaml(const IdentificationResult& result, double mass_kg,
                                  const std::string& provenance);

/// The parameters a simulation really used, to compare with (simulated data only).
struct TruePlant {
  double b_mm_s2_per_us = 0.0, c_mm_s2 = 0.0, friction_accel_mm_s2 = 0.0;
  /// The sine and cosine amplitudes of d_sys at each fitted frequency (0 where it has none).
  std::vector<DisturbanceEstimate> disturbance;
  RigEffects effects;
};

/// The truth of a simulated experiment: the config's plant and its disturbance terms at the
/// fitted frequencies (a sine term A sin(w t + phi) is A cos(phi) sin + A sin(phi) cos).
TruePlant true_plant_of(const ExperimentConfig& config, const std::vector<double>& frequencies);

/// The true value of a term's parameter (by its config key, TermEstimate::name): 0 for an
/// effect the plant does not have (R = 0: no ground effect); nullopt for an unknown key.
std::optional<double> true_term_value(const TruePlant& truth, const std::string& name);

/// Writes identification.csv (t_s, z_mm, tau_u_us, valid, z_true_mm, zdot_estimate_mm_s,
/// stretch, z_fit_mm, residual_mm), identification.json (estimates, standard errors,
/// covariance, fit quality, refused terms, and with `truth` the true values and z-scores) and
/// plant_identified.yaml into `dir` (created). Throws duav::Error when a file cannot be written.
void write_identification_outputs(const std::string& dir, const IdentificationData& data,
                                  const IdentificationResult& result, double mass_kg,
                                  const std::string& provenance,
                                  const std::optional<TruePlant>& truth,
                                  const Counters& process_counters = {});

/// The recorded data alone, without fit columns (when a fit fails, for inspection), as
/// <dir>/<file_name>.
void write_identification_data(const std::string& dir, const IdentificationData& data,
                               const std::string& file_name = "identification.csv");

}  // namespace duav
