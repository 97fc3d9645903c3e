#pragma once
// The host side of the rig (docs/rig.md): the serial port, the protocol link with its counters,
// the sensor calibration, and RigProcess, the duav::Process that flies the real vehicle through
// the Arduino (or duav_emulator, or the firmware in simavr) behind the same experiment loop as
// the simulation.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "duav/descent.hpp"
#include "duav/process.hpp"
#include "duav/protocol.h"

namespace YAML {
class Node;
}

namespace duav {

struct ExperimentConfig;

// ---------------------------------------------------------------------------------------------
// Calibration: raw ADC counts -> volts at the sensor -> altitude and thrust.

/// One analog input: sensor output (0-10 V) through a resistive divider into the AVR's ADC.
struct AdcChannelParams {
  double divider_ratio = 0.5;  ///< V_adc / V_sensor; 0.5 maps the sensors' 0-10 V onto 0-5 V
};

/// Table 5: laser sensor, 200-1000 mm over 0-10 V.
struct LaserParams {
  AdcChannelParams adc;
  double mm_at_zero_v = 200.0;  ///< distance reading at 0 V (Table 5: range starts at 200 mm)
  double mm_per_v = 80.0;       ///< (1000 - 200) mm / 10 V, Table 5
  /// Laser distance when the vehicle rests on the ground, i.e. at z = 0 of eq. (30).
  double ground_distance_mm = 200.0;
  /// true: the laser looks up at the vehicle (distance grows with z); false: it looks down.
  bool distance_grows_with_altitude = true;
  double output_max_v = 10.0;  ///< the sensor's output saturates at 0 and at this voltage
};

/// Table 5: load cell, 20 kgf at 10 V.
struct LoadCellParams {
  AdcChannelParams adc;
  double kgf_per_v = 2.0;  ///< 20 kgf / 10 V
  double zero_v = 0.0;     ///< output with no load (tare)
  double output_max_v = 10.0;
};

/// The ADC: 10 bits on the ATmega2560, referenced to AVcc.
struct AdcParams {
  int bits = 10;
  double reference_v = 5.0;
};

/// Conversions between ADC counts and physical quantities, both ways (the emulator needs the
/// inverse to produce the counts a real sensor would).
class RigCalibration {
 public:
  RigCalibration(AdcParams adc, LaserParams laser, LoadCellParams load_cell);
  /// The ADC of the ATmega2560 truncates: code = floor(V_in * 2^bits / V_ref) (datasheet, ADC
  /// conversion result). The centre of a code's interval is therefore (code + 0.5) LSB.
  double adc_volts(std::uint16_t code) const;
  std::uint16_t adc_code(double adc_volts) const;
  double laser_volts(std::uint16_t code) const;  ///< at the sensor, before the divider
  double z_mm(std::uint16_t laser_code) const;
  /// Volts at the ADC pin for altitude z: the laser's output for that distance (Table 5,
  /// clipped to 0-output_max_v) through the divider. What the simulated rigs (duav_emulator,
  /// duav_hil) put on the ADC.
  double laser_pin_volts(double z_mm) const;
  /// The code a laser would produce at altitude z: adc_code(laser_pin_volts(z)).
  std::uint16_t laser_code(double z_mm) const;
  double load_kgf(std::uint16_t load_code) const;
  /// Volts at the ADC pin for a load (output clipped to 0-output_max_v), through the divider.
  double load_pin_volts(double load_kgf) const;
  std::uint16_t load_code(double load_kgf) const;
  /// Altitude change of one ADC code.
  double z_resolution_mm() const;
  const AdcParams& adc() const { return adc_; }

 private:
  AdcParams adc_;
  LaserParams laser_;
  LoadCellParams load_cell_;
};

// ---------------------------------------------------------------------------------------------
// The serial port.

/// One pilot per device (docs/rig.md, "One pilot"): an exclusive flock on a lock file named
/// after the device (its resolved path), which holds the owner's pid. Taken before the device
/// is even opened, because opening an Arduino's port resets it (DTR). flock is advisory and
/// holds against root too (TIOCEXCL does not: CAP_SYS_ADMIN passes it); the kernel releases it
/// when its holder exits, however it exits, so a lock file is never stale.
class DeviceLock {
 public:
  /// Throws SerialError naming the pid that holds the device.
  explicit DeviceLock(const std::string& device_path);
  ~DeviceLock();
  DeviceLock(const DeviceLock&) = delete;
  DeviceLock& operator=(const DeviceLock&) = delete;
  const std::string& path() const { return path_; }
  /// The lock file of a device: /run/lock/duav-<resolved path, '/' as '_'>.lock, or in /tmp
  /// where /run/lock is not writable.
  static std::string lock_file_for(const std::string& device_path);

 private:
  std::string path_;
  int fd_ = -1;
};

/// A raw 8N1 serial port (termios), non-blocking, with deadline-based reads.
class SerialPort {
 public:
  /// Takes the device's DeviceLock, then opens and configures `path` (raw mode, `baud`,
  /// exclusive: TIOCEXCL and a flock on the device itself). Throws SerialError.
  SerialPort(const std::string& path, int baud);
  ~SerialPort();
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;

  /// Writes everything or throws SerialError (hang-up, I/O error, or no progress for
  /// `timeout_s`).
  void write_all(const std::uint8_t* data, std::size_t size, double timeout_s);
  /// Waits until `deadline_ns` (CLOCK_MONOTONIC) for input and returns what is there (0 at the
  /// deadline). A deadline in the past only drains. Throws SerialError on hang-up.
  std::size_t read_until(std::uint8_t* buffer, std::size_t capacity, std::int64_t deadline_ns);
  /// Discards unread input (stale frames of an earlier session).
  void flush_input();
  const std::string& path() const { return path_; }
  int baud() const { return baud_; }

  /// The termios speeds this port accepts.
  static std::vector<int> supported_bauds();

 private:
  std::string path_;
  int baud_;
  DeviceLock lock_;
  int fd_ = -1;
};

// ---------------------------------------------------------------------------------------------
// The protocol link.

/// Everything the link counts; exported to summary.json by RigProcess::counters().
struct LinkCounters {
  std::int64_t frames_sent = 0;
  std::int64_t bytes_sent = 0;
  std::int64_t bytes_received = 0;
  std::int64_t frames_received = 0;
  std::int64_t telemetry_received = 0;
  std::int64_t device_errors = 0;       ///< ERROR frames from the device
  std::int64_t lost_device_frames = 0;  ///< gaps in the device's seq
  std::int64_t acked_commands = 0;      ///< commands whose reply arrived
  duav_decoder_stats_t decoder{};

  /// Frames the decoder rejected (every cause).
  std::int64_t rejected_frames() const;
};

/// The newest telemetry, with when it arrived.
struct ReceivedTelemetry {
  duav_telemetry_t body{};
  std::uint16_t seq = 0;
  std::int64_t host_rx_ns = 0;  ///< CLOCK_MONOTONIC when its last byte was read
  std::int64_t serial = 0;      ///< increments with every telemetry received
};

/// Speaks the protocol over a SerialPort: numbers and stamps outgoing frames, decodes incoming
/// ones, keeps the newest telemetry and measures command-to-telemetry latency by ack_seq.
class RigLink {
 public:
  explicit RigLink(std::unique_ptr<SerialPort> port);

  /// Sends `msg` with the next seq (the version and seq fields are filled in). Returns the seq.
  std::uint16_t send(duav_message_t msg);
  /// Receives until `deadline_ns`, or until `done` (if given) returns true for a received
  /// message. Returns whether `done` was satisfied.
  bool receive_until(std::int64_t deadline_ns,
                     const std::function<bool(const duav_message_t&)>& done = nullptr);

  const std::optional<ReceivedTelemetry>& latest_telemetry() const { return latest_; }
  /// The version byte of the newest intact frame of another protocol version, if any.
  std::optional<std::uint8_t> foreign_version() const { return foreign_version_; }
  const LinkCounters& counters() const { return counters_; }
  /// Command-to-telemetry latencies (send call to the reply's arrival), in ns.
  const std::vector<std::int64_t>& latencies_ns() const { return latencies_ns_; }
  SerialPort& port() { return *port_; }
  bool is_open() const { return port_ != nullptr; }
  /// Closes the port; the counters stay readable.
  void close();

 private:
  void on_message(const duav_message_t& msg, std::int64_t rx_ns);
  std::unique_ptr<SerialPort> port_;
  duav_decoder_t decoder_;
  std::uint16_t next_seq_ = 0;
  bool have_device_seq_ = false;
  std::uint16_t last_device_seq_ = 0;
  std::optional<ReceivedTelemetry> latest_;
  std::optional<std::uint8_t> foreign_version_;
  LinkCounters counters_;
  /// Send time by seq (low 12 bits); a slot is cleared once its reply has been matched.
  std::vector<std::int64_t> sent_ns_;
  std::vector<std::int32_t> sent_seq_;
  std::vector<std::int64_t> latencies_ns_;
};

// ---------------------------------------------------------------------------------------------
// The rig as a Process.

/// The `hardware:` section of a config plus the command line (--hw, --baud, --dry-run).
struct RigParams {
  std::string device;  ///< e.g. /dev/ttyACM0, or the pty duav_emulator prints
  int baud = 1000000;
  bool dry_run = false;  ///< talk to the device but never arm: the ESC stays at minimum
  double sample_time_s = 0.002;
  /// The last stretch before each tick's deadline is spent spinning on CLOCK_MONOTONIC instead
  /// of sleeping, because a sleeping thread wakes as late as the kernel's (or the hypervisor's)
  /// timer allows: up to ~580 us at p99 on a KVM guest. 0 = sleep to the deadline. In [0, period);
  /// costs spin_wait_us / period of one core (docs/rig.md, "Timing").
  double spin_wait_us = 0.0;

  AdcParams adc;
  LaserParams laser;
  LoadCellParams load_cell;

  /// The range sent with ARM; the device clips every SET_PWM to it (from actuator:).
  double pwm_min_us = 1000.0;
  double pwm_max_us = 2000.0;
  /// ESC held at pwm_min_us this long after ARM before it follows commands (ESC datasheet).
  double esc_arming_time_s = 3.0;
  /// Device watchdog: no valid frame for this long -> ESC to minimum, failsafe.
  double watchdog_timeout_s = 0.1;
  /// Consecutive ticks without fresh telemetry that count as a lost link: safety.max_stale_ticks,
  /// which the experiment loop enforces (copied here for the counters and the docs).
  int link_timeout_ticks = 25;
  /// More than error_storm_max_errors of the last error_storm_window_ticks ticks that lost or
  /// had rejected frames (device frames missing from its seq, ERROR replies, telemetry flagging
  /// RX_ERROR; not the decoder's resync of noise between frames; a tick counts once) end the run
  /// (SerialError): the link can no longer be trusted.
  int error_storm_max_errors = 20;
  int error_storm_window_ticks = 100;

  /// An Arduino resets when its port is opened (DTR) and runs its bootloader for about a second
  /// before it answers; the attempts must cover that.
  /// SCHED_FIFO priority of the control thread (1-99), with the memory locked; 0 = leave the
  /// scheduling alone. Needs CAP_SYS_NICE or an rtprio limit (docs/rig.md, "Timing").
  int realtime_priority = 0;
  double handshake_timeout_s = 0.5;  ///< per HELLO attempt
  int handshake_attempts = 6;
  /// The descent safe_stop() flies when the loop could not fly its own (the run ended on an
  /// exception mid-flight): the same Descent (duav/descent.hpp) and landing: keys, with the
  /// hover thrust of the config's plant.
  LandingParams landing;
  double hover_pwm_us = 1597.94;
};

/// The device's description, from its DEVICE_INFO.
struct DeviceInfo {
  int firmware_major = 0;
  int firmware_minor = 0;
  int adc_bits = 0;
  int adc_reference_mv = 0;
  int sample_period_us = 0;
  int pwm_hard_min_us = 0;
  int pwm_hard_max_us = 0;
};

class RigProcess final : public Process {
 public:
  explicit RigProcess(RigParams params);
  ~RigProcess() override;

  /// Opens the port, checks the protocol version, arms (ESC at minimum for esc_arming_time_s,
  /// unless dry_run) and returns the first measurement. Throws SerialError.
  Measurement start() override;
  /// Sends pwm_us at once, waits for the next tick's absolute deadline while receiving, and
  /// returns the newest telemetry (kStale when none arrived this tick, kFailsafe when the device
  /// is in failsafe or no longer armed). Throws SerialError on hang-up or an error storm.
  Measurement step(double pwm_us) override;
  /// The last resort: if the last command sent is above the ESC minimum (the loop could not fly
  /// its descent), flies the Descent itself on the telemetry; then disarms and closes the port.
  /// Idempotent.
  void safe_stop() noexcept override;
  /// The vehicle is in the air at the end of a run (unless dry_run): the loop flies it down.
  bool lands_after_run() const override { return !params_.dry_run; }
  /// The laser's readings (Table 5: 200-1000 mm) as altitudes. A reading at the far end's
  /// saturated code (2^bits - 1: at or beyond 1000 mm) lies above the range; the near end's code 0
  /// is the ground where the vehicle rests at the laser's 200 mm (the configs), so it is within.
  std::optional<SensorRange> sensor_range() const override;
  double sample_time_s() const override { return params_.sample_time_s; }
  Counters counters() const override;
  bool is_realtime() const override { return true; }

  const RigParams& params() const { return params_; }
  const RigCalibration& calibration() const { return calibration_; }
  const std::optional<DeviceInfo>& device_info() const { return device_info_; }
  /// The newest load-cell reading, in kgf (NaN before the first telemetry).
  double load_kgf() const { return load_kgf_; }
  /// How late each tick woke after its deadline, in ns (the loop-period jitter).
  const std::vector<std::int64_t>& tick_lateness_ns() const { return lateness_ns_; }
  const RigLink* link() const { return link_.get(); }

 private:
  void handshake();
  void arm();
  void wait_for_tick(std::int64_t tick);
  Measurement measure();
  void check_error_storm();
  std::int64_t link_threats() const;
  std::uint16_t to_wire_pwm(double pwm_us) const;

  RigParams params_;
  RigCalibration calibration_;
  std::unique_ptr<RigLink> link_;
  std::optional<DeviceInfo> device_info_;
  std::int64_t period_ns_;
  std::int64_t spin_ns_;  ///< params_.spin_wait_us
  std::int64_t start_ns_ = 0;
  std::int64_t tick_ = 0;
  std::int64_t returned_serial_ = -1;  ///< telemetry serial handed to the loop last
  double last_pwm_us_ = 0.0;
  double load_kgf_;
  Measurement last_;
  bool armed_ = false;
  bool stopped_ = false;
  bool disconnected_ = false;
  bool storm_ = false;
  bool was_watchdog_ = false;
  std::vector<std::int64_t> lateness_ns_;
  std::vector<std::int64_t> errors_per_tick_;  ///< ring over error_storm_window_ticks
  std::int64_t errors_seen_ = 0;
  std::int64_t stale_ticks_ = 0;
  std::int64_t failsafe_ticks_ = 0;
  std::int64_t watchdog_trips_ = 0;
  std::int64_t device_rx_error_ticks_ = 0;
  std::int64_t clamped_ticks_ = 0;
  std::int64_t missed_ticks_ = 0;
  std::int64_t safe_stop_ticks_ = 0;
};

// ---------------------------------------------------------------------------------------------
// Real time (src/serial/realtime.cpp).

/// Runs the calling thread at SCHED_FIFO `priority` (1-99) with all memory locked: page faults
/// and preemption by ordinary processes are what make a real-time tick late. The control loop,
/// duav_emulator and duav_hil use it. Throws Error with the reason when the machine does not
/// permit it (CAP_SYS_NICE and CAP_IPC_LOCK, or rtprio and memlock limits).
void enter_realtime(int priority);

// ---------------------------------------------------------------------------------------------
// Configuration (src/serial/rig_config.cpp).

/// What duav_run's --hw, --baud and --dry-run say.
struct RigCommandLine {
  std::string device;
  std::optional<int> baud;
  bool dry_run = false;
};

/// Reads the `hardware:` section of `config` (absent: the defaults of RigParams) and combines
/// it with the command line, the run's sample time and the actuator's PWM range. Throws
/// ConfigError naming the file and key.
RigParams parse_rig_params(const ExperimentConfig& config, const RigCommandLine& cli);

/// The same from a YAML mapping (for the emulator and tests); `source` names it in errors.
/// `defaults.sample_time_s` is the period the section will be flown at (hardware.spin_wait_us
/// must lie below it): set it from the config's run.sample_time_s.
RigParams parse_rig_section(const YAML::Node& hardware, const std::string& source,
                            RigParams defaults);

/// The RigProcess of a config, with the experiment's sample time; see parse_rig_params.
std::unique_ptr<RigProcess> make_rig_process(const ExperimentConfig& config,
                                             const RigCommandLine& cli);

}  // namespace duav
