// The fixed command path: tau_u -> PWM -> saturation -> rate limit -> finite check.
#include <algorithm>
#include <cmath>

#include "duav/command_chain.hpp"
#include "duav/error.hpp"

namespace duav {

CommandChain::CommandChain(ActuatorLimits limits) : limits_(limits) {
  if (!(std::isfinite(limits_.tau_esc0_us) && std::isfinite(limits_.pwm_min_us) &&
        std::isfinite(limits_.pwm_max_us) && limits_.pwm_min_us < limits_.pwm_max_us)) {
    throw InvalidArgument("CommandChain: need finite pwm_min < pwm_max");
  }
  if (!(std::isfinite(limits_.max_rate_us_per_s) && limits_.max_rate_us_per_s >= 0.0)) {
    throw InvalidArgument("CommandChain: max_rate must be finite and >= 0 (0 = off)");
  }
  reset(limits_.tau_esc0_us);  // eq. (30): tau_ESC(0) = tau_ESC0
}

void CommandChain::reset(double pwm_us) {
  if (!std::isfinite(pwm_us)) throw InvalidArgument("CommandChain::reset: PWM not finite");
  // Saturation is the hard limit: the previous command the rate limit starts from lies inside it,
  // so a rate-limited command can never leave [pwm_min, pwm_max].
  last_pwm_us_ = std::clamp(pwm_us, limits_.pwm_min_us, limits_.pwm_max_us);
}

CommandOutput CommandChain::process(double tau_u_requested_us, double dt_s) {
  CommandOutput out;
  out.tau_u_requested_us = tau_u_requested_us;

  // Saturation. std::clamp passes NaN through and turns +-Inf into a limit; the finite check
  // below therefore looks at the request itself, so that an infinite request is not disguised as
  // an ordinary saturated command.
  const double pwm_raw_us = limits_.tau_esc0_us + tau_u_requested_us;
  double pwm_us = std::clamp(pwm_raw_us, limits_.pwm_min_us, limits_.pwm_max_us);
  out.saturated = pwm_us != pwm_raw_us && !std::isnan(pwm_raw_us);

  // Rate limit on the saturated command, relative to the last command sent.
  if (limits_.max_rate_us_per_s > 0.0) {
    const double step_us =
        limits_.max_rate_us_per_s * (std::isfinite(dt_s) && dt_s > 0.0 ? dt_s : 0.0);
    const double limited_us = std::clamp(pwm_us, last_pwm_us_ - step_us, last_pwm_us_ + step_us);
    out.rate_limited = limited_us != pwm_us && !std::isnan(pwm_us);
    pwm_us = limited_us;
  }

  // Finite check: a non-finite command never reaches the actuator; the last one is held.
  if (!std::isfinite(tau_u_requested_us) || !std::isfinite(pwm_us)) {
    out.pwm_us = last_pwm_us_;
    out.tau_u_applied_us = last_pwm_us_ - limits_.tau_esc0_us;
    out.saturated = false;
    out.rate_limited = false;
    out.status = CommandStatus::kNonFinite;
    return out;
  }

  out.pwm_us = pwm_us;
  // Unclipped, the request went through unchanged: report it exactly. (tau0 + tau) - tau0 differs
  // from tau by rounding, which anti-windup would otherwise read as a tiny saturation.
  out.tau_u_applied_us =
      out.saturated || out.rate_limited ? pwm_us - limits_.tau_esc0_us : tau_u_requested_us;
  out.status = out.rate_limited ? CommandStatus::kRateLimited
                                : (out.saturated ? CommandStatus::kSaturated : CommandStatus::kOk);
  last_pwm_us_ = pwm_us;
  return out;
}

}  // namespace duav
