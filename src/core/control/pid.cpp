// PID of section 3.2 in parallel form, tau_u = -(K_p e + K_I int e dt + K_D e'), e = z - z_d.
// The minus sign follows from e = z - z_d (eq. 4): a vehicle below the reference (e < 0) must
// receive more thrust.
#include <cmath>
#include <memory>

#include "duav/controller.hpp"
#include "internal.hpp"

namespace duav {

namespace {

using control_detail::require;
using control_detail::usable_dt;

class PidController final : public Controller {
 public:
  explicit PidController(const PidParams& p) : p_(p) {
    const char* who = "PID";
    require(std::isfinite(p.kp_us_per_mm) && p.kp_us_per_mm >= 0.0, who, "K_p must be >= 0");
    require(std::isfinite(p.ki_us_per_mm_s) && p.ki_us_per_mm_s >= 0.0, who, "K_I must be >= 0");
    require(std::isfinite(p.kd_us_s_per_mm) && p.kd_us_s_per_mm >= 0.0, who, "K_D must be >= 0");
    require(std::isfinite(p.derivative_filter_time_constant_s) &&
                p.derivative_filter_time_constant_s >= 0.0,
            who, "the derivative filter time constant must be >= 0");
    require(p.anti_windup != AntiWindup::kBackCalculation ||
                (std::isfinite(p.back_calculation_time_s) && p.back_calculation_time_s > 0.0),
            who, "the back-calculation time T_t must be > 0");
    if (p.hover_feedforward) control_detail::validate_model(p.model, who);
    reset();
  }

  const char* name() const override { return "pid"; }

  void reset() override {
    integral_mm_s_ = 0.0;
    filtered_rate_mm_s_ = 0.0;
    filter_primed_ = false;
    last_dt_s_ = 0.0;
    last_requested_us_ = 0.0;
    saturation_direction_ = 0;
    telemetry_ = ControllerTelemetry{};
    telemetry_.kp = p_.kp_us_per_mm;
    telemetry_.ki = p_.ki_us_per_mm_s;
    telemetry_.kd = p_.kd_us_s_per_mm;
    telemetry_.integral = 0.0;
  }

  double update(const ControllerInput& in) override {
    const double dt_s = usable_dt(in.dt_s);
    const double e_mm = in.z_mm - in.ref.z_mm;
    // e' from the velocity estimate the loop supplies, e' = z' - z_d' with the analytic z_d':
    // no derivative kick at reference corners beyond the true change of slope, and the same
    // estimate the SMC and F-SMFC use (no second differentiator inside the controller).
    const double edot_mm_s = in.zdot_mm_s - in.ref.zdot_mm_s;

    // Integrator, backward Euler (the current sample's error is included). The change it would
    // make to the command is -K_I e dt; kConditional drops it while the last command was
    // clipped and this change would push further into the same limit.
    const double integral_step_mm_s = e_mm * dt_s;
    const double command_step_us = -p_.ki_us_per_mm_s * integral_step_mm_s;
    const bool freeze =
        p_.anti_windup == AntiWindup::kConditional && saturation_direction_ * command_step_us > 0.0;
    if (!freeze) integral_mm_s_ += integral_step_mm_s;

    // Derivative term through 1/(T_f s + 1), discretised exactly for a held input
    // (alpha = 1 - exp(-dt/T_f)). The filter starts at the first raw value so that it does not
    // invent a transient of its own after a reset.
    double rate_mm_s = edot_mm_s;
    const double tf_s = p_.derivative_filter_time_constant_s;
    if (tf_s > 0.0) {
      if (!filter_primed_) {
        filtered_rate_mm_s_ = edot_mm_s;
        filter_primed_ = true;
      } else {
        const double alpha = -std::expm1(-dt_s / tf_s);
        filtered_rate_mm_s_ += alpha * (edot_mm_s - filtered_rate_mm_s_);
      }
      rate_mm_s = filtered_rate_mm_s_;
    }

    double tau_u_us = -(p_.kp_us_per_mm * e_mm + p_.ki_us_per_mm_s * integral_mm_s_ +
                        p_.kd_us_s_per_mm * rate_mm_s);
    if (p_.hover_feedforward) tau_u_us += -p_.model.c_mm_s2 / p_.model.b_mm_s2_per_us;

    last_dt_s_ = dt_s;
    last_requested_us_ = tau_u_us;
    telemetry_.integral = integral_mm_s_;
    return tau_u_us;
  }

  void on_applied(double tau_u_applied_us) override {
    // Any difference between request and application (saturation or rate limit) counts.
    const double excess_us = last_requested_us_ - tau_u_applied_us;
    if (!std::isfinite(excess_us)) {
      saturation_direction_ = 0;
      return;
    }
    saturation_direction_ = excess_us > 0.0 ? 1 : (excess_us < 0.0 ? -1 : 0);
    if (p_.anti_windup == AntiWindup::kBackCalculation && p_.ki_us_per_mm_s > 0.0) {
      // Astrom-Hagglund tracking for u_I = -K_I I: du_I/dt = -K_I e + (applied - requested)/T_t,
      // i.e. dI/dt gains (requested - applied) / (K_I T_t). It bleeds the integrator toward the
      // value at which the request equals what the actuator can deliver.
      integral_mm_s_ += excess_us * last_dt_s_ / (p_.ki_us_per_mm_s * p_.back_calculation_time_s);
      telemetry_.integral = integral_mm_s_;
    }
  }

  const ControllerTelemetry& telemetry() const override { return telemetry_; }

 private:
  PidParams p_;
  double integral_mm_s_ = 0.0;
  double filtered_rate_mm_s_ = 0.0;
  bool filter_primed_ = false;
  double last_dt_s_ = 0.0;
  double last_requested_us_ = 0.0;
  int saturation_direction_ = 0;
  ControllerTelemetry telemetry_;
};

}  // namespace

std::unique_ptr<Controller> make_pid(const PidParams& params) {
  return std::make_unique<PidController>(params);
}

}  // namespace duav
