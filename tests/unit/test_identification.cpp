// Identification of eq. (1)-(2): the PRBS, the least-squares fit against exactly integrated data
// (known answer), its error bars over many noise seeds, the duav plant through the experiment
// loop, and clean failures on data that cannot identify the parameters.

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <iostream>
#include <random>
#include <sstream>
#include <stdexcept>

#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/experiment.hpp"
#include "duav/identification.hpp"
#include "duav/plant.hpp"
#include "duav/process.hpp"

namespace duav {
namespace {

// ---- PRBS ------------------------------------------------------------------------------------

TEST(Prbs, MaximumLengthSequencesHaveTheTwoValuedAutocorrelation) {
  // A maximum-length sequence of period N = 2^n - 1 has 2^(n-1) ones and circular
  // autocorrelation -1 at every nonzero shift (in +-1 form); a shorter cycle cannot.
  for (int n = 2; n <= 10; ++n) {
    const Prbs p(PrbsParams{1.0, 1.0, n, 1});
    const std::int64_t N = (1 << n) - 1;
    ASSERT_EQ(p.period(), static_cast<std::size_t>(N)) << "order " << n;
    std::int64_t ones = 0;
    for (std::int64_t k = 0; k < N; ++k) ones += p.bit(k) > 0;
    EXPECT_EQ(ones, N / 2 + 1) << "order " << n;
    for (std::int64_t s = 1; s < N; ++s) {
      std::int64_t r = 0;
      for (std::int64_t k = 0; k < N; ++k) r += p.bit(k) * p.bit(k + s);
      ASSERT_EQ(r, -1) << "order " << n << " shift " << s;
    }
  }
  // Longer registers: balance is checked (the full autocorrelation is N^2 work).
  for (int n = 11; n <= 20; ++n) {
    const Prbs p(PrbsParams{1.0, 1.0, n, 1});
    std::int64_t sum = 0;
    for (std::size_t k = 0; k < p.period(); ++k) sum += p.bit(static_cast<std::int64_t>(k));
    EXPECT_EQ(sum, 1) << "order " << n;  // one more +1 than -1
  }
  EXPECT_THROW(Prbs(PrbsParams{1.0, 1.0, 21, 1}), InvalidArgument);
  EXPECT_THROW(Prbs(PrbsParams{1.0, 1.0, 4, 16}), InvalidArgument);  // zero low bits
}

TEST(Prbs, HoldsEachBitForItsBitTime) {
  const Prbs p(PrbsParams{20.0, 1.5, 5, 7});
  for (int k = 0; k < 40; ++k) {
    const double t0 = 1.5 * k;
    EXPECT_EQ(p.at(t0), 20.0 * p.bit(k)) << k;
    EXPECT_EQ(p.at(t0 + 1.4999), 20.0 * p.bit(k)) << k;
  }
  EXPECT_EQ(p.at(-0.1), 0.0);
  EXPECT_EQ(p.bit(31), p.bit(0));  // period 31
}

TEST(NoiseEstimate, RecoversWhiteNoiseOnSmoothMotion) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 0.7);
  std::vector<double> z;
  for (int k = 0; k < 20000; ++k) {
    const double t = 0.001 * k;
    z.push_back(300.0 + 5.0 * t + 0.2 * t * t + g(rng));
  }
  // The median of 20000 |second differences| has a relative standard error of about 1 %.
  EXPECT_NEAR(estimate_noise_std_mm(z), 0.7, 0.7 * 0.04);
}

// ---- exactly integrated data -----------------------------------------------------------------

struct TruePlantParams {
  double b = 0.024674, c = -0.442705, F = 1000.0 * 0.0005 / 2.39;  // F = fbar_b / m
};

/// Eq. (1)-(2) integrated exactly over each held command: constant acceleration between the
/// samples, split where the velocity reaches zero, static friction holding a vehicle at rest
/// while |b u + c| <= F.
struct ExactPlant {
  TruePlantParams p;
  double z = 300.0, v = 0.0;
  void advance(double u, double h) {
    while (h > 0.0) {
      const double drive = p.b * u + p.c;
      double a;
      if (v == 0.0) {
        if (std::fabs(drive) <= p.F) return;  // stuck for the rest of the interval
        a = drive - p.F * (drive > 0 ? 1.0 : -1.0);
      } else {
        a = drive - p.F * (v > 0 ? 1.0 : -1.0);
      }
      double step = h;
      bool stops = false;
      if (v != 0.0 && a * v < 0.0 && -v / a < h) {
        step = -v / a;
        stops = true;
      }
      z += v * step + 0.5 * a * step * step;
      v = stops ? 0.0 : v + a * step;
      h -= step;
    }
  }
};

IdentificationExperimentParams experiment_in_the_air() {
  IdentificationExperimentParams e;
  e.duration_s = 240.0;
  e.prior.b_mm_s2_per_us = 0.022;  // a 10 % wrong guess: the stabiliser absorbs it
  e.prior.c_mm_s2 = -0.40;
  e.stabiliser.setpoint_mm = 300.0;
  e.stabiliser.lift_time_s = 20.0;  // a climb from 100 mm: one long stretch of large commands
  e.excitation.start_s = 25.0;
  e.excitation.prbs = {20.0, 1.5, 9, 1};
  e.excitation.steps = {{0.0, 0.0}, {80.0, 8.0}, {160.0, -8.0}};
  return e;
}

/// Runs the excitation controller against the exact plant, measuring with noise; the vehicle
/// starts at rest 200 mm below the setpoint.
IdentificationData simulate_exact(const IdentificationExperimentParams& e, double noise_std_mm,
                                  std::uint64_t seed, double dt = 0.002, double jitter = 0.0) {
  ExactPlant plant;
  plant.z = e.stabiliser.setpoint_mm - 200.0;
  auto controller = make_excitation_controller(e);
  controller->reset();
  const WaypointReference ref(identification_waypoints(e, plant.z));
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> uni(-0.5, 0.5);
  IdentificationData data;
  for (double t = 0.0; t < e.duration_s;) {
    // jitter > 0: sample periods vary (as a rig's may); the fit must use the actual times.
    const double h = dt * (1.0 + jitter * uni(rng));
    const double z_meas = plant.z + noise_std_mm * g(rng);
    ControllerInput in{t, h, z_meas, 0.0, ref.at(t)};
    const double u = controller->update(in);
    data.samples.push_back({t, z_meas, u, true, plant.z});
    plant.advance(u, h);
    t += h;
  }
  return data;
}

TEST(IdentificationFit, RecoversExactDataToRoundingError) {
  const auto data = simulate_exact(experiment_in_the_air(), 0.0, 1);
  FitParams fp;
  const IdentificationResult r = fit_plant_model(data, fp);
  const TruePlantParams t;
  EXPECT_NEAR(r.b_mm_s2_per_us.value, t.b, 1e-9 * t.b);
  EXPECT_NEAR(r.c_mm_s2.value, t.c, 1e-8);
  EXPECT_NEAR(r.friction_accel_mm_s2.value, t.F, 1e-8);
  EXPECT_LT(r.residual_std_mm, 1e-7);
  // Both directions of motion are present, which is what separates c from F.
  std::size_t up = 0;
  for (const auto& s : r.stretches) up += s.direction > 0;
  EXPECT_GT(up, 0u);
  EXPECT_LT(up, r.stretches.size());
  // The fitted curve reproduces the data where it is defined.
  for (std::size_t k = 0; k < data.samples.size(); ++k) {
    if (r.stretch_of_sample[k] >= 0) {
      ASSERT_NEAR(r.fitted_z_mm[k], data.samples[k].z_mm, 1e-6);
    }
  }
}

TEST(IdentificationFit, UsesTheActualSampleTimesWhenTheyJitter) {
  const auto data = simulate_exact(experiment_in_the_air(), 0.0, 2, 0.005, 0.2);
  const IdentificationResult r = fit_plant_model(data, FitParams{});
  const TruePlantParams t;
  EXPECT_NEAR(r.b_mm_s2_per_us.value, t.b, 1e-9 * t.b);
  EXPECT_NEAR(r.c_mm_s2.value, t.c, 1e-8);
  EXPECT_NEAR(r.friction_accel_mm_s2.value, t.F, 1e-8);
}

TEST(IdentificationFit, ErrorBarsAreHonestOverNoiseSeeds) {
  // 20 noise realisations: every estimate within 4 standard errors of the truth, and the
  // z-scores spread like N(0, 1) (their std within the 99.9 % range of a chi distribution with
  // 19 degrees of freedom, roughly 0.55-1.5): the error bars are neither too small nor inflated.
  const TruePlantParams t;
  const double truth[3] = {t.b, t.c, t.F};
  std::vector<double> z[3];
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const auto data = simulate_exact(experiment_in_the_air(), 0.5, seed, 0.002);
    const IdentificationResult r = fit_plant_model(data, FitParams{});
    const Estimate e[3] = {r.b_mm_s2_per_us, r.c_mm_s2, r.friction_accel_mm_s2};
    EXPECT_NEAR(r.residual_std_mm, 0.5, 0.01);
    EXPECT_NEAR(r.noise_std_estimate_mm, 0.5, 0.03);
    for (int i = 0; i < 3; ++i) {
      ASSERT_GT(e[i].std_error, 0.0);
      const double zi = (e[i].value - truth[i]) / e[i].std_error;
      EXPECT_LT(std::fabs(zi), 4.0) << "parameter " << i << " seed " << seed;
      z[i].push_back(zi);
    }
    // Tight enough to be useful: b to better than 0.5 %.
    EXPECT_LT(r.b_mm_s2_per_us.std_error, 0.005 * t.b)
        << r.samples_used << " samples, " << r.stretches.size() << " stretches";
  }
  for (int i = 0; i < 3; ++i) {
    double m = 0.0, s = 0.0;
    for (double v : z[i]) m += v / 20.0;
    for (double v : z[i]) s += (v - m) * (v - m) / 19.0;
    EXPECT_GT(std::sqrt(s), 0.55) << "parameter " << i;
    EXPECT_LT(std::sqrt(s), 1.5) << "parameter " << i;
  }
}

TEST(IdentificationFit, FixedFrictionFitsBAndC) {
  const auto data = simulate_exact(experiment_in_the_air(), 0.0, 1);
  FitParams fp;
  fp.friction = FitParams::Friction::kFixed;
  fp.fixed_friction_accel_mm_s2 = TruePlantParams{}.F;
  const IdentificationResult r = fit_plant_model(data, fp);
  EXPECT_FALSE(r.friction_estimated);
  EXPECT_NEAR(r.b_mm_s2_per_us.value, 0.024674, 1e-11);
  EXPECT_NEAR(r.c_mm_s2.value, -0.442705, 1e-8);
  EXPECT_EQ(r.friction_accel_mm_s2.std_error, 0.0);
  ASSERT_EQ(r.covariance.rows(), 3u);
  EXPECT_EQ(r.covariance(2, 2), 0.0);
  EXPECT_GT(r.covariance(0, 0), 0.0);
}

std::string error_of(const IdentificationData& data, const FitParams& fp = {}) {
  try {
    fit_plant_model(data, fp);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(IdentificationFit, FailsCleanlyWithoutExcitation) {
  // A constant command above hover: the vehicle accelerates upward, one stretch, constant tau_u.
  ExactPlant plant;
  IdentificationData data;
  for (int k = 0; k < 20000; ++k) {
    const double t = 0.005 * k;
    data.samples.push_back({t, plant.z, 30.0, true, plant.z});
    plant.advance(30.0, 0.005);
  }
  const std::string msg = error_of(data);
  EXPECT_NE(msg.find("no excitation"), std::string::npos) << msg;
  EXPECT_NE(msg.find("tau_u is constant (30 us)"), std::string::npos) << msg;
  EXPECT_NE(msg.find("b and c of eq. (1) cannot be separated"), std::string::npos) << msg;
}

TEST(IdentificationFit, FailsCleanlyWhenMovingOneWayOnly) {
  // A varying command that always accelerates the vehicle upward: c and F are confounded.
  ExactPlant plant;
  plant.v = 1.0;
  IdentificationData data;
  for (int k = 0; k < 20000; ++k) {
    const double t = 0.005 * k;
    const double u = 25.0 + 5.0 * ((k / 200) % 2);
    data.samples.push_back({t, plant.z, u, true, plant.z});
    plant.advance(u, 0.005);
  }
  const std::string msg = error_of(data);
  EXPECT_NE(msg.find("moved up only"), std::string::npos) << msg;
  // With the friction known the same data do identify b and c.
  FitParams fixed;
  fixed.friction = FitParams::Friction::kFixed;
  fixed.fixed_friction_accel_mm_s2 = TruePlantParams{}.F;
  const auto r = fit_plant_model(data, fixed);
  EXPECT_NEAR(r.b_mm_s2_per_us.value, 0.024674, 1e-10);
}

TEST(IdentificationFit, FailsCleanlyWhenTheVehicleNeverMoves) {
  // On the ground below the hover command: every sample within the contact margin.
  IdentificationData data;
  for (int k = 0; k < 5000; ++k) data.samples.push_back({0.01 * k, 0.0, 5.0 * (k % 7), true, 0.0});
  const std::string msg = error_of(data);
  EXPECT_NE(msg.find("no usable data"), std::string::npos) << msg;
  // Invalid (stale) samples are never used either.
  const auto good = simulate_exact(experiment_in_the_air(), 0.0, 1);
  IdentificationData stale = good;
  for (auto& s : stale.samples) s.valid = false;
  EXPECT_NE(error_of(stale).find("no usable data"), std::string::npos);
  IdentificationData shuffled = good;
  std::swap(shuffled.samples[10], shuffled.samples[11]);
  EXPECT_NE(error_of(shuffled).find("increase strictly"), std::string::npos);
}

// ---- the duav plant through the experiment loop ----------------------------------------------

struct ExperimentRun {
  ExperimentConfig cfg;
  IdentificationData data;
};

/// The identification experiment on the duav plant through the experiment loop.
ExperimentRun run_plant_experiment(
    const std::string& disturbance_yaml, const std::string& plant_effects = "",
    const std::function<void(IdentificationExperimentParams&)>& design = nullptr,
    double sample_time_s = 0.002) {
  ExperimentRun out{parse_config(R"(
run: {sample_time_s: )" + std::to_string(sample_time_s) +
                                     R"(, duration_s: 300, seed: 7}
plant: {b_mm_s2_per_us: 0.0231, c_mm_s2: -0.47, friction_force_N: 0.0008, mass_kg: 2.39)" +
                                     plant_effects + R"(}
noise: {std_mm: 0.5}
integrator: {method: rk4, rk4_substeps: 4}
controller: {type: pid}
)" + disturbance_yaml,
                                 "test", {}),
                    {}};
  const ExperimentConfig& cfg = out.cfg;
  IdentificationExperimentParams e;  // the defaults of the experiment file
  e.duration_s = 300.0;
  e.prior = cfg.controller.pid.model;  // the prior is the (here correct) controller model
  e.prior.b_mm_s2_per_us = 0.0246;     // ... made wrong by 6 % for b
  e.stabiliser.setpoint_mm = 400.0;
  e.excitation.prbs = {20.0, 1.5, 9, 1};
  e.excitation.steps = {{0.0, 0.0}, {100.0, 8.0}, {180.0, -8.0}};
  if (design) design(e);

  auto plant = make_plant(cfg.plant, Disturbance(cfg.disturbance), cfg.integrator);
  SimulatedProcess process(std::move(plant), cfg.initial, cfg.run.sample_time_s, cfg.noise,
                           cfg.run.seed);
  auto controller = make_excitation_controller(e);
  const WaypointReference ref(identification_waypoints(e, cfg.initial.z_mm));
  ExperimentOptions opts;
  opts.duration_s = e.duration_s;
  opts.reference_prefilter_time_constant_s = 1.0;
  Experiment experiment(process, *controller, ref, CommandChain(cfg.actuator),
                        VelocityEstimator(cfg.estimator), opts);
  IdentificationRecorder recorder;
  experiment.add_sink(&recorder);
  const ExperimentResult run = experiment.run(RunInfo{});
  EXPECT_FALSE(run.aborted) << run.summary.outcome;
  out.data = recorder.data();
  return out;
}

void expect_within(const Estimate& e, double truth, double sigmas, const char* what) {
  EXPECT_LT(std::fabs(e.value - truth), sigmas * e.std_error)
      << what << ": " << e.value << " +- " << e.std_error << ", true " << truth;
}

TEST(IdentificationExperiment, RecoversTheSimulatedPlantWithinItsErrorBars) {
  const ExperimentRun run = run_plant_experiment("disturbance: []\n");
  const ExperimentConfig& cfg = run.cfg;
  ASSERT_EQ(run.data.samples.size(), 150000u);  // every tick, not decimated

  FitParams fp;
  fp.ground_z_mm = cfg.plant.ground_z_mm;
  fp.top_stop_z_mm = cfg.plant.top_stop_z_mm;
  const IdentificationResult r = fit_plant_model(run.data, fp);
  const double F = cfg.plant.friction_accel_mm_s2();
  expect_within(r.b_mm_s2_per_us, 0.0231, 4, "b");
  expect_within(r.c_mm_s2, -0.47, 4, "c");
  expect_within(r.friction_accel_mm_s2, F, 4, "F");
  EXPECT_LT(r.b_mm_s2_per_us.std_error, 0.005 * 0.0231);
  EXPECT_LT(r.friction_accel_mm_s2.std_error, 0.2 * F);
  EXPECT_NEAR(r.residual_std_mm, 0.5, 0.02);
  expect_within(r.friction_force_N(2.39), 0.0008, 4, "fbar_b");

  // The plant section written for configs loads and carries the estimates.
  const std::string yaml = identified_plant_yaml(r, 2.39, "test");
  const ExperimentConfig back = parse_config(yaml + "controller: {type: pid}\n", "identified", {});
  EXPECT_NEAR(back.plant.b_mm_s2_per_us, r.b_mm_s2_per_us.value, 1e-8 * 0.0231);
  EXPECT_NEAR(back.plant.c_mm_s2, r.c_mm_s2.value, 1e-8);
  EXPECT_NEAR(back.plant.friction_force_N, r.friction_force_N(2.39).value, 1e-12);
}

TEST(IdentificationExperiment, FitsAKnownPeriodicDisturbanceAlongside) {
  // Eq. (29)'s d_sys = 0.5 sin t, here with a phase: 0.5 sin(t + 0.6) = 0.5 cos 0.6 sin t +
  // 0.5 sin 0.6 cos t.
  const ExperimentRun run = run_plant_experiment(
      "disturbance: [{type: sine, amplitude_mm_s2: 0.5, frequency_rad_s: 1.0, phase_rad: 0.6}]\n");
  FitParams fp;
  fp.disturbance_frequencies_rad_s = {1.0};
  const IdentificationResult r = fit_plant_model(run.data, fp);
  const TruePlant t = true_plant_of(run.cfg, fp.disturbance_frequencies_rad_s);
  ASSERT_EQ(r.disturbance.size(), 1u);
  EXPECT_NEAR(t.disturbance[0].sine_mm_s2.value, 0.5 * std::cos(0.6), 1e-15);
  expect_within(r.b_mm_s2_per_us, 0.0231, 4, "b");
  expect_within(r.c_mm_s2, -0.47, 4, "c");
  expect_within(r.friction_accel_mm_s2, t.friction_accel_mm_s2, 4, "F");
  expect_within(r.disturbance[0].sine_mm_s2, 0.5 * std::cos(0.6), 4, "A_sin");
  expect_within(r.disturbance[0].cosine_mm_s2, 0.5 * std::sin(0.6), 4, "A_cos");
  EXPECT_LT(r.disturbance[0].sine_mm_s2.std_error, 0.02);
  EXPECT_EQ(r.covariance.rows(), 5u);
  EXPECT_EQ(r.parameter_names[3], "A_sin(1.000000 rad/s)");
  // Without the harmonic terms the same data fit worse, and b comes out biased: the
  // disturbance, 0.5 mm of position at 1 rad/s, is left in the residual and leaks into the
  // estimates.
  const IdentificationResult blind = fit_plant_model(run.data, FitParams{});
  EXPECT_GT(blind.residual_std_mm, 1.05 * r.residual_std_mm);
  EXPECT_GT(std::fabs(blind.b_mm_s2_per_us.value - 0.0231), 4 * blind.b_mm_s2_per_us.std_error)
      << blind.b_mm_s2_per_us.value << " +- " << blind.b_mm_s2_per_us.std_error;
  // The phase survives into the disturbance line of the plant file.
  EXPECT_NE(identified_plant_yaml(r, 2.39, "t").find("frequency_rad_s: 1, phase_rad: 0.6"),
            std::string::npos)
      << identified_plant_yaml(r, 2.39, "t");
}

TEST(IdentificationExperiment, RecoversThrustCurvatureAndDragWithinTheirErrorBars) {
  // A simulated rig with two effects eq. (1) lacks (docs/model.md, "Rig effects"): the thrust
  // map c + b tau_u + a_2 tau_u^2 and linear drag k_1 z'. The fit names them (fit.terms) and
  // must recover each within its error bars, call both significant, and write a plant file that
  // loads back with them.
  const double a2 = 5e-5, k1 = 0.05;
  const ExperimentRun run = run_plant_experiment(
      "disturbance: []\n",
      ", effects: {thrust_map: {model: quadratic, curvature_mm_s2_per_us2: 5.0e-5}, "
      "drag: {linear_per_s: 0.05}}");
  FitParams fp;
  fp.terms = {FitParams::Term::kThrustCurvature, FitParams::Term::kDragLinear};
  const IdentificationResult r = fit_plant_model(run.data, fp);
  ASSERT_EQ(r.terms.size(), 2u);
  expect_within(r.b_mm_s2_per_us, 0.0231, 4, "b");
  expect_within(r.c_mm_s2, -0.47, 4, "c");
  expect_within(r.friction_accel_mm_s2, run.cfg.plant.friction_accel_mm_s2(), 4, "F");
  expect_within({r.terms[0].value, r.terms[0].std_error}, a2, 4, "a_2");
  expect_within({r.terms[1].value, r.terms[1].std_error}, k1, 4, "k_1");
  EXPECT_TRUE(r.terms[0].significant()) << r.terms[0].value << " +- " << r.terms[0].std_error;
  EXPECT_TRUE(r.terms[1].significant()) << r.terms[1].value << " +- " << r.terms[1].std_error;
  EXPECT_EQ(r.covariance.rows(), 5u);
  const std::string yaml = identified_plant_yaml(r, 2.39, "test");
  const ExperimentConfig back = parse_config(yaml + "controller: {type: pid}\n", "identified", {});
  ASSERT_EQ(back.plant.effects.thrust.coefficients.size(), 3u) << yaml;
  EXPECT_NEAR(back.plant.effects.thrust.coefficients[2], r.terms[0].value, 1e-8 * a2);
  EXPECT_NEAR(back.plant.effects.drag_linear_per_s, r.terms[1].value, 1e-8 * k1);
  // The fit on eq. (1) alone (no terms) is biased by what it leaves out.
  const IdentificationResult plain = fit_plant_model(run.data, FitParams{});
  EXPECT_GT(plain.residual_std_mm, r.residual_std_mm);
}

std::string describe(const IdentificationResult& r) {
  std::ostringstream os;
  os << "b " << r.b_mm_s2_per_us.value << " +- " << r.b_mm_s2_per_us.std_error << ", c "
     << r.c_mm_s2.value << " +- " << r.c_mm_s2.std_error << ", F " << r.friction_accel_mm_s2.value
     << " +- " << r.friction_accel_mm_s2.std_error << ", residual " << r.residual_std_mm << ", GN "
     << r.gauss_newton_iterations << "\n";
  for (const TermEstimate& t : r.terms) {
    os << "  " << t.name << " " << t.value << " +- " << t.std_error << " (resolution "
       << t.resolution_mm_s2 << " mm/s^2)\n";
  }
  for (const RefusedTerm& t : r.refused) os << "  refused: " << t.reason << "\n";
  return os.str();
}

/// Doublets of +-offset_us, each half `half_s` long, alternately up-first and down-first, every
/// `period_s` (times relative to the excitation's start): fast excursions of the vehicle.
std::vector<InputStep> doublets(double offset_us, double half_s, double period_s, double until_s) {
  std::vector<InputStep> steps;
  for (double t = 0.0, sign = 1.0; t + 2.0 * half_s < until_s; t += period_s, sign = -sign) {
    steps.push_back({t + 1.0, sign * offset_us});
    steps.push_back({t + 1.0 + half_s, -sign * offset_us});
    steps.push_back({t + 1.0 + 2.0 * half_s, 0.0});
  }
  return steps;
}

const TermEstimate& term_named(const IdentificationResult& r, const std::string& name) {
  const TermEstimate* t = r.term(name);
  if (!t) throw std::runtime_error("no term " + name + "\n" + describe(r));
  return *t;
}

void fast_sweeps(IdentificationExperimentParams& e) {
  e.stabiliser.setpoint_mm = 500.0;
  e.excitation.steps = doublets(250.0, 5.0, 25.0, 260.0);
}

/// Within `sigmas` standard errors of the truth, with a standard error small enough (a quarter of
/// the true value) that an estimate of 0, a fit that missed the term, would fail.
void expect_recovered(const TermEstimate& t, double truth, double sigmas = 4.0) {
  EXPECT_LT(std::fabs(t.value - truth), sigmas * t.std_error)
      << t.name << ": " << t.value << " +- " << t.std_error << ", true " << truth;
  EXPECT_LT(t.std_error, 0.25 * std::fabs(truth)) << t.name;
  EXPECT_TRUE(t.significant()) << t.name;
}

ExperimentConfig loads_back(const IdentificationResult& r) {
  const std::string yaml = identified_plant_yaml(r, 2.39, "test");
  return parse_config(yaml + "controller: {type: pid}\n", "identified", {});
}

bool refused(const IdentificationResult& r, FitParams::Term term, const std::string& words) {
  for (const RefusedTerm& t : r.refused) {
    if (t.term == term && t.reason.find(words) != std::string::npos) return true;
  }
  return false;
}

TEST(IdentificationExperiment, RecoversQuadraticDragWhenFastAndRefusesItWhenSlow) {
  // Drag k_1 z' + k_2 z'|z'|. Under doublets of +-250 us the vehicle reaches about 30 mm/s and
  // both coefficients are recovered; hovering at 400 mm under the light PRBS (a few mm/s) the
  // data cannot fix k_2 (nor k_1) across the envelope, and both are refused with the reason.
  const std::string effects = ", effects: {drag: {linear_per_s: 0.05, quadratic_per_mm: 1.0e-3}}";
  FitParams fp;
  fp.terms = {FitParams::Term::kDragLinear, FitParams::Term::kDragQuadratic};
  const ExperimentRun fast = run_plant_experiment("disturbance: []\n", effects, fast_sweeps, 0.005);
  const IdentificationResult r = fit_plant_model(fast.data, fp);
  EXPECT_TRUE(r.refused.empty()) << describe(r);
  expect_recovered(term_named(r, "linear_per_s"), 0.05);
  expect_recovered(term_named(r, "quadratic_per_mm"), 1e-3);
  expect_within(r.b_mm_s2_per_us, 0.0231, 4, "b");
  expect_within(r.c_mm_s2, -0.47, 4, "c");
  const ExperimentConfig back = loads_back(r);
  EXPECT_NEAR(back.plant.effects.drag_quadratic_per_mm, term_named(r, "quadratic_per_mm").value,
              1e-9);
  EXPECT_NEAR(back.plant.effects.drag_linear_per_s, term_named(r, "linear_per_s").value, 1e-8);

  const ExperimentRun slow =
      run_plant_experiment("disturbance: []\n", effects + ", initial: {z_mm: 400}", nullptr, 0.005);
  const IdentificationResult q = fit_plant_model(slow.data, fp);
  EXPECT_TRUE(refused(q, FitParams::Term::kDragQuadratic,
                      "drag_quadratic cannot be identified from these data: quadratic_per_mm = "))
      << describe(q);
  EXPECT_EQ(q.term("quadratic_per_mm"), nullptr);
  EXPECT_NE(identified_plant_yaml(q, 2.39, "t").find("# REFUSED fit.terms: drag_quadratic"),
            std::string::npos);
}

void low_heights(IdentificationExperimentParams& e) {
  e.stabiliser.setpoint_mm = 600.0;
  e.stabiliser.more_setpoints_mm = {350.0, 200.0, 100.0};
  e.stabiliser.kp_us_per_mm = 2.0;
  e.stabiliser.kd_us_s_per_mm = 20.0;
  e.stabiliser.ki_us_per_mm_s = 0.2;
  e.excitation.start_s = 30.0;
}

void one_height(IdentificationExperimentParams& e) {
  low_heights(e);
  e.stabiliser.more_setpoints_mm.clear();
}

TEST(IdentificationExperiment, RecoversTheGroundEffectAtLowHeightsAndRefusesItHigh) {
  // G(z) = 1 / (1 - (R / 4 (z + h_0))^2) with R = 60 mm, h_0 = 400 mm: a thrust gain of 0.09 %
  // (8.8 mm/s^2) at 100 mm, 0.02 % at 600 mm. Stepping through 600, 350, 200 and 100 mm the fit
  // recovers R and h_0 by Gauss-Newton; holding 600 mm only (starting there, no lift-off), the
  // data see a nearly constant G - 1 that c absorbs, and the term is refused; so is it on a
  // plant without ground effect.
  const std::string effects =
      ", effects: {ground_effect: {rotor_radius_mm: 60, rotor_height_at_z0_mm: 400}}";
  FitParams fp;
  fp.terms = {FitParams::Term::kGroundEffect};
  const ExperimentRun low = run_plant_experiment("disturbance: []\n", effects, low_heights, 0.005);
  const IdentificationResult r = fit_plant_model(low.data, fp);
  EXPECT_TRUE(r.refused.empty()) << describe(r);
  EXPECT_GT(r.gauss_newton_iterations, 0);
  expect_recovered(term_named(r, "rotor_radius_mm"), 60.0);
  expect_recovered(term_named(r, "rotor_height_at_z0_mm"), 400.0);
  expect_within(r.b_mm_s2_per_us, 0.0231, 4, "b");
  expect_within(r.c_mm_s2, -0.47, 4, "c");
  const ExperimentConfig back = loads_back(r);
  EXPECT_TRUE(back.plant.effects.ground_effect);
  EXPECT_NEAR(back.plant.effects.rotor_radius_mm, term_named(r, "rotor_radius_mm").value, 1e-6);

  const ExperimentRun high = run_plant_experiment(
      "disturbance: []\n", effects + ", initial: {z_mm: 600}", one_height, 0.005);
  const IdentificationResult q = fit_plant_model(high.data, fp);
  EXPECT_TRUE(refused(q, FitParams::Term::kGroundEffect,
                      "ground_effect cannot be identified from these data: rotor_radius_mm = "))
      << describe(q);
  EXPECT_TRUE(q.terms.empty());
  const ExperimentRun none = run_plant_experiment("disturbance: []\n", "", low_heights, 0.005);
  EXPECT_TRUE(refused(fit_plant_model(none.data, fp), FitParams::Term::kGroundEffect,
                      "ground_effect cannot be identified"));
}

TEST(IdentificationExperiment, RecoversAMotorLagAndRefusesOneTooShortToSee) {
  // T_m p' = tau_u - p. With T_m = 50 ms the PRBS's 170 command flips delay the response enough
  // for output error on z to recover it; with T_m = 5 ms the same experiment cannot tell the lag
  // from none, and the term is refused (the decision is the data's: same name, same experiment).
  FitParams fp;
  fp.terms = {FitParams::Term::kMotorLag};
  const ExperimentRun run = run_plant_experiment(
      "disturbance: []\n", ", effects: {motor_lag: {time_constant_s: 0.05}}", nullptr, 0.005);
  const IdentificationResult r = fit_plant_model(run.data, fp);
  EXPECT_TRUE(r.refused.empty()) << describe(r);
  expect_recovered(term_named(r, "time_constant_s"), 0.05);
  expect_within(r.b_mm_s2_per_us, 0.0231, 4, "b");
  EXPECT_NEAR(loads_back(r).plant.effects.motor_lag_time_constant_s,
              term_named(r, "time_constant_s").value, 1e-9);

  const ExperimentRun tiny = run_plant_experiment(
      "disturbance: []\n", ", effects: {motor_lag: {time_constant_s: 0.005}}", nullptr, 0.005);
  const IdentificationResult q = fit_plant_model(tiny.data, fp);
  EXPECT_TRUE(refused(q, FitParams::Term::kMotorLag,
                      "motor_lag cannot be identified from these data: time_constant_s = "))
      << describe(q);
  EXPECT_TRUE(q.terms.empty());
}

// ---- the experiment file ---------------------------------------------------------------------

TEST(IdentificationSpec, ParsesAndRejectsBadKeys) {
  const IdentificationSpec s = parse_identification_spec(R"(
config: ../sim_pid.yaml
set: [noise.std_mm=0.5]
experiment:
  duration_s: 200
  prior: {b_mm_s2_per_us: 0.02, c_mm_s2: -0.4}
  excitation: {start_s: 30, prbs: {amplitude_us: 15, bit_time_s: 2}, steps: [[0, 1], [50, -2]]}
fit: {friction: fixed, friction_force_N: 0.001}
)",
                                                         "spec.yaml", "/base/dir");
  EXPECT_EQ(s.config_path, "/base/sim_pid.yaml");
  EXPECT_EQ(s.overrides, std::vector<std::string>{"noise.std_mm=0.5"});
  EXPECT_TRUE(s.prior_given);
  EXPECT_EQ(s.experiment.excitation.prbs.amplitude_us, 15.0);
  ASSERT_EQ(s.experiment.excitation.steps.size(), 2u);
  EXPECT_EQ(s.experiment.excitation.steps[1].offset_us, -2.0);
  EXPECT_EQ(s.fit.friction, FitParams::Friction::kFixed);
  ASSERT_TRUE(s.fixed_friction_force_N);

  auto key_of = [](const std::string& text) {
    try {
      parse_identification_spec(text, "spec.yaml", ".");
    } catch (const ConfigError& e) {
      return e.key();
    }
    return std::string("<none>");
  };
  EXPECT_EQ(key_of("experiment: {bogus: 1}\n"), "experiment.bogus");
  EXPECT_EQ(key_of("fit: {terms: [thrust_curvature, drag_lnear]}\n"), "fit.terms");
  EXPECT_EQ(
      parse_identification_spec("fit: {terms: [thrust_curvature, drag_linear]}\n", "spec.yaml", ".")
          .fit.terms.size(),
      2u);
  const IdentificationSpec all = parse_identification_spec(
      "experiment: {stabiliser: {setpoint_mm: 600, more_setpoints_mm: [300, 100], ki_us_per_mm_s: "
      "0.2}}\nfit: {terms: [drag_quadratic, ground_effect, motor_lag], term_resolution_mm_s2: 1}\n",
      "spec.yaml", ".");
  EXPECT_EQ(all.fit.terms, (std::vector<FitParams::Term>{FitParams::Term::kDragQuadratic,
                                                         FitParams::Term::kGroundEffect,
                                                         FitParams::Term::kMotorLag}));
  EXPECT_EQ(all.fit.term_resolution_mm_s2, 1.0);
  EXPECT_EQ(all.experiment.stabiliser.more_setpoints_mm, (std::vector<double>{300.0, 100.0}));
  EXPECT_EQ(all.experiment.stabiliser.ki_us_per_mm_s, 0.2);
  // 300 s less the 30-s lift shared by three setpoints: 90 s each, a 5-s ramp into the next.
  const auto w = identification_waypoints(all.experiment, 0.0);
  ASSERT_EQ(w.size(), 7u);
  EXPECT_DOUBLE_EQ(w[2].t_s, 115.0);
  EXPECT_DOUBLE_EQ(w[3].t_s, 120.0);
  EXPECT_EQ(w[3].z_mm, 300.0);
  EXPECT_EQ(w[6].z_mm, 100.0);
  EXPECT_EQ(key_of("experiment: {stabiliser: {more_setpoints_mm: [100], transition_s: 200}}\n"),
            "experiment.stabiliser.transition_s");
  EXPECT_EQ(key_of("experiment: {excitation: {steps: [[5, 1], [2, 1]]}}\n"),
            "experiment.excitation.steps");
  EXPECT_EQ(key_of("experiment: {prior: {b_mm_s2_per_us: 0.02}}\n"), "experiment.prior.c_mm_s2");
  EXPECT_EQ(key_of("fit: {friction_force_N: 0.1}\n"), "fit.friction_force_N");
  EXPECT_EQ(key_of("experiment: {excitation: {prbs: {order: 30}}}\n"),
            "experiment.excitation.prbs.order");
}

}  // namespace
}  // namespace duav
