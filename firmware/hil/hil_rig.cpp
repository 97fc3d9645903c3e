// See hil_rig.hpp.
#include "hil_rig.hpp"

#include <algorithm>
#include <cmath>

namespace duav::hil {

HilRig::HilRig(SimulatedBoard& board, HilParams params)
    : board_(board),
      params_(std::move(params)),
      plant_(make_plant(params_.plant, Disturbance(params_.disturbance), params_.integrator)),
      calibration_(AdcParams{}, params_.sensors.laser, params_.sensors.load_cell),
      rng_(params_.seed),
      esc_(params_.esc.arming_s, params_.esc.idle_max_us) {
  PlantState initial = params_.initial;
  initial.t_s = board_.time_s();
  plant_->reset(initial);
  last_.t_s = initial.t_s;
  last_.z_mm = initial.z_mm;
  last_.esc_us = esc_.output_us();
  // The sensors are live from power-on, before the first plant step.
  last_.laser_v = calibration_.laser_pin_volts(initial.sensed_z_mm);
  last_.load_v = calibration_.load_pin_volts(0.0);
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
    if (esc_.armed()) ++stats_.signal_losses;
    esc_.disarm();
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
  const bool was_armed = esc_.armed();
  esc_.on_pulse(t_s, pulse_us);
  if (esc_.armed() && !was_armed) ++stats_.esc_armings;
}

void HilRig::step() {
  const double t_s = board_.time_s();
  // The motor followed the ESC's previous output over the step that ends now (zero-order hold).
  plant_->advance_to(t_s, esc_.output_us());
  update_esc(t_s);
  const PlantState& x = plant_->state();

  const double sensed_z_mm = x.sensed_z_mm + params_.sensors.noise_std_mm * gauss_(rng_);
  const double load_kgf =
      esc_.armed() ? load_cell_thrust_kgf(params_.plant, x.applied_pwm_us, x.z_mm) : 0.0;
  last_.t_s = t_s;
  last_.z_mm = x.z_mm;
  last_.zdot_mm_s = x.zdot_mm_s;
  last_.pulse_us = board_.esc_signal().last_pulse_us().value_or(0.0);
  last_.esc_us = esc_.output_us();
  last_.esc_armed = esc_.armed();
  last_.laser_v = calibration_.laser_pin_volts(sensed_z_mm);
  last_.load_v = calibration_.load_pin_volts(load_kgf);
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
