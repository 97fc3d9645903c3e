#pragma once
// Plausibility of the altitude reading (docs/rig.md, "Failsafes"): a reading that stopped
// changing although the commanded thrust must have moved the vehicle, a reading outside the
// sensor's range, and a change between two readings that no motion of the vehicle can make each end
// the run within a stated number of ticks. The experiment loop runs it for a process that reports
// its sensor's range (the rig); a simulation's sensor is the model's own and is not judged.

#include <cstdint>
#include <string>

namespace duav {

/// `safety.sensor:` of a config, validated once by the config loader.
struct SensorCheckParams {
  /// Changes within this band are noise: the frozen check looks for none larger, and the jump
  /// check allows this much on top of max_speed. At least four times the laser's noise std.
  double noise_band_mm = 2.0;
  /// Frozen: the reading stayed within noise_band_mm of where the stretch began for T seconds
  /// (off the ground) although the mean command over the stretch, u, drives eq. (1) at
  /// a = |b (u - u_hover)| - unmodelled_accel_mm_s2, and no motion under a constant a stays
  /// within a band of 2 noise_band_mm for longer than T: a T^2 / 8 > 2 noise_band_mm (the
  /// least excursion over [0, T] is a T^2 / 8, for the initial velocity -a T / 2).
  /// unmodelled_accel_mm_s2 covers what eq. (1)'s b and c leave out: the disturbance of
  /// eq. (29) (0.5 mm/s^2), friction, an error in hover thrust.
  double unmodelled_accel_mm_s2 = 1.0;
  /// No motion of the vehicle is faster (its fastest, free fall from the 1000-mm top stop, is
  /// 169 mm/s by eq. 1).
  double max_speed_mm_s = 500.0;
};

/// The readings the sensor can give, as measured altitudes: a reading below min_mm or above
/// max_mm is outside its range (Table 5's laser saturates at both ends of 200-1000 mm).
struct SensorRange {
  double min_mm = 0.0;
  double max_mm = 0.0;
};

enum class SensorFault : std::uint8_t { kNone, kFrozen, kOutOfRange, kJump };

class SensorCheck {
 public:
  /// `ground_mm`: at or below this reading the vehicle rests on the ground, where a reading
  /// that does not change is what is expected (landing.touchdown_altitude_mm).
  /// `hover_pwm_us` and `b_mm_s2_per_us`: eq. (1)'s hover thrust and gain, for the frozen check.
  SensorCheck(const SensorCheckParams& params, const SensorRange& range, double ground_mm,
              double sample_time_s, double hover_pwm_us, double b_mm_s2_per_us);
  /// One tick: the reading, whether it is fresh (a stale tick repeats the last one and is not
  /// judged), the PWM commanded this tick, and the time on the process's clock (the wall clock
  /// on the rig), so that a jump is judged over the time that really passed: a host held off
  /// the CPU works off its ticks at once. Returns the first fault seen (then stays there).
  SensorFault update(double z_mm, bool fresh, double pwm_us, double now_s);
  SensorFault fault() const { return fault_; }
  /// Why, with the numbers, for the run's outcome.
  const std::string& reason() const { return reason_; }

 private:
  SensorCheckParams p_;
  SensorRange range_;
  double ground_mm_;
  double dt_;
  double hover_pwm_us_;
  double b_;
  bool have_last_ = false;
  double last_z_ = 0.0;
  double last_fresh_s_ = 0.0;
  std::int64_t ticks_since_fresh_ = 0;
  double anchor_z_ = 0.0;
  std::int64_t stretch_ = 0;  ///< ticks since the stretch began (the reading within the band)
  double cmd_sum_ = 0.0;      ///< the commands that acted during the stretch
  SensorFault fault_ = SensorFault::kNone;
  std::string reason_;
};

}  // namespace duav
