// The identification experiment (include/duav/identification_experiment.hpp): the PRBS, the
// stabiliser-plus-excitation command law and its reference.

#include "duav/identification_experiment.hpp"

#include <cmath>

#include "duav/error.hpp"

namespace duav {

// ---- PRBS ------------------------------------------------------------------------------------

namespace {

/// Feedback taps of maximum-length LFSRs (Xilinx XAPP052, Table 3), by register length.
const std::vector<std::vector<int>>& lfsr_taps() {
  static const std::vector<std::vector<int>> taps{{},
                                                  {},
                                                  {2, 1},
                                                  {3, 2},
                                                  {4, 3},
                                                  {5, 3},
                                                  {6, 5},
                                                  {7, 6},
                                                  {8, 6, 5, 4},
                                                  {9, 5},
                                                  {10, 7},
                                                  {11, 9},
                                                  {12, 6, 4, 1},
                                                  {13, 4, 3, 1},
                                                  {14, 5, 3, 1},
                                                  {15, 14},
                                                  {16, 15, 13, 4},
                                                  {17, 14},
                                                  {18, 11},
                                                  {19, 6, 2, 1},
                                                  {20, 17}};
  return taps;
}

}  // namespace

Prbs::Prbs(PrbsParams params) : params_(params) {
  const int n = params_.order;
  if (n < 2 || n > 20) throw InvalidArgument("Prbs: order must be 2..20");
  if (!(params_.bit_time_s > 0.0)) throw InvalidArgument("Prbs: bit_time_s must be > 0");
  const std::uint32_t full = (1u << n) - 1u;
  std::uint32_t state = params_.seed & full;
  if (state == 0) throw InvalidArgument("Prbs: the seed must be nonzero in its low bits");
  std::uint32_t mask = 0;
  for (int t : lfsr_taps()[static_cast<std::size_t>(n)]) mask |= 1u << (t - 1);
  bits_.resize(full);
  for (std::uint32_t k = 0; k < full; ++k) {
    bits_[k] = (state & 1u) ? 1 : -1;
    const std::uint32_t feedback = static_cast<std::uint32_t>(__builtin_parity(state & mask));
    state = ((state << 1) | feedback) & full;
  }
}

int Prbs::bit(std::int64_t n) const {
  const auto p = static_cast<std::int64_t>(bits_.size());
  return bits_[static_cast<std::size_t>(((n % p) + p) % p)];
}

double Prbs::at(double t_s) const {
  if (params_.amplitude_us == 0.0 || t_s < 0.0) return 0.0;
  // The small offset keeps a sample time that lands on a bit edge (t = k * bit_time up to
  // rounding) on the new bit.
  const auto n = static_cast<std::int64_t>(std::floor(t_s / params_.bit_time_s + 1e-9));
  return params_.amplitude_us * bit(n);
}

// ---- the experiment's controller -------------------------------------------------------------

namespace {

class ExcitationController final : public Controller {
 public:
  explicit ExcitationController(const IdentificationExperimentParams& p)
      : p_(p),
        prbs_(p.excitation.prbs.amplitude_us != 0.0 ? p.excitation.prbs
                                                    : PrbsParams{0.0, 1.0, 2, 1}) {
    if (!(p_.prior.b_mm_s2_per_us > 0.0)) {
      throw InvalidArgument("identification: the prior b must be > 0");
    }
    for (std::size_t i = 1; i < p_.excitation.steps.size(); ++i) {
      if (!(p_.excitation.steps[i].t_s > p_.excitation.steps[i - 1].t_s)) {
        throw InvalidArgument("identification: step times must increase");
      }
    }
  }
  const char* name() const override { return "identification"; }
  void reset() override {
    started_ = false;
    v_filtered_ = 0.0;
    integral_ = 0.0;
  }
  double update(const ControllerInput& in) override {
    const StabiliserParams& s = p_.stabiliser;
    if (!started_) {
      last_z_ = in.z_mm;
      started_ = true;
    } else if (in.dt_s > 0.0) {
      const double raw = (in.z_mm - last_z_) / in.dt_s;
      last_z_ = in.z_mm;
      const double tau = s.velocity_filter_time_constant_s;
      const double alpha = tau > 0.0 ? 1.0 - std::exp(-in.dt_s / tau) : 1.0;
      v_filtered_ += alpha * (raw - v_filtered_);
    }
    const double e = in.z_mm - in.ref.z_mm;
    const double e_dot = v_filtered_ - in.ref.zdot_mm_s;
    if (in.dt_s > 0.0) integral_ += e * in.dt_s;
    // Hover feed-forward from the prior, -c/b (eq. 1 with z'' = 0).
    const double hover = -p_.prior.c_mm_s2 / p_.prior.b_mm_s2_per_us;
    const double u = hover - s.kp_us_per_mm * e - s.ki_us_per_mm_s * integral_ -
                     s.kd_us_s_per_mm * e_dot + excitation(in.t_s);
    tel_.kp = s.kp_us_per_mm;
    tel_.ki = s.ki_us_per_mm_s;
    tel_.kd = s.kd_us_s_per_mm;
    return u;
  }
  const ControllerTelemetry& telemetry() const override { return tel_; }

 private:
  double excitation(double t_s) const {
    const double t = t_s - p_.excitation.start_s;
    if (t < 0.0) return 0.0;
    double offset = 0.0;
    for (const InputStep& st : p_.excitation.steps) {
      if (t + 1e-9 >= st.t_s) offset = st.offset_us;
    }
    return offset + prbs_.at(t);
  }

  IdentificationExperimentParams p_;
  Prbs prbs_;
  ControllerTelemetry tel_;
  bool started_ = false;
  double last_z_ = 0.0;
  double v_filtered_ = 0.0;
  double integral_ = 0.0;  // of z - z_d, mm s
};

}  // namespace

std::unique_ptr<Controller> make_excitation_controller(const IdentificationExperimentParams& p) {
  return std::make_unique<ExcitationController>(p);
}

std::vector<Waypoint> identification_waypoints(const IdentificationExperimentParams& p,
                                               double z0_mm) {
  const StabiliserParams& s = p.stabiliser;
  if (!(s.lift_time_s > 0.0) || !(p.duration_s > s.lift_time_s)) {
    throw InvalidArgument("identification: need 0 < lift_time_s < duration_s");
  }
  // Each setpoint holds for an equal share of the time after the lift; the ramp to the next one
  // takes transition_s out of the end of the previous share.
  const std::size_t n = 1 + s.more_setpoints_mm.size();
  const double share = (p.duration_s - s.lift_time_s) / static_cast<double>(n);
  if (n > 1 && !(s.transition_s > 0.0 && s.transition_s < share)) {
    throw InvalidArgument(
        "identification: the transition between setpoints must be > 0 and shorter than each "
        "setpoint's share of the time");
  }
  std::vector<Waypoint> w{{0.0, z0_mm}, {s.lift_time_s, s.setpoint_mm}};
  double z = s.setpoint_mm;
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const double t_end = s.lift_time_s + share * static_cast<double>(i + 1);
    w.push_back({t_end - s.transition_s, z});
    z = s.more_setpoints_mm[i];
    w.push_back({t_end, z});
  }
  w.push_back({p.duration_s, z});
  return w;
}

}  // namespace duav
