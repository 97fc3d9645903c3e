#pragma once
// The identification experiment file (configs/experiments/identify_*.yaml), parsed once into a
// validated IdentificationSpec. Keys:
//   config: ../sim_fsmfc.yaml      # the experiment config: plant, noise, actuator, sample time
//   set: [noise.std_mm=0.5]        # overrides of that config
//   experiment: {duration_s, prior: {b_mm_s2_per_us, c_mm_s2},
//                stabiliser: {setpoint_mm, more_setpoints_mm, transition_s, lift_time_s,
//                             kp_us_per_mm, ki_us_per_mm_s, kd_us_s_per_mm, ...},
//                excitation: {start_s, prbs: {...}, steps: [[t_s, offset_us], ...]}}
//   fit: {friction: estimate|fixed, friction_force_N (fixed), velocity_half_window_s,
//         sign_confidence, min_speed_mm_s, min_stretch_s, contact_margin_mm,
//         disturbance_frequencies_rad_s: [1.0], term_resolution_mm_s2: 0.5,
//         envelope_speed_mm_s: 50, nonlinear_relative_std_error: 0.5,
//         terms: [thrust_curvature, drag_linear, drag_quadratic, ground_effect, motor_lag]}

#include <optional>
#include <string>
#include <vector>

#include "duav/config.hpp"
#include "duav/identification_experiment.hpp"
#include "duav/identification_fit_params.hpp"

namespace duav {

struct IdentificationSpec {
  std::string source_file;
  std::string config_path;  ///< resolved against the file; empty when it names none
  std::vector<std::string> overrides;
  IdentificationExperimentParams experiment;
  bool prior_given = false;  ///< else the config's controller model is the prior
  FitParams fit;
  std::optional<double> fixed_friction_force_N;  ///< fit.friction: fixed; else the config's
};

/// Parses the file; relative paths resolve against base_dir. Throws ConfigError.
IdentificationSpec parse_identification_spec(const std::string& yaml_text,
                                             const std::string& source_name,
                                             const std::string& base_dir);
IdentificationSpec load_identification_spec(const std::string& path);
/// Fills what the spec takes from the experiment config: the prior (controller model), the
/// stops for the fit, and the fixed friction (plant.friction_force_N / mass).
void complete_from_config(IdentificationSpec& spec, const ExperimentConfig& config);

}  // namespace duav
