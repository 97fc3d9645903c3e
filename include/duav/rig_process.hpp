#pragma once
// The rig as a Process (one concept): RigProcess flies the real vehicle through the Arduino (or
// duav_emulator, or the firmware in simavr) behind the same experiment loop as the simulation:
// handshake, arming, one SET_PWM per tick on absolute deadlines, telemetry -> Measurement
// through the calibration, and the last-resort descent of safe_stop() (docs/rig.md).

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "duav/process.hpp"
#include "duav/rig_calibration.hpp"
#include "duav/rig_config.hpp"
#include "duav/rig_link.hpp"

namespace duav {

struct ExperimentConfig;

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

/// Where RigProcess::start() gets its transport, and what kind of clock that transport keeps.
struct RigConnector {
  /// Opens the transport (throws SerialError); called once, by start().
  std::function<std::unique_ptr<RigTransport>(const RigParams&)> open;
  /// true: the transport's clock is wall time (a serial port): the loop adds no pacing and
  /// stamps its records with wall-clock time. false: a virtual clock (VirtualRigLink): the loop
  /// times everything by its ticks, as in a simulation.
  bool wall_clock = true;
};

/// The serial port of params.device at params.baud (duav/serial_port.hpp).
RigConnector serial_port_connector();

class RigProcess final : public Process {
 public:
  /// `nonce_seed` seeds the HELLO nonces (default: std::random_device), which tell this session's
  /// DEVICE_INFO from an earlier one's.
  explicit RigProcess(RigParams params, RigConnector connector = serial_port_connector(),
                      std::optional<std::uint32_t> nonce_seed = std::nullopt);
  ~RigProcess() override;

  /// Opens the transport, checks the protocol version, arms (ESC at minimum for
  /// esc_arming_time_s, unless dry_run) and returns the first measurement. Throws SerialError
  /// (the link) or SafetyError (a device that may not or will not be flown).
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
  /// The transport's clock is wall time (RigConnector::wall_clock).
  bool is_realtime() const override { return connector_.wall_clock; }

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
  std::int64_t now_ns() const;
  Measurement measure();
  void check_error_storm();
  std::int64_t link_threats() const;
  std::uint16_t to_wire_pwm(double pwm_us) const;

  RigParams params_;
  RigConnector connector_;
  std::function<std::uint32_t()> nonce_;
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

/// The RigProcess of a config on its serial port, with the experiment's sample time; see
/// parse_rig_params.
std::unique_ptr<RigProcess> make_rig_process(const ExperimentConfig& config,
                                             const RigCommandLine& cli);

}  // namespace duav
