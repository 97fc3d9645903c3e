// Exact discretisation of the linear part of eq. (1)-(3); see include/duav/plant_exact.hpp.
//
// Augmented state w = [z, z', (lag), sin_i, cos_i ..., u, d_held, 1] with
//   z'' = b (thrust - tau0) + c + d_held + sum_i A_i sin_i,   thrust = lag (actuator) or u,
//   lag' = (u - lag)/T (actuator) or (z - lag)/T (sensor),
//   sin_i' = w_i cos_i, cos_i' = -w_i sin_i,   u' = d_held' = 1' = 0,
// so one constant matrix A covers every piece and only u and d_held are set at a piece start.

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "duav/error.hpp"
#include "duav/plant_exact.hpp"
#include "plant_model.hpp"

namespace duav {
namespace {

using detail::DisturbanceSplit;
using detail::ModelConstants;
using detail::PlantLag;

class ExactLinearPlant final : public Plant {
 public:
  ExactLinearPlant(const PlantParams& params, const Disturbance& disturbance)
      : m_(params), d_(disturbance) {
    const bool has_lag = m_.lag != PlantLag::kNone;
    lag_ = has_lag ? 2 : -1;
    sine0_ = has_lag ? 3 : 2;
    const int n_sines = static_cast<int>(d_.sines().size());
    u_ = sine0_ + 2 * n_sines;
    held_ = u_ + 1;
    one_ = u_ + 2;
    n_ = u_ + 3;
    A_ = Eigen::MatrixXd::Zero(n_, n_);
    A_(0, 1) = 1.0;
    if (m_.lag == PlantLag::kActuator) {
      A_(1, lag_) = m_.b;
      A_(lag_, u_) = 1.0 / m_.lag_T;
      A_(lag_, lag_) = -1.0 / m_.lag_T;
    } else {
      A_(1, u_) = m_.b;
      if (m_.lag == PlantLag::kSensor) {
        A_(lag_, 0) = 1.0 / m_.lag_T;
        A_(lag_, lag_) = -1.0 / m_.lag_T;
      }
    }
    A_(1, one_) = m_.c - m_.b * m_.tau0;
    A_(1, held_) = 1.0;
    for (int i = 0; i < n_sines; ++i) {
      const auto& s = d_.sines()[static_cast<std::size_t>(i)];
      const int k = sine0_ + 2 * i;
      A_(1, k) = s.amplitude;
      A_(k, k + 1) = s.omega;
      A_(k + 1, k) = -s.omega;
    }
    w_ = Eigen::VectorXd::Zero(n_);
    tmp_ = Eigen::VectorXd::Zero(n_);
    reset(detail::default_state(m_));
  }

  void reset(const PlantState& initial) override {
    detail::check_initial_state(m_, initial);
    t_ = initial.t_s;
    w_.setZero();
    w_(0) = initial.z_mm;
    w_(1) = initial.zdot_mm_s;
    if (m_.lag == PlantLag::kActuator) w_(lag_) = initial.applied_pwm_us;
    if (m_.lag == PlantLag::kSensor) w_(lag_) = initial.sensed_z_mm;
    w_(u_) = initial.applied_pwm_us;
    w_(one_) = 1.0;
    stats_ = IntegratorStats{};
    publish();
  }

  void advance_to(double t_end_s, double commanded_pwm_us) override {
    if (!std::isfinite(t_end_s) || !std::isfinite(commanded_pwm_us) || t_end_s < t_) {
      throw InvalidArgument("Plant::advance_to: time must be finite and not decrease");
    }
    if (t_end_s == t_) return;
    double t = t_;
    while (t < t_end_s) {
      const double t1 = std::min(t_end_s, d_.next_switch_after(t));
      w_(u_) = commanded_pwm_us;
      w_(held_) = d_.held(t);
      // Re-seed the oscillators from the exact phase so that no rounding drift accumulates.
      for (std::size_t i = 0; i < d_.sines().size(); ++i) {
        const auto& s = d_.sines()[i];
        const int k = sine0_ + 2 * static_cast<int>(i);
        w_(k) = std::sin(s.omega * t + s.phase);
        w_(k + 1) = std::cos(s.omega * t + s.phase);
      }
      propagate(t1 - t);
      ++stats_.steps;
      t = t1;
    }
    t_ = t_end_s;
    publish();
    if (w_(0) < m_.ground || w_(0) > m_.top) {
      throw Error("exact linear plant: z = " + std::to_string(w_(0)) + " mm at t = " +
                  std::to_string(t_) + " s is outside the stops, where the linear model ends");
    }
  }

  const PlantState& state() const override { return state_; }
  IntegratorStats stats() const override { return stats_; }

 private:
  // w <- expm(A tau) w. Sample lengths computed as t_{k+1} - t_k differ by rounding from one
  // sample to the next; expm(A tau) = expm(A tau_c) (I + A (tau - tau_c)) + O((tau - tau_c)^2)
  // reuses a cached exponential at no loss of accuracy for |tau - tau_c| <= 1e-9 tau_c.
  void propagate(double tau) {
    for (auto& [tau_c, phi] : cache_) {
      if (std::abs(tau - tau_c) <= 1e-9 * tau_c) {
        tmp_.noalias() = A_ * w_;
        tmp_ = w_ + (tau - tau_c) * tmp_;
        w_.noalias() = phi * tmp_;
        return;
      }
    }
    Eigen::MatrixXd phi = (A_ * tau).exp();
    tmp_ = w_;
    w_.noalias() = phi * tmp_;
    if (cache_.size() >= 8) cache_.erase(cache_.begin());
    cache_.emplace_back(tau, std::move(phi));
  }

  void publish() {
    state_.t_s = t_;
    state_.z_mm = w_(0);
    state_.zdot_mm_s = w_(1);
    state_.applied_pwm_us = m_.lag == PlantLag::kActuator ? w_(lag_) : w_(u_);
    state_.sensed_z_mm = m_.lag == PlantLag::kSensor ? w_(lag_) : w_(0);
    state_.mode = PlantMode::kFree;
  }

  ModelConstants m_;
  DisturbanceSplit d_;
  int lag_ = -1, sine0_ = 2, u_ = 0, held_ = 0, one_ = 0, n_ = 0;
  Eigen::MatrixXd A_;
  Eigen::VectorXd w_;
  Eigen::VectorXd tmp_;  // scratch, so that a sample allocates nothing
  std::vector<std::pair<double, Eigen::MatrixXd>> cache_;
  double t_ = 0.0;
  PlantState state_;
  IntegratorStats stats_;
};

}  // namespace

std::unique_ptr<Plant> make_exact_linear_plant(const PlantParams& params,
                                               const Disturbance& disturbance) {
  if (params.friction_force_N != 0.0) {
    throw InvalidArgument(
        "make_exact_linear_plant: the exact discretisation has no friction (friction_force_N = " +
        std::to_string(params.friction_force_N) + " N)");
  }
  if (!(params.lag.time_constant_s > 0.0)) {
    throw InvalidArgument("make_exact_linear_plant: the lag time constant must be positive");
  }
  if (params.effects.any()) {
    throw InvalidArgument(
        "make_exact_linear_plant: the exact discretisation is eq. (1) alone, without rig effects");
  }
  return std::make_unique<ExactLinearPlant>(params, disturbance);
}

}  // namespace duav
