// libFuzzer target for the config loader (parse_config: YAML, --set overrides, every section's
// validation). Built with clang by fuzz/CMakeLists.txt (-fsanitize=fuzzer,address,undefined) and
// run by fuzz/run.sh config and the ctest fuzz.config.
//
// The first byte picks how the rest becomes input:
//   even: the bytes are the YAML text itself (seeds: the configs in configs/);
//   odd:  the bytes drive a generator of YAML trees built from the loader's own vocabulary
//         (section and key names, enum values, extreme numbers, path-like names), in block or
//         flow style, with duplicate keys, aliases and nesting, plus up to three --set
//         overrides; random text alone would rarely get past the first unknown key.
//
// Besides crashes, leaks and UB (the sanitizers) and hangs (libFuzzer's -timeout), it checks what
// a validated config promises:
//   - the only exception is ConfigError;
//   - a config that loads has a duration the loop can count and a run name that is one folder;
//   - its reference and controller can be built, and the reference evaluated at both ends;
//   - its echo (effective_yaml, what summary.json records) loads again to the same run settings.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "duav/config.hpp"
#include "duav/error.hpp"

namespace {

void check(bool condition) {
  if (!condition) std::abort();
}

class Bytes {
 public:
  Bytes(const std::uint8_t* data, std::size_t size) : p_(data), n_(size) {}
  std::uint8_t next() {
    if (n_ == 0) return 0;
    --n_;
    return *p_++;
  }
  std::size_t below(std::size_t n) { return n == 0 ? 0 : next() % n; }
  bool empty() const { return n_ == 0; }

 private:
  const std::uint8_t* p_;
  std::size_t n_;
};

template <std::size_t N>
const char* pick(Bytes& b, const char* const (&words)[N]) {
  return words[b.below(N)];
}

const char* const kSections[] = {"name",       "run",         "output",  "plant",
                                 "integrator", "disturbance", "noise",   "actuator",
                                 "estimator",  "safety",      "landing", "reference",
                                 "controller", "telemetry",   "hardware"};

const char* const kKeys[] = {"duration_s",
                             "sample_time_s",
                             "seed",
                             "realtime_factor",
                             "dir",
                             "csv",
                             "csv_decimation",
                             "b_mm_s2_per_us",
                             "c_mm_s2",
                             "mass_kg",
                             "friction_force_N",
                             "tau_esc0_us",
                             "ground_z_mm",
                             "top_stop_z_mm",
                             "lag",
                             "placement",
                             "time_constant_s",
                             "initial",
                             "z_mm",
                             "zdot_mm_s",
                             "pwm_us",
                             "method",
                             "rtol",
                             "atol",
                             "rk4_substeps",
                             "max_step_s",
                             "type",
                             "amplitude_mm_s2",
                             "frequency_rad_s",
                             "phase_rad",
                             "start_s",
                             "end_s",
                             "std_mm",
                             "pwm_min_us",
                             "pwm_max_us",
                             "max_rate_us_per_s",
                             "velocity",
                             "filter_time_constant_s",
                             "max_altitude_mm",
                             "max_tracking_error_mm",
                             "max_stale_ticks",
                             "sink_rate_mm_s",
                             "floor_below_hover_us",
                             "touchdown_time_s",
                             "max_duration_s",
                             "points",
                             "z0_mm",
                             "height_mm",
                             "t_step_s",
                             "offset_mm",
                             "amplitude_mm",
                             "model",
                             "pid",
                             "smc",
                             "fsmfc",
                             "kp_us_per_mm",
                             "ki_us_per_mm_s",
                             "kd_us_s_per_mm",
                             "ziegler_nichols",
                             "delay_L_s",
                             "time_constant_T_s",
                             "derivative_filter_time_constant_s",
                             "anti_windup",
                             "back_calculation_time_s",
                             "hover_feedforward",
                             "k1_per_s",
                             "delta1_mm_s2",
                             "inverse_b_scope",
                             "compensate_friction",
                             "xi2_mm_s",
                             "k2_bounds",
                             "delta2_bounds",
                             "shoulders",
                             "k2_membership",
                             "k2_outputs",
                             "delta2_membership",
                             "delta2_outputs",
                             "fuzzy_input",
                             "mapping",
                             "rate_hz",
                             "channel_prefix",
                             "lcm_url",
                             "publish",
                             "baud"};

const char* const kScalars[] = {"0",
                                "1",
                                "-1",
                                "2",
                                "3",
                                "0.001",
                                "0.01",
                                "0.5",
                                "10",
                                "100",
                                "280",
                                "1580",
                                "1000",
                                "2000",
                                "1e300",
                                "-1e300",
                                "1e17",
                                "1e-9",
                                "1e-300",
                                ".inf",
                                "-.inf",
                                ".nan",
                                "9223372036854775807",
                                "-9223372036854775808",
                                "99999999999999999999",
                                "0x10",
                                "1_000",
                                "true",
                                "false",
                                "null",
                                "~",
                                "''",
                                "\"\"",
                                "pid",
                                "smc",
                                "fsmfc",
                                "trapezoid_eq31",
                                "waypoints",
                                "step",
                                "sine",
                                "hold",
                                "constant",
                                "cvode",
                                "arkode",
                                "rk4",
                                "none",
                                "reference",
                                "actuator",
                                "sensor",
                                "conditional",
                                "back_calculation",
                                "whole_law",
                                "reference_only",
                                "abs_error",
                                "error",
                                "inverse_dynamics",
                                "direct",
                                "difference",
                                "true_state",
                                "../../x",
                                "a/b",
                                "..",
                                ".",
                                "run",
                                "memq://",
                                "\"a\\tb\"",
                                "'it''s'",
                                "*a",
                                "&a 1",
                                "!!str 3",
                                "!!binary aGk=",
                                "[]",
                                "{}",
                                "[0, 3, 8]",
                                "[[0, 0], [5, 10]]",
                                "[1, 2]"};

constexpr int kMaxDepth = 5;

std::string indent(int depth) {
  return std::string(static_cast<std::size_t>(2 * depth), ' ');
}

std::string scalar(Bytes& b) {
  if (b.below(8) == 0) {
    // Raw bytes as a scalar (printable, so the document stays one document).
    std::string s;
    for (std::size_t n = 1 + b.below(8); n > 0; --n) s += static_cast<char>(' ' + b.below(95));
    return s;
  }
  return pick(b, kScalars);
}

std::string key(Bytes& b, int depth) {
  if (b.below(16) == 0) return scalar(b);
  return depth == 0 ? pick(b, kSections) : pick(b, kKeys);
}

std::string flow(Bytes& b, int depth);

/// A flow-style node: scalar, [list] or {map}.
std::string flow(Bytes& b, int depth) {
  const std::size_t kind = depth >= kMaxDepth ? 0 : b.below(4);
  if (kind <= 1) return scalar(b);
  const bool map = kind == 3;
  std::string s = map ? "{" : "[";
  for (std::size_t n = b.below(5); n > 0; --n) {
    if (map) s += key(b, depth + 1) + ": ";
    s += flow(b, depth + 1);
    if (n > 1) s += ", ";
  }
  return s + (map ? "}" : "]");
}

/// A block-style mapping at `depth`, one key per line (keys may repeat).
void block_map(Bytes& b, int depth, std::string& out) {
  for (std::size_t n = 1 + b.below(6); n > 0 && !b.empty(); --n) {
    out += indent(depth) + key(b, depth) + ":";
    const std::size_t kind = depth >= kMaxDepth ? 0 : b.below(6);
    if (kind <= 2) {
      out += " " + flow(b, depth) + "\n";
    } else if (kind <= 4) {
      out += "\n";
      block_map(b, depth + 1, out);
    } else {
      out += "\n";
      for (std::size_t m = 1 + b.below(3); m > 0; --m) {
        out += indent(depth + 1) + "- " + flow(b, depth + 1) + "\n";
      }
    }
  }
}

std::string override_text(Bytes& b) {
  std::string k = pick(b, kSections);
  for (std::size_t n = b.below(3); n > 0; --n) {
    k += ".";
    k += b.below(4) == 0 ? std::to_string(b.below(3)) : std::string(pick(b, kKeys));
  }
  return k + "=" + (b.below(8) == 0 ? std::string() : flow(b, 1));
}

void check_loaded(const duav::ExperimentConfig& c) {
  check(!duav::run_duration_problem(c.run.duration_s, c.run.sample_time_s));
  check(!c.run.name.empty() && c.run.name != "." && c.run.name != "..");
  check(c.run.name.find('/') == std::string::npos);
  const auto reference = duav::make_reference(c.reference);
  (void)reference->at(0.0);
  (void)reference->at(reference->end_time_s());
  // Every built-in controller builds from any config that loads. An external one would open its
  // LCM link (and start its command), which is the run's business, not the loader's.
  if (c.controller.kind != duav::ControllerParams::Kind::kExternal) {
    (void)duav::make_controller(c.controller);
  }
  // The echo loads again, to the same run (it is what summary.json records).
  const duav::ExperimentConfig again = duav::parse_config(c.effective_yaml, "echo", {});
  check(again.run.name == c.run.name && again.run.seed == c.run.seed);
  check(again.run.duration_s == c.run.duration_s);
  check(again.run.sample_time_s == c.run.sample_time_s);
  check(again.controller.kind == c.controller.kind);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  Bytes b(data + 1, size - 1);
  std::string text;
  std::vector<std::string> overrides;
  if ((data[0] & 1) == 0) {
    text.assign(reinterpret_cast<const char*>(data + 1), size - 1);
  } else {
    if (b.below(4) == 0) {
      text = flow(b, 0) + "\n";
    } else {
      block_map(b, 0, text);
    }
    for (std::size_t n = b.below(4); n > 0; --n) overrides.push_back(override_text(b));
  }
  duav::ExperimentConfig config;
  try {
    config = duav::parse_config(text, "fuzz.yaml", overrides);
  } catch (const duav::ConfigError&) {
    return 0;  // the expected way to refuse; any other exception escapes and aborts
  }
  check_loaded(config);
  return 0;
}
