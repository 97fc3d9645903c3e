// See hil_rig.hpp.
#include "hil_rig.hpp"

#include <algorithm>
#include <cmath>

namespace duav::hil {

namespace {
constexpr double kStandardGravity_mm_s2 = 9806.65;
}

double laser_pin_volts(const LaserParams& laser, double z_mm) {
  const double sign = laser.distance_grows_with_altitude ? 1.0 : -1.0;
  const double distance_mm = laser.ground_distance_mm + sign * z_mm;
  const double sensor_v =
      std::clamp((distance_mm - laser.mm_at_zero_v) / laser.mm_per_v, 0.0, laser.output_max_v);
  return sensor_v * laser.adc.divider_ratio;
}

double load_pin_volts(const LoadCellParams& load_cell, double load_kgf) {
  const double sensor_v =
      std::clamp(load_cell.zero_v + load_kgf / load_cell.kgf_per_v, 0.0, load_cell.output_max_v);
  return sensor_v * load_cell.adc.divider_ratio;
}

double thrust_kgf(const PlantParams& plant, double applied_pwm_us) {
  const double accel_mm_s2 =
      plant.b_mm_s2_per_us * (applied_pwm_us - plant.tau_esc0_us) + plant.c_mm_s2;
  return plant.mass_kg * (1.0 + accel_mm_s2 / kStandardGravity_mm_s2);
}

HilRig::HilRig(SimulatedBoard& board, HilParams params)
    : board_(board),
      params_(std::move(params)),
      plant_(make_plant(params_.plant, Disturbance(params_.disturbance), params_.integrator)),
      rng_(params_.seed) {
  PlantState initial = params_.initial;
  initial.t_s = board_.time_s();
  plant_->reset(initial);
  last_.t_s = initial.t_s;
  last_.z_mm = initial.z_mm;
  last_.esc_us = esc_us_;
  // The sensors are live from power-on, before the first plant step.
  last_.laser_v = laser_pin_volts(params_.sensors.laser, initial.sensed_z_mm);
  last_.load_v = load_pin_volts(params_.sensors.load_cell, 0.0);
  last_.laser_code = board_.set_adc_volts(0, last_.laser_v);
  last_.load_code = board_.set_adc_volts(1, last_.load_v);
  board_.every(params_.plant_step_us, [this] { step(); });
}

void HilRig::trace_to(std::FILE* file) {
  trace_ = file;
  if (trace_ != nullptr) {
    std::fputs(
        "t_s,z_mm,zdot_mm_s,pulse_us,esc_us,esc_armed,laser_v,load_v,laser_code,load_code,"
        "last_rx_s\n",
        trace_);
  }
}

void HilRig::update_esc(double t_s) {
  const PulseMeter& meter = board_.esc_signal();
  const EscParams& esc = params_.esc;
  const bool new_pulse = meter.pulses() != seen_pulses_;
  seen_pulses_ = meter.pulses();

  const double last_fall_s =
      meter.last_fall_cycle()
          ? static_cast<double>(*meter.last_fall_cycle()) / SimulatedBoard::kCpuHz
          : 0.0;
  if (t_s - last_fall_s > esc.signal_loss_s) {
    if (esc_armed_) ++stats_.signal_losses;
    esc_armed_ = false;
    idle_since_s_ = -1.0;
    esc_us_ = DUAV_PWM_HARD_MIN_US;
    return;
  }
  if (!new_pulse) return;  // zero-order hold of the last pulse between frames

  double pulse_us = *meter.last_pulse_us();
  ++stats_.pulses;
  if (stats_.pulses == 1) {
    stats_.min_pulse_us = stats_.max_pulse_us = pulse_us;
  } else {
    stats_.min_pulse_us = std::min(stats_.min_pulse_us, pulse_us);
    stats_.max_pulse_us = std::max(stats_.max_pulse_us, pulse_us);
  }
  if (pulse_us < DUAV_PWM_HARD_MIN_US - 0.5 || pulse_us > DUAV_PWM_HARD_MAX_US + 0.5) {
    ++stats_.out_of_range_pulses;
  }
  pulse_us = std::clamp(pulse_us, static_cast<double>(DUAV_PWM_HARD_MIN_US),
                        static_cast<double>(DUAV_PWM_HARD_MAX_US));
  if (pulse_us <= esc.idle_max_us) {
    if (idle_since_s_ < 0.0) idle_since_s_ = t_s;
    if (!esc_armed_ && t_s - idle_since_s_ >= esc.arming_s - 1e-9) {
      esc_armed_ = true;
      ++stats_.esc_armings;
    }
  } else {
    idle_since_s_ = -1.0;
  }
  esc_us_ = esc_armed_ ? pulse_us : static_cast<double>(DUAV_PWM_HARD_MIN_US);
}

void HilRig::step() {
  const double t_s = board_.time_s();
  // The motor followed the ESC's previous output over the step that ends now (zero-order hold).
  plant_->advance_to(t_s, esc_us_);
  update_esc(t_s);
  const PlantState& x = plant_->state();

  const double sensed_z_mm = x.sensed_z_mm + params_.sensors.noise_std_mm * gauss_(rng_);
  const double load_kgf = esc_armed_ ? thrust_kgf(params_.plant, x.applied_pwm_us) : 0.0;
  last_.t_s = t_s;
  last_.z_mm = x.z_mm;
  last_.zdot_mm_s = x.zdot_mm_s;
  last_.pulse_us = board_.esc_signal().last_pulse_us().value_or(0.0);
  last_.esc_us = esc_us_;
  last_.esc_armed = esc_armed_;
  last_.laser_v = laser_pin_volts(params_.sensors.laser, sensed_z_mm);
  last_.load_v = load_pin_volts(params_.sensors.load_cell, load_kgf);
  last_.laser_code = board_.set_adc_volts(0, last_.laser_v);
  last_.load_code = board_.set_adc_volts(1, last_.load_v);
  last_.last_rx_s = board_.last_host_write_s();
  ++stats_.plant_steps;

  if (trace_ != nullptr) {
    std::fprintf(trace_, "%.6f,%.4f,%.4f,%.4f,%.4f,%d,%.5f,%.5f,%u,%u,%.6f\n", last_.t_s,
                 last_.z_mm, last_.zdot_mm_s, last_.pulse_us, last_.esc_us, last_.esc_armed ? 1 : 0,
                 last_.laser_v, last_.load_v, last_.laser_code, last_.load_code, last_.last_rx_s);
  }
}

}  // namespace duav::hil
