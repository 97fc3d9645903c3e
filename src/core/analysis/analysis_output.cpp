// Output files of --identify and --tune-zn, and the tuning pipeline (identification.hpp,
// tuning.hpp).

#include <yaml-cpp/yaml.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "duav/error.hpp"
#include "duav/identification.hpp"
#include "duav/tuning.hpp"

namespace duav {

namespace fs = std::filesystem;

namespace {

fs::path make_dir(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error("cannot create output folder " + dir + ": " + ec.message());
  return fs::path(dir);
}

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  out.flush();
  if (!out) throw Error("cannot write " + path.string());
}

std::string g17(double v) {
  if (std::isnan(v)) return "nan";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

nlohmann::json num(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}

nlohmann::json estimate_json(const Estimate& e) {
  return {{"value", num(e.value)}, {"std_error", num(e.std_error)}};
}

void write_data_csv(const fs::path& path, const IdentificationData& data,
                    const IdentificationResult* fit) {
  std::ostringstream os;
  os << "t_s,z_mm,tau_u_us,valid,z_true_mm";
  if (fit) os << ",zdot_estimate_mm_s,stretch,z_fit_mm,residual_mm";
  os << "\n";
  for (std::size_t k = 0; k < data.samples.size(); ++k) {
    const auto& s = data.samples[k];
    os << g17(s.t_s) << "," << g17(s.z_mm) << "," << g17(s.tau_u_us) << "," << (s.valid ? 1 : 0)
       << "," << g17(s.z_true_mm);
    if (fit) {
      const double zf = fit->fitted_z_mm[k];
      os << "," << g17(fit->velocity_estimate_mm_s[k]) << "," << fit->stretch_of_sample[k] << ","
         << g17(zf) << "," << g17(std::isnan(zf) ? zf : s.z_mm - zf);
    }
    os << "\n";
  }
  write_text(path, os.str());
}

}  // namespace

void write_identification_data(const std::string& dir, const IdentificationData& data,
                               const std::string& file_name) {
  write_data_csv(make_dir(dir) / file_name, data, nullptr);
}

TruePlant true_plant_of(const ExperimentConfig& config, const std::vector<double>& frequencies) {
  TruePlant t;
  t.b_mm_s2_per_us = config.plant.b_mm_s2_per_us;
  t.c_mm_s2 = config.plant.c_mm_s2;
  t.friction_accel_mm_s2 = config.plant.friction_accel_mm_s2();
  t.effects = config.plant.effects;
  for (double w : frequencies) {
    DisturbanceEstimate d;
    d.frequency_rad_s = w;
    for (const DisturbanceTerm& term : config.disturbance) {
      if (term.kind == DisturbanceTerm::Kind::kSine && term.frequency_rad_s == w) {
        d.sine_mm_s2.value += term.amplitude_mm_s2 * std::cos(term.phase_rad);
        d.cosine_mm_s2.value += term.amplitude_mm_s2 * std::sin(term.phase_rad);
      }
    }
    t.disturbance.push_back(d);
  }
  return t;
}

void write_identification_outputs(const std::string& dir, const IdentificationData& data,
                                  const IdentificationResult& r, double mass_kg,
                                  const std::string& provenance,
                                  const std::optional<TruePlant>& truth,
                                  const Counters& process_counters) {
  const fs::path out = make_dir(dir);
  write_data_csv(out / "identification.csv", data, &r);

  nlohmann::json j;
  j["provenance"] = provenance;
  j["b_mm_s2_per_us"] = estimate_json(r.b_mm_s2_per_us);
  j["c_mm_s2"] = estimate_json(r.c_mm_s2);
  j["friction_accel_mm_s2"] = estimate_json(r.friction_accel_mm_s2);
  j["friction_force_N"] = estimate_json(r.friction_force_N(mass_kg));
  j["friction_estimated"] = r.friction_estimated;
  j["mass_kg"] = mass_kg;
  nlohmann::json dist = nlohmann::json::array();
  for (const auto& d : r.disturbance) {
    dist.push_back({{"frequency_rad_s", d.frequency_rad_s},
                    {"sine_mm_s2", estimate_json(d.sine_mm_s2)},
                    {"cosine_mm_s2", estimate_json(d.cosine_mm_s2)},
                    {"amplitude_mm_s2", std::hypot(d.sine_mm_s2.value, d.cosine_mm_s2.value)}});
  }
  j["disturbance"] = dist;
  nlohmann::json terms = nlohmann::json::array();
  for (const TermEstimate& t : r.terms) {
    nlohmann::json e{{"term", term_key(t.term)},
                     {"name", t.name},
                     {"value", t.value},
                     {"std_error", t.std_error},
                     {"resolution_mm_s2", t.resolution_mm_s2},
                     {"t_ratio", t.t_ratio()},
                     {"significant_at_5_percent", t.significant()}};
    if (truth) {
      if (const auto v = true_term_value(*truth, t.name)) {
        e["true"] = *v;
        e["z_score"] = t.std_error > 0.0 ? num((t.value - *v) / t.std_error) : nlohmann::json();
      }
    }
    terms.push_back(e);
  }
  j["effect_terms"] = terms;
  nlohmann::json refused = nlohmann::json::array();
  for (const RefusedTerm& t : r.refused) {
    refused.push_back({{"term", term_key(t.term)}, {"reason", t.reason}});
  }
  j["refused_terms"] = refused;
  j["gauss_newton_iterations"] = r.gauss_newton_iterations;
  nlohmann::json cov = nlohmann::json::array();
  for (std::size_t i = 0; i < r.covariance.rows(); ++i) {
    nlohmann::json row = nlohmann::json::array();
    for (std::size_t k = 0; k < r.covariance.rows(); ++k) row.push_back(r.covariance(i, k));
    cov.push_back(row);
  }
  j["covariance"] = {{"parameters", r.parameter_names}, {"matrix", cov}};
  j["residual_std_mm"] = r.residual_std_mm;
  j["noise_std_estimate_mm"] = r.noise_std_estimate_mm;
  j["samples"] = data.samples.size();
  j["samples_used"] = r.samples_used;
  j["dof"] = r.dof;
  j["stretches"] = r.stretches.size();
  std::size_t up = 0;
  for (const auto& s : r.stretches) up += s.direction > 0;
  j["stretches_up"] = up;
  j["stretches_down"] = r.stretches.size() - up;
  j["condition_number"] = r.condition_number;
  nlohmann::json counters = nlohmann::json::object();
  for (const auto& [name, value] : process_counters) counters[name] = value;
  j["process_counters"] = counters;
  if (truth) {
    auto cmp = [](const Estimate& e, double t) {
      return nlohmann::json{
          {"true", t},
          {"error", e.value - t},
          {"z_score", e.std_error > 0.0 ? num((e.value - t) / e.std_error) : nlohmann::json()}};
    };
    j["truth"] = {
        {"b_mm_s2_per_us", cmp(r.b_mm_s2_per_us, truth->b_mm_s2_per_us)},
        {"c_mm_s2", cmp(r.c_mm_s2, truth->c_mm_s2)},
        {"friction_accel_mm_s2", cmp(r.friction_accel_mm_s2, truth->friction_accel_mm_s2)}};
  }
  write_text(out / "identification.json", j.dump(2) + "\n");
  write_text(out / "plant_identified.yaml", identified_plant_yaml(r, mass_kg, provenance));
}

// ---- tuning ----------------------------------------------------------------------------------

TuningResult tune_from_step_test(const IdentificationData& data, const StepTestSpec& spec) {
  TuningResult r;
  r.response = step_response_from(data, spec.test, spec.tangent);
  r.tangent = fit_fopdt_tangent(r.response, spec.tangent);
  try {
    r.least_squares = fit_fopdt_least_squares(r.response, r.tangent.model);
  } catch (const Error& e) {
    r.least_squares_error = e.what();
  }
  const FopdtModel& m = r.model();
  if (!(m.delay_L_s > 0.0)) {
    throw Error("step test: the fitted delay L is " + g17(m.delay_L_s) +
                " s; Table 1 and the Ziegler-Nichols rules need L > 0");
  }
  r.table1 = ziegler_nichols_table1(m.delay_L_s, m.time_constant_T_s);
  r.classic_rule = ziegler_nichols_classic(m, ZnController::kPID);
  r.classic_total = tuned_pid_gains(r.classic_rule, spec.test.stabiliser);
  return r;
}

namespace {

nlohmann::json model_json(const FopdtModel& m) {
  return {{"y0_mm", m.y0},
          {"gain_K_mm_per_us", m.gain_K},
          {"delay_L_s", m.delay_L_s},
          {"time_constant_T_s", m.time_constant_T_s}};
}

nlohmann::json gains_json(const PidGains& g) {
  return {{"kp_us_per_mm", g.kp}, {"ki_us_per_mm_s", g.ki}, {"kd_us_s_per_mm", g.kd}};
}

std::string pid_config(const ExperimentConfig& config, const std::string& name_suffix,
                       const std::string& header, const StepTestSpec& spec,
                       const std::function<void(YAML::Node&)>& set_gains) {
  YAML::Node tree = YAML::Load(config.effective_yaml);
  tree["name"] = config.run.name + name_suffix;
  YAML::Node controller = tree["controller"];
  controller["type"] = "pid";
  YAML::Node pid = controller["pid"];
  if (!pid.IsMap()) pid = YAML::Node(YAML::NodeType::Map);
  for (const char* k : {"kp_us_per_mm", "ki_us_per_mm_s", "kd_us_s_per_mm", "ziegler_nichols"}) {
    pid.remove(k);
  }
  set_gains(pid);
  // The step test fed -c/b of its prior forward; the PID does the same with the same model.
  pid["hover_feedforward"] = true;
  controller["pid"] = pid;
  controller["model"]["b_mm_s2_per_us"] = spec.test.prior.b_mm_s2_per_us;
  controller["model"]["c_mm_s2"] = spec.test.prior.c_mm_s2;
  tree["controller"] = controller;
  YAML::Emitter e;
  e.SetDoublePrecision(10);
  e << tree;
  const std::string text = header + e.c_str() + "\n";
  // What we write must load; a failure here is a bug, not bad input.
  try {
    (void)parse_config(text, "generated PID config", {});
  } catch (const ConfigError& err) {
    throw Error(std::string("internal error: the generated PID config does not load: ") +
                err.what());
  }
  return text;
}

}  // namespace

void write_tuning_outputs(const std::string& dir, const TuningResult& r, const StepTestSpec& spec,
                          const ExperimentConfig& config) {
  const fs::path out = make_dir(dir);
  {
    std::ostringstream os;
    os << "t_s,z_mm,tangent_fit_mm,lsq_fit_mm\n";
    const StepResponse& d = r.response;
    for (std::size_t k = 0; k < d.t_s.size(); ++k) {
      os << g17(d.t_s[k]) << "," << g17(d.y[k]) << ","
         << g17(r.tangent.model.response(d.t_s[k], d.t_step_s, d.du)) << ","
         << g17(r.least_squares ? r.least_squares->model.response(d.t_s[k], d.t_step_s, d.du)
                                : std::nan(""))
         << "\n";
    }
    write_text(out / "step_response.csv", os.str());
  }
  {
    nlohmann::json j;
    j["step_time_s"] = spec.test.step_time_s;
    j["step_us"] = spec.test.step_us;
    j["stabiliser"] = {{"kp_us_per_mm", spec.test.stabiliser.kp_us_per_mm},
                       {"kd_us_s_per_mm", spec.test.stabiliser.kd_us_s_per_mm},
                       {"setpoint_mm", spec.test.stabiliser.setpoint_mm}};
    j["prior"] = {{"b_mm_s2_per_us", spec.test.prior.b_mm_s2_per_us},
                  {"c_mm_s2", spec.test.prior.c_mm_s2}};
    j["tangent"] = model_json(r.tangent.model);
    j["tangent"]["rmse_mm"] = r.tangent.rmse;
    j["tangent"]["inflection_t_s"] = r.tangent.inflection_t_s;
    j["tangent"]["inflection_z_mm"] = r.tangent.inflection_y;
    j["tangent"]["max_slope_mm_s"] = r.tangent.max_slope;
    if (r.least_squares) {
      j["least_squares"] = model_json(r.least_squares->model);
      j["least_squares"]["rmse_mm"] = r.least_squares->rmse;
      j["least_squares"]["std_error"] = model_json(r.least_squares->std_error);
    } else {
      j["least_squares"] = {{"error", r.least_squares_error}};
    }
    j["model_used"] = r.least_squares ? "least_squares" : "tangent";
    j["table1"] = gains_json(r.table1);
    j["classic_zn_pid_for_stabilised_vehicle"] = gains_json(r.classic_rule);
    j["classic_zn_pid_total"] = gains_json(r.classic_total);
    write_text(out / "tune_zn.json", j.dump(2) + "\n");
  }
  const FopdtModel& m = r.model();
  char buf[1024];
  std::snprintf(
      buf, sizeof buf,
      "# From duav_run --tune-zn: FOPDT fit (%s) of a %.6g us step on the stabilised\n"
      "# vehicle (kp %.6g us/mm, kd %.6g us s/mm): K = %.6g mm/us, L = %.6g s, T = %.6g s.\n",
      r.least_squares ? "least squares" : "tangent method", spec.test.step_us,
      spec.test.stabiliser.kp_us_per_mm, spec.test.stabiliser.kd_us_s_per_mm, m.gain_K, m.delay_L_s,
      m.time_constant_T_s);
  const std::string fit_line = buf;
  std::snprintf(buf, sizeof buf,
                "# Table 1 as printed (K_p = 0.3053 T/L, K_I = 0.0787 L, K_D = 3.2384 L): %.6g, "
                "%.6g, %.6g.\n",
                r.table1.kp, r.table1.ki, r.table1.kd);
  write_text(out / "pid_table1.yaml",
             pid_config(config, "_zn_table1", fit_line + buf, spec, [&](YAML::Node& pid) {
               pid["ziegler_nichols"]["delay_L_s"] = m.delay_L_s;
               pid["ziegler_nichols"]["time_constant_T_s"] = m.time_constant_T_s;
             }));
  std::snprintf(buf, sizeof buf,
                "# Classic Ziegler-Nichols PID (K_p = 1.2 T/(K L), T_i = 2 L, T_d = L/2) for the\n"
                "# stabilised vehicle: %.6g, %.6g, %.6g; plus the stabiliser's kp and kd, which\n"
                "# acted on the same error, gives the gains below for the bare vehicle.\n",
                r.classic_rule.kp, r.classic_rule.ki, r.classic_rule.kd);
  write_text(out / "pid_zn_classic.yaml",
             pid_config(config, "_zn_classic", fit_line + buf, spec, [&](YAML::Node& pid) {
               pid["kp_us_per_mm"] = r.classic_total.kp;
               pid["ki_us_per_mm_s"] = r.classic_total.ki;
               pid["kd_us_s_per_mm"] = r.classic_total.kd;
             }));
}

}  // namespace duav
