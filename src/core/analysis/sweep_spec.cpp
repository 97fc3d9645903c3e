// The sweep file and its expansion into runs (include/duav/sweep.hpp).

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <set>
#include <sstream>

#include "duav/config.hpp"
#include "duav/config_reader.hpp"
#include "duav/error.hpp"
#include "duav/sha256.hpp"
#include "duav/sweep.hpp"
#include "duav/version.hpp"
#include "sweep_internal.hpp"

namespace duav {

namespace fs = std::filesystem;

std::string format_exact(double value) {
  // 17 significant digits parse back to the same double, so a value travels through --set,
  // --duration, the echoed config, summary.json and runs.csv unchanged.
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", value);
  return buf;
}

std::string format_override(const std::string& key, double value) {
  return key + "=" + format_exact(value);
}

namespace detail {

std::optional<double> scalar_at(const YAML::Node& root, const std::string& dotted_key) {
  YAML::Node cur;
  cur.reset(root);
  std::istringstream is(dotted_key);
  std::string part;
  while (std::getline(is, part, '.')) {
    YAML::Node next;
    if (cur.IsSequence()) {
      if (part.empty() || part.find_first_not_of("0123456789") != std::string::npos) return {};
      const std::size_t idx = std::stoul(part);
      if (idx >= cur.size()) return {};
      next.reset(cur[idx]);
    } else if (cur.IsMap()) {
      if (!cur[part].IsDefined()) return {};
      next.reset(cur[part]);
    } else {
      return {};
    }
    cur.reset(next);
  }
  if (!cur.IsScalar()) return {};
  try {
    return cur.as<double>();
  } catch (const YAML::Exception&) {
    return {};
  }
}

}  // namespace detail

namespace {

std::vector<std::uint64_t> parse_seeds(ConfigSection& top) {
  if (!top.has("seeds")) {
    top.raw("seeds");
    return {};
  }
  const YAML::Node n = top.raw("seeds");
  std::vector<std::uint64_t> seeds;
  if (n.IsSequence()) {
    for (const auto& item : n) {
      try {
        const auto v = item.as<std::int64_t>();
        if (v < 0) top.fail("seeds", "seeds must be >= 0");
        seeds.push_back(static_cast<std::uint64_t>(v));
      } catch (const YAML::Exception&) {
        top.fail("seeds", "expected a list of integers or {first, count}");
      }
    }
  } else if (n.IsMap()) {
    ConfigSection s = top.section("seeds");
    const auto first = s.integer("first", 1, 0, std::numeric_limits<std::int64_t>::max() / 2);
    const auto count = s.integer("count", 1, 1, 10000000);
    s.finish();
    for (std::int64_t i = 0; i < count; ++i) seeds.push_back(static_cast<std::uint64_t>(first + i));
  } else {
    top.fail("seeds", "expected a list of integers or {first, count}");
  }
  if (seeds.empty()) top.fail("seeds", "needs at least one seed");
  std::set<std::uint64_t> unique(seeds.begin(), seeds.end());
  if (unique.size() != seeds.size()) top.fail("seeds", "seeds must be distinct");
  return seeds;
}

SweepParameter parse_parameter(ConfigSection& s, SweepSpec::Mode mode) {
  SweepParameter p;
  using K = SweepParameter::Kind;
  p.key = s.string("key", "");
  if (p.key.empty()) s.fail("key", "missing: the dotted config key to sweep, e.g. plant.c_mm_s2");
  p.relative = s.boolean("relative", false);
  const std::vector<std::string> grid_kinds{"values", "linspace"};
  const std::vector<std::string> random_kinds{"uniform", "normal", "log_uniform", "choice"};
  std::vector<std::string> given;
  for (const auto& k : grid_kinds) {
    if (s.has(k)) given.push_back(k);
  }
  for (const auto& k : random_kinds) {
    if (s.has(k)) given.push_back(k);
  }
  const bool grid = mode == SweepSpec::Mode::kGrid;
  const std::string expected = grid ? "values or linspace (mode: grid)"
                                    : "uniform, normal, log_uniform or choice (mode: random)";
  if (given.size() != 1) {
    s.fail(given.empty() ? "key" : given[1], "give exactly one of " + expected);
  }
  const std::string& kind = given[0];
  const bool is_grid_kind = kind == "values" || kind == "linspace";
  if (is_grid_kind != grid) s.fail(kind, "not allowed here; give one of " + expected);

  auto pair = [&](const std::string& key) {
    const auto v = s.numbers(key, {});
    if (v.size() != 2) s.fail(key, "expected two numbers");
    return v;
  };
  if (kind == "values" || kind == "choice") {
    p.kind = kind == "values" ? K::kValues : K::kChoice;
    p.values = s.numbers(kind, {});
    if (p.values.empty()) s.fail(kind, "needs at least one value");
  } else if (kind == "linspace") {
    p.kind = K::kValues;
    const auto v = s.numbers("linspace", {});
    if (v.size() != 3) s.fail("linspace", "expected [from, to, count]");
    const double count = v[2];
    if (!(count >= 1.0 && count == std::floor(count) && count <= 1e6)) {
      s.fail("linspace", "count must be a whole number >= 1");
    }
    const auto n = static_cast<std::size_t>(count);
    if (n == 1 && v[0] != v[1]) s.fail("linspace", "count 1 needs from == to");
    for (std::size_t i = 0; i < n; ++i) {
      // Endpoints exactly as written; interior points by the usual formula.
      const double x =
          (i + 1 == n) ? v[1]
                       : v[0] + (v[1] - v[0]) * static_cast<double>(i) / static_cast<double>(n - 1);
      p.values.push_back(n == 1 ? v[0] : x);
    }
  } else if (kind == "uniform") {
    p.kind = K::kUniform;
    const auto v = pair("uniform");
    if (!(v[0] < v[1])) s.fail("uniform", "expected [low, high] with low < high");
    p.a = v[0];
    p.b = v[1];
  } else if (kind == "log_uniform") {
    p.kind = K::kLogUniform;
    const auto v = pair("log_uniform");
    if (!(v[0] > 0.0 && v[0] < v[1])) {
      s.fail("log_uniform", "expected [low, high] with 0 < low < high");
    }
    p.a = v[0];
    p.b = v[1];
  } else {
    p.kind = K::kNormal;
    const auto v = pair("normal");
    if (!(v[1] > 0.0)) s.fail("normal", "expected [mean, std] with std > 0");
    p.a = v[0];
    p.b = v[1];
  }
  s.finish();
  return p;
}

}  // namespace

SweepSpec parse_sweep(const std::string& yaml_text, const std::string& source_name,
                      const std::string& base_dir) {
  const YAML::Node root = load_yaml(yaml_text, source_name);
  if (!root.IsMap()) throw ConfigError(source_name, "", 1, "a sweep file is a mapping of keys");
  auto origin = std::make_shared<ConfigOrigin>();
  origin->file = source_name;
  ConfigSection top(root, origin, "");

  SweepSpec spec;
  spec.source_file = source_name;
  spec.name = top.folder_name("name", "sweep");
  {
    const YAML::Node configs = top.raw("configs");
    if (!configs.IsDefined() || !configs.IsSequence() || configs.size() == 0) {
      top.fail("configs", "needs a list of experiment configs (one arm each)");
    }
    for (const auto& c : configs) {
      if (!c.IsScalar()) top.fail("configs", "entries must be file paths");
      fs::path p(c.Scalar());
      if (p.is_relative()) p = fs::path(base_dir) / p;
      spec.config_paths.push_back(p.lexically_normal().string());
    }
  }
  {
    const YAML::Node set = top.raw("set");
    if (set.IsDefined() && !set.IsNull()) {
      if (!set.IsSequence()) top.fail("set", "expected a list of key=value overrides");
      for (const auto& o : set) {
        if (!o.IsScalar() || o.Scalar().find('=') == std::string::npos) {
          top.fail("set", "entries must be key=value, e.g. run.sample_time_s=0.01");
        }
        spec.overrides.push_back(o.Scalar());
      }
    }
  }
  spec.nominal_controller_model =
      top.choice<bool>("controller_model", true, {{"nominal", true}, {"follows_plant", false}});
  spec.mode = top.choice<SweepSpec::Mode>(
      "mode", SweepSpec::Mode::kGrid,
      {{"grid", SweepSpec::Mode::kGrid}, {"random", SweepSpec::Mode::kRandom}});
  const bool random = spec.mode == SweepSpec::Mode::kRandom;
  if (random && !top.has("samples")) top.fail("samples", "missing: mode random needs samples");
  if (!random && top.has("samples")) top.fail("samples", "only for mode: random");
  if (!random && top.has("random_seed")) top.fail("random_seed", "only for mode: random");
  spec.samples = random ? static_cast<std::size_t>(top.integer("samples", 1, 1, 10000000)) : 0;
  spec.random_seed = static_cast<std::uint64_t>(
      top.integer("random_seed", 1, 0, std::numeric_limits<std::int64_t>::max()));
  spec.seeds = parse_seeds(top);
  if (random) {
    if (spec.seeds.empty()) {
      for (std::size_t i = 0; i < spec.samples; ++i) spec.seeds.push_back(i + 1);
    } else if (spec.seeds.size() != spec.samples) {
      top.fail("seeds", "mode random runs draw i with seed i: give " +
                            std::to_string(spec.samples) + " seeds (one per sample), got " +
                            std::to_string(spec.seeds.size()));
    }
  } else if (spec.seeds.empty()) {
    spec.seeds = {1};
  }
  std::set<std::string> keys;
  for (ConfigSection& s : top.sections("parameters")) {
    spec.parameters.push_back(parse_parameter(s, spec.mode));
    if (!keys.insert(spec.parameters.back().key).second) {
      s.fail("key", "'" + spec.parameters.back().key + "' is swept twice");
    }
  }
  top.finish();
  return spec;
}

SweepSpec load_sweep(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path, "", 0, "cannot read the file");
  std::stringstream buf;
  buf << in.rdbuf();
  const fs::path dir = fs::absolute(fs::path(path)).parent_path();
  SweepSpec spec = parse_sweep(buf.str(), path, dir.string());
  spec.source_sha256 = sha256_hex(buf.str());
  return spec;
}

namespace {

/// Draws from the raw 64-bit output of mt19937_64, which the standard fixes exactly, rather than
/// through std::*_distribution, whose algorithms differ between standard libraries: the same
/// sweep file draws the same points everywhere.
constexpr double kPi = 3.14159265358979323846;

class PortableRandom {
 public:
  explicit PortableRandom(std::uint64_t seed) : engine_(seed) {}
  /// Uniform on [0, 1) with 53 random bits.
  double uniform01() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double normal() {
    // Box-Muller; 1 - u lies in (0, 1], so the logarithm is finite.
    const double u1 = 1.0 - uniform01();
    const double u2 = uniform01();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }

 private:
  std::mt19937_64 engine_;
};

double draw(PortableRandom& rng, const SweepParameter& p) {
  using K = SweepParameter::Kind;
  switch (p.kind) {
    case K::kUniform:
      return p.a + (p.b - p.a) * rng.uniform01();
    case K::kLogUniform:
      return std::exp(std::log(p.a) + (std::log(p.b) - std::log(p.a)) * rng.uniform01());
    case K::kNormal:
      return p.a + p.b * rng.normal();
    case K::kChoice: {
      auto i = static_cast<std::size_t>(rng.uniform01() * static_cast<double>(p.values.size()));
      return p.values[std::min(i, p.values.size() - 1)];
    }
    case K::kValues:
      break;
  }
  throw Error("sweep: a grid parameter cannot be drawn");
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path, "", 0, "cannot read the file (named in the sweep's configs)");
  std::stringstream buf;
  buf << in.rdbuf();
  return buf.str();
}

std::string describe_point(const SweepPlan& plan, const std::vector<double>& values) {
  std::ostringstream os;
  for (std::size_t j = 0; j < values.size(); ++j) {
    os << (j ? ", " : "") << plan.spec.parameters[j].key << " = " << values[j];
  }
  return values.empty() ? std::string("the base configuration") : os.str();
}

}  // namespace

std::vector<SweepPoint> sweep_points(const SweepSpec& spec) {
  std::vector<SweepPoint> points;
  if (spec.mode == SweepSpec::Mode::kGrid) {
    std::size_t total = 1;
    for (const auto& p : spec.parameters) {
      total *= p.values.size();
      if (total > 10000000) throw ConfigError(spec.source_file, "parameters", 0, "grid too large");
    }
    for (std::size_t i = 0; i < total; ++i) {
      SweepPoint pt;
      // The last parameter varies fastest.
      std::size_t rest = i;
      pt.values.resize(spec.parameters.size());
      for (std::size_t j = spec.parameters.size(); j-- > 0;) {
        const auto& v = spec.parameters[j].values;
        pt.values[j] = v[rest % v.size()];
        rest /= v.size();
      }
      points.push_back(pt);
    }
  } else {
    PortableRandom rng(spec.random_seed);
    for (std::size_t i = 0; i < spec.samples; ++i) {
      SweepPoint pt;
      for (const auto& p : spec.parameters) pt.values.push_back(draw(rng, p));
      points.push_back(pt);
    }
  }
  return points;
}

SweepPlan expand_sweep(const SweepSpec& spec, bool validate) {
  SweepPlan plan;
  plan.spec = spec;
  // Sweeps run as fast as possible, whatever pace the arm's config asks for.
  plan.spec.overrides.insert(plan.spec.overrides.begin(), "run.realtime_factor=0");

  // Base values per arm for `relative` parameters, and the pins of the nominal model.
  std::vector<std::vector<double>> base_values;
  for (const std::string& path : spec.config_paths) {
    SweepArm arm;
    arm.config_path = path;
    arm.config_text = read_text(path);
    const ExperimentConfig cfg = parse_config(arm.config_text, path, plan.spec.overrides);
    arm.name = cfg.run.name;
    arm.controller = to_string(cfg.controller.kind);
    const YAML::Node tree = YAML::Load(cfg.effective_yaml);
    if (spec.nominal_controller_model) {
      // The controller's model as the arm defines it: controller.model.* where given, else the
      // arm's (unperturbed) plant, which is what the config loader defaults it to.
      const std::pair<const char*, double> fields[] = {
          {"b_mm_s2_per_us", cfg.plant.b_mm_s2_per_us},
          {"c_mm_s2", cfg.plant.c_mm_s2},
          {"mass_kg", cfg.plant.mass_kg},
          {"friction_force_N", cfg.plant.friction_force_N}};
      for (const auto& [field, plant_value] : fields) {
        const std::string key = std::string("controller.model.") + field;
        arm.pin_overrides.push_back(
            format_override(key, detail::scalar_at(tree, key).value_or(plant_value)));
      }
    }
    std::vector<double> bases;
    for (const SweepParameter& p : spec.parameters) {
      double base = std::numeric_limits<double>::quiet_NaN();
      if (p.relative) {
        auto v = detail::scalar_at(tree, p.key);
        if (!v) v = detail::known_default(cfg, p.key);
        if (!v) {
          throw ConfigError(spec.source_file, "parameters", 0,
                            "'" + p.key + "' is relative, but " + path +
                                " has no numeric value at that key to scale");
        }
        base = *v;
      }
      bases.push_back(base);
    }
    base_values.push_back(bases);
    plan.arms.push_back(std::move(arm));
  }

  plan.points = sweep_points(spec);

  // Runs, arm-major; every (arm, point) is validated once.
  for (std::size_t a = 0; a < plan.arms.size(); ++a) {
    const SweepArm& arm = plan.arms[a];
    for (std::size_t pi = 0; pi < plan.points.size(); ++pi) {
      std::vector<double> applied;
      std::vector<std::string> overrides = plan.spec.overrides;
      overrides.insert(overrides.end(), arm.pin_overrides.begin(), arm.pin_overrides.end());
      for (std::size_t j = 0; j < spec.parameters.size(); ++j) {
        const double raw = plan.points[pi].values[j];
        const double v = spec.parameters[j].relative ? raw * base_values[a][j] : raw;
        applied.push_back(v);
        overrides.push_back(format_override(spec.parameters[j].key, v));
      }
      try {
        if (validate) (void)parse_config(arm.config_text, arm.config_path, overrides);
      } catch (const ConfigError& e) {
        throw ConfigError(spec.source_file, "parameters", 0,
                          "arm " + arm.name + " at point " + std::to_string(pi) + " (" +
                              describe_point(plan, applied) +
                              ") is not a valid config: " + e.what());
      }
      auto add_run = [&](std::uint64_t seed) {
        SweepRun run;
        run.index = plan.runs.size();
        run.arm = a;
        run.point = pi;
        run.seed = seed;
        run.values = applied;
        run.overrides = overrides;
        run.overrides.push_back("run.seed=" + std::to_string(seed));
        plan.runs.push_back(std::move(run));
      };
      if (spec.mode == SweepSpec::Mode::kRandom) {
        add_run(spec.seeds[pi]);
      } else {
        for (std::uint64_t seed : spec.seeds) add_run(seed);
      }
    }
  }
  return plan;
}

SweepPlan sample_sweep(const SweepPlan& plan, std::size_t max_runs) {
  if (max_runs >= plan.runs.size()) return plan;
  const std::size_t arms = plan.arms.size();
  if (max_runs < arms) {
    throw InvalidArgument("a sample of " + std::to_string(max_runs) + " runs cannot cover the " +
                          std::to_string(arms) + " arms");
  }
  std::vector<std::vector<std::size_t>> of_arm(arms);
  for (const SweepRun& r : plan.runs) of_arm[r.arm].push_back(r.index);
  // Shares as even as they go; an arm with fewer runs than its share passes the rest on.
  std::vector<std::size_t> share(arms, 0);
  for (std::size_t left = max_runs; left > 0;) {
    bool any = false;
    for (std::size_t a = 0; a < arms && left > 0; ++a) {
      if (share[a] < of_arm[a].size()) {
        ++share[a];
        --left;
        any = true;
      }
    }
    if (!any) break;
  }
  std::vector<bool> chosen(plan.runs.size(), false);
  for (std::size_t a = 0; a < arms; ++a) {
    const std::size_t m = of_arm[a].size(), q = share[a];
    for (std::size_t j = 0; j < q; ++j) chosen[of_arm[a][j * m / q]] = true;
  }
  SweepPlan sample = plan;
  sample.runs.clear();
  for (const SweepRun& r : plan.runs) {
    if (!chosen[r.index]) continue;
    sample.runs.push_back(r);
    sample.runs.back().index = sample.runs.size() - 1;
  }

  std::ostringstream how;
  how << max_runs << " of the " << plan.runs.size() << " runs: ";
  const bool equal_shares =
      std::all_of(share.begin(), share.end(), [&](std::size_t q) { return q == share[0]; });
  if (equal_shares) {
    how << share[0] << " of each of the " << arms << " arms (";
  } else {
    how << "per arm (";
  }
  for (std::size_t a = 0; a < arms; ++a) {
    how << (a ? ", " : "") << plan.arms[a].name;
    if (!equal_shares) how << " " << share[a];
  }
  how << ")";
  const std::size_t m0 = of_arm[0].size();
  const bool equal_runs =
      std::all_of(of_arm.begin(), of_arm.end(), [&](const auto& v) { return v.size() == m0; });
  if (equal_shares && equal_runs && m0 % share[0] == 0) {
    const std::size_t q = share[0], k = m0 / q;
    how << (q == 1 ? ", run 0" : ", runs 0, " + std::to_string(k));
    if (q > 2) how << ", ..., " << (q - 1) * k;
    how << " of each arm's " << m0;
  } else {
    how << ", spread evenly over each arm's runs (run floor(j m / q) of m, j < q)";
  }
  how << " (points, then seeds, in plan order)";
  sample.sample = how.str();
  return sample;
}

std::string plan_sha256(const SweepPlan& plan, const std::optional<double>& duration_s) {
  // Fields separated by bytes that no config text or override holds (0x1e between runs, 0x1f
  // within), so that no two different plans serialise alike.
  std::string text = std::string("duav ") + kVersion + "\x1f" + plan.spec.name + "\x1f" +
                     (duration_s ? format_override("duration", *duration_s) : "") + "\x1e";
  for (const SweepArm& arm : plan.arms) {
    text += sha256_hex(arm.config_text) + "\x1e";  // the text, not where it lies
  }
  for (const SweepRun& run : plan.runs) {
    text += std::to_string(run.arm);
    for (const std::string& o : run.overrides) text += "\x1f" + o;
    text += "\x1e";
  }
  return sha256_hex(text);
}

}  // namespace duav

namespace duav::detail {

std::optional<double> known_default(const ExperimentConfig& c, const std::string& key) {
  const std::pair<const char*, double> fields[] = {
      {"run.duration_s", c.run.duration_s},
      {"run.sample_time_s", c.run.sample_time_s},
      {"plant.b_mm_s2_per_us", c.plant.b_mm_s2_per_us},
      {"plant.c_mm_s2", c.plant.c_mm_s2},
      {"plant.mass_kg", c.plant.mass_kg},
      {"plant.friction_force_N", c.plant.friction_force_N},
      {"plant.tau_esc0_us", c.plant.tau_esc0_us},
      {"plant.lag.time_constant_s", c.plant.lag.time_constant_s},
      {"noise.std_mm", c.noise.std_mm},
      {"controller.pid.kp_us_per_mm", c.controller.pid.kp_us_per_mm},
      {"controller.pid.ki_us_per_mm_s", c.controller.pid.ki_us_per_mm_s},
      {"controller.pid.kd_us_s_per_mm", c.controller.pid.kd_us_s_per_mm},
      {"controller.smc.k1_per_s", c.controller.smc.k1_per_s},
      {"controller.smc.delta1_mm_s2", c.controller.smc.delta1_mm_s2},
      {"controller.fsmfc.xi2_mm_s", c.controller.fsmfc.xi2_mm_s},
  };
  for (const auto& [name, value] : fields) {
    if (key == name) return value;
  }
  return {};
}

}  // namespace duav::detail
