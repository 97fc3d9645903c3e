// The rig effects of the plant model (docs/model.md, "Rig effects") against closed forms: drag's
// terminal velocity, the hover PWM of a quadratic thrust map, the motor lag's step response, the
// equilibrium height the ground effect shifts; CVODE against fine-step RK4 with every effect on;
// and the config errors of bad effect input.

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/plant.hpp"

namespace duav {
namespace {

constexpr double kTau0 = 1580.0;

PlantParams free_params() {
  PlantParams p;
  p.friction_force_N = 0.0;
  p.ground_z_mm = -1e6;
  p.top_stop_z_mm = 1e6;
  return p;
}

PlantState at_rest(double z_mm, double pwm_us) {
  PlantState s;
  s.z_mm = z_mm;
  s.sensed_z_mm = z_mm;
  s.applied_pwm_us = pwm_us;
  s.mode = PlantMode::kFree;
  return s;
}

IntegratorParams integrator(IntegratorMethod m, int substeps = 1) {
  IntegratorParams i;
  i.method = m;
  i.rk4_substeps = substeps;
  return i;
}

void hold(Plant& plant, double pwm, double t_end_s, double dt_s) {
  const double t0 = plant.state().t_s;
  const auto n = static_cast<int>(std::llround((t_end_s - t0) / dt_s));
  for (int k = 1; k <= n; ++k) plant.advance_to(k == n ? t_end_s : t0 + k * dt_s, pwm);
}

/// Each effect under each integrator (the parameter): start() makes the plant of p on it, at
/// rest at z_mm with pwm_us applied.
class Effects : public ::testing::TestWithParam<IntegratorMethod> {
 protected:
  std::unique_ptr<Plant> start(const PlantParams& p, double z_mm, double pwm_us) const {
    auto plant = make_plant(p, Disturbance(), integrator(GetParam()));
    plant->reset(at_rest(z_mm, pwm_us));
    return plant;
  }
};

INSTANTIATE_TEST_SUITE_P(Plant, Effects,
                         ::testing::Values(IntegratorMethod::kCvode, IntegratorMethod::kRk4,
                                           IntegratorMethod::kArkode),
                         [](const auto& info) {
                           const IntegratorMethod m = info.param;
                           return std::string(m == IntegratorMethod::kCvode ? "Cvode"
                                              : m == IntegratorMethod::kRk4 ? "Rk4"
                                                                            : "Arkode");
                         });

TEST_P(Effects, DragGivesTheTerminalVelocity) {
  // Falling under a constant net thrust a0 < 0 against D(v) = k1 v + k2 v|v|: the terminal
  // velocity v = -w solves a0 + k1 w + k2 w^2 = 0, w = (-k1 + sqrt(k1^2 - 4 k2 a0)) / (2 k2).
  PlantParams p = free_params();
  p.effects.drag_linear_per_s = 0.5;
  p.effects.drag_quadratic_per_mm = 0.01;
  const double pwm = 1300.0;
  const double a0 = p.b_mm_s2_per_us * (pwm - kTau0) + p.c_mm_s2;
  const double k1 = 0.5, k2 = 0.01;
  const double w = (-k1 + std::sqrt(k1 * k1 - 4.0 * k2 * a0)) / (2.0 * k2);
  auto plant = start(p, 0.0, pwm);
  hold(*plant, pwm, 40.0, 1e-3);  // time constant 1 / (k1 + 2 k2 w) = 1.2 s: 33 of them
  EXPECT_NEAR(plant->state().zdot_mm_s, -w, 1e-8 * w);
  EXPECT_GT(w, 1.0);
}

TEST_P(Effects, QuadraticThrustHoversAtItsRoot) {
  // A(p) = a0 + a1 x + a2 x^2 with x = p - 1580: hover where A = 0 rising,
  // x = (-a1 + sqrt(a1^2 - 4 a2 a0)) / (2 a2). Held there the vehicle stays put; one us above it
  // accelerates at A'(x) = a1 + 2 a2 x.
  PlantParams p = free_params();
  const double a0 = -0.442705, a1 = 0.012, a2 = 2e-4;
  p.effects.thrust.kind = ThrustMap::Kind::kPolynomial;
  p.effects.thrust.coefficients = {a0, a1, a2};
  const double x = (-a1 + std::sqrt(a1 * a1 - 4.0 * a2 * a0)) / (2.0 * a2);
  const double hover = hover_pwm_us(p, 1000.0, 2000.0);
  EXPECT_NEAR(hover, kTau0 + x, 1e-9);
  EXPECT_NEAR(thrust_accel_mm_s2(p, kTau0 + x), 0.0, 1e-12);
  auto plant = start(p, 500.0, hover);
  hold(*plant, hover, 10.0, 1e-3);
  EXPECT_NEAR(plant->state().z_mm, 500.0, 1e-8);
  plant->reset(at_rest(500.0, hover + 1.0));
  hold(*plant, hover + 1.0, 2.0, 1e-3);
  const double a = a0 + a1 * (x + 1.0) + a2 * (x + 1.0) * (x + 1.0);
  EXPECT_NEAR(plant->state().z_mm - 500.0, 0.5 * a * 4.0, 1e-8);
  EXPECT_NEAR(a, (a1 + 2.0 * a2 * x) + a2, 1e-12);  // A(x + 1) = A'(x) + a2 exactly
}

TEST_P(Effects, MotorLagGivesTheFirstOrderStepResponse) {
  // A command step of D us through T_m p' = u - p: p = u - D exp(-t/T_m), and the altitude
  // z = b D (t^2/2 - T_m t + T_m^2 (1 - exp(-t/T_m))) + (b (p0 - tau0) + c) t^2/2.
  PlantParams p = free_params();
  const double Tm = 0.08, D = 100.0, p0 = kTau0;
  p.effects.motor_lag_time_constant_s = Tm;
  auto plant = start(p, 0.0, p0);
  const double b = p.b_mm_s2_per_us, c = p.c_mm_s2;
  for (int k = 1; k <= 500; ++k) {
    const double t = k * 1e-3;
    plant->advance_to(t, p0 + D);
    const double e = std::exp(-t / Tm);
    // RK4's error on exp(-h/T_m) at h/T_m = 1/80: 1.2e-9 us over the run; the adaptive
    // integrators hold rtol = 1e-12 of |p| per step (ARKODE: 1.0e-8 us at t = 14 ms).
    ASSERT_NEAR(plant->state().applied_pwm_us, p0 + D * (1.0 - e), 1e-11 * p0) << "t = " << t;
    const double z =
        b * D * (0.5 * t * t - Tm * t + Tm * Tm * (1.0 - e)) + (b * (p0 - kTau0) + c) * 0.5 * t * t;
    ASSERT_NEAR(plant->state().z_mm, z, 1e-9) << "t = " << t;
  }
}

TEST_P(Effects, MotorLagBehindThePapersActuatorLagIsTheTwoLagCascade) {
  // Both lags on (T = 1 s on the command, T_m = 0.25 s on the motor): from rest at p0 under a
  // step of D, p_m = p0 + D (1 - (T exp(-t/T) - T_m exp(-t/T_m)) / (T - T_m)).
  PlantParams p = free_params();
  p.lag.placement = LagPlacement::kActuator;
  p.effects.motor_lag_time_constant_s = 0.25;
  const double T = 1.0, Tm = 0.25, D = 50.0;
  auto plant = start(p, 0.0, kTau0);
  for (int k = 1; k <= 3000; ++k) {
    const double t = k * 1e-3;
    plant->advance_to(t, kTau0 + D);
    const double pm =
        kTau0 + D * (1.0 - (T * std::exp(-t / T) - Tm * std::exp(-t / Tm)) / (T - Tm));
    ASSERT_NEAR(plant->state().applied_pwm_us, pm, 1e-8) << "t = " << t;
    ASSERT_NEAR(plant->state().lagged_command_us, kTau0 + D * (1.0 - std::exp(-t / T)), 1e-8);
  }
}

TEST_P(Effects, GroundEffectShiftsTheEquilibriumHeight) {
  // Cheeseman-Bennett: thrust x G(h), G = 1 / (1 - (R / 4h)^2), h = z + h0. Under a command
  // whose free-air net acceleration is A < 0 the vehicle settles where G (g + A) = g, i.e.
  // h = R / (4 sqrt(-A / g)). Drag damps the approach; friction is off.
  PlantParams p = free_params();
  p.b_mm_s2_per_us = 1.0;  // a thrust map with authority enough to reach it in the PWM range
  p.c_mm_s2 = 0.0;
  p.ground_z_mm = 0.0;
  p.effects.ground_effect = true;
  p.effects.rotor_radius_mm = 205.0;
  p.effects.rotor_height_at_z0_mm = 200.0;
  p.effects.drag_linear_per_s = 1.3;  // about critical damping of the ground-effect spring
  const double pwm = kTau0 - 100.0;   // A = -100 mm/s^2
  const double A = -100.0, g = kStandardGravity_mm_s2;
  const double h = 205.0 / (4.0 * std::sqrt(-A / g));
  const double z_eq = h - 200.0;
  auto plant = start(p, z_eq + 20.0, pwm);
  hold(*plant, pwm, 40.0, 1e-3);
  EXPECT_NEAR(plant->state().z_mm, z_eq, 1e-6);
  EXPECT_NEAR(plant->state().zdot_mm_s, 0.0, 1e-6);
  EXPECT_GT(z_eq, 250.0);  // in the air, above the ground stop
}

TEST(PlantEffectsCrossCheck, CvodeAgreesWithFineStepRk4WithEveryEffectOn) {
  // Quadratic thrust, motor lag, drag, ground effect, the default friction and stops, under a
  // PD-like loop that lifts off, climbs and holds: CVODE against RK4 at ten substeps per sample.
  PlantParams p;  // default friction, ground at 0, top at 1000
  p.effects.thrust.kind = ThrustMap::Kind::kPolynomial;
  p.effects.thrust.coefficients = {-0.442705, 0.024674, 2e-5};
  p.effects.motor_lag_time_constant_s = 0.05;
  p.effects.drag_linear_per_s = 0.02;
  p.effects.drag_quadratic_per_mm = 1e-4;
  p.effects.ground_effect = true;
  p.effects.rotor_height_at_z0_mm = 1500.0;  // a weak effect, within the PWM authority
  const Disturbance d({DisturbanceTerm{DisturbanceTerm::Kind::kSine, 0.5, 1.0, 0.0, 0.0, 1e300}});
  std::vector<std::unique_ptr<Plant>> plants;
  plants.push_back(make_plant(p, d, integrator(IntegratorMethod::kCvode)));
  plants.push_back(make_plant(p, d, integrator(IntegratorMethod::kRk4, 10)));
  plants.push_back(make_plant(p, d, integrator(IntegratorMethod::kArkode)));
  std::vector<std::vector<double>> z(plants.size());
  for (std::size_t i = 0; i < plants.size(); ++i) {
    Plant& plant = *plants[i];
    plant.reset(PlantState{});
    double last = 0.0;
    for (int k = 0; k < 40000; ++k) {
      const double t = k * 1e-3, zm = plant.state().z_mm;
      const double ref = std::min(10.0 * t, 300.0);
      const double v = k == 0 ? 0.0 : (zm - last) / 1e-3;
      last = zm;
      const double pwm = std::min(2000.0, std::max(1000.0, 1598.0 + 3.0 * (ref - zm) - 5.0 * v));
      plant.advance_to((k + 1) * 1e-3, pwm);
      z[i].push_back(plant.state().z_mm);
    }
  }
  for (std::size_t i : {0u, 2u}) {  // CVODE and ARKODE, each against RK4
    double worst = 0.0;
    for (std::size_t k = 0; k < z[i].size(); ++k)
      worst = std::max(worst, std::abs(z[i][k] - z[1][k]));
    EXPECT_LT(worst, 1e-5) << i;
    EXPECT_EQ(plants[i]->stats().root_events, plants[1]->stats().root_events) << i;
  }
  EXPECT_GT(z[0].back(), 250.0);  // it flew
}

// ----------------------------------------------------------------------------------------------
// Bad effect input: one ConfigError naming the key and the line (duav_run exits 2).

ConfigError config_error(const std::string& yaml) {
  try {
    parse_config(yaml, "test.yaml", {});
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "expected a ConfigError for:\n" << yaml;
  return ConfigError("", "", 0, "");
}

TEST(PlantEffectsConfig, EffectsAreOffByDefaultAndLoadWhenGiven) {
  const ExperimentConfig none = parse_config("controller: {type: pid}\n", "a.yaml", {});
  EXPECT_FALSE(none.plant.effects.any());
  const ExperimentConfig all = parse_config(
      "controller: {type: pid}\n"
      "plant:\n"
      "  effects:\n"
      "    thrust_map: {model: quadratic, curvature_mm_s2_per_us2: 1.0e-5}\n"
      "    motor_lag: {time_constant_s: 0.05}\n"
      "    drag: {linear_per_s: 0.1, quadratic_per_mm: 1.0e-4}\n"
      "    ground_effect: {rotor_height_at_z0_mm: 300}\n",
      "a.yaml", {});
  const RigEffects& e = all.plant.effects;
  EXPECT_EQ(e.thrust.kind, ThrustMap::Kind::kPolynomial);
  ASSERT_EQ(e.thrust.coefficients.size(), 3u);  // [c, b, a_2]: eq. (1) plus the curvature
  EXPECT_DOUBLE_EQ(e.thrust.coefficients[1], PlantParams{}.b_mm_s2_per_us);
  EXPECT_DOUBLE_EQ(e.thrust.coefficients[2], 1e-5);
  EXPECT_DOUBLE_EQ(e.motor_lag_time_constant_s, 0.05);
  EXPECT_DOUBLE_EQ(e.drag_quadratic_per_mm, 1e-4);
  EXPECT_TRUE(e.ground_effect);
  EXPECT_DOUBLE_EQ(e.rotor_radius_mm, 205.0);  // Table 5: 410-mm duct
}

/// A bad effects section, the key and line its ConfigError must name, and a word its message
/// must hold (empty: only key and line are checked).
struct BadEffects {
  const char* name;
  const char* yaml;
  const char* key;
  int line;
  const char* says;
};

void PrintTo(const BadEffects& bad, std::ostream* os) {
  *os << bad.name;
}

class PlantEffectsBadInput : public ::testing::TestWithParam<BadEffects> {};

TEST_P(PlantEffectsBadInput, NamesKeyAndLine) {
  const BadEffects& bad = GetParam();
  const ConfigError e =
      config_error(std::string("controller: {type: pid}\nplant:\n  effects:\n") + bad.yaml);
  EXPECT_EQ(e.key(), bad.key);
  EXPECT_EQ(e.line(), bad.line);
  EXPECT_NE(std::string(e.what()).find(bad.says), std::string::npos) << e.what();
}

INSTANTIATE_TEST_SUITE_P(
    PlantEffectsConfig, PlantEffectsBadInput,
    ::testing::Values(
        BadEffects{"UnknownEffectKey",
                   "    drag: {linear_per_s: 0.1}\n    motor_lga: {time_constant_s: 0.1}\n",
                   "plant.effects.motor_lga", 5, ""},
        BadEffects{"NonMonotonicThrustTable",
                   "    thrust_map:\n      model: table\n      pwm_us: [1000, 1500, 2000]\n"
                   "      thrust_kgf: [0.5, 2.6, 2.4]\n",
                   "plant.effects.thrust_map.thrust_kgf", 7, "monotonic"},
        BadEffects{"NegativeTimeConstant", "    motor_lag:\n      time_constant_s: -0.1\n",
                   "plant.effects.motor_lag.time_constant_s", 5, ""},
        // a0 > 0 and rising: the vehicle climbs at every PWM of the range, there is no hover.
        BadEffects{"PolynomialWithoutHover",
                   "    thrust_map:\n      model: polynomial\n"
                   "      coefficients: [5.0, 0.002, 1.0e-5]\n",
                   "plant.effects.thrust_map", 4, "hover"}),
    [](const auto& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace duav
