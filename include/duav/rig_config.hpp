#pragma once
// The rig's configuration (one concept): RigParams, the validated `hardware:` section of a
// config completed by the run's sample time, the actuator's PWM range, the landing: keys and
// duav_run's --hw, --baud and --dry-run (docs/rig.md, "Configuration").

#include <optional>
#include <string>

#include "duav/descent.hpp"
#include "duav/rig_calibration.hpp"

namespace YAML {
class Node;
}

namespace duav {

struct ExperimentConfig;
class ConfigSection;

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
  /// which the experiment loop enforces (kept here for the checks of parse_rig_params).
  int link_timeout_ticks = 25;
  /// More than error_storm_max_errors of the last error_storm_window_ticks ticks that lost or
  /// had rejected frames (device frames missing from its seq, ERROR replies, telemetry flagging
  /// RX_ERROR; not the decoder's resync of noise between frames; a tick counts once) end the run
  /// (SerialError): the link can no longer be trusted.
  int error_storm_max_errors = 20;
  int error_storm_window_ticks = 100;

  /// SCHED_FIFO priority of the control thread (1-99), with the memory locked; 0 = leave the
  /// scheduling alone. Needs CAP_SYS_NICE or an rtprio limit (docs/rig.md, "Timing").
  int realtime_priority = 0;
  /// An Arduino resets when its port is opened (DTR) and runs its bootloader for about a second
  /// before it answers; the attempts must cover that.
  double handshake_timeout_s = 0.5;  ///< per HELLO attempt
  int handshake_attempts = 6;
  /// The descent safe_stop() flies when the loop could not fly its own (the run ended on an
  /// exception mid-flight): the config's landing: keys and its plant's hover thrust, flown by
  /// the loop's own Descent (duav/descent.hpp).
  LandingParams landing;
  double hover_pwm_us = 1597.94;
};

/// What duav_run's --hw, --baud and --dry-run say.
struct RigCommandLine {
  std::string device;
  std::optional<int> baud;
  bool dry_run = false;
};

/// The `hardware:` section `hw` of a config whose other sections are parsed (absent: the
/// defaults of RigParams), completed by its run.sample_time_s, actuator PWM range, landing:
/// keys, the plant's hover thrust and safety.max_stale_ticks. parse_config calls it in every
/// mode, so that a simulation validates the section too. Throws ConfigError naming file, key
/// and line.
RigParams parse_hardware_section(ConfigSection& hw, const ExperimentConfig& config);

/// config.hardware completed by the rest of `config` as it is now (a caller may have changed
/// the run's sample time since parsing, as bench_rig does).
RigParams hardware_params(const ExperimentConfig& config);

/// The RigParams of a flight: hardware_params(config) with the command line, checked for what
/// flying needs (a device, a supported baud rate, the safety limits a lost link or a runaway
/// vehicle needs). Throws ConfigError naming the file and key. In src/serial.
RigParams parse_rig_params(const ExperimentConfig& config, const RigCommandLine& cli);

/// The same from a YAML mapping (for the emulator and tests); `source` names it in errors.
/// `defaults.sample_time_s` is the period the section will be flown at (hardware.spin_wait_us
/// must lie below it): set it from the config's run.sample_time_s.
RigParams parse_rig_section(const YAML::Node& hardware, const std::string& source,
                            RigParams defaults);

}  // namespace duav
