#include "duav/config.hpp"

#include <yaml-cpp/yaml.h>

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <system_error>

#include "duav/config_reader.hpp"
#include "duav/error.hpp"

namespace duav {

namespace {

// ---- --set overrides ---------------------------------------------------------------------

bool is_index(const std::string& part) {
  return !part.empty() && part.find_first_not_of("0123456789") == std::string::npos;
}

/// The list entry `part` names (is_index(part)), or throws when the list has no such entry; an
/// index too long for any integer type is past the end of every list too.
std::size_t list_index(const YAML::Node& list, const std::string& part, const std::string& key,
                       const std::string& source) {
  std::size_t idx = 0;
  const auto [end, ec] = std::from_chars(part.data(), part.data() + part.size(), idx);
  if (ec != std::errc() || end != part.data() + part.size() || idx >= list.size()) {
    throw ConfigError(source + " (--set " + key + ")", key, 0,
                      "index " + part + " is past the end of the list, which has " +
                          std::to_string(list.size()) + (list.size() == 1 ? " entry" : " entries"));
  }
  return idx;
}

std::vector<std::string> split_key(const std::string& key) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream is(key);
  while (std::getline(is, part, '.')) parts.push_back(part);
  return parts;
}

/// Applies "a.b.c=value" to the tree; numeric parts index sequences. Returns the dotted key in
/// the form the readers report ("a.b[2].c").
std::string apply_override(YAML::Node& root, const std::string& assignment,
                           const std::string& source) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw ConfigError("--set", assignment, 0, "expected key=value, e.g. run.sample_time_s=0.01");
  }
  const std::string key = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  if (text.find_first_not_of(" \t") == std::string::npos) {
    // YAML reads an empty value as null, i.e. the default: almost always a forgotten value.
    throw ConfigError(source + " (--set " + key + ")", key, 0,
                      "has no value: give --set " + key +
                          "=VALUE (to keep the default, leave the --set out; an explicit null "
                          "is written ~)");
  }
  YAML::Node value;
  try {
    value = load_yaml(text, "--set " + key);
  } catch (const ConfigError& e) {
    throw ConfigError(source + " (--set " + key + ")", key, 0,
                      std::string("value is not valid YAML: ") + e.what());
  }
  const auto parts = split_key(key);
  if (parts.empty()) throw ConfigError("--set", key, 0, "empty key");
  // Walks the parts, assigning at the last: a list takes an index, a mapping (or nothing yet) a
  // key, and a single value neither (yaml-cpp would throw BadSubscript, or turn a list into a
  // mapping).
  YAML::Node cur;
  cur.reset(root);
  std::string dotted;
  const auto fail_at = [&](const std::string& why) -> ConfigError {
    return ConfigError(source + " (--set " + key + ")", key, 0,
                       "'" + (dotted.empty() ? std::string("the top level") : dotted) + "' " + why);
  };
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const std::string& p = parts[i];
    const bool last = i + 1 == parts.size();
    if (cur.IsSequence()) {
      if (!is_index(p)) throw fail_at("is a list: give an index (0, 1, ...), not '" + p + "'");
      const std::size_t idx = list_index(cur, p, key, source);
      dotted += "[" + p + "]";
      if (last) {
        cur[idx] = value;
      } else {
        YAML::Node next = cur[idx];
        cur.reset(next);
      }
    } else if (cur.IsMap() || cur.IsNull()) {
      dotted += (dotted.empty() ? "" : ".") + p;
      if (last) {
        cur[p] = value;
      } else {
        if (!cur[p].IsDefined() || cur[p].IsNull()) cur[p] = YAML::Node(YAML::NodeType::Map);
        YAML::Node next = cur[p];
        cur.reset(next);
      }
    } else {
      throw fail_at("is a single value, not a mapping with '" + p + "' in it");
    }
  }
  return dotted;
}

// ---- sections ----------------------------------------------------------------------------

TriangularMf parse_mf(ConfigSection& s, const std::string& key, const std::vector<double>& v,
                      std::size_t index) {
  if (v.size() != 3) {
    s.fail(key, "membership function " + std::to_string(index) +
                    " needs [left, peak, right], got " + std::to_string(v.size()) + " numbers");
  }
  if (!(v[0] <= v[1] && v[1] <= v[2] && v[0] < v[2])) {
    s.fail(key, "membership function " + std::to_string(index) +
                    " breakpoints must ascend: left <= peak <= right, left < right");
  }
  return TriangularMf{v[0], v[1], v[2]};
}

SugenoParams parse_schedule(ConfigSection& s, const std::string& mf_key, const std::string& out_key,
                            const SugenoParams& fallback, bool shoulders) {
  SugenoParams p;
  p.shoulders = shoulders;
  const YAML::Node mfs = s.raw(mf_key);
  if (mfs.IsDefined() && !mfs.IsNull()) {
    if (!mfs.IsSequence()) s.fail(mf_key, "expected a list of [left, peak, right] triples");
    for (std::size_t i = 0; i < mfs.size(); ++i) {
      std::vector<double> v;
      if (!mfs[i].IsSequence()) s.fail(mf_key, "expected a list of [left, peak, right] triples");
      for (const auto& x : mfs[i]) {
        try {
          v.push_back(x.as<double>());
        } catch (const YAML::Exception&) {
          s.fail(mf_key, "breakpoints must be numbers");
        }
        // YAML reads .inf and .nan as numbers; the fuzzy system needs finite feet (eq. 20-21).
        if (!std::isfinite(v.back())) s.fail(mf_key, "breakpoints must be finite");
      }
      p.inputs.push_back(parse_mf(s, mf_key, v, i));
    }
  } else {
    p.inputs = fallback.inputs;
  }
  p.outputs = s.numbers(out_key, fallback.outputs);
  if (p.inputs.empty()) s.fail(mf_key, "needs at least one membership function");
  if (p.outputs.size() != p.inputs.size()) {
    s.fail(out_key, "needs one output per membership function (" + std::to_string(p.inputs.size()) +
                        "), got " + std::to_string(p.outputs.size()));
  }
  for (std::size_t i = 1; i < p.inputs.size(); ++i) {
    if (!(p.inputs[i].peak > p.inputs[i - 1].peak && p.inputs[i].left >= p.inputs[i - 1].left &&
          p.inputs[i].right >= p.inputs[i - 1].right)) {
      s.fail(mf_key,
             "membership functions must ascend (peaks strictly increasing, feet "
             "non-decreasing); function " +
                 std::to_string(i) + " does not");
    }
    if (p.inputs[i].left > p.inputs[i - 1].right) {
      s.fail(mf_key, "membership functions " + std::to_string(i - 1) + " and " + std::to_string(i) +
                         " leave a gap where no rule fires");
    }
  }
  return p;
}

std::pair<double, double> parse_bounds(ConfigSection& s, const std::string& key,
                                       std::pair<double, double> fallback) {
  const auto v = s.numbers(key, {fallback.first, fallback.second});
  if (v.size() != 2) s.fail(key, "expected [min, max]");
  if (!(v[0] > 0.0 && v[0] <= v[1])) s.fail(key, "expected 0 < min <= max");
  return {v[0], v[1]};
}

// plant.effects: the rig effects of docs/model.md, each off unless its section is present.
ConfigSection parse_effects(ConfigSection s, PlantParams& p) {
  RigEffects& e = p.effects;
  if (s.has("thrust_map")) {
    ConfigSection t = s.section("thrust_map");
    // "quadratic" is eq. (1) plus a_2 (p - tau_ESC0)^2: the polynomial [c, b, a_2], with one
    // number to sweep (configs/sweeps/rig_thrust_curvature.yaml).
    enum class Model { kLinear, kQuadratic, kPolynomial, kTable };
    const Model model = t.choice<Model>("model", Model::kLinear,
                                        {{"linear", Model::kLinear},
                                         {"quadratic", Model::kQuadratic},
                                         {"polynomial", Model::kPolynomial},
                                         {"table", Model::kTable}});
    e.thrust.kind = model == Model::kLinear  ? ThrustMap::Kind::kLinear
                    : model == Model::kTable ? ThrustMap::Kind::kTable
                                             : ThrustMap::Kind::kPolynomial;
    if (model == Model::kQuadratic) {
      e.thrust.coefficients = {p.c_mm_s2, p.b_mm_s2_per_us,
                               t.number("curvature_mm_s2_per_us2", 0.0)};
    }
    if (model == Model::kPolynomial) {
      e.thrust.coefficients = t.numbers("coefficients", {});
      if (e.thrust.coefficients.size() < 3) {
        t.fail("coefficients",
               "a thrust polynomial needs at least a_0, a_1, a_2 (quadratic), in mm/s^2 per us^k");
      }
    }
    if (e.thrust.kind == ThrustMap::Kind::kTable) {
      e.thrust.table_pwm_us = t.numbers("pwm_us", {});
      e.thrust.table_thrust_kgf = t.numbers("thrust_kgf", {});
      const auto& pw = e.thrust.table_pwm_us;
      const auto& th = e.thrust.table_thrust_kgf;
      if (pw.size() < 2) t.fail("pwm_us", "a thrust table needs at least two points");
      if (th.size() != pw.size()) t.fail("thrust_kgf", "needs one value per entry of pwm_us");
      for (std::size_t i = 1; i < pw.size(); ++i) {
        if (!(pw[i] > pw[i - 1])) t.fail("pwm_us", "must increase strictly");
        if (!(th[i] > th[i - 1])) {
          t.fail("thrust_kgf", "must increase strictly with pwm_us (entry " + std::to_string(i) +
                                   "): a thrust map is monotonic");
        }
      }
    }
    t.finish();
  }
  if (s.has("motor_lag")) {
    ConfigSection m = s.section("motor_lag");
    e.motor_lag_time_constant_s = m.number("time_constant_s", 0.0, NumberRange::positive());
    m.finish();
  }
  if (s.has("drag")) {
    ConfigSection d = s.section("drag");
    e.drag_linear_per_s = d.number("linear_per_s", 0.0, NumberRange::non_negative());
    e.drag_quadratic_per_mm = d.number("quadratic_per_mm", 0.0, NumberRange::non_negative());
    d.finish();
  }
  if (s.has("ground_effect")) {
    ConfigSection g = s.section("ground_effect");
    e.ground_effect = true;
    e.rotor_radius_mm = g.number("rotor_radius_mm", e.rotor_radius_mm, NumberRange::positive());
    if (!g.has("rotor_height_at_z0_mm")) {
      g.fail("rotor_height_at_z0_mm",
             "is required: the rotor plane's height above the ground at z = 0, in mm");
    }
    e.rotor_height_at_z0_mm = g.number("rotor_height_at_z0_mm", 0.0);
    if (!(p.ground_z_mm + e.rotor_height_at_z0_mm > 0.25 * e.rotor_radius_mm)) {
      g.fail("rotor_height_at_z0_mm",
             "the rotor must stay above R/4 at the ground stop (Cheeseman-Bennett diverges there)");
    }
    g.finish();
  }
  s.finish();
  return s;
}

ControllerModel parse_model(ConfigSection s, const PlantParams& plant) {
  ControllerModel m;
  m.b_mm_s2_per_us = s.number("b_mm_s2_per_us", plant.b_mm_s2_per_us, NumberRange::positive());
  m.c_mm_s2 = s.number("c_mm_s2", plant.c_mm_s2);
  const double mass = s.number("mass_kg", plant.mass_kg, NumberRange::positive());
  const double friction =
      s.number("friction_force_N", plant.friction_force_N, NumberRange::non_negative());
  m.friction_accel_mm_s2 = 1000.0 * friction / mass;
  s.finish();
  return m;
}

PidParams parse_pid(ConfigSection s, const ControllerModel& model) {
  PidParams p;
  p.model = model;
  const bool explicit_gains =
      s.has("kp_us_per_mm") || s.has("ki_us_per_mm_s") || s.has("kd_us_s_per_mm");
  if (s.has("ziegler_nichols")) {
    if (explicit_gains) {
      s.fail("ziegler_nichols", "give either the gains or ziegler_nichols, not both");
    }
    ConfigSection zn = s.section("ziegler_nichols");
    const double L = zn.number("delay_L_s", 1.5, NumberRange::positive());
    const double T = zn.number("time_constant_T_s", 13.8, NumberRange::positive());
    zn.finish();
    const PidGains g = ziegler_nichols_table1(L, T);
    p.kp_us_per_mm = g.kp;
    p.ki_us_per_mm_s = g.ki;
    p.kd_us_s_per_mm = g.kd;
  } else {
    s.section("ziegler_nichols");
    p.kp_us_per_mm = s.number("kp_us_per_mm", p.kp_us_per_mm, NumberRange::non_negative());
    p.ki_us_per_mm_s = s.number("ki_us_per_mm_s", p.ki_us_per_mm_s, NumberRange::non_negative());
    p.kd_us_s_per_mm = s.number("kd_us_s_per_mm", p.kd_us_s_per_mm, NumberRange::non_negative());
  }
  p.derivative_filter_time_constant_s =
      s.number("derivative_filter_time_constant_s", p.derivative_filter_time_constant_s,
               NumberRange::non_negative());
  p.anti_windup = s.choice<AntiWindup>("anti_windup", p.anti_windup,
                                       {{"none", AntiWindup::kNone},
                                        {"conditional", AntiWindup::kConditional},
                                        {"back_calculation", AntiWindup::kBackCalculation}});
  p.back_calculation_time_s =
      s.number("back_calculation_time_s", p.back_calculation_time_s, NumberRange::positive());
  p.hover_feedforward = s.boolean("hover_feedforward", p.hover_feedforward);
  s.finish();
  return p;
}

SmcParams parse_smc(ConfigSection s, const ControllerModel& model) {
  SmcParams p;
  p.model = model;
  p.k1_per_s = s.number("k1_per_s", p.k1_per_s, NumberRange::positive());
  p.delta1_mm_s2 = s.number("delta1_mm_s2", p.delta1_mm_s2, NumberRange::positive());
  p.inverse_b_scope =
      s.choice<InverseGainScope>("inverse_b_scope", p.inverse_b_scope,
                                 {{"whole_law", InverseGainScope::kWholeLaw},
                                  {"reference_only", InverseGainScope::kReferenceOnly}});
  p.compensate_friction = s.boolean("compensate_friction", p.compensate_friction);
  s.finish();
  return p;
}

FsmfcParams parse_fsmfc(ConfigSection s, const ControllerModel& model) {
  FsmfcParams p = paper_fsmfc_params();
  p.model = model;
  p.xi2_mm_s = s.number("xi2_mm_s", p.xi2_mm_s, NumberRange::positive());
  std::tie(p.k2_min, p.k2_max) = parse_bounds(s, "k2_bounds", {p.k2_min, p.k2_max});
  std::tie(p.delta2_min, p.delta2_max) =
      parse_bounds(s, "delta2_bounds", {p.delta2_min, p.delta2_max});
  const bool shoulders = s.boolean("shoulders", true);
  p.k_schedule = parse_schedule(s, "k2_membership", "k2_outputs", p.k_schedule, shoulders);
  p.delta_schedule =
      parse_schedule(s, "delta2_membership", "delta2_outputs", p.delta_schedule, shoulders);
  for (double k : p.k_schedule.outputs) {
    if (k < p.k2_min || k > p.k2_max) {
      s.fail("k2_outputs", "every k_M must lie within k2_bounds (eq. 25)");
    }
  }
  for (double d : p.delta_schedule.outputs) {
    if (d < p.delta2_min || d > p.delta2_max) {
      s.fail("delta2_outputs", "every delta_M must lie within delta2_bounds (eq. 26)");
    }
  }
  p.fuzzy_input =
      s.choice<FuzzyInput>("fuzzy_input", p.fuzzy_input,
                           {{"abs_error", FuzzyInput::kAbsError}, {"error", FuzzyInput::kError}});
  p.mapping =
      s.choice<VirtualInputMapping>("mapping", p.mapping,
                                    {{"inverse_dynamics", VirtualInputMapping::kInverseDynamics},
                                     {"direct", VirtualInputMapping::kDirect}});
  p.compensate_friction = s.boolean("compensate_friction", p.compensate_friction);
  p.surface = s.choice<FsmfcSurface>("surface", p.surface,
                                     {{"printed", FsmfcSurface::kPrinted},
                                      {"derivative", FsmfcSurface::kDerivative},
                                      {"damped", FsmfcSurface::kDamped}});
  p.tolerated_lag_s = s.number("tolerated_lag_s", p.tolerated_lag_s, NumberRange::non_negative());
  s.finish();
  return p;
}

ExternalControllerParams parse_external(ConfigSection s, const ActuatorLimits& actuator) {
  ExternalControllerParams p;
  const YAML::Node cmd = s.raw("command");
  if (cmd.IsDefined() && !cmd.IsNull()) {
    if (!cmd.IsSequence() || cmd.size() == 0) {
      s.fail("command",
             "expected the program and its arguments as a list, e.g. [python3, "
             "examples/offboard_pid.py]");
    }
    for (const auto& a : cmd) {
      if (!a.IsScalar() || a.Scalar().empty()) s.fail("command", "every entry must be a string");
      p.command.push_back(a.Scalar());
    }
  }
  p.lcm_url = s.string("lcm_url", "");
  if (p.lcm_url.rfind("udpm://", 0) == 0) {
    // Control traffic never leaves the machine (docs/offboard.md): ttl=0, given or implied.
    const auto at = p.lcm_url.find("ttl=");
    if (at != std::string::npos) {
      const auto end = p.lcm_url.find('&', at);
      const std::string ttl =
          p.lcm_url.substr(at + 4, end == std::string::npos ? end : end - at - 4);
      if (ttl != "0") {
        s.fail("lcm_url", "a udpm URL must keep ttl=0: control traffic never leaves the machine");
      }
    }
  }
  p.channel = s.string("channel", p.channel);
  if (p.channel.empty()) s.fail("channel", "must not be empty");
  using T = ExternalControllerParams::Timing;
  p.timing =
      s.choice<T>("timing", p.timing,
                  {{"auto", T::kAuto}, {"lockstep", T::kLockstep}, {"deadline", T::kDeadline}});
  p.timeout_s = s.number("timeout_s", p.timeout_s, NumberRange::positive());
  p.deadline_s = s.number("deadline_s", p.deadline_s, NumberRange::non_negative());
  p.hold_ticks = static_cast<int>(s.integer("hold_ticks", p.hold_ticks, 0, 1000000));
  // Not saturation (the command chain clips any request to the PWM range): a guard against
  // garbage and unit mistakes. A noisy difference-estimated z' makes the built-in PID ask for
  // several times the PWM span (0.5 mm of noise at 1 ms: |K_D e'| ~ 5000 us), so the default
  // is a hundred spans: far beyond any law's request, far below a unit slip of 1e3 or 1e6.
  p.max_abs_tau_u_us =
      s.number("max_abs_tau_u_us", 100.0 * (actuator.pwm_max_us - actuator.pwm_min_us),
               NumberRange::positive());
  p.initial_hold_tau_u_us = actuator.pwm_min_us - actuator.tau_esc0_us;
  s.finish();
  return p;
}

ReferenceParams parse_reference(ConfigSection s, double duration_s) {
  ReferenceParams r;
  using K = ReferenceParams::Kind;
  r.kind = s.choice<K>("type", K::kTrapezoidEq31,
                       {{"trapezoid_eq31", K::kTrapezoidEq31},
                        {"waypoints", K::kWaypoints},
                        {"step", K::kStep},
                        {"sine", K::kSine},
                        {"hold", K::kHold}});
  r.end_s = s.number("end_s", duration_s, NumberRange::positive());
  switch (r.kind) {
    case K::kTrapezoidEq31:
      break;
    case K::kWaypoints: {
      const YAML::Node pts = s.raw("points");
      if (!pts.IsDefined() || !pts.IsSequence() || pts.size() < 2) {
        s.fail("points", "waypoints need a list of at least two [t_s, z_mm] pairs");
      }
      for (std::size_t i = 0; i < pts.size(); ++i) {
        if (!pts[i].IsSequence() || pts[i].size() != 2) {
          s.fail("points", "entry " + std::to_string(i) + " must be [t_s, z_mm]");
        }
        Waypoint w;
        try {
          w.t_s = pts[i][0].as<double>();
          w.z_mm = pts[i][1].as<double>();
        } catch (const YAML::Exception&) {
          s.fail("points", "entry " + std::to_string(i) + " must hold two numbers");
        }
        if (!std::isfinite(w.t_s) || !std::isfinite(w.z_mm)) {
          s.fail("points", "entry " + std::to_string(i) + " must hold two finite numbers");
        }
        if (!r.points.empty() && !(w.t_s > r.points.back().t_s)) {
          s.fail("points", "times must increase strictly (entry " + std::to_string(i) + ")");
        }
        if (r.points.empty() && w.t_s < 0.0) s.fail("points", "times must be >= 0");
        r.points.push_back(w);
      }
      break;
    }
    case K::kStep:
      r.z0_mm = s.number("z0_mm", 0.0);
      r.height_mm = s.number("height_mm", 100.0);
      r.t_step_s = s.number("t_step_s", 1.0, NumberRange::non_negative());
      if (!(r.t_step_s < r.end_s)) s.fail("t_step_s", "must be before reference.end_s");
      break;
    case K::kSine:
      r.offset_mm = s.number("offset_mm", 300.0);
      r.amplitude_mm = s.number("amplitude_mm", 100.0, NumberRange::non_negative());
      r.frequency_rad_s = s.number("frequency_rad_s", 0.1, NumberRange::positive());
      r.phase_rad = s.number("phase_rad", 0.0);
      break;
    case K::kHold:
      r.z0_mm = s.number("z_mm", 300.0);
      break;
  }
  s.finish();
  return r;
}

std::vector<DisturbanceTerm> parse_disturbance(ConfigSection& root) {
  std::vector<DisturbanceTerm> terms;
  for (ConfigSection& s : root.sections("disturbance")) {
    DisturbanceTerm d;
    using K = DisturbanceTerm::Kind;
    d.kind = s.choice<K>("type", K::kSine,
                         {{"sine", K::kSine}, {"constant", K::kConstant}, {"step", K::kStep}});
    d.amplitude_mm_s2 = s.number("amplitude_mm_s2", 0.0);
    if (d.kind == K::kSine) {
      d.frequency_rad_s = s.number("frequency_rad_s", 1.0, NumberRange::non_negative());
      d.phase_rad = s.number("phase_rad", 0.0);
    }
    if (d.kind == K::kStep) {
      d.start_s = s.number("start_s", 0.0, NumberRange::non_negative());
      d.end_s = s.number("end_s", 1e300, NumberRange::positive());
      if (!(d.end_s > d.start_s)) s.fail("end_s", "must be after start_s");
    }
    s.finish();
    terms.push_back(d);
  }
  return terms;
}

ExperimentConfig parse_tree(YAML::Node root, std::shared_ptr<ConfigOrigin> origin,
                            const std::string& text_after_overrides) {
  ExperimentConfig cfg;
  cfg.source_file = origin->file;
  cfg.effective_yaml = text_after_overrides;
  ConfigSection top(root, origin, "");

  cfg.run.name = top.folder_name("name", "run");
  {
    ConfigSection s = top.section("run");
    cfg.run.duration_s = s.number("duration_s", cfg.run.duration_s, NumberRange::positive());
    cfg.run.sample_time_s =
        s.number("sample_time_s", cfg.run.sample_time_s, NumberRange{0.0, 1.0, true, false});
    cfg.run.seed = static_cast<std::uint64_t>(s.integer("seed", 1, 0, INT64_MAX));
    cfg.run.realtime_factor = s.number("realtime_factor", 0.0, NumberRange::non_negative());
    if (const auto problem = run_duration_problem(cfg.run.duration_s, cfg.run.sample_time_s)) {
      s.fail("duration_s", *problem);
    }
    s.finish();
  }
  {
    ConfigSection s = top.section("output");
    cfg.output.dir = s.string("dir", "");
    cfg.output.csv = s.boolean("csv", true);
    cfg.output.csv_decimation = static_cast<int>(s.integer("csv_decimation", 1, 1, 1000000));
    s.finish();
  }
  std::optional<ConfigSection> effects_section;  // for the hover check after the actuator
  {
    ConfigSection s = top.section("plant");
    PlantParams& p = cfg.plant;
    p.b_mm_s2_per_us = s.number("b_mm_s2_per_us", p.b_mm_s2_per_us, NumberRange::positive());
    p.c_mm_s2 = s.number("c_mm_s2", p.c_mm_s2);
    p.mass_kg = s.number("mass_kg", p.mass_kg, NumberRange::positive());
    p.friction_force_N =
        s.number("friction_force_N", p.friction_force_N, NumberRange::non_negative());
    p.tau_esc0_us = s.number("tau_esc0_us", p.tau_esc0_us, NumberRange::positive());
    p.ground_z_mm = s.number("ground_z_mm", p.ground_z_mm);
    p.top_stop_z_mm = s.number("top_stop_z_mm", p.top_stop_z_mm);
    if (!(p.top_stop_z_mm > p.ground_z_mm)) s.fail("top_stop_z_mm", "must be above ground_z_mm");
    {
      ConfigSection lag = s.section("lag");
      p.lag.placement = lag.choice<LagPlacement>("placement", p.lag.placement,
                                                 {{"reference", LagPlacement::kReference},
                                                  {"actuator", LagPlacement::kActuator},
                                                  {"sensor", LagPlacement::kSensor},
                                                  {"none", LagPlacement::kNone}});
      p.lag.time_constant_s =
          lag.number("time_constant_s", p.lag.time_constant_s, NumberRange::positive());
      lag.finish();
    }
    effects_section = parse_effects(s.section("effects"), p);
    {
      ConfigSection init = s.section("initial");
      cfg.initial.z_mm =
          init.number("z_mm", p.ground_z_mm, NumberRange::closed(p.ground_z_mm, p.top_stop_z_mm));
      cfg.initial.zdot_mm_s = init.number("zdot_mm_s", 0.0);
      cfg.initial.applied_pwm_us = init.number("pwm_us", p.tau_esc0_us, NumberRange::positive());
      cfg.initial.sensed_z_mm = cfg.initial.z_mm;
      cfg.initial.mode = cfg.initial.z_mm <= p.ground_z_mm && cfg.initial.zdot_mm_s <= 0.0
                             ? PlantMode::kOnGround
                             : PlantMode::kFree;
      init.finish();
    }
    s.finish();
  }
  {
    ConfigSection s = top.section("integrator");
    IntegratorParams& i = cfg.integrator;
    i.method = s.choice<IntegratorMethod>("method", i.method,
                                          {{"cvode", IntegratorMethod::kCvode},
                                           {"rk4", IntegratorMethod::kRk4},
                                           {"arkode", IntegratorMethod::kArkode}});
    i.rtol = s.number("rtol", i.rtol, NumberRange{0.0, 1e-2, true, false});
    i.atol = s.number("atol", i.atol, NumberRange{0.0, 1.0, true, false});
    i.rk4_substeps = static_cast<int>(s.integer("rk4_substeps", i.rk4_substeps, 1, 100000));
    i.max_step_s = s.number("max_step_s", i.max_step_s, NumberRange::non_negative());
    s.finish();
  }
  cfg.disturbance = parse_disturbance(top);
  {
    ConfigSection s = top.section("noise");
    cfg.noise.std_mm = s.number("std_mm", 0.0, NumberRange::non_negative());
    s.finish();
  }
  {
    ConfigSection s = top.section("actuator");
    ActuatorLimits& a = cfg.actuator;
    a.tau_esc0_us = s.number("tau_esc0_us", cfg.plant.tau_esc0_us, NumberRange::positive());
    a.pwm_min_us = s.number("pwm_min_us", a.pwm_min_us, NumberRange::positive());
    a.pwm_max_us = s.number("pwm_max_us", a.pwm_max_us, NumberRange::positive());
    if (!(a.pwm_max_us > a.pwm_min_us)) s.fail("pwm_max_us", "must be above pwm_min_us");
    if (a.tau_esc0_us < a.pwm_min_us || a.tau_esc0_us > a.pwm_max_us) {
      s.fail("tau_esc0_us", "must lie within [pwm_min_us, pwm_max_us]");
    }
    a.max_rate_us_per_s = s.number("max_rate_us_per_s", 0.0, NumberRange::non_negative());
    s.finish();
    // A thrust map that cannot hold the vehicle anywhere in the ESC's range has no hover.
    if (cfg.plant.effects.thrust.kind != ThrustMap::Kind::kLinear &&
        std::isnan(hover_pwm_us(cfg.plant, a.pwm_min_us, a.pwm_max_us))) {
      effects_section->fail("thrust_map",
                            "the thrust map has no hover solution (A(p) = 0 rising) within the "
                            "actuator's PWM range [" +
                                std::to_string(a.pwm_min_us) + ", " + std::to_string(a.pwm_max_us) +
                                "] us");
    }
  }
  {
    ConfigSection s = top.section("estimator");
    using Src = VelocityEstimatorParams::Source;
    cfg.estimator.source = s.choice<Src>("velocity", Src::kDifference,
                                         {{"difference", Src::kDifference},
                                          {"true_state", Src::kTrueState},
                                          {"observer", Src::kObserver}});
    cfg.estimator.filter_time_constant_s =
        s.number("filter_time_constant_s", 0.0, NumberRange::non_negative());
    cfg.estimator.observer_bandwidth_rad_s =
        s.number("observer_bandwidth_rad_s", 0.0, NumberRange::non_negative());
    if (cfg.estimator.source == Src::kObserver && !(cfg.estimator.observer_bandwidth_rad_s > 0.0))
      s.fail("observer_bandwidth_rad_s", "must be > 0 with velocity: observer");
    cfg.estimator.b_mm_s2_per_us = cfg.plant.b_mm_s2_per_us;
    cfg.estimator.c_mm_s2 = cfg.plant.c_mm_s2;
    s.finish();
  }
  {
    ConfigSection s = top.section("safety");
    cfg.safety.max_altitude_mm = s.number("max_altitude_mm", 0.0, NumberRange::non_negative());
    cfg.safety.max_tracking_error_mm =
        s.number("max_tracking_error_mm", 0.0, NumberRange::non_negative());
    cfg.safety.max_stale_ticks = static_cast<int>(s.integer("max_stale_ticks", 0, 0, 1000000));
    {
      // Plausibility of the altitude reading (include/duav/sensor_check.hpp, docs/rig.md).
      ConfigSection q = s.section("sensor");
      SensorCheckParams& c = cfg.safety.sensor;
      c.noise_band_mm = q.number("noise_band_mm", c.noise_band_mm, NumberRange::positive());
      c.unmodelled_accel_mm_s2 =
          q.number("unmodelled_accel_mm_s2", c.unmodelled_accel_mm_s2, NumberRange::non_negative());
      c.max_speed_mm_s = q.number("max_speed_mm_s", c.max_speed_mm_s, NumberRange::positive());
      q.finish();
    }
    s.finish();
  }
  {
    // The controlled descent (include/duav/descent.hpp; defaults and why: docs/rig.md).
    ConfigSection s = top.section("landing");
    LandingParams& l = cfg.landing;
    l.sink_rate_mm_s = s.number("sink_rate_mm_s", l.sink_rate_mm_s, NumberRange::positive());
    l.velocity_gain_us_per_mm_s =
        s.number("velocity_gain_us_per_mm_s", l.velocity_gain_us_per_mm_s, NumberRange::positive());
    l.floor_below_hover_us =
        s.number("floor_below_hover_us", l.floor_below_hover_us, NumberRange::positive());
    l.brake_above_hover_us =
        s.number("brake_above_hover_us", l.brake_above_hover_us, NumberRange::non_negative());
    l.velocity_window_s =
        s.number("velocity_window_s", l.velocity_window_s, NumberRange::positive());
    l.touchdown_altitude_mm =
        s.number("touchdown_altitude_mm", l.touchdown_altitude_mm, NumberRange::non_negative());
    l.touchdown_time_s = s.number("touchdown_time_s", l.touchdown_time_s, NumberRange::positive());
    l.max_duration_s = s.number("max_duration_s", l.max_duration_s, NumberRange::positive());
    // The descent counts its ticks as the run does (a ceil that would overflow at 1e300 s).
    if (cfg.landing.max_duration_s / cfg.run.sample_time_s > kMaxRunTicks) {
      if (const auto problem =
              run_duration_problem(cfg.landing.max_duration_s, cfg.run.sample_time_s)) {
        s.fail("max_duration_s", *problem);
      }
    }
    s.finish();
  }
  {
    cfg.reference = parse_reference(top.section("reference"), cfg.run.duration_s);
    const auto ref = make_reference(cfg.reference);
    if (ref->end_time_s() > cfg.run.duration_s + 1e-9) {
      ConfigSection run = top.section("run");
      std::ostringstream os;
      os << "run of " << cfg.run.duration_s << " s does not cover the reference, which ends at "
         << ref->end_time_s() << " s";
      run.fail("duration_s", os.str());
    }
  }
  {
    ConfigSection s = top.section("controller");
    using K = ControllerParams::Kind;
    if (!s.has("type")) s.fail("type", "missing; expected one of pid, smc, fsmfc, external");
    cfg.controller.kind = s.choice<K>(
        "type", K::kFsmfc,
        {{"pid", K::kPid}, {"smc", K::kSmc}, {"fsmfc", K::kFsmfc}, {"external", K::kExternal}});
    const ControllerModel model = parse_model(s.section("model"), cfg.plant);
    cfg.controller.pid = parse_pid(s.section("pid"), model);
    cfg.controller.smc = parse_smc(s.section("smc"), model);
    cfg.controller.fsmfc = parse_fsmfc(s.section("fsmfc"), model);
    cfg.controller.external = parse_external(s.section("external"), cfg.actuator);
    s.finish();
  }
  {
    ConfigSection s = top.section("telemetry");
    TelemetryParams& t = cfg.telemetry;
    t.rate_hz = s.number("rate_hz", 0.0, NumberRange::non_negative());
    if (t.rate_hz > 0.0 && t.rate_hz > 1.0 / cfg.run.sample_time_s + 1e-9) {
      s.fail("rate_hz", "is above the control rate 1/run.sample_time_s");
    }
    t.channel_prefix = s.string("channel_prefix", "");
    t.lcm_url = s.string("lcm_url", "");
    using Publish = TelemetryParams::Publish;
    t.publish = s.choice<Publish>(
        "publish", Publish::kAuto,
        {{"auto", Publish::kAuto}, {"true", Publish::kAlways}, {"false", Publish::kNever}});
    s.finish();
  }
  {
    ConfigSection s = top.section("hardware");
    cfg.hardware = parse_hardware_section(s, cfg);
  }
  top.finish();
  return cfg;
}

}  // namespace

ExperimentConfig parse_config(const std::string& yaml_text, const std::string& source_name,
                              const std::vector<std::string>& overrides) {
  YAML::Node root = load_yaml(yaml_text, source_name);
  if (root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  if (!root.IsMap()) {
    throw ConfigError(source_name, "", 1, "the top level must be a mapping of sections");
  }
  auto origin = std::make_shared<ConfigOrigin>();
  origin->file = source_name;
  for (const auto& o : overrides) {
    origin->overridden_keys.insert(apply_override(root, o, source_name));
  }
  YAML::Emitter out;
  out << root;
  return parse_tree(root, origin, out.c_str());
}

ExperimentConfig load_config(const std::string& path, const std::vector<std::string>& overrides) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw ConfigError(path, "", 0, "is a directory, not a config file");
  }
  std::ifstream in(path);
  if (!in) throw ConfigError(path, "", 0, "cannot read the file");
  std::stringstream buf;
  buf << in.rdbuf();
  if (in.bad()) throw ConfigError(path, "", 0, "cannot read the file");
  return parse_config(buf.str(), path, overrides);
}

std::optional<std::string> run_duration_problem(double duration_s, double sample_time_s) {
  std::ostringstream os;
  if (!std::isfinite(duration_s) || !(duration_s > 0.0)) {
    os << "must be a positive finite number of seconds, got " << duration_s;
    return os.str();
  }
  // Both are positive and finite here, so the quotient is a number (possibly inf).
  const double ticks = duration_s / sample_time_s;
  if (duration_s < sample_time_s) {
    os << duration_s << " s is shorter than one control tick (run.sample_time_s = " << sample_time_s
       << " s)";
    return os.str();
  }
  if (!(ticks <= kMaxRunTicks)) {
    os << duration_s << " s is " << ticks << " control ticks of " << sample_time_s
       << " s; a run holds at most " << kMaxRunTicks << " ticks";
    return os.str();
  }
  return std::nullopt;
}

double hover_pwm_us(const ExperimentConfig& config) {
  if (config.plant.effects.thrust.kind == ThrustMap::Kind::kLinear) {
    return config.actuator.tau_esc0_us + config.plant.hover_tau_u_us();
  }
  return hover_pwm_us(config.plant, config.actuator.pwm_min_us, config.actuator.pwm_max_us);
}

const char* to_string(ControllerParams::Kind kind) {
  switch (kind) {
    case ControllerParams::Kind::kPid:
      return "pid";
    case ControllerParams::Kind::kSmc:
      return "smc";
    case ControllerParams::Kind::kFsmfc:
      return "fsmfc";
    case ControllerParams::Kind::kExternal:
      return "external";
  }
  return "?";
}

std::unique_ptr<Reference> make_reference(const ReferenceParams& r) {
  using K = ReferenceParams::Kind;
  switch (r.kind) {
    case K::kTrapezoidEq31:
      return std::make_unique<WaypointReference>(make_trapezoid_eq31());
    case K::kWaypoints:
      return std::make_unique<WaypointReference>(r.points);
    case K::kStep:
      return std::make_unique<StepReference>(r.z0_mm, r.height_mm, r.t_step_s, r.end_s);
    case K::kSine:
      return std::make_unique<SineReference>(r.offset_mm, r.amplitude_mm, r.frequency_rad_s,
                                             r.phase_rad, r.end_s);
    case K::kHold:
      return std::make_unique<WaypointReference>(
          std::vector<Waypoint>{{0.0, r.z0_mm}, {r.end_s, r.z0_mm}});
  }
  throw Error("unknown reference kind");
}

std::unique_ptr<Controller> make_controller(const ControllerParams& c) {
  switch (c.kind) {
    case ControllerParams::Kind::kPid:
      return make_pid(c.pid);
    case ControllerParams::Kind::kSmc:
      return make_smc(c.smc);
    case ControllerParams::Kind::kFsmfc:
      return make_fsmfc(c.fsmfc);
    case ControllerParams::Kind::kExternal:
      if (const ExternalControllerFactory factory = external_controller_factory()) {
        return factory(c.external);
      }
      throw Error(
          "controller.type external needs the LCM transport: link duav::telemetry and call "
          "duav::enable_external_controllers()");
  }
  throw Error("unknown controller kind");
}

}  // namespace duav
