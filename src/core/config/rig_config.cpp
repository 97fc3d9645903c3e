// The `hardware:` section of an experiment config (configs/hw_*.yaml, docs/rig.md), read with
// the same checked reader as every other section, so that every error names file, key and line.
// Part of every config (ExperimentConfig::hardware), so it lives in core: a simulation
// validates it too. The command line and the checks only a flight needs are parse_rig_params
// (src/serial/rig_params.cpp).
#include <yaml-cpp/yaml.h>

#include <sstream>

#include "duav/config.hpp"
#include "duav/config_reader.hpp"
#include "duav/rig_config.hpp"

namespace duav {

namespace {

AdcChannelParams parse_channel(ConfigSection& s, AdcChannelParams p) {
  p.divider_ratio =
      s.number("divider_ratio", p.divider_ratio, {0.0, 1.0, /*min_exclusive=*/true, false});
  return p;
}

}  // namespace

namespace {

/// `p` completed by the rest of `config`: what the hardware: section does not say itself.
RigParams completed_by(RigParams p, const ExperimentConfig& config) {
  p.sample_time_s = config.run.sample_time_s;
  p.pwm_min_us = config.actuator.pwm_min_us;
  p.pwm_max_us = config.actuator.pwm_max_us;
  p.landing = config.landing;
  p.hover_pwm_us = hover_pwm_us(config);
  p.link_timeout_ticks = config.safety.max_stale_ticks;
  return p;
}

RigParams parse_rig_section(ConfigSection& hw, RigParams p) {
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

}  // namespace

RigParams parse_hardware_section(ConfigSection& hw, const ExperimentConfig& config) {
  return parse_rig_section(hw, completed_by(RigParams{}, config));
}

RigParams hardware_params(const ExperimentConfig& config) {
  return completed_by(config.hardware, config);
}

RigParams parse_rig_section(const YAML::Node& hardware, const std::string& source,
                            RigParams defaults) {
  auto origin = std::make_shared<ConfigOrigin>();
  origin->file = source;
  ConfigSection hw(hardware, origin, "hardware");
  return parse_rig_section(hw, defaults);
}

}  // namespace duav
