// The `hardware:` section of an experiment config (configs/hw_*.yaml, docs/rig.md), read with
// the same checked reader as every other section, so that every error names file, key and line.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "duav/config.hpp"
#include "duav/config_reader.hpp"
#include "duav/error.hpp"
#include "duav/rig.hpp"

namespace duav {

namespace {

AdcChannelParams parse_channel(ConfigSection& s, AdcChannelParams p) {
  p.divider_ratio =
      s.number("divider_ratio", p.divider_ratio, {0.0, 1.0, /*min_exclusive=*/true, false});
  return p;
}

}  // namespace

RigParams parse_rig_section(const YAML::Node& hardware, const std::string& source, RigParams p) {
  auto origin = std::make_shared<ConfigOrigin>();
  origin->file = source;
  ConfigSection hw(hardware, origin, "hardware");

  p.baud = static_cast<int>(hw.integer("baud", p.baud, 1200, 4000000));
  {
    ConfigSection s = hw.section("adc");
    p.adc.bits = static_cast<int>(s.integer("bits", p.adc.bits, 8, 16));
    p.adc.reference_v = s.number("reference_v", p.adc.reference_v, NumberRange::positive());
    s.finish();
  }
  {
    ConfigSection s = hw.section("laser");
    p.laser.adc = parse_channel(s, p.laser.adc);
    p.laser.mm_at_zero_v = s.number("mm_at_zero_v", p.laser.mm_at_zero_v);
    p.laser.mm_per_v = s.number("mm_per_v", p.laser.mm_per_v, NumberRange::positive());
    p.laser.ground_distance_mm = s.number("ground_distance_mm", p.laser.ground_distance_mm);
    p.laser.distance_grows_with_altitude =
        s.boolean("distance_grows_with_altitude", p.laser.distance_grows_with_altitude);
    p.laser.output_max_v = s.number("output_max_v", p.laser.output_max_v, NumberRange::positive());
    if (p.laser.output_max_v * p.laser.adc.divider_ratio > p.adc.reference_v * 1.05) {
      s.fail("divider_ratio",
             "maps the sensor's full output above the ADC reference: the ADC would clip");
    }
    s.finish();
  }
  {
    ConfigSection s = hw.section("load_cell");
    p.load_cell.adc = parse_channel(s, p.load_cell.adc);
    p.load_cell.kgf_per_v = s.number("kgf_per_v", p.load_cell.kgf_per_v, NumberRange::positive());
    p.load_cell.zero_v = s.number("zero_v", p.load_cell.zero_v);
    p.load_cell.output_max_v =
        s.number("output_max_v", p.load_cell.output_max_v, NumberRange::positive());
    s.finish();
  }
  // The device's own limits (docs/protocol.md, "Device"): ARM is refused outside them.
  p.esc_arming_time_s =
      hw.number("esc_arming_time_s", p.esc_arming_time_s, NumberRange::closed(0.0, 10.0));
  p.watchdog_timeout_s =
      hw.number("watchdog_timeout_s", p.watchdog_timeout_s, NumberRange::closed(0.01, 2.0));
  {
    ConfigSection s = hw.section("error_storm");
    p.error_storm_max_errors =
        static_cast<int>(s.integer("max_errors", p.error_storm_max_errors, 1, 1000000));
    p.error_storm_window_ticks =
        static_cast<int>(s.integer("window_ticks", p.error_storm_window_ticks, 1, 1000000));
    s.finish();
  }
  p.realtime_priority =
      static_cast<int>(hw.integer("realtime_priority", p.realtime_priority, 0, 99));
  p.spin_wait_us = hw.number("spin_wait_us", p.spin_wait_us, NumberRange::non_negative());
  // A spin of a whole period would never sleep (docs/rig.md, "Timing").
  if (p.spin_wait_us >= p.sample_time_s * 1e6) {
    std::ostringstream os;
    os << "must be below the sample period (run.sample_time_s = " << p.sample_time_s * 1e6
       << " us): the loop would spin through every tick and never sleep";
    hw.fail("spin_wait_us", os.str());
  }
  {
    ConfigSection s = hw.section("handshake");
    p.handshake_timeout_s =
        s.number("timeout_s", p.handshake_timeout_s, NumberRange::closed(0.01, 10.0));
    p.handshake_attempts = static_cast<int>(s.integer("attempts", p.handshake_attempts, 1, 100));
    s.finish();
  }
  hw.finish();
  return p;
}

RigParams parse_rig_params(const ExperimentConfig& config, const RigCommandLine& cli) {
  RigParams p;
  p.device = cli.device;
  p.dry_run = cli.dry_run;
  p.sample_time_s = config.run.sample_time_s;
  p.pwm_min_us = config.actuator.pwm_min_us;
  p.pwm_max_us = config.actuator.pwm_max_us;
  p.landing = config.landing;
  p.hover_pwm_us = config.actuator.tau_esc0_us + config.plant.hover_tau_u_us();
  p.link_timeout_ticks = config.safety.max_stale_ticks;
  if (config.hardware) p = parse_rig_section(*config.hardware, config.source_file, p);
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

std::unique_ptr<RigProcess> make_rig_process(const ExperimentConfig& config,
                                             const RigCommandLine& cli) {
  return std::make_unique<RigProcess>(parse_rig_params(config, cli));
}

}  // namespace duav
