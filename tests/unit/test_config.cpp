// The config loader: defaults from the paper, overrides, and one clear error per bad input
// naming file, key and line.

#include <gtest/gtest.h>

#include <fstream>
#include <limits>
#include <string>

#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/identification.hpp"

namespace duav {
namespace {

const std::string kConfigs = std::string(DUAV_SOURCE_DIR) + "/configs/";

ConfigError expect_config_error(const std::string& yaml, std::vector<std::string> overrides = {}) {
  try {
    parse_config(yaml, "test.yaml", overrides);
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "expected a ConfigError for:\n" << yaml;
  return ConfigError("", "", 0, "");
}

TEST(Config, PaperConfigsLoadWithTheirTablesValues) {
  const ExperimentConfig pid = load_config(kConfigs + "sim_pid.yaml", {});
  EXPECT_EQ(pid.controller.kind, ControllerParams::Kind::kPid);
  // Table 1 at L = 1.5 s, T = 13.8 s gives Table 3's gains.
  EXPECT_NEAR(pid.controller.pid.kp_us_per_mm, 2.809, 5e-4);
  EXPECT_NEAR(pid.controller.pid.ki_us_per_mm_s, 0.118, 5e-4);
  EXPECT_NEAR(pid.controller.pid.kd_us_s_per_mm, 4.858, 5e-4);

  const ExperimentConfig smc = load_config(kConfigs + "sim_smc.yaml", {});
  EXPECT_DOUBLE_EQ(smc.controller.smc.k1_per_s, 0.126);
  EXPECT_DOUBLE_EQ(smc.controller.smc.delta1_mm_s2, 0.705);

  const ExperimentConfig f = load_config(kConfigs + "sim_fsmfc.yaml", {});
  EXPECT_DOUBLE_EQ(f.controller.fsmfc.xi2_mm_s, 360.0);
  ASSERT_EQ(f.controller.fsmfc.k_schedule.inputs.size(), 3u);
  EXPECT_DOUBLE_EQ(f.controller.fsmfc.k_schedule.inputs[1].peak, 10.0);
  EXPECT_DOUBLE_EQ(f.controller.fsmfc.k_schedule.outputs[2], 13.15);
  EXPECT_DOUBLE_EQ(f.controller.fsmfc.delta_schedule.inputs[1].left, 4.0);
  EXPECT_DOUBLE_EQ(f.plant.b_mm_s2_per_us, 0.024674);
  EXPECT_DOUBLE_EQ(f.plant.c_mm_s2, -0.442705);
  ASSERT_EQ(f.disturbance.size(), 1u);
  EXPECT_DOUBLE_EQ(f.disturbance[0].amplitude_mm_s2, 0.5);
  EXPECT_DOUBLE_EQ(f.initial.applied_pwm_us, 1580.0);
  // The controller's nominal model defaults to the plant's.
  EXPECT_DOUBLE_EQ(f.controller.fsmfc.model.b_mm_s2_per_us, f.plant.b_mm_s2_per_us);
  EXPECT_NEAR(f.controller.fsmfc.model.friction_accel_mm_s2, 1000 * 0.0005 / 2.39, 1e-12);
}

TEST(Config, OverridesReplaceValuesAndAreEchoed) {
  const ExperimentConfig c = load_config(
      kConfigs + "sim_smc.yaml",
      {"controller.smc.k1_per_s=0.2", "disturbance.0.amplitude_mm_s2=0.25", "noise.std_mm=1.5"});
  EXPECT_DOUBLE_EQ(c.controller.smc.k1_per_s, 0.2);
  EXPECT_DOUBLE_EQ(c.disturbance[0].amplitude_mm_s2, 0.25);
  EXPECT_DOUBLE_EQ(c.noise.std_mm, 1.5);
  EXPECT_NE(c.effective_yaml.find("k1_per_s: 0.2"), std::string::npos);
}

TEST(Config, OverrideCanSwitchController) {
  const ExperimentConfig c = load_config(kConfigs + "sim_smc.yaml", {"controller.type=pid"});
  EXPECT_EQ(c.controller.kind, ControllerParams::Kind::kPid);
}

TEST(Config, IntegratorMethodNamesEachIntegrator) {
  // docs/model.md "Integrators": cvode (default), arkode, rk4; anything else names the key.
  EXPECT_EQ(load_config(kConfigs + "sim_pid.yaml", {}).integrator.method, IntegratorMethod::kCvode);
  EXPECT_EQ(load_config(kConfigs + "sim_pid.yaml", {"integrator.method=arkode"}).integrator.method,
            IntegratorMethod::kArkode);
  EXPECT_EQ(load_config(kConfigs + "sim_pid.yaml", {"integrator.method=rk4"}).integrator.method,
            IntegratorMethod::kRk4);
  const ConfigError e = expect_config_error("integrator:\n  method: euler\n");
  EXPECT_NE(std::string(e.what()).find("method"), std::string::npos) << e.what();
}

TEST(Config, UnknownKeyNamesKeyAndLine) {
  const ConfigError e = expect_config_error(
      "controller:\n  type: smc\n  smc:\n    k1_per_s: 0.1\n    dleta1_mm_s2: 0.7\n");
  EXPECT_EQ(e.key(), "controller.smc.dleta1_mm_s2");
  EXPECT_EQ(e.line(), 5);
  EXPECT_EQ(e.file(), "test.yaml");
  EXPECT_NE(std::string(e.what()).find("unknown key"), std::string::npos);
  EXPECT_NE(std::string(e.what()).find("test.yaml:5"), std::string::npos);
}

TEST(Config, UnknownTopLevelSection) {
  const ConfigError e = expect_config_error("controller: {type: pid}\nplnat: {}\n");
  EXPECT_EQ(e.key(), "plnat");
  EXPECT_EQ(e.line(), 2);
}

TEST(Config, WrongTypeNamesKeyAndLine) {
  const ConfigError e =
      expect_config_error("controller:\n  type: pid\nrun:\n  sample_time_s: fast\n");
  EXPECT_EQ(e.key(), "run.sample_time_s");
  EXPECT_EQ(e.line(), 4);
  EXPECT_NE(std::string(e.what()).find("expected a number"), std::string::npos);
}

TEST(Config, ObserverNeedsABandwidthAndTakesThePlantsModel) {
  const ConfigError e =
      expect_config_error("controller:\n  type: fsmfc\nestimator:\n  velocity: observer\n");
  EXPECT_EQ(e.key(), "estimator.observer_bandwidth_rad_s");
  const ExperimentConfig cfg = load_config(kConfigs + "hw_fsmfc.yaml", {});
  EXPECT_EQ(cfg.estimator.source, VelocityEstimatorParams::Source::kObserver);
  EXPECT_EQ(cfg.estimator.observer_bandwidth_rad_s, 3.0);
  EXPECT_EQ(cfg.estimator.b_mm_s2_per_us, cfg.plant.b_mm_s2_per_us);
  EXPECT_EQ(cfg.estimator.c_mm_s2, cfg.plant.c_mm_s2);
}

TEST(Config, NegativeGainIsOutOfRange) {
  const ConfigError e =
      expect_config_error("controller:\n  type: smc\n  smc:\n    delta1_mm_s2: -0.7\n");
  EXPECT_EQ(e.key(), "controller.smc.delta1_mm_s2");
  EXPECT_EQ(e.line(), 4);
  EXPECT_NE(std::string(e.what()).find("out of range"), std::string::npos);
}

TEST(Config, NonPositiveSampleTime) {
  EXPECT_EQ(expect_config_error("controller: {type: pid}\nrun: {sample_time_s: 0}\n").key(),
            "run.sample_time_s");
  EXPECT_EQ(expect_config_error("controller: {type: pid}\nrun: {sample_time_s: -1e-3}\n").key(),
            "run.sample_time_s");
}

TEST(Config, MembershipBreakpointsMustAscend) {
  const ConfigError e = expect_config_error(
      "controller:\n  type: fsmfc\n  fsmfc:\n    k2_membership:\n      - [0, 3, 8]\n"
      "      - [5, 4, 20]\n      - [14, 20, 50]\n");
  EXPECT_EQ(e.key(), "controller.fsmfc.k2_membership");
  EXPECT_EQ(e.line(), 4);
  EXPECT_NE(std::string(e.what()).find("ascend"), std::string::npos);
}

TEST(Config, MembershipFunctionsOutOfOrder) {
  const ConfigError e = expect_config_error(
      "controller:\n  type: fsmfc\n  fsmfc:\n    k2_membership: [[5, 10, 20], [0, 3, 8], "
      "[14, 20, 50]]\n");
  EXPECT_EQ(e.key(), "controller.fsmfc.k2_membership");
}

TEST(Config, FuzzyOutputOutsideEq25Bounds) {
  const ConfigError e = expect_config_error(
      "controller:\n  type: fsmfc\n  fsmfc:\n    k2_outputs: [12.65, 12.92, 13.5]\n");
  EXPECT_EQ(e.key(), "controller.fsmfc.k2_outputs");
}

TEST(Config, DurationMustCoverTheReference) {
  const ConfigError e = expect_config_error("controller: {type: pid}\nrun:\n  duration_s: 100\n");
  EXPECT_EQ(e.key(), "run.duration_s");
  EXPECT_EQ(e.line(), 3);
  EXPECT_NE(std::string(e.what()).find("does not cover the reference"), std::string::npos);
}

TEST(Config, WaypointTimesMustIncrease) {
  const ConfigError e = expect_config_error(
      "controller: {type: pid}\nreference:\n  type: waypoints\n  points: [[0, 0], [5, 10], [5, "
      "20]]\n");
  EXPECT_EQ(e.key(), "reference.points");
}

// YAML reads .inf and .nan as numbers. In the lists read element by element they once reached
// the constructors (WaypointReference, SugenoSystem), whose precondition errors duav_run reported
// as internal errors, exit 1, instead of naming the key.
TEST(Config, NonFiniteNumbersInListsNameTheKey) {
  for (const char* point : {"[1, .nan]", "[.inf, 10]", "[1, -.inf]"}) {
    const ConfigError e = expect_config_error(
        std::string("controller: {type: pid}\nreference:\n  type: waypoints\n  end_s: 5\n"
                    "  points: [[0, 0], ") +
        point + "]\nrun: {duration_s: 5}\n");
    EXPECT_EQ(e.key(), "reference.points") << point;
    EXPECT_EQ(e.line(), 5) << point;
    EXPECT_NE(std::string(e.what()).find("entry 1 must hold two finite numbers"), std::string::npos)
        << e.what();
  }
  const ConfigError mf = expect_config_error(
      "controller:\n  type: fsmfc\n  fsmfc:\n    k2_membership: [[-.inf, 0, .inf]]\n"
      "    k2_outputs: [13]\n");
  EXPECT_EQ(mf.key(), "controller.fsmfc.k2_membership");
  EXPECT_EQ(mf.line(), 4);
  EXPECT_NE(std::string(mf.what()).find("breakpoints must be finite"), std::string::npos)
      << mf.what();
  try {
    parse_identification_spec("experiment:\n  excitation:\n    steps: [[0, .nan]]\n", "id.yaml",
                              ".");
    ADD_FAILURE() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), "id.yaml");
    EXPECT_EQ(e.key(), "experiment.excitation.steps");
    EXPECT_EQ(e.line(), 3);
  }
}

TEST(Config, StepMustHappenBeforeTheReferenceEnds) {
  const ConfigError e = expect_config_error(
      "controller: {type: pid}\nrun: {duration_s: 20}\nreference:\n  type: step\n  t_step_s: 30\n");
  EXPECT_EQ(e.key(), "reference.t_step_s");
  EXPECT_EQ(e.line(), 5);
}

TEST(Config, UnknownChoiceListsTheValidOnes) {
  const ConfigError e = expect_config_error("controller:\n  type: lqr\n");
  EXPECT_EQ(e.key(), "controller.type");
  EXPECT_NE(std::string(e.what()).find("pid, smc, fsmfc"), std::string::npos);
}

TEST(Config, FsmfcSurfaceIsPrintedUnlessTheConfigSaysDamped) {
  // sim_fsmfc.yaml is the reproduction: the printed law. sim_fsmfc_damped.yaml and the rig fly
  // the damped reading (docs/controllers.md, "Readings of the F-SMFC surface").
  EXPECT_EQ(paper_fsmfc_params().surface, FsmfcSurface::kPrinted);
  EXPECT_EQ(load_config(kConfigs + "sim_fsmfc.yaml", {}).controller.fsmfc.surface,
            FsmfcSurface::kPrinted);
  const FsmfcParams damped = load_config(kConfigs + "sim_fsmfc_damped.yaml", {}).controller.fsmfc;
  EXPECT_EQ(damped.surface, FsmfcSurface::kDamped);
  EXPECT_DOUBLE_EQ(damped.tolerated_lag_s, 1.0);  // section 4's 1/(s+1), wherever it sits
  const FsmfcParams hw = load_config(kConfigs + "hw_fsmfc.yaml", {}).controller.fsmfc;
  EXPECT_EQ(hw.surface, FsmfcSurface::kDamped);
  const ConfigError e = expect_config_error(
      "controller:\n  type: fsmfc\n  fsmfc:\n    xi2_mm_s: 360\n    surface: undamped\n");
  EXPECT_EQ(e.key(), "controller.fsmfc.surface");
  EXPECT_EQ(e.line(), 5);
  EXPECT_NE(std::string(e.what()).find("printed, derivative, damped"), std::string::npos);
  EXPECT_EQ(
      expect_config_error("controller:\n  type: fsmfc\n  fsmfc:\n    tolerated_lag_s: -1\n").key(),
      "controller.fsmfc.tolerated_lag_s");
}

TEST(Config, MissingControllerType) {
  EXPECT_EQ(expect_config_error("run: {duration_s: 300}\n").key(), "controller.type");
}

TEST(Config, BadOverrideIsReportedAsSuch) {
  const ConfigError e = expect_config_error("controller: {type: pid}\n", {"run.seed=-3"});
  EXPECT_EQ(e.key(), "run.seed");
  EXPECT_EQ(e.line(), 0);
  EXPECT_NE(std::string(e.what()).find("--set run.seed"), std::string::npos);
  EXPECT_EQ(expect_config_error("controller: {type: pid}\n", {"no_equals_sign"}).file(), "--set");
}

TEST(Config, OverrideOfUnknownKeyIsRejected) {
  const ConfigError e = expect_config_error("controller: {type: pid}\n", {"controller.pid.kp=3"});
  EXPECT_EQ(e.key(), "controller.pid.kp");
  EXPECT_NE(std::string(e.what()).find("unknown key"), std::string::npos);
}

TEST(Config, YamlSyntaxErrorHasLine) {
  const ConfigError e = expect_config_error("controller:\n  type: pid\n  pid: [1, 2\n");
  EXPECT_GT(e.line(), 0);
  EXPECT_NE(std::string(e.what()).find("YAML syntax error"), std::string::npos);
}

TEST(Config, UnreadableFile) {
  try {
    load_config("/nonexistent/duav.yaml", {});
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), "/nonexistent/duav.yaml");
    EXPECT_NE(std::string(e.what()).find("cannot read"), std::string::npos);
  }
}

TEST(Config, ZieglerNicholsAndExplicitGainsConflict) {
  const ConfigError e = expect_config_error(
      "controller:\n  type: pid\n  pid:\n    kp_us_per_mm: 2\n    ziegler_nichols: {delay_L_s: "
      "1.5}\n");
  EXPECT_EQ(e.key(), "controller.pid.ziegler_nichols");
}

TEST(Config, ReferencesAreBuiltFromTheirSections) {
  const ExperimentConfig c = parse_config(
      "controller: {type: pid}\nrun: {duration_s: 20}\nreference: {type: step, z0_mm: 100, "
      "height_mm: 50, t_step_s: 2}\n",
      "inline", {});
  const auto ref = make_reference(c.reference);
  EXPECT_DOUBLE_EQ(ref->at(1.0).z_mm, 100.0);
  EXPECT_DOUBLE_EQ(ref->at(3.0).z_mm, 150.0);
  EXPECT_DOUBLE_EQ(ref->end_time_s(), 20.0);
}

// ---- duplicate keys (yaml-cpp keeps the first one silently) ------------------------------------

TEST(Config, DuplicateKeyInASectionNamesBothLines) {
  const ConfigError e = expect_config_error(
      "controller: {type: pid}\nrun:\n  sample_time_s: 0.01\n  duration_s: 300\n"
      "  sample_time_s: 0.5\n");
  EXPECT_EQ(e.file(), "test.yaml");
  EXPECT_EQ(e.key(), "run.sample_time_s");
  EXPECT_EQ(e.line(), 5);
  EXPECT_NE(std::string(e.what()).find("duplicate key: given on line 3 and again on line 5"),
            std::string::npos)
      << e.what();
}

TEST(Config, DuplicateSectionIsAnError) {
  const ConfigError e =
      expect_config_error("run:\n  duration_s: 300\ncontroller: {type: pid}\nrun:\n  seed: 4\n");
  EXPECT_EQ(e.key(), "run");
  EXPECT_EQ(e.line(), 4);
  EXPECT_NE(std::string(e.what()).find("line 1 and again on line 4"), std::string::npos);
}

TEST(Config, DuplicateKeyDeepInAListAndInFlowStyle) {
  const ConfigError in_list = expect_config_error(
      "controller: {type: pid}\ndisturbance:\n  - {type: sine, amplitude_mm_s2: 1}\n"
      "  - type: constant\n    amplitude_mm_s2: 1\n    type: sine\n");
  EXPECT_EQ(in_list.key(), "disturbance[1].type");
  EXPECT_EQ(in_list.line(), 6);
  const ConfigError flow = expect_config_error("controller: {type: pid, type: smc}\n");
  EXPECT_EQ(flow.key(), "controller.type");
  EXPECT_EQ(flow.line(), 1);
  // The hardware section is read by the rig, but the document is checked whole.
  EXPECT_EQ(expect_config_error("controller: {type: pid}\nhardware:\n  baud: 1\n  baud: 2\n").key(),
            "hardware.baud");
}

TEST(Config, SameKeyInDifferentSectionsIsFine) {
  const ExperimentConfig c = parse_config(
      "controller: {type: pid}\nplant: {tau_esc0_us: 1580}\nactuator: {tau_esc0_us: 1580}\n",
      "inline", {});
  EXPECT_DOUBLE_EQ(c.actuator.tau_esc0_us, 1580.0);
}

TEST(Config, AliasBombIsRefusedNotExpanded) {
  // Each level doubles: 2^20 uses of the scalar once aliases are followed.
  std::string yaml = "a0: &a0 [x, x]\n";
  for (int i = 1; i <= 20; ++i) {
    yaml += "a" + std::to_string(i) + ": &a" + std::to_string(i) + " [*a" + std::to_string(i - 1) +
            ", *a" + std::to_string(i - 1) + "]\n";
  }
  const ConfigError e = expect_config_error(yaml);
  EXPECT_NE(std::string(e.what()).find("more than 100000 nodes"), std::string::npos) << e.what();
}

// ---- durations the loop could not count
// ----------------------------------------------------------

TEST(Config, ImpossibleDurationsAreRejected) {
  const std::string base = "controller: {type: pid}\nreference: {type: hold, z_mm: 10}\n";
  for (const char* d : {"1e300", "1e17", ".inf", "1e-9"}) {
    const ConfigError e = expect_config_error(base + "run:\n  duration_s: " + d + "\n");
    EXPECT_EQ(e.key(), "run.duration_s") << d;
    EXPECT_EQ(e.line(), 4) << d;
  }
  // 1e-9 s is shorter than a tick; 1e17 s at 1 ms is 1e20 ticks (llround would overflow).
  EXPECT_NE(std::string(expect_config_error(base + "run: {duration_s: 1e-9}\n").what())
                .find("shorter than one control tick"),
            std::string::npos);
  EXPECT_NE(std::string(expect_config_error(base + "run: {duration_s: 1e17}\n").what())
                .find("at most 1e+09 ticks"),
            std::string::npos);
  // The bound itself: 10^9 ticks of 1 ms is a run; one tick more is not.
  EXPECT_NO_THROW(parse_config(base + "run: {duration_s: 1e6, sample_time_s: 0.001}\n", "t", {}));
  expect_config_error(base + "run: {duration_s: 1000000.001, sample_time_s: 0.001}\n");
  // One whole tick is the shortest run.
  EXPECT_NO_THROW(parse_config(base + "run: {duration_s: 0.01, sample_time_s: 0.01}\n", "t", {}));
}

TEST(Config, LandingTimeoutTheDescentCannotCount) {
  const ConfigError e =
      expect_config_error("controller: {type: pid}\nlanding:\n  max_duration_s: 1e300\n");
  EXPECT_EQ(e.key(), "landing.max_duration_s");
  EXPECT_EQ(e.line(), 3);
  // Shorter than a tick is fine for a timeout: the descent gets one tick.
  EXPECT_NO_THROW(
      parse_config("controller: {type: pid}\nlanding: {max_duration_s: 1e-6}\n", "t", {}));
}

TEST(Config, RunDurationProblemCoversTheCommandLine) {
  EXPECT_FALSE(run_duration_problem(280.0, 0.001));
  EXPECT_TRUE(run_duration_problem(std::numeric_limits<double>::infinity(), 0.001));
  EXPECT_TRUE(run_duration_problem(std::numeric_limits<double>::quiet_NaN(), 0.001));
  EXPECT_TRUE(run_duration_problem(-1.0, 0.001));
  EXPECT_TRUE(run_duration_problem(0.0, 0.001));
  EXPECT_TRUE(run_duration_problem(0.0009, 0.001));
  EXPECT_TRUE(run_duration_problem(1e17, 0.001));
  EXPECT_FALSE(run_duration_problem(0.001, 0.001));
}

// ---- --set and names ---------------------------------------------------------------------------

TEST(Config, HugeListIndexIsPastTheEnd) {
  const std::string yaml = "controller: {type: pid}\ndisturbance: [{type: constant}]\n";
  const ConfigError e = expect_config_error(yaml, {"disturbance.99999999999999999999.x=3"});
  EXPECT_EQ(e.key(), "disturbance.99999999999999999999.x");
  EXPECT_NE(std::string(e.what()).find("past the end of the list, which has 1 entry"),
            std::string::npos)
      << e.what();
  EXPECT_NE(std::string(expect_config_error(yaml, {"disturbance.1=3"}).what()).find("past the end"),
            std::string::npos);
}

TEST(Config, OverrideThroughAValueOrAListByNameIsAnError) {
  // Found by fuzz/fuzz_config.cpp: both reached yaml-cpp's BadSubscript ("internal error").
  const std::string yaml = "controller: {type: pid}\nrun: {duration_s: 300}\ndisturbance: []\n";
  const ConfigError scalar = expect_config_error(yaml, {"run.duration_s.x=3"});
  EXPECT_EQ(scalar.key(), "run.duration_s.x");
  EXPECT_NE(std::string(scalar.what()).find("'run.duration_s' is a single value"),
            std::string::npos)
      << scalar.what();
  const ConfigError list = expect_config_error(yaml, {"disturbance.type=sine"});
  EXPECT_NE(std::string(list.what()).find("'disturbance' is a list: give an index"),
            std::string::npos)
      << list.what();
}

TEST(Config, EmptyOverrideValueIsAnError) {
  for (const char* o : {"noise.std_mm=", "noise.std_mm=  "}) {
    const ConfigError e = expect_config_error("controller: {type: pid}\n", {o});
    EXPECT_EQ(e.key(), "noise.std_mm");
    EXPECT_NE(std::string(e.what()).find("has no value"), std::string::npos) << e.what();
  }
  // An explicit null is the way to say "the default".
  EXPECT_NO_THROW(parse_config("controller: {type: pid}\n", "t", {"noise.std_mm=~"}));
}

TEST(Config, DuplicateKeyInAnOverrideValue) {
  const ConfigError e =
      expect_config_error("controller: {type: pid}\n", {"noise={std_mm: 1, std_mm: 2}"});
  EXPECT_EQ(e.key(), "noise");
  EXPECT_NE(std::string(e.what()).find("duplicate key"), std::string::npos);
}

TEST(Config, RunNameIsOneFolderName) {
  for (const char* name : {"../../x", "a/b", "..", ".", "a\\\\b", "''"}) {
    const ConfigError e =
        expect_config_error("controller: {type: pid}\n", {std::string("name=") + name});
    EXPECT_EQ(e.key(), "name") << name;
    EXPECT_EQ(e.line(), 0) << name;
  }
  const ConfigError in_file = expect_config_error("controller: {type: pid}\nname: ../up\n");
  EXPECT_EQ(in_file.line(), 2);
  EXPECT_EQ(parse_config("controller: {type: pid}\nname: fsmfc_run-2.b\n", "t", {}).run.name,
            "fsmfc_run-2.b");
}

TEST(Config, DirectoryAsConfigSaysSo) {
  try {
    load_config(DUAV_SOURCE_DIR "/configs", {});
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), DUAV_SOURCE_DIR "/configs");
    EXPECT_NE(std::string(e.what()).find("is a directory"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace duav
