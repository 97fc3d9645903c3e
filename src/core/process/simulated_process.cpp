#include <cmath>
#include <utility>

#include "duav/error.hpp"
#include "duav/process.hpp"

namespace duav {

SimulatedProcess::SimulatedProcess(std::unique_ptr<Plant> plant, PlantState initial,
                                   double sample_time_s, NoiseParams noise, std::uint64_t seed)
    : plant_(std::move(plant)),
      initial_(initial),
      sample_time_s_(sample_time_s),
      noise_(noise),
      seed_(seed),
      rng_(seed) {
  if (!plant_) throw InvalidArgument("SimulatedProcess: no plant");
  if (!(sample_time_s_ > 0.0) || !std::isfinite(sample_time_s_)) {
    throw InvalidArgument("SimulatedProcess: the sample time must be positive");
  }
  if (!(noise_.std_mm >= 0.0) || !std::isfinite(noise_.std_mm)) {
    throw InvalidArgument("SimulatedProcess: the noise std must be >= 0");
  }
}

Measurement SimulatedProcess::start() {
  // Same seed, same run: the noise stream restarts with the plant.
  rng_.seed(seed_);
  gauss_.reset();
  tick_ = 0;
  plant_->reset(initial_);
  return measure();
}

Measurement SimulatedProcess::step(double pwm_us) {
  ++tick_;
  // Sample times from the tick count, so that rounding does not accumulate over a long run.
  plant_->advance_to(initial_.t_s + static_cast<double>(tick_) * sample_time_s_, pwm_us);
  return measure();
}

Measurement SimulatedProcess::measure() {
  const PlantState& s = plant_->state();
  Measurement m;
  m.t_s = s.t_s;
  // d_s of eq. (3) corrupts the measurement only; the dynamics never see it.
  m.z_mm = s.sensed_z_mm;
  if (noise_.std_mm > 0.0) m.z_mm += noise_.std_mm * gauss_(rng_);
  m.z_true_mm = s.z_mm;
  m.zdot_true_mm_s = s.zdot_mm_s;
  m.applied_pwm_us = s.applied_pwm_us;
  m.status = SampleStatus::kOk;
  return m;
}

Counters SimulatedProcess::counters() const {
  const IntegratorStats s = plant_->stats();
  return {{"samples", tick_},
          {"integrator_steps", s.steps},
          {"integrator_rhs_evals", s.rhs_evals},
          {"integrator_root_events", s.root_events},
          {"integrator_reinits", s.reinits}};
}

}  // namespace duav
