#pragma once
// The Arduino as software (duav_emulator, docs/rig.md "Emulator"): the protocol's device state
// machine, the ADC with the rig's sensor model and quantisation, an ESC with its arming
// behaviour, the core library's plant, a model of the UART's wire time, and fault injection.
//
// EmulatedRig is driven by explicit times (ns on any monotonic clock), so that tests run it in
// virtual time; duav_emulator drives it from CLOCK_MONOTONIC through a pseudo-terminal.

#include <atomic>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "duav/plant.hpp"
#include "duav/protocol.h"
#include "duav/rig_calibration.hpp"

namespace duav {

/// What the load cell carries while the motor runs, in kgf: the plant model's thrust at the
/// PWM the thrust follows (the motor lag's output when plant.effects.motor_lag is on) and the
/// altitude z, m G(z) (1 + A(p) / g) (thrust_kgf, duav/plant.hpp), with A the thrust map
/// (eq. (1)'s b tau_u + c, tau_u = tau_ESC - tau_ESC0 (eq. 30), or plant.effects.thrust_map)
/// and G the ground effect (1 when off). Both simulated rigs (EmulatedRig, duav_hil) load the
/// cell with it.
double load_cell_thrust_kgf(const PlantParams& plant, double applied_pwm_us, double z_mm);

/// The ESC between the device's pulse and the motor, in both simulated rigs: it arms only after
/// seeing an idle pulse (at most idle_max_us) continuously for arming_s, as ESCs do at power-up;
/// until then the motor is off (DUAV_PWM_HARD_MIN_US); armed, the motor follows the pulse.
class EscModel {
 public:
  EscModel(double arming_s, double idle_max_us) : arming_s_(arming_s), idle_max_us_(idle_max_us) {}
  /// The ESC sees a pulse of `pulse_us` at `t_s`; returns what the motor follows.
  double on_pulse(double t_s, double pulse_us);
  /// The signal was lost: the motor stops, and the ESC must be armed again.
  void disarm();
  bool armed() const { return armed_; }
  double output_us() const { return output_us_; }

 private:
  double arming_s_;
  double idle_max_us_;
  double idle_since_s_ = -1.0;
  bool armed_ = false;
  double output_us_ = DUAV_PWM_HARD_MIN_US;
};

/// Faults, each off by default. Times are seconds after the first valid host frame (the
/// handshake), so that they fall at the same point of a flight whatever the start-up took.
struct EmulatorFaults {
  double drop_fraction = 0.0;     ///< frames lost, each direction independently
  double corrupt_fraction = 0.0;  ///< frames with one flipped bit, each direction
  double delay_fraction = 0.0;    ///< device frames held back by delay_s (later frames queue)
  double delay_s = 0.02;
  double stall_at_s = -1.0;  ///< the firmware stops running (PWM output keeps its last value)
  double stall_duration_s = 0.0;
  double disconnect_after_s = -1.0;  ///< the USB cable is pulled (duav_emulator closes the pty)
  double stuck_sensor_at_s = -1.0;   ///< the laser reading freezes
  /// From this time on the laser reads laser_offset_mm farther than the truth (a jump; large
  /// enough, the sensor saturates: a reading outside its range).
  double laser_offset_at_s = -1.0;
  double laser_offset_mm = 0.0;
  double esc_ignore_at_s = -1.0;  ///< the ESC keeps its output whatever the pulse says
  /// Random bytes toward the host at this rate, between frames (a noisy USB bridge, EMI): noise
  /// the decoder resynchronises after, which costs no frame.
  double garbage_bytes_per_s = 0.0;
};

struct EmulatorParams {
  int baud = 1000000;                     ///< for the wire-time model (10 bits per byte, 8N1)
  std::uint16_t sample_period_us = 1000;  ///< ADC sampling, as in the firmware
  /// The ESC spins only after seeing a pulse <= esc_idle_max_us for esc_arming_s.
  double esc_arming_s = 1.0;
  double esc_idle_max_us = 1050.0;
  /// The transmit queue: bytes not yet on the wire. A reply that does not fit whole is dropped
  /// rather than block the device's loop. The firmware's queue (firmware/src/fw_ring.h,
  /// FW_RING_CAPACITY) holds 255 bytes; test_firmware_logic checks that the two agree.
  std::size_t tx_buffer_bytes = 255;
  /// Receive FIFO while stalled: what does not fit is lost (hardware overrun).
  std::size_t rx_overrun_bytes = 64;
  double noise_std_mm = 0.0;  ///< d_s of eq. (3), on the laser before quantisation
  std::uint64_t seed = 1;
  EmulatorFaults faults;
};

struct EmulatorStats {
  std::int64_t frames_from_host = 0;  ///< valid frames the device processed
  std::int64_t rejected_from_host = 0;
  std::int64_t frames_to_host = 0;
  std::int64_t dropped_from_host = 0;
  std::int64_t dropped_to_host = 0;
  std::int64_t corrupted_from_host = 0;
  std::int64_t corrupted_to_host = 0;
  std::int64_t delayed = 0;
  std::int64_t tx_overruns = 0;
  std::int64_t rx_overruns = 0;  ///< bytes lost while stalled
  std::int64_t watchdog_trips = 0;
};

/// One row of the emulator's trace (the truth the host cannot see).
struct EmulatorSample {
  double t_s = 0.0;  ///< since the emulator started
  double z_true_mm = 0.0;
  double zdot_true_mm_s = 0.0;
  std::uint16_t device_pwm_us = 0;  ///< what the firmware generates
  double esc_pwm_us = 0.0;          ///< what the motor follows
  bool esc_armed = false;
  std::uint8_t device_state = 0;  ///< duav_device_state_t
  std::uint8_t flags = 0;
  std::uint16_t laser_adc = 0;
  std::uint16_t load_adc = 0;
  double last_rx_s = 0.0;  ///< when the device last processed a valid host frame
};

class EmulatedRig {
 public:
  EmulatedRig(EmulatorParams params, RigCalibration calibration, PlantParams plant_params,
              std::unique_ptr<Plant> plant, PlantState initial, std::int64_t start_ns);

  /// Bytes the host wrote, arriving at the device's pin from now on (wire time applies).
  void receive_from_host(const std::uint8_t* data, std::size_t size, std::int64_t now_ns);
  /// Runs everything due up to now_ns: received bytes, ADC samples, plant, replies.
  void advance(std::int64_t now_ns);
  /// Bytes whose last bit has left the device's TX pin by now (moved out of the emulator).
  std::vector<std::uint8_t> take_output(std::int64_t now_ns);
  /// When advance() or take_output() next has something to do.
  std::int64_t next_event_ns() const;

  /// True once the disconnect fault has fired.
  bool disconnected() const { return disconnected_; }
  const EmulatorStats& stats() const { return stats_; }
  const std::vector<EmulatorSample>& trace() const { return trace_; }
  void set_tracing(bool on) { tracing_ = on; }
  /// The latest ADC sample and ESC state.
  const EmulatorSample& last_sample() const { return last_; }
  const duav_device_t& device() const { return device_; }

  /// Seconds per byte on the wire at `baud` (8N1: start, 8 data, stop bit).
  static double byte_time_s(int baud) { return 10.0 / baud; }

 private:
  struct TxFrame {
    std::vector<std::uint8_t> bytes;
    std::int64_t done_ns = 0;     ///< last bit on the wire
    std::int64_t deliver_ns = 0;  ///< readable by the host (after any injected delay)
  };
  double since_start_s(std::int64_t t_ns) const;
  double since_first_frame_s(std::int64_t t_ns) const;
  bool stalled(std::int64_t t_ns) const;
  void process_byte(std::uint8_t byte, std::int64_t t_ns);
  void handle_frame_bytes(std::vector<std::uint8_t>& frame, std::int64_t t_ns);
  void sample(std::int64_t t_ns);
  void send(const duav_message_t& msg, std::int64_t t_ns);
  std::uint32_t device_us(std::int64_t t_ns) const;
  bool chance(double p);

  EmulatorParams params_;
  RigCalibration calibration_;
  PlantParams plant_params_;
  std::unique_ptr<Plant> plant_;
  std::int64_t start_ns_;
  std::int64_t byte_ns_;
  std::int64_t period_ns_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> gauss_{0.0, 1.0};

  duav_device_t device_{};
  duav_decoder_t decoder_{};
  duav_sample_t adc_{};

  std::deque<std::pair<std::int64_t, std::uint8_t>> rx_wire_;  ///< (available at, byte)
  std::int64_t rx_wire_free_ns_;
  std::vector<std::uint8_t> rx_frame_;  ///< bytes since the last delimiter (for drop/corrupt)
  std::deque<TxFrame> tx_wire_;
  std::int64_t tx_wire_free_ns_;
  std::int64_t next_sample_ns_;
  std::optional<std::int64_t> first_frame_ns_;

  EscModel esc_;
  std::optional<std::uint16_t> stuck_laser_;
  double garbage_due_ = 0.0;  ///< garbage bytes owed to the wire (garbage_bytes_per_s)
  bool disconnected_ = false;
  bool tracing_ = false;
  std::uint32_t last_watchdog_trips_ = 0;
  EmulatorSample last_;
  std::vector<EmulatorSample> trace_;
  EmulatorStats stats_;
};

/// A pseudo-terminal pair whose far end is an EmulatedRig, run in real time (CLOCK_MONOTONIC).
/// The slave side stays open here too, so that the master never sees a hang-up between host
/// sessions.
class PtyEmulator {
 public:
  /// Opens the pair (raw mode). Throws SerialError.
  PtyEmulator();
  ~PtyEmulator();
  PtyEmulator(const PtyEmulator&) = delete;
  PtyEmulator& operator=(const PtyEmulator&) = delete;

  /// The path a host opens (/dev/pts/N).
  const std::string& device_path() const { return path_; }
  /// Moves bytes between the pty and `rig` until `stop` is set, `duration_s` (> 0) has passed,
  /// or `linger_s` after the disconnect fault closed the pty. `rig` must have been built with
  /// start_ns = monotonic_ns() just before.
  void run(EmulatedRig& rig, const std::atomic<bool>& stop, double duration_s = 0.0,
           double linger_s = 1.0);

 private:
  void close_pty();
  int master_ = -1;
  int slave_ = -1;
  std::string path_;
};

}  // namespace duav
