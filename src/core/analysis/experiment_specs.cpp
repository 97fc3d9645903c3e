// The experiment files of --identify and --tune-zn (identification.hpp, tuning.hpp).

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "duav/config_reader.hpp"
#include "duav/error.hpp"
#include "duav/identification_spec.hpp"
#include "duav/tuning.hpp"

namespace duav {

namespace fs = std::filesystem;
using Term = FitParams::Term;

namespace {

struct Common {
  std::string config_path;
  std::vector<std::string> overrides;
};

YAML::Node load_root(const std::string& text, const std::string& source) {
  YAML::Node root = load_yaml(text, source);
  if (root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  if (!root.IsMap()) throw ConfigError(source, "", 1, "the top level must be a mapping");
  return root;
}

Common parse_common(ConfigSection& top, const std::string& base_dir) {
  Common c;
  const std::string config = top.string("config", "");
  if (!config.empty()) {
    fs::path p(config);
    if (p.is_relative()) p = fs::path(base_dir) / p;
    c.config_path = p.lexically_normal().string();
  }
  const YAML::Node set = top.raw("set");
  if (set.IsDefined() && !set.IsNull()) {
    if (!set.IsSequence()) top.fail("set", "expected a list of key=value overrides");
    for (const auto& o : set) {
      if (!o.IsScalar() || o.Scalar().find('=') == std::string::npos) {
        top.fail("set", "entries must be key=value, e.g. noise.std_mm=0.5");
      }
      c.overrides.push_back(o.Scalar());
    }
  }
  return c;
}

bool parse_prior(ConfigSection s, ControllerModel& prior) {
  const bool given = s.has("b_mm_s2_per_us") || s.has("c_mm_s2");
  if (given && !(s.has("b_mm_s2_per_us") && s.has("c_mm_s2"))) {
    s.fail(s.has("b_mm_s2_per_us") ? "c_mm_s2" : "b_mm_s2_per_us",
           "the prior needs both b_mm_s2_per_us and c_mm_s2");
  }
  prior.b_mm_s2_per_us = s.number("b_mm_s2_per_us", prior.b_mm_s2_per_us, NumberRange::positive());
  prior.c_mm_s2 = s.number("c_mm_s2", prior.c_mm_s2);
  s.finish();
  return given;
}

StabiliserParams parse_stabiliser(ConfigSection s, StabiliserParams p) {
  p.setpoint_mm = s.number("setpoint_mm", p.setpoint_mm);
  p.lift_time_s = s.number("lift_time_s", p.lift_time_s, NumberRange::positive());
  p.kp_us_per_mm = s.number("kp_us_per_mm", p.kp_us_per_mm, NumberRange::non_negative());
  p.ki_us_per_mm_s = s.number("ki_us_per_mm_s", p.ki_us_per_mm_s, NumberRange::non_negative());
  p.kd_us_s_per_mm = s.number("kd_us_s_per_mm", p.kd_us_s_per_mm, NumberRange::non_negative());
  p.velocity_filter_time_constant_s =
      s.number("velocity_filter_time_constant_s", p.velocity_filter_time_constant_s,
               NumberRange::non_negative());
  p.more_setpoints_mm = s.numbers("more_setpoints_mm", p.more_setpoints_mm);
  p.transition_s = s.number("transition_s", p.transition_s, NumberRange::positive());
  s.finish();
  return p;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path, "", 0, "cannot read the file");
  std::stringstream buf;
  buf << in.rdbuf();
  return buf.str();
}

std::string folder_of(const std::string& path) {
  return fs::absolute(fs::path(path)).parent_path().string();
}

}  // namespace

IdentificationSpec parse_identification_spec(const std::string& text, const std::string& source,
                                             const std::string& base_dir) {
  auto origin = std::make_shared<ConfigOrigin>();
  origin->file = source;
  ConfigSection top(load_root(text, source), origin, "");
  IdentificationSpec spec;
  spec.source_file = source;
  const Common c = parse_common(top, base_dir);
  spec.config_path = c.config_path;
  spec.overrides = c.overrides;
  {
    ConfigSection e = top.section("experiment");
    IdentificationExperimentParams& x = spec.experiment;
    x.duration_s = e.number("duration_s", x.duration_s, NumberRange::positive());
    spec.prior_given = parse_prior(e.section("prior"), x.prior);
    x.stabiliser = parse_stabiliser(e.section("stabiliser"), x.stabiliser);
    if (!(x.stabiliser.lift_time_s < x.duration_s)) {
      e.fail("duration_s", "must be longer than stabiliser.lift_time_s");
    }
    if (!x.stabiliser.more_setpoints_mm.empty()) {
      const double share = (x.duration_s - x.stabiliser.lift_time_s) /
                           static_cast<double>(1 + x.stabiliser.more_setpoints_mm.size());
      if (!(x.stabiliser.transition_s < share)) {
        e.section("stabiliser")
            .fail("transition_s", "must be shorter than each setpoint's share of the time (" +
                                      std::to_string(share) + " s)");
      }
    }
    ConfigSection ex = e.section("excitation");
    x.excitation.start_s = ex.number("start_s", x.excitation.start_s, NumberRange::non_negative());
    if (!(x.excitation.start_s < x.duration_s)) ex.fail("start_s", "must lie before duration_s");
    {
      ConfigSection pr = ex.section("prbs");
      PrbsParams& p = x.excitation.prbs;
      p.amplitude_us = pr.number("amplitude_us", 0.0, NumberRange::non_negative());
      p.bit_time_s = pr.number("bit_time_s", p.bit_time_s, NumberRange::positive());
      p.order = static_cast<int>(pr.integer("order", p.order, 2, 20));
      p.seed = static_cast<std::uint32_t>(pr.integer("seed", p.seed, 1, (1ll << p.order) - 1));
      pr.finish();
    }
    const YAML::Node steps = ex.raw("steps");
    if (steps.IsDefined() && !steps.IsNull()) {
      if (!steps.IsSequence()) ex.fail("steps", "expected a list of [t_s, offset_us] pairs");
      for (std::size_t i = 0; i < steps.size(); ++i) {
        if (!steps[i].IsSequence() || steps[i].size() != 2) {
          ex.fail("steps", "entry " + std::to_string(i) + " must be [t_s, offset_us]");
        }
        InputStep st;
        try {
          st.t_s = steps[i][0].as<double>();
          st.offset_us = steps[i][1].as<double>();
        } catch (const YAML::Exception&) {
          ex.fail("steps", "entry " + std::to_string(i) + " must hold two numbers");
        }
        if (!std::isfinite(st.t_s) || !std::isfinite(st.offset_us)) {
          ex.fail("steps", "entry " + std::to_string(i) + " must hold two finite numbers");
        }
        if (!x.excitation.steps.empty() && !(st.t_s > x.excitation.steps.back().t_s)) {
          ex.fail("steps", "times must increase strictly (entry " + std::to_string(i) + ")");
        }
        if (st.t_s < 0.0) ex.fail("steps", "times are relative to start_s and must be >= 0");
        x.excitation.steps.push_back(st);
      }
    }
    ex.finish();
    e.finish();
  }
  {
    ConfigSection f = top.section("fit");
    FitParams& p = spec.fit;
    p.friction = f.choice<FitParams::Friction>(
        "friction", p.friction,
        {{"estimate", FitParams::Friction::kEstimate}, {"fixed", FitParams::Friction::kFixed}});
    if (f.has("friction_force_N")) {
      if (p.friction != FitParams::Friction::kFixed) {
        f.fail("friction_force_N", "only with friction: fixed");
      }
      spec.fixed_friction_force_N = f.number("friction_force_N", 0.0, NumberRange::non_negative());
    } else {
      f.raw("friction_force_N");
    }
    p.velocity_half_window_s =
        f.number("velocity_half_window_s", p.velocity_half_window_s, NumberRange::positive());
    p.sign_confidence = f.number("sign_confidence", p.sign_confidence, NumberRange::positive());
    p.min_speed_mm_s = f.number("min_speed_mm_s", p.min_speed_mm_s, NumberRange::non_negative());
    p.min_stretch_s = f.number("min_stretch_s", p.min_stretch_s, NumberRange::positive());
    p.contact_margin_mm =
        f.number("contact_margin_mm", p.contact_margin_mm, NumberRange::non_negative());
    p.disturbance_frequencies_rad_s = f.numbers("disturbance_frequencies_rad_s", {});
    p.term_resolution_mm_s2 =
        f.number("term_resolution_mm_s2", p.term_resolution_mm_s2, NumberRange::positive());
    p.envelope_speed_mm_s =
        f.number("envelope_speed_mm_s", p.envelope_speed_mm_s, NumberRange::positive());
    p.nonlinear_relative_std_error = f.number(
        "nonlinear_relative_std_error", p.nonlinear_relative_std_error, NumberRange::positive());
    if (f.has("terms")) {
      YAML::Node terms = f.raw("terms");
      if (!terms.IsSequence()) f.fail("terms", "expected a list of rig-effect terms");
      const Term all[] = {Term::kThrustCurvature, Term::kDragLinear, Term::kDragQuadratic,
                          Term::kGroundEffect, Term::kMotorLag};
      for (const YAML::Node& t : terms) {
        const std::string name = t.IsScalar() ? t.Scalar() : std::string();
        const Term* found = std::find_if(std::begin(all), std::end(all),
                                         [&](Term x) { return name == term_key(x); });
        if (found == std::end(all)) {
          f.fail("terms", "unknown term '" + name +
                              "'; expected thrust_curvature, drag_linear, drag_quadratic, "
                              "ground_effect or motor_lag");
        }
        p.terms.push_back(*found);
      }
    } else {
      f.raw("terms");
    }
    for (double w : p.disturbance_frequencies_rad_s) {
      if (!(w > 0.0)) f.fail("disturbance_frequencies_rad_s", "frequencies must be > 0");
    }
    f.finish();
  }
  top.finish();
  return spec;
}

IdentificationSpec load_identification_spec(const std::string& path) {
  return parse_identification_spec(read_file(path), path, folder_of(path));
}

void complete_from_config(IdentificationSpec& spec, const ExperimentConfig& config) {
  if (!spec.prior_given) spec.experiment.prior = config.controller.pid.model;
  spec.fit.ground_z_mm = config.plant.ground_z_mm;
  spec.fit.top_stop_z_mm = config.plant.top_stop_z_mm;
  spec.fit.tau_u_min_us = config.actuator.pwm_min_us - config.actuator.tau_esc0_us;
  spec.fit.tau_u_max_us = config.actuator.pwm_max_us - config.actuator.tau_esc0_us;
  if (spec.fit.friction == FitParams::Friction::kFixed) {
    const double force = spec.fixed_friction_force_N.value_or(config.plant.friction_force_N);
    spec.fit.fixed_friction_accel_mm_s2 = 1000.0 * force / config.plant.mass_kg;
  }
}

StepTestSpec parse_step_test_spec(const std::string& text, const std::string& source,
                                  const std::string& base_dir) {
  auto origin = std::make_shared<ConfigOrigin>();
  origin->file = source;
  ConfigSection top(load_root(text, source), origin, "");
  StepTestSpec spec;
  spec.source_file = source;
  const Common c = parse_common(top, base_dir);
  spec.config_path = c.config_path;
  spec.overrides = c.overrides;
  {
    ConfigSection s = top.section("step_test");
    StepTestParams& t = spec.test;
    t.duration_s = s.number("duration_s", t.duration_s, NumberRange::positive());
    t.step_time_s = s.number("step_time_s", t.step_time_s, NumberRange::positive());
    if (!(t.step_time_s < t.duration_s)) s.fail("step_time_s", "must lie before duration_s");
    t.step_us = s.number("step_us", t.step_us);
    if (t.step_us == 0.0) s.fail("step_us", "must be nonzero");
    spec.prior_given = parse_prior(s.section("prior"), t.prior);
    StabiliserParams defaults;
    defaults.kp_us_per_mm = 1.0;
    defaults.kd_us_s_per_mm = 15.0;
    t.stabiliser = parse_stabiliser(s.section("stabiliser"), defaults);
    if (!(t.stabiliser.lift_time_s < t.step_time_s)) {
      s.fail("step_time_s", "must come after stabiliser.lift_time_s");
    }
    s.finish();
  }
  {
    ConfigSection f = top.section("fit");
    TangentParams& p = spec.tangent;
    p.slope_half_window_s =
        f.number("slope_half_window_s", p.slope_half_window_s, NumberRange::positive());
    p.baseline_window_s =
        f.number("baseline_window_s", p.baseline_window_s, NumberRange::positive());
    p.settle_window_s = f.number("settle_window_s", p.settle_window_s, NumberRange::positive());
    p.settled_fraction =
        f.number("settled_fraction", p.settled_fraction, NumberRange{0.0, 1.0, true, false});
    f.finish();
  }
  top.finish();
  return spec;
}

StepTestSpec load_step_test_spec(const std::string& path) {
  return parse_step_test_spec(read_file(path), path, folder_of(path));
}

void complete_from_config(StepTestSpec& spec, const ExperimentConfig& config) {
  if (!spec.prior_given) spec.test.prior = config.controller.pid.model;
}

StepResponse step_response_from(const IdentificationData& data, const StepTestParams& test,
                                const TangentParams& tangent) {
  StepResponse r;
  r.t_step_s = test.step_time_s;
  r.du = test.step_us;
  for (const auto& s : data.samples) {
    if (!s.valid || s.t_s < test.step_time_s - tangent.baseline_window_s) continue;
    r.t_s.push_back(s.t_s);
    r.y.push_back(s.z_mm);
  }
  return r;
}

}  // namespace duav
