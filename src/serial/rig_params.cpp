// A flight's RigParams: the config's validated hardware: section (src/core/config/rig_config.cpp)
// completed by duav_run's --hw, --baud and --dry-run, and the checks only a flight needs.

#include <algorithm>
#include <cmath>
#include <sstream>

#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/protocol.h"
#include "duav/rig_config.hpp"
#include "duav/serial_port.hpp"

namespace duav {

RigParams parse_rig_params(const ExperimentConfig& config, const RigCommandLine& cli) {
  RigParams p = hardware_params(config);
  p.device = cli.device;
  p.dry_run = cli.dry_run;
  if (cli.baud) p.baud = *cli.baud;
  {
    const auto bauds = SerialPort::supported_bauds();
    if (std::find(bauds.begin(), bauds.end(), p.baud) == bauds.end()) {
      std::string list;
      for (int b : bauds) list += (list.empty() ? "" : ", ") + std::to_string(b);
      throw ConfigError(
          cli.baud ? "--baud" : config.source_file, cli.baud ? "" : "hardware.baud", 0,
          "unsupported baud rate " + std::to_string(p.baud) + " (supported: " + list + ")");
    }
  }

  const std::string& file = config.source_file;
  if (p.device.empty()) throw ConfigError("--hw", "", 0, "needs a device path");
  // Flying without these limits would leave a lost link or a runaway vehicle to the device's
  // watchdog alone (docs/rig.md, "Failsafes").
  if (config.safety.max_stale_ticks <= 0) {
    throw ConfigError(file, "safety.max_stale_ticks", 0,
                      "must be > 0 on the rig: it is the lost-link timeout in ticks");
  }
  if (!p.dry_run && !(config.safety.max_altitude_mm > 0.0)) {
    throw ConfigError(file, "safety.max_altitude_mm", 0, "must be > 0 on the rig");
  }
  const double stale_s = config.safety.max_stale_ticks * p.sample_time_s;
  if (p.watchdog_timeout_s < 5.0 * p.sample_time_s) {
    std::ostringstream os;
    os << "is below 5 sample periods (" << 5.0 * p.sample_time_s
       << " s): ordinary scheduling jitter would trip the device's watchdog";
    throw ConfigError(file, "hardware.watchdog_timeout_s", 0, os.str());
  }
  if (stale_s > 10.0) {
    throw ConfigError(file, "safety.max_stale_ticks", 0,
                      "is more than 10 s of ticks: a lost link would go unnoticed too long");
  }
  if (p.pwm_min_us < DUAV_PWM_HARD_MIN_US || p.pwm_max_us > DUAV_PWM_HARD_MAX_US) {
    throw ConfigError(file, "actuator.pwm_min_us", 0,
                      "the rig's PWM range must lie within [1000, 2000] us (docs/protocol.md)");
  }
  const auto period_us = std::lround(p.sample_time_s * 1e6);
  if (period_us < 1000) {
    throw ConfigError(file, "run.sample_time_s", 0,
                      "the rig runs at 1 kHz at most: the device samples its ADC every 1 ms");
  }
  return p;
}

}  // namespace duav
