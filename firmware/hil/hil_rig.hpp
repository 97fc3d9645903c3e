#pragma once
// The rig around the simulated board (docs/firmware.md, "Hardware in the loop"): the core
// library's plant of eq. (1)-(3) stepped in the AVR's simulated time, driven by the ESC pulse
// the firmware really generates on OC1A, and sensed through the laser and load-cell models and
// the 1:2 dividers into ADC0 and ADC1. Everything the firmware sees comes through its pins.

#include <cstdint>
#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "board.hpp"
#include "duav/plant.hpp"
#include "duav/rig.hpp"
#include "duav/rig_emulator.hpp"

namespace duav::hil {

/// The ESC between OC1A and the motor: duav_emulator's EscModel (rig_emulator.hpp), which arms
/// after seeing an idle pulse for a while and then follows the pulse width, plus what only a
/// real pulse train has: it stops the motor and disarms when the pulses stop.
struct EscParams {
  double arming_s = 1.0;      ///< continuous idle pulses needed to arm (EmulatorParams default)
  double idle_max_us = 1050;  ///< a pulse at most this wide counts as idle (EmulatorParams)
  /// No complete pulse for this long: the ESC treats the signal as lost, stops the motor and
  /// must be armed again. BLHeli-class ESCs cut out within about a quarter second.
  double signal_loss_s = 0.25;
};

/// The sensors as the host calibrates them (the hardware: section): HilRig puts
/// RigCalibration's pin voltages on ADC0/ADC1, and the chip quantises them.
struct SensorParams {
  LaserParams laser;
  LoadCellParams load_cell;
  double noise_std_mm = 0.0;  ///< d_s of eq. (3), added to the altitude the laser sees
};

struct HilParams {
  PlantParams plant;
  std::vector<DisturbanceTerm> disturbance;
  IntegratorParams integrator;
  PlantState initial;
  SensorParams sensors;
  EscParams esc;
  std::uint32_t plant_step_us =
      1000;  ///< the plant advances (and the ADC inputs change) this often
  std::uint64_t seed = 1;
};

/// One row of the harness's trace, at every plant step.
struct HilSample {
  double t_s = 0.0;   ///< simulated AVR time since reset
  double z_mm = 0.0;  ///< true altitude
  double zdot_mm_s = 0.0;
  double pulse_us = 0.0;  ///< width of the last complete pulse on OC1A (0 before any)
  double esc_us = 0.0;    ///< what the motor follows (1000 while the ESC is disarmed)
  bool esc_armed = false;
  double laser_v = 0.0;          ///< at the ADC0 pin
  double load_v = 0.0;           ///< at the ADC1 pin
  std::uint16_t laser_code = 0;  ///< what the chip's ADC converts laser_v to
  std::uint16_t load_code = 0;
  double last_rx_s = -1.0;  ///< simulated time of the last byte from the host
};

struct HilStats {
  std::int64_t plant_steps = 0;
  std::int64_t pulses = 0;
  std::int64_t out_of_range_pulses = 0;  ///< outside 1000-2000 us (the ESC clips them)
  std::int64_t signal_losses = 0;
  std::int64_t esc_armings = 0;
  double min_pulse_us = 0.0;
  double max_pulse_us = 0.0;
};

class HilRig {
 public:
  HilRig(SimulatedBoard& board, HilParams params);

  const HilSample& last() const { return last_; }
  const HilStats& stats() const { return stats_; }
  const Plant& plant() const { return *plant_; }
  /// Writes every sample as a CSV row to `file` (header first); nullptr stops tracing.
  void trace_to(std::FILE* file);

 private:
  void step();
  void update_esc(double t_s);

  SimulatedBoard& board_;
  HilParams params_;
  std::unique_ptr<Plant> plant_;
  /// Only its pin voltages are used: the chip's own ADC (SimulatedBoard) makes the codes.
  RigCalibration calibration_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> gauss_{0.0, 1.0};
  std::int64_t seen_pulses_ = 0;
  EscModel esc_;
  HilSample last_;
  HilStats stats_;
  std::FILE* trace_ = nullptr;
};

}  // namespace duav::hil
