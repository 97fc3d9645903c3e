#pragma once
// Helpers shared by the controllers of section 3 (private to src/core/control).

#include <cmath>
#include <string>

#include "duav/controller.hpp"
#include "duav/error.hpp"

namespace duav::control_detail {

/// sign of eq. (10): sign(0) = 0.
inline double sign_eq10(double x) {
  return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0);
}

/// The controller's nominal f_b(z') of eq. (2), -(fbar_b/m) sign(z'), or 0 when not compensated.
inline double nominal_friction_mm_s2(const ControllerModel& model, bool compensate,
                                     double zdot_mm_s) {
  return compensate ? -model.friction_accel_mm_s2 * sign_eq10(zdot_mm_s) : 0.0;
}

inline void require(bool ok, const char* who, const std::string& what) {
  if (!ok) throw InvalidArgument(std::string(who) + ": " + what);
}

inline void validate_model(const ControllerModel& m, const char* who) {
  require(std::isfinite(m.b_mm_s2_per_us) && m.b_mm_s2_per_us > 0.0, who,
          "model b must be finite and > 0 (it is inverted)");
  require(std::isfinite(m.c_mm_s2), who, "model c must be finite");
  require(std::isfinite(m.friction_accel_mm_s2) && m.friction_accel_mm_s2 >= 0.0, who,
          "model friction acceleration must be finite and >= 0");
}

/// dt usable for integration: a non-positive or non-finite step integrates nothing.
inline double usable_dt(double dt_s) {
  return std::isfinite(dt_s) && dt_s > 0.0 ? dt_s : 0.0;
}

}  // namespace duav::control_detail
