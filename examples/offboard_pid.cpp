// The paper's PID (section 3.2, Tables 1 and 3) as an external duav controller in C++, on LCM and
// the generated types alone (docs/offboard.md): the same law as examples/offboard_pid.py.
//
//   duav_run --config configs/sim_offboard_pid.yaml
//            --set 'controller.external.command=[build/examples/offboard_pid]'   (one line)
//
// URL and channel come from DUAV_CONTROLLER_LCM_URL and DUAV_CONTROLLER_CHANNEL (set by duav when
// it starts the controller), else LCM's default URL and DUAV_CONTROL.
#include <lcm/lcm-cpp.hpp>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>

#include "duav/controller_input_t.hpp"
#include "duav/controller_output_t.hpp"

namespace {

constexpr double kL = 1.5, kT = 13.8;                                           // Table 3
constexpr double kKp = 0.3053 * kT / kL, kKi = 0.0787 * kL, kKd = 3.2384 * kL;  // Table 1

class Pid {
 public:
  Pid(lcm::LCM& bus, std::string reply_channel) : bus_(bus), reply_(std::move(reply_channel)) {}

  void on_input(const lcm::ReceiveBuffer*, const std::string&, const duav::controller_input_t* in) {
    // The ping (tick -1) and a resent tick get an answer but change no state.
    if (in->tick >= 0 && in->tick != last_tick_) {
      if (in->tick == 0) integral_ = 0.0;
      const double e = in->z_mm - in->z_d_mm;  // e = z - z_d (eq. 4)
      const double edot = in->zdot_mm_s - in->zdot_d_mm_s;
      const double dt = in->dt_s > 0.0 ? in->dt_s : 0.0;
      // Conditional anti-windup: no integration that pushes further into the last clip.
      const double excess = in->last_tau_u_requested_us - in->last_tau_u_applied_us;
      const int direction = (excess > 0.0) - (excess < 0.0);
      if (!(direction * (-kKi * (e * dt)) > 0.0)) integral_ += e * dt;
      out_.tick = in->tick;
      out_.tau_u_us = -(kKp * e + kKi * integral_ + kKd * edot);
      out_.integral = integral_;
      last_tick_ = in->tick;
    }
    duav::controller_output_t reply = out_;
    reply.tick = in->tick;
    bus_.publish(reply_, &reply);
  }

  duav::controller_output_t out_ = [] {
    duav::controller_output_t o{};
    const double nan = std::numeric_limits<double>::quiet_NaN();
    o.sigma = o.k = o.delta = o.tau_v_mm_s2 = nan;
    for (int i = 0; i < 3; ++i) o.mu_k[i] = o.mu_delta[i] = nan;
    o.kp = kKp;
    o.ki = kKi;
    o.kd = kKd;
    return o;
  }();

 private:
  lcm::LCM& bus_;
  std::string reply_;
  std::int64_t last_tick_ = -1;
  double integral_ = 0.0;
};

std::string env_or(const char* name, const char* fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? v : fallback;
}

}  // namespace

int main() {
  lcm::LCM bus(env_or("DUAV_CONTROLLER_LCM_URL", ""));
  if (!bus.good()) return 1;
  const std::string channel = env_or("DUAV_CONTROLLER_CHANNEL", "DUAV_CONTROL");
  Pid pid(bus, channel + "_REPLY");
  bus.subscribe(channel, &Pid::on_input, &pid);
  while (bus.handle() == 0) {
  }
  return 0;
}
