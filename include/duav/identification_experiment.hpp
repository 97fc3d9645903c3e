#pragma once
// The identification experiment: the command law that duav_run --identify flies (a light
// stabiliser that keeps the vehicle in the air plus an excitation of PRBS and steps in tau_u),
// its PRBS, and the reference it tracks (docs/model.md, "Identifying them").

#include <cstdint>
#include <memory>
#include <vector>

#include "duav/controller.hpp"
#include "duav/reference.hpp"

namespace duav {

/// Maximum-length pseudo-random binary sequence from a Fibonacci LFSR of `order` bits: period
/// 2^order - 1 bits, 2^(order-1) of them ones. Values +-amplitude_us, one bit per bit_time_s.
struct PrbsParams {
  double amplitude_us = 0.0;  ///< 0 = no PRBS
  double bit_time_s = 1.0;
  int order = 9;           ///< 2..20
  std::uint32_t seed = 1;  ///< initial register, nonzero in its low `order` bits
};

class Prbs {
 public:
  explicit Prbs(PrbsParams params);  ///< throws InvalidArgument on a bad order or seed
  /// +1 or -1 for bit n (periodic).
  int bit(std::int64_t n) const;
  /// The signal at time t_s after the start: +-amplitude_us, held for bit_time_s.
  double at(double t_s) const;
  std::size_t period() const { return bits_.size(); }

 private:
  PrbsParams params_;
  std::vector<std::int8_t> bits_;
};

/// An offset added to tau_u from t_s on (until the next step).
struct InputStep {
  double t_s = 0.0;
  double offset_us = 0.0;
};

/// The light PID loop that keeps the vehicle in the air and inside the rig while the excitation
/// runs: tau_u = u_hover - kp (z - z_d) - ki integral(z - z_d) - kd v, with v a
/// first-order-filtered difference of the measured z. The filter keeps the measurement noise from
/// feeding back into the command at the sample rate, which would correlate the regressors with
/// the noise. The integral (default off) holds the setpoints where the thrust depends on the
/// height (the ground effect), which a PD would leave offset by g (G(z) - 1) / (b kp).
struct StabiliserParams {
  double setpoint_mm = 300.0;
  double lift_time_s = 30.0;  ///< the first setpoint is reached by a ramp from the initial altitude
  double kp_us_per_mm = 0.5;
  double ki_us_per_mm_s = 0.0;
  double kd_us_s_per_mm = 10.0;
  double velocity_filter_time_constant_s = 0.5;
  /// Further setpoints visited in turn after the first (empty: hold setpoint_mm): the time after
  /// the lift is shared equally among all of them, each reached by a ramp of transition_s.
  std::vector<double> more_setpoints_mm;
  double transition_s = 5.0;
};

struct ExcitationParams {
  double start_s = 40.0;  ///< the excitation is added from here on
  PrbsParams prbs{20.0, 1.0, 9, 1};
  std::vector<InputStep> steps;  ///< times relative to start_s
};

struct IdentificationExperimentParams {
  double duration_s = 300.0;
  /// Prior guess of the model for the hover command -c/b (the values being identified).
  ControllerModel prior;
  StabiliserParams stabiliser;
  ExcitationParams excitation;
};

/// The experiment's command law as a duav::Controller: hover feed-forward from the prior, the
/// stabiliser on the loop's reference, plus the excitation. Name "identification".
std::unique_ptr<Controller> make_excitation_controller(const IdentificationExperimentParams& p);

/// The reference the stabiliser tracks: a ramp from z0_mm to the setpoint over lift_time_s, a
/// hold, and a ramp of transition_s to each further setpoint, until duration_s.
std::vector<Waypoint> identification_waypoints(const IdentificationExperimentParams& p,
                                               double z0_mm);

}  // namespace duav
