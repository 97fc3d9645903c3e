// Fuzzy sliding-mode feedback control, section 3.3, eq. (14)-(28).
#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "duav/controller.hpp"
#include "duav/fuzzy.hpp"
#include "internal.hpp"

namespace duav {

namespace {

using control_detail::nominal_friction_mm_s2;
using control_detail::require;
using control_detail::usable_dt;

class FsmfcController final : public Controller {
 public:
  explicit FsmfcController(const FsmfcParams& p)
      : p_(p),
        k_schedule_(p.k_schedule),
        delta_schedule_(p.delta_schedule),
        mu_k_(k_schedule_.size()),
        mu_delta_(delta_schedule_.size()) {
    const char* who = "F-SMFC";
    require(std::isfinite(p.xi2_mm_s) && p.xi2_mm_s > 0.0, who, "xi_2 must be > 0 (eq. 19)");
    require(std::isfinite(p.k2_min) && std::isfinite(p.k2_max) && p.k2_min > 0.0 &&
                p.k2_min <= p.k2_max,
            who, "need 0 < k2_min <= k2_max (eq. 16, 25)");
    require(std::isfinite(p.delta2_min) && std::isfinite(p.delta2_max) && p.delta2_min > 0.0 &&
                p.delta2_min <= p.delta2_max,
            who, "need 0 < delta2_min <= delta2_max (eq. 21, 26)");
    require(std::isfinite(p.tolerated_lag_s) && p.tolerated_lag_s >= 0.0, who,
            "tolerated_lag_s must be >= 0");
    control_detail::validate_model(p.model, who);
    reset();
  }

  const char* name() const override { return "fsmfc"; }

  void reset() override {
    integral_mm_s_ = 0.0;
    telemetry_ = ControllerTelemetry{};
    telemetry_.integral = 0.0;
  }

  double update(const ControllerInput& in) override {
    const ControllerModel& m = p_.model;
    const double e2_mm = in.z_mm - in.ref.z_mm;  // eq. (14)
    const double e2dot_mm_s = in.zdot_mm_s - in.ref.zdot_mm_s;

    // Gain scheduling, eq. (25)-(28). The scheduler reads |e2| by default: Table 3's breakpoints
    // are all >= 0, so with the signed error every negative error would fall on the low shoulder.
    const double x = p_.fuzzy_input == FuzzyInput::kAbsError ? std::abs(e2_mm) : e2_mm;
    const double k2 =
        clamp_or_nan(k_schedule_.evaluate_into(x, mu_k_.data()), p_.k2_min, p_.k2_max);
    const double delta2 = clamp_or_nan(delta_schedule_.evaluate_into(x, mu_delta_.data()),
                                       p_.delta2_min, p_.delta2_max);

    // The sliding surface (FsmfcSurface) and the tau_v that makes sigma_2' = -delta_2 phi(sigma_2)
    // of eq. (21) hold on the nominal z'' = tau_v of eq. (23). The integral of eq. (16) is
    // accumulated once per sample (backward Euler) and weighted by this sample's k2.
    integral_mm_s_ += e2_mm * usable_dt(in.dt_s);
    double sigma2_mm_s = 0.0;
    double equivalent_mm_s2 = 0.0;  // -(d/dt of sigma_2 - e2''): the equivalent control's terms
    switch (p_.surface) {
      case FsmfcSurface::kPrinted:  // eq. (16), (24)
        sigma2_mm_s = e2dot_mm_s + k2 * integral_mm_s_;
        equivalent_mm_s2 = k2 * e2_mm;
        break;
      case FsmfcSurface::kDerivative:  // eq. (17)'s sigma_2' = e2'' + k2 e2' and eq. (21)
        sigma2_mm_s = e2dot_mm_s + k2 * e2_mm;
        equivalent_mm_s2 = k2 * e2dot_mm_s;
        break;
      case FsmfcSurface::kDamped: {  // Remark 3's Delta(s) = s + lambda + k2/s, Hurwitz
        const double lambda = fsmfc_damping_lambda(k2, p_.tolerated_lag_s);
        sigma2_mm_s = e2dot_mm_s + lambda * e2_mm + k2 * integral_mm_s_;
        equivalent_mm_s2 = lambda * e2dot_mm_s + k2 * e2_mm;
        break;
      }
    }

    // The reaching term of eq. (21)-(22) with the smooth sign of eq. (19).
    const double smooth_sign = sigma2_mm_s / (std::abs(sigma2_mm_s) + p_.xi2_mm_s);
    const double tau_v_mm_s2 =
        in.ref.zddot_mm_s2 - delta2 * std::abs(sigma2_mm_s) * smooth_sign - equivalent_mm_s2;

    double tau_u_us = tau_v_mm_s2;
    if (p_.mapping == VirtualInputMapping::kInverseDynamics) {
      // Eq. (23) asks for z'' = tau_v; the nominal eq. (1) delivers it with this tau_u (d(t) is
      // not known to the controller).
      const double fb_mm_s2 = nominal_friction_mm_s2(m, p_.compensate_friction, in.zdot_mm_s);
      tau_u_us = (tau_v_mm_s2 - m.c_mm_s2 - fb_mm_s2) / m.b_mm_s2_per_us;
    }

    telemetry_.sigma = sigma2_mm_s;
    telemetry_.integral = integral_mm_s_;
    telemetry_.k = k2;
    telemetry_.delta = delta2;
    telemetry_.tau_v = tau_v_mm_s2;
    copy_degrees(mu_k_, telemetry_.mu_k);
    copy_degrees(mu_delta_, telemetry_.mu_delta);
    return tau_u_us;
  }

  const ControllerTelemetry& telemetry() const override { return telemetry_; }

 private:
  // An undefined schedule (NaN: no rule fired) stays NaN instead of being clamped into a
  // plausible gain; std::clamp would leave it NaN anyway, this makes the intent explicit.
  static double clamp_or_nan(double v, double lo, double hi) {
    return std::isnan(v) ? v : std::clamp(v, lo, hi);
  }

  static void copy_degrees(const std::vector<double>& from, std::array<double, 3>& to) {
    for (std::size_t n = 0; n < to.size(); ++n) {
      to[n] = n < from.size() ? from[n] : ControllerTelemetry::kNaN;
    }
  }

  FsmfcParams p_;
  SugenoSystem k_schedule_;
  SugenoSystem delta_schedule_;
  std::vector<double> mu_k_;
  std::vector<double> mu_delta_;
  double integral_mm_s_ = 0.0;
  ControllerTelemetry telemetry_;
};

}  // namespace

double fsmfc_damping_lambda(double k2_per_s2, double tolerated_lag_s) {
  // Critical damping of Remark 3's Delta(s) s = s^2 + lambda s + k2, raised where needed so that
  // Routh's lambda > T_L k2 for the lagged loop holds twice over.
  return std::max(2.0 * std::sqrt(k2_per_s2), 2.0 * tolerated_lag_s * k2_per_s2);
}

std::unique_ptr<Controller> make_fsmfc(const FsmfcParams& params) {
  return std::make_unique<FsmfcController>(params);
}

}  // namespace duav
