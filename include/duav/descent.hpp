#pragma once
// The controlled descent (docs/rig.md, "Landing"), written once: the experiment loop flies it
// after every run on a process that must land (the rig) and after every abort, and
// RigProcess::safe_stop flies the same law when the loop cannot (an exception mid-flight).
//
// The law is a sink-rate loop on the measured altitude, through eq. (1) z'' = b tau_u + c:
//
//   v      = (z_k - z_{k-N}) / (N dt)            velocity over the last velocity_window_s
//   u      = u_hover + K_v (-v_sink - v)          K_v = landing.velocity_gain_us_per_mm_s
//   u_lo   = max(pwm_min, u_hover - floor_below_hover_us)           the floor
//   u_hi   = v < -v_sink ? min(pwm_max, u_hover + brake_above_hover_us) : u_hover
//   PWM    = clamp(u, u_lo, u_hi)
//
// so the thrust exceeds hover only to brake a sink faster than v_sink; a vehicle that climbs
// (v > 0 > -v_sink) always gets less than hover thrust, and one that cannot be measured (an
// implausible or absent reading) gets the floor: a net downward acceleration, never a climb.
// The floor bounds that acceleration to b x floor_below_hover_us, so the vehicle is not dropped.
// Landed = touchdown_time_s worth of trusted readings at or below touchdown_altitude_mm, none
// above it in between (ticks without a trusted reading neither count nor restart); then
// the ESC minimum, and the caller disarms. Without a detected landing the descent ends after
// max_duration_s (the timeout), also at the ESC minimum.

#include <cstdint>
#include <vector>

namespace duav {

/// The `landing:` section of a config, validated once by the config loader. The defaults and
/// their reasons are in docs/rig.md, "Landing".
struct LandingParams {
  double sink_rate_mm_s = 30.0;             ///< v_sink: the sink-rate limit
  double velocity_gain_us_per_mm_s = 20.0;  ///< K_v
  double floor_below_hover_us = 300.0;      ///< the floor, below hover thrust
  double brake_above_hover_us = 100.0;      ///< headroom above hover to brake a fast sink
  double velocity_window_s = 0.2;           ///< baseline of the velocity difference
  double touchdown_altitude_mm = 5.0;       ///< at or below: on the ground
  double touchdown_time_s = 0.5;            ///< on the ground this long: landed
  double max_duration_s = 60.0;             ///< the timeout
};

/// What the descent knows of the vehicle besides its own keys.
struct DescentVehicle {
  double hover_pwm_us = 1597.94;  ///< tau_ESC0 + (-c / b), the equilibrium of eq. (1)
  double pwm_min_us = 1000.0;
  double pwm_max_us = 2000.0;
  double sample_time_s = 0.002;
};

enum class DescentEnd : std::uint8_t {
  kFlying,   ///< not done yet
  kLanded,   ///< touchdown detected
  kTimeout,  ///< max_duration_s passed without a detected touchdown
};

const char* to_string(DescentEnd end);

struct DescentCommand {
  double pwm_us = 0.0;
  double zdot_mm_s = 0.0;  ///< the descent's velocity estimate
  bool done = false;       ///< pwm_us is the ESC minimum and the caller disarms now
  DescentEnd end = DescentEnd::kFlying;
};

class Descent {
 public:
  Descent(const LandingParams& params, const DescentVehicle& vehicle);

  /// Begins a descent; zdot_mm_s is the best velocity estimate at hand (0 if none), which
  /// fills the velocity window's history until real samples replace it.
  void start(double zdot_mm_s);
  /// One tick: the newest reading and whether it can be believed (fresh and plausible). Returns
  /// the command to send now. After a `done` command the descent stays done.
  DescentCommand update(double z_mm, bool trusted);

  /// Commands issued since start().
  std::int64_t ticks() const { return ticks_; }
  DescentEnd end() const { return end_; }
  std::int64_t max_ticks() const { return max_ticks_; }
  std::int64_t touchdown_ticks() const { return touchdown_ticks_; }

 private:
  LandingParams p_;
  DescentVehicle v_;
  std::int64_t window_;
  std::int64_t touchdown_ticks_;
  std::int64_t max_ticks_;
  std::vector<double> history_;  ///< the last window_ + 1 trusted altitudes, a ring
  std::size_t head_ = 0;
  bool primed_ = false;
  double zdot0_ = 0.0;
  double last_trusted_z_ = 0.0;
  std::int64_t ticks_ = 0;
  std::int64_t ground_run_ = 0;
  DescentEnd end_ = DescentEnd::kFlying;
};

}  // namespace duav
