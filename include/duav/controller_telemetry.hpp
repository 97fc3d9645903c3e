#pragma once
// What a controller reports of its internals each tick (Controller::telemetry(), controller.hpp):
// plain values for the telemetry records, so that a sink needs no controller.

#include <array>
#include <limits>

namespace duav {

/// Live internals for telemetry (CSV, gains_t). Fields a controller does not have stay NaN.
struct ControllerTelemetry {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double sigma = kNaN;                     ///< sliding variable sigma_1 (eq. 5) or sigma_2 (eq. 16)
  double kp = kNaN, ki = kNaN, kd = kNaN;  ///< PID gains
  double integral = kNaN;                  ///< PID integrator state, or int e2 dt of eq. (16)
  double k = kNaN;                         ///< k_1 (SMC) or scheduled k_2 (F-SMFC)
  double delta = kNaN;                     ///< delta_1 (SMC) or scheduled delta_2 (F-SMFC)
  std::array<double, 3> mu_k{kNaN, kNaN, kNaN};      ///< F-SMFC membership degrees for k_2
  std::array<double, 3> mu_delta{kNaN, kNaN, kNaN};  ///< F-SMFC membership degrees for delta_2
  double tau_v = kNaN;                               ///< F-SMFC virtual input of eq. (24), mm/s^2
};

}  // namespace duav
