// Table 1 of the paper: the Ziegler-Nichols style tuning used for the PID of Table 3.
#include <cmath>

#include "duav/controller.hpp"
#include "duav/error.hpp"

namespace duav {

PidGains ziegler_nichols_table1(double delay_L_s, double time_constant_T_s) {
  if (!(std::isfinite(delay_L_s) && delay_L_s > 0.0) ||
      !(std::isfinite(time_constant_T_s) && time_constant_T_s > 0.0)) {
    throw InvalidArgument("ziegler_nichols_table1: L and T must be finite and > 0");
  }
  // Table 1 prints tolerances (+-10 %, +-5 %, +-10 %); these are the nominal values. With
  // L = 1.5 s and T = 13.8 s they round to Table 3's 2.809, 0.118 and 4.858.
  PidGains g;
  g.kp = 0.3053 * time_constant_T_s / delay_L_s;
  g.ki = 0.0787 * delay_L_s;
  g.kd = 3.2384 * delay_L_s;
  return g;
}

}  // namespace duav
