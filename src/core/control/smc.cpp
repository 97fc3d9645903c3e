// Classical sliding mode control, section 3.1, eq. (4)-(10).
#include <cmath>
#include <memory>

#include "duav/controller.hpp"
#include "internal.hpp"

namespace duav {

namespace {

using control_detail::nominal_friction_mm_s2;
using control_detail::require;
using control_detail::sign_eq10;

class SmcController final : public Controller {
 public:
  explicit SmcController(const SmcParams& p) : p_(p) {
    const char* who = "SMC";
    require(std::isfinite(p.k1_per_s) && p.k1_per_s > 0.0, who,
            "k_1 must be > 0 (Remark 2: s + k_1 Hurwitz)");
    require(std::isfinite(p.delta1_mm_s2) && p.delta1_mm_s2 > 0.0, who,
            "delta_1 must be > 0 (eq. 12)");
    control_detail::validate_model(p.model, who);
    reset();
  }

  const char* name() const override { return "smc"; }

  void reset() override {
    telemetry_ = ControllerTelemetry{};
    telemetry_.k = p_.k1_per_s;
    telemetry_.delta = p_.delta1_mm_s2;
  }

  double update(const ControllerInput& in) override {
    const ControllerModel& m = p_.model;
    const double e1_mm = in.z_mm - in.ref.z_mm;  // eq. (4)
    const double e1dot_mm_s = in.zdot_mm_s - in.ref.zdot_mm_s;
    const double sigma1_mm_s = e1dot_mm_s + p_.k1_per_s * e1_mm;  // eq. (5)
    const double fb_mm_s2 = nominal_friction_mm_s2(m, p_.compensate_friction, in.zdot_mm_s);
    // Eq. (9) without its d(t) term: the disturbance is not measured. delta_1 sign(sigma_1)
    // dominates it instead (|d_sys| = 0.5 < delta_1 = 0.705 mm/s^2 keeps sigma_1 sigma_1' < 0).
    const double switching_mm_s2 = p_.delta1_mm_s2 * sign_eq10(sigma1_mm_s);  // eq. (10)
    const double damping_mm_s2 = p_.k1_per_s * e1dot_mm_s;
    double tau_u_us = 0.0;
    if (p_.inverse_b_scope == InverseGainScope::kWholeLaw) {
      // Solving eq. (7) = eq. (12) for tau: every term is an acceleration, divided by b.
      tau_u_us = (in.ref.zddot_mm_s2 - m.c_mm_s2 - fb_mm_s2 - switching_mm_s2 - damping_mm_s2) /
                 m.b_mm_s2_per_us;
    } else {
      // The literal typesetting of eq. (9): only z_d'' is divided by b.
      tau_u_us = in.ref.zddot_mm_s2 / m.b_mm_s2_per_us - m.c_mm_s2 - fb_mm_s2 - switching_mm_s2 -
                 damping_mm_s2;
    }
    telemetry_.sigma = sigma1_mm_s;
    return tau_u_us;
  }

  const ControllerTelemetry& telemetry() const override { return telemetry_; }

 private:
  SmcParams p_;
  ControllerTelemetry telemetry_;
};

}  // namespace

std::unique_ptr<Controller> make_smc(const SmcParams& params) {
  return std::make_unique<SmcController>(params);
}

}  // namespace duav
