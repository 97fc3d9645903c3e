#pragma once
// An experiment, parsed once from YAML into validated parameter structs. Every error names the
// file, the key and the line (ConfigError); nothing downstream re-validates.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "duav/command_chain.hpp"
#include "duav/controller.hpp"
#include "duav/descent.hpp"
#include "duav/external_controller.hpp"
#include "duav/plant.hpp"
#include "duav/process.hpp"
#include "duav/reference.hpp"
#include "duav/rig_config.hpp"
#include "duav/safety_limits.hpp"
#include "duav/telemetry_params.hpp"
#include "duav/velocity_estimator.hpp"

namespace duav {

struct RunParams {
  std::string name = "run";
  double duration_s = 280.0;
  double sample_time_s = 0.001;
  std::uint64_t seed = 1;
  double realtime_factor = 0.0;
};

struct OutputParams {
  std::string dir;  ///< empty: out/<name>
  bool csv = true;
  int csv_decimation = 1;  ///< write every Nth tick to timeseries.csv
};

struct ReferenceParams {
  enum class Kind { kTrapezoidEq31, kWaypoints, kStep, kSine, kHold };
  Kind kind = Kind::kTrapezoidEq31;
  std::vector<Waypoint> points;  ///< kWaypoints
  double z0_mm = 0.0;            ///< kStep, kHold (the held value)
  double height_mm = 0.0;        ///< kStep
  double t_step_s = 0.0;         ///< kStep
  double offset_mm = 0.0, amplitude_mm = 0.0, frequency_rad_s = 0.0, phase_rad = 0.0;  ///< kSine
  double end_s = 0.0;  ///< kStep, kSine, kHold: where the reference (and its segments) end
};

struct ControllerParams {
  enum class Kind { kPid, kSmc, kFsmfc, kExternal };
  Kind kind = Kind::kFsmfc;
  PidParams pid;
  SmcParams smc;
  FsmfcParams fsmfc;
  ExternalControllerParams external;  ///< controller.external (docs/offboard.md)
};

struct ExperimentConfig {
  std::string source_file;
  std::string effective_yaml;  ///< the configuration after --set overrides, as YAML text
  RunParams run;
  OutputParams output;
  PlantParams plant;
  PlantState initial;
  std::vector<DisturbanceTerm> disturbance;
  NoiseParams noise;
  IntegratorParams integrator;
  ActuatorLimits actuator;
  VelocityEstimatorParams estimator;
  SafetyLimits safety;
  LandingParams landing;
  ReferenceParams reference;
  ControllerParams controller;
  TelemetryParams telemetry;
  /// The `hardware:` section, validated in every mode (parse_hardware_section; the defaults
  /// when absent); a flight completes it with the command line (parse_rig_params).
  RigParams hardware;
};

/// Loads `path`, applies `overrides` ("dotted.key=value", YAML value syntax) and validates.
/// Throws ConfigError.
ExperimentConfig load_config(const std::string& path, const std::vector<std::string>& overrides);

/// The same from YAML text; `source_name` is used in error messages.
ExperimentConfig parse_config(const std::string& yaml_text, const std::string& source_name,
                              const std::vector<std::string>& overrides);

/// The most control ticks one run may hold: 10^9, i.e. 11.6 days at 1 kHz. Longer is no
/// experiment this tool runs, and the bound keeps every tick count and time far inside the
/// range where they are exact.
constexpr double kMaxRunTicks = 1e9;

/// Why a run of `duration_s` cannot be run at `sample_time_s` (> 0): not a positive finite
/// number, shorter than one control tick, or more than kMaxRunTicks ticks; nothing when it can.
/// Used for run.duration_s and for every duration given on the command line (--duration), so
/// that the experiment loop only sees runs it can count.
std::optional<std::string> run_duration_problem(double duration_s, double sample_time_s);

/// The PWM at which the configured plant hovers (without friction, drag, ground effect or
/// disturbance): eq. (1)'s tau_ESC0 - c/b, or with a thrust map the hover of that map within the
/// actuator's range (parse_config refuses a map without one). The descent's ceiling and the
/// rig's hover come from here, so that a curved rig lands about its own hover.
double hover_pwm_us(const ExperimentConfig& config);

const char* to_string(ControllerParams::Kind kind);

std::unique_ptr<Reference> make_reference(const ReferenceParams& params);
/// kExternal needs the transport installed by duav::telemetry (enable_external_controllers());
/// without it, throws duav::Error.
std::unique_ptr<Controller> make_controller(const ControllerParams& params);

}  // namespace duav
