#pragma once
// The one fixed path every command takes (libfranka's control loop):
//   controller -> saturation -> rate limit -> finite check -> actuator.
// Saturation and rate limiting are normal operation and reported as status; a non-finite command
// never reaches the actuator (the last finite command is held and the status says so).

#include <cstdint>

namespace duav {

struct ActuatorLimits {
  double tau_esc0_us = 1580.0;  ///< tau_ESC = tau_ESC0 + tau_u, eq. (30)
  double pwm_min_us = 1000.0;
  double pwm_max_us = 2000.0;
  double max_rate_us_per_s = 0.0;  ///< 0 = no rate limit
};

enum class CommandStatus : std::uint8_t {
  kOk,
  kSaturated,    ///< clipped to [pwm_min, pwm_max]
  kRateLimited,  ///< clipped by max_rate (possibly also saturated)
  kNonFinite,    ///< the controller returned NaN/Inf; the previous command was held
};

struct CommandOutput {
  double tau_u_requested_us = 0.0;  ///< what the controller asked for
  double tau_u_applied_us = 0.0;    ///< after the chain, = pwm_us - tau_esc0
  double pwm_us = 0.0;              ///< tau_ESC sent to the actuator
  bool saturated = false;
  bool rate_limited = false;
  CommandStatus status = CommandStatus::kOk;
};

class CommandChain {
 public:
  explicit CommandChain(ActuatorLimits limits);
  /// Sets the previous command (for the rate limit and the non-finite hold).
  void reset(double pwm_us);
  CommandOutput process(double tau_u_requested_us, double dt_s);
  const ActuatorLimits& limits() const { return limits_; }
  double last_pwm_us() const { return last_pwm_us_; }

 private:
  ActuatorLimits limits_;
  double last_pwm_us_;
};

}  // namespace duav
