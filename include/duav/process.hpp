#pragma once
// What the experiment loop drives: a simulated plant or the real rig. The loop sees only this
// interface, so the same controller code runs in simulation and on the rig.

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "duav/counters.hpp"
#include "duav/measurement.hpp"
#include "duav/sensor_check.hpp"

#include "duav/plant.hpp"

namespace duav {

class Process {
 public:
  virtual ~Process() = default;
  /// Brings the process to t = 0 and returns the first measurement.
  virtual Measurement start() = 0;
  /// Applies pwm_us for one sample period and returns the measurement at the next tick. The
  /// process owns time: a simulation integrates one period; the rig sends the command at once and
  /// waits for the next tick's absolute deadline (duav::Pacer) before reading its telemetry.
  virtual Measurement step(double pwm_us) = 0;
  /// Commands the safest state available (ESC at minimum, disarmed). Never throws.
  virtual void safe_stop() noexcept = 0;
  virtual double sample_time_s() const = 0;
  /// Named counters for summary.json (integrator work, link errors, ...).
  virtual Counters counters() const = 0;
  /// True when step() itself keeps wall-clock time (the rig): the loop then adds no pacing of its
  /// own and stamps telemetry with wall-clock time.
  virtual bool is_realtime() const = 0;
  /// True for a process whose vehicle is in the air at the end of a run and must be flown down
  /// before safe_stop() (the rig): the loop then flies its descent after a completed run too.
  /// A simulation ends where the run ends, so that its records are those of the run.
  virtual bool lands_after_run() const { return false; }
  /// The readings the altitude sensor can give, for the loop's plausibility checks
  /// (duav/sensor_check.hpp); none for a simulation, whose sensor is the model's.
  virtual std::optional<SensorRange> sensor_range() const { return std::nullopt; }
};

struct NoiseParams {
  double std_mm = 0.0;  ///< d_s of eq. (3): zero-mean Gaussian on the measurement, seeded
};

/// The plant of eq. (1)-(3) sampled every sample_time_s, with seeded sensing noise.
class SimulatedProcess final : public Process {
 public:
  SimulatedProcess(std::unique_ptr<Plant> plant, PlantState initial, double sample_time_s,
                   NoiseParams noise, std::uint64_t seed);
  Measurement start() override;
  Measurement step(double pwm_us) override;
  void safe_stop() noexcept override {}
  double sample_time_s() const override { return sample_time_s_; }
  Counters counters() const override;
  bool is_realtime() const override { return false; }
  const Plant& plant() const { return *plant_; }

 private:
  Measurement measure();
  std::unique_ptr<Plant> plant_;
  PlantState initial_;
  double sample_time_s_;
  NoiseParams noise_;
  std::uint64_t seed_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> gauss_{0.0, 1.0};
  std::int64_t tick_ = 0;
};

}  // namespace duav
