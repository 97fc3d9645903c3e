// The plant of eq. (1)-(3) against closed-form answers: free flight under a held command, the
// lag's step response, Coulomb friction stopping and holding the vehicle, the ground and top stops,
// step disturbances inside a sample, and the integrators against each other and against the exact
// discretisation.

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "duav/error.hpp"
#include "duav/plant.hpp"
#include "duav/plant_exact.hpp"

namespace duav {
namespace {

constexpr double kB = 0.024674;   // eq. (1)
constexpr double kC = -0.442705;  // eq. (1)
constexpr double kTau0 = 1580.0;  // eq. (30)

// Free flight, no friction, no lag, stops out of the way: the plain double integrator of eq. (1).
PlantParams free_params(LagPlacement lag = LagPlacement::kNone) {
  PlantParams p;
  p.friction_force_N = 0.0;
  p.ground_z_mm = -1e6;
  p.top_stop_z_mm = 1e6;
  p.lag.placement = lag;
  return p;
}

PlantState state_at(double z_mm, double zdot_mm_s, double pwm_us = kTau0) {
  PlantState s;
  s.z_mm = z_mm;
  s.zdot_mm_s = zdot_mm_s;
  s.applied_pwm_us = pwm_us;
  s.sensed_z_mm = z_mm;
  s.mode = PlantMode::kFree;
  return s;
}

DisturbanceTerm sine(double amplitude, double omega, double phase = 0.0) {
  DisturbanceTerm d;
  d.kind = DisturbanceTerm::Kind::kSine;
  d.amplitude_mm_s2 = amplitude;
  d.frequency_rad_s = omega;
  d.phase_rad = phase;
  return d;
}

DisturbanceTerm constant(double amplitude) {
  DisturbanceTerm d;
  d.kind = DisturbanceTerm::Kind::kConstant;
  d.amplitude_mm_s2 = amplitude;
  return d;
}

DisturbanceTerm step(double amplitude, double start_s, double end_s = 1e300) {
  DisturbanceTerm d;
  d.kind = DisturbanceTerm::Kind::kStep;
  d.amplitude_mm_s2 = amplitude;
  d.start_s = start_s;
  d.end_s = end_s;
  return d;
}

IntegratorParams cvode() {
  return IntegratorParams{};
}
IntegratorParams arkode() {
  IntegratorParams i;
  i.method = IntegratorMethod::kArkode;
  return i;
}
IntegratorParams rk4(int substeps = 1) {
  IntegratorParams i;
  i.method = IntegratorMethod::kRk4;
  i.rk4_substeps = substeps;
  return i;
}

// Holds `pwm` over samples of dt_s from the plant's time to t_end_s, calling check() after each.
void hold(Plant& plant, double pwm, double t_end_s, double dt_s,
          const std::function<void(const PlantState&)>& check = nullptr) {
  const double t0 = plant.state().t_s;
  const auto n = static_cast<int>(std::llround((t_end_s - t0) / dt_s));
  for (int k = 1; k <= n; ++k) {
    plant.advance_to(k == n ? t_end_s : t0 + k * dt_s, pwm);
    if (check) check(plant.state());
  }
}

// ----------------------------------------------------------------------------------------------
// d_sys of eq. (3)

TEST(Disturbance, NoTermsIsZero) {
  EXPECT_EQ(Disturbance().at(12.3), 0.0);
}

TEST(Disturbance, SumsSineConstantAndStepTerms) {
  // eq. (29) plus a constant and a step active on [2, 5).
  const Disturbance d({sine(0.5, 1.0), constant(-0.2), step(0.3, 2.0, 5.0)});
  EXPECT_NEAR(d.at(0.0), -0.2, 1e-15);
  EXPECT_NEAR(d.at(1.0), 0.5 * std::sin(1.0) - 0.2, 1e-15);
  EXPECT_NEAR(d.at(2.0), 0.5 * std::sin(2.0) - 0.2 + 0.3, 1e-15);  // start is inclusive
  EXPECT_NEAR(d.at(4.999), 0.5 * std::sin(4.999) - 0.2 + 0.3, 1e-15);
  EXPECT_NEAR(d.at(5.0), 0.5 * std::sin(5.0) - 0.2, 1e-15);  // end is exclusive
}

TEST(Disturbance, SineUsesFrequencyAndPhase) {
  const Disturbance d({sine(2.0, 3.0, 0.25), sine(-1.0, 0.5)});
  const double t = 0.7;
  EXPECT_NEAR(d.at(t), 2.0 * std::sin(3.0 * t + 0.25) - std::sin(0.5 * t), 1e-15);
}

// ----------------------------------------------------------------------------------------------
// Free flight under a held command

std::string integrator_name(IntegratorMethod m) {
  switch (m) {
    case IntegratorMethod::kCvode:
      return "Cvode";
    case IntegratorMethod::kRk4:
      return "Rk4";
    case IntegratorMethod::kArkode:
      return "Arkode";
  }
  return "?";
}

class BothIntegrators : public ::testing::TestWithParam<IntegratorMethod> {
 protected:
  IntegratorParams integrator() const {
    IntegratorParams i = cvode();
    i.method = GetParam();
    return i;
  }
  std::unique_ptr<Plant> make(const PlantParams& p, const Disturbance& d = Disturbance()) const {
    return make_plant(p, d, integrator());
  }
};

INSTANTIATE_TEST_SUITE_P(Plant, BothIntegrators,
                         ::testing::Values(IntegratorMethod::kCvode, IntegratorMethod::kRk4,
                                           IntegratorMethod::kArkode),
                         [](const auto& info) { return integrator_name(info.param); });

TEST_P(BothIntegrators, ConstantInputGivesAParabola) {
  // Issue 2: z = (b tau + c) t^2 / 2 from rest at z = 0, here with tau_u = 120 us.
  auto plant = make(free_params());
  plant->reset(state_at(0.0, 0.0, kTau0 + 120.0));
  const double a = kB * 120.0 + kC;
  hold(*plant, kTau0 + 120.0, 20.0, 1e-3, [&](const PlantState& s) {
    const double expected = 0.5 * a * s.t_s * s.t_s;
    ASSERT_NEAR(s.z_mm, expected, 1e-6 * expected + 1e-12) << "t = " << s.t_s;
    ASSERT_NEAR(s.zdot_mm_s, a * s.t_s, 1e-6 * a * s.t_s + 1e-12);
  });
  EXPECT_EQ(plant->state().mode, PlantMode::kFree);
  EXPECT_DOUBLE_EQ(plant->state().t_s, 20.0);
}

TEST_P(BothIntegrators, SineDisturbanceIntegratesToItsClosedForm) {
  // z'' = a + A sin(w t): z = a t^2/2 + (A/w) t - (A/w^2) sin(w t) from rest. The sine is the part
  // CVODE integrates numerically: 1e-6 relative error, and near t = 0, where z is tiny, the
  // absolute floor that atol = 1e-8 per step allows (1e-7 mm).
  const double A = 0.5, w = 1.0;
  auto plant = make(free_params(), Disturbance({sine(A, w)}));
  plant->reset(state_at(0.0, 0.0, kTau0 + 40.0));
  const double a = kB * 40.0 + kC;
  hold(*plant, kTau0 + 40.0, 30.0, 1e-3, [&](const PlantState& s) {
    const double t = s.t_s;
    const double z = 0.5 * a * t * t + A / w * t - A / (w * w) * std::sin(w * t);
    const double v = a * t + A / w * (1.0 - std::cos(w * t));
    ASSERT_NEAR(s.z_mm, z, 1e-6 * std::abs(z) + 1e-7) << "t = " << t;
    ASSERT_NEAR(s.zdot_mm_s, v, 1e-6 * std::abs(v) + 1e-7) << "t = " << t;
  });
}

TEST_P(BothIntegrators, ActuatorLagGivesTheFirstOrderStepResponse) {
  // A 100-us command step through 1/(T s + 1): applied = 1580 + 100 (1 - exp(-t/T)), and the
  // altitude its double integral z = b 100 (t^2/2 - T t + T^2 (1 - exp(-t/T))) + c t^2/2.
  for (double T : {1.0, 0.4}) {
    PlantParams p = free_params(LagPlacement::kActuator);
    p.lag.time_constant_s = T;
    auto plant = make(p);
    plant->reset(state_at(0.0, 0.0, kTau0));
    hold(*plant, kTau0 + 100.0, 5.0, 1e-3, [&](const PlantState& s) {
      const double t = s.t_s;
      const double step_response = 1.0 - std::exp(-t / T);
      ASSERT_NEAR((s.applied_pwm_us - kTau0) / 100.0, step_response, 1e-10) << "t = " << t;
      const double z =
          kB * 100.0 * (0.5 * t * t - T * t + T * T * (1.0 - std::exp(-t / T))) + 0.5 * kC * t * t;
      ASSERT_NEAR(s.z_mm, z, 1e-6 * std::abs(z) + 1e-10) << "t = " << t;
      ASSERT_EQ(s.sensed_z_mm, s.z_mm);  // no sensor lag in this placement
    });
  }
}

TEST_P(BothIntegrators, ReferenceAndNonePlacementsLeaveThePlantWithoutLag) {
  // kReference puts the filter on z_d in the experiment loop (the documented alternative to the
  // default kNone); the plant then applies the command at once, exactly as with kNone.
  for (LagPlacement lag : {LagPlacement::kReference, LagPlacement::kNone}) {
    auto plant = make(free_params(lag));
    plant->reset(state_at(0.0, 0.0, kTau0));
    hold(*plant, kTau0 + 100.0, 2.0, 1e-3, [&](const PlantState& s) {
      ASSERT_EQ(s.applied_pwm_us, kTau0 + 100.0);
      ASSERT_EQ(s.sensed_z_mm, s.z_mm);
    });
    const double a = kB * 100.0 + kC;
    EXPECT_NEAR(plant->state().z_mm, 0.5 * a * 4.0, 1e-9);
  }
}

TEST_P(BothIntegrators, SensorLagFiltersTheAltitude) {
  // Moving vehicle, z = a t^2/2: the sensor output s' = (z - s)/T from s(0) = 0 is
  // s = a (t^2/2 - T t + T^2 (1 - exp(-t/T))). The thrust follows the command directly.
  PlantParams p = free_params(LagPlacement::kSensor);
  auto plant = make(p);
  plant->reset(state_at(0.0, 0.0, kTau0 + 80.0));
  const double a = kB * 80.0 + kC, T = 1.0;
  hold(*plant, kTau0 + 80.0, 6.0, 1e-3, [&](const PlantState& s) {
    const double t = s.t_s;
    ASSERT_NEAR(s.z_mm, 0.5 * a * t * t, 1e-6 * 0.5 * a * t * t + 1e-12);
    const double sensed = a * (0.5 * t * t - T * t + T * T * (1.0 - std::exp(-t / T)));
    ASSERT_NEAR(s.sensed_z_mm, sensed, 1e-6 * std::abs(sensed) + 1e-10) << "t = " << t;
    ASSERT_EQ(s.applied_pwm_us, kTau0 + 80.0);
  });
}

TEST_P(BothIntegrators, SensorLagStepResponseWhileResting) {
  // On the ground at 100 mm with a sensor that starts at 0: s = 100 (1 - exp(-t/T)).
  PlantParams p;
  p.lag.placement = LagPlacement::kSensor;
  p.ground_z_mm = 100.0;
  auto plant = make(p);
  PlantState s0 = state_at(100.0, 0.0, kTau0);
  s0.sensed_z_mm = 0.0;
  plant->reset(s0);
  EXPECT_EQ(plant->state().mode, PlantMode::kOnGround);
  hold(*plant, kTau0, 4.0, 1e-3, [&](const PlantState& s) {
    ASSERT_NEAR(s.sensed_z_mm / 100.0, 1.0 - std::exp(-s.t_s), 1e-10) << "t = " << s.t_s;
    ASSERT_EQ(s.z_mm, 100.0);
  });
}

TEST_P(BothIntegrators, StepDisturbanceInsideASampleIsExact) {
  // Hover command (b tau_u + c = 0) and a step of 2 mm/s^2 switching on at t = 1.0004 s, inside
  // a 1-ms sample: z = 2 (t - 1.0004)^2 / 2 afterwards, with no smearing over the sample.
  const double hover = kTau0 - kC / kB;
  auto plant = make(free_params(), Disturbance({step(2.0, 1.0004, 1.5)}));
  plant->reset(state_at(10.0, 0.0, hover));
  hold(*plant, hover, 2.0, 1e-3, [&](const PlantState& s) {
    const double t = s.t_s;
    const double on = std::min(std::max(t - 1.0004, 0.0), 0.4996);
    const double z = 10.0 + 0.5 * 2.0 * on * on + 2.0 * on * std::max(t - 1.5, 0.0);
    ASSERT_NEAR(s.z_mm, z, 1e-9) << "t = " << t;
  });
}

// ----------------------------------------------------------------------------------------------
// Coulomb friction, eq. (2)

TEST_P(BothIntegrators, FrictionStopsASlidingVehicleAtThePredictedTimeAndHoldsIt) {
  // Command 0.5 mm/s^2 below hover and kinetic friction fbar_b/m = 10 mm/s^2: a vehicle sliding
  // up at 20 mm/s decelerates at 10.5 mm/s^2 and stops at t* = 20/10.5 s, 20^2/(2 10.5) mm up.
  // Static friction then holds it: |b tau_u + c| = 0.5 < 10.
  PlantParams p = free_params();
  p.friction_force_N = 10.0 * p.mass_kg / 1000.0;
  ASSERT_NEAR(p.friction_accel_mm_s2(), 10.0, 1e-12);
  const double pwm = kTau0 + (-kC - 0.5) / kB;
  auto plant = make(p);
  plant->reset(state_at(500.0, 20.0, pwm));
  const double t_stop = 20.0 / 10.5;
  const double z_stop = 500.0 + 20.0 * 20.0 / (2.0 * 10.5);

  plant->advance_to(t_stop - 1e-6, pwm);
  EXPECT_EQ(plant->state().mode, PlantMode::kFree);
  EXPECT_NEAR(plant->state().zdot_mm_s, 10.5e-6, 1e-9);
  plant->advance_to(t_stop + 1e-6, pwm);
  EXPECT_EQ(plant->state().mode, PlantMode::kStuck);
  EXPECT_EQ(plant->state().zdot_mm_s, 0.0);
  EXPECT_NEAR(plant->state().z_mm, z_stop, 1e-9);
  EXPECT_GE(plant->stats().root_events, 1);

  hold(*plant, pwm, 30.0, 1e-2, [&](const PlantState& s) {
    ASSERT_EQ(s.mode, PlantMode::kStuck);
    ASSERT_NEAR(s.z_mm, z_stop, 1e-9);
    ASSERT_EQ(s.zdot_mm_s, 0.0);
  });
}

TEST_P(BothIntegrators, FrictionOpposesDownwardMotionToo) {
  // Sliding down at 15 mm/s with the hover command: friction alone stops it at t* = 15/10 s.
  PlantParams p = free_params();
  p.friction_force_N = 10.0 * p.mass_kg / 1000.0;
  const double hover = kTau0 - kC / kB;
  auto plant = make(p);
  plant->reset(state_at(500.0, -15.0, hover));
  plant->advance_to(1.5 - 1e-6, hover);
  EXPECT_EQ(plant->state().mode, PlantMode::kFree);
  EXPECT_NEAR(plant->state().zdot_mm_s, -10e-6, 1e-9);
  plant->advance_to(1.5 + 1e-6, hover);
  EXPECT_EQ(plant->state().mode, PlantMode::kStuck);
  EXPECT_NEAR(plant->state().z_mm, 500.0 - 15.0 * 15.0 / 20.0, 1e-9);
}

TEST_P(BothIntegrators, VehicleReversesWhenTheNetForceExceedsStaticFriction) {
  // Command 12 mm/s^2 below hover, friction 10: up at 20 mm/s, it stops at t1 = 20/22 s, then
  // slides down at (12 - 10) mm/s^2, friction now pointing up.
  PlantParams p = free_params();
  p.friction_force_N = 10.0 * p.mass_kg / 1000.0;
  const double pwm = kTau0 + (-kC - 12.0) / kB;
  auto plant = make(p);
  plant->reset(state_at(500.0, 20.0, pwm));
  const double t1 = 20.0 / 22.0, z1 = 500.0 + 20.0 * 20.0 / 44.0;
  plant->advance_to(t1 + 1.0, pwm);
  EXPECT_EQ(plant->state().mode, PlantMode::kFree);
  EXPECT_NEAR(plant->state().zdot_mm_s, -2.0 * 1.0, 1e-8);
  EXPECT_NEAR(plant->state().z_mm, z1 - 0.5 * 2.0 * 1.0, 1e-8);
}

TEST_P(BothIntegrators, StuckVehicleReleasesWhenTheLaggedThrustExceedsFriction) {
  // Stuck at rest (v = 0, hover thrust, friction 10). The command jumps by 20 mm/s^2 worth of
  // PWM behind the actuator lag: the net force b (p - p_hover) = 20 (1 - exp(-t)) exceeds
  // friction at t_r = ln 2, after which z'' = 20 (1 - exp(-t)) - 10.
  PlantParams p = free_params(LagPlacement::kActuator);
  p.friction_force_N = 10.0 * p.mass_kg / 1000.0;
  const double hover = kTau0 - kC / kB;
  auto plant = make(p);
  plant->reset(state_at(300.0, 0.0, hover));
  EXPECT_EQ(plant->state().mode, PlantMode::kStuck);
  const double pwm = hover + 20.0 / kB;
  const double t_r = std::log(2.0);
  hold(*plant, pwm, t_r - 1e-6, 1e-3);
  EXPECT_EQ(plant->state().mode, PlantMode::kStuck);
  EXPECT_EQ(plant->state().z_mm, 300.0);
  hold(*plant, pwm, 2.0, 1e-3);
  EXPECT_EQ(plant->state().mode, PlantMode::kFree);
  // z - 300 = int_{t_r}^{2} int_{t_r}^{s} (10 - 20 exp(-r)) dr ds.
  auto v = [&](double t) { return 10.0 * (t - t_r) + 20.0 * (std::exp(-t) - std::exp(-t_r)); };
  auto dz = [&](double t) {
    return 5.0 * (t - t_r) * (t - t_r) - 20.0 * (std::exp(-t) - std::exp(-t_r)) -
           20.0 * std::exp(-t_r) * (t - t_r);
  };
  EXPECT_NEAR(plant->state().zdot_mm_s, v(2.0), 1e-7);
  EXPECT_NEAR(plant->state().z_mm - 300.0, dz(2.0), 1e-7);
}

TEST_P(BothIntegrators, StaticFrictionThresholdAtRest) {
  // At rest, in the air or on the ground, the vehicle moves only if the net force of eq. (1)
  // exceeds fbar_b/m (= 10 mm/s^2 here); then it accelerates at the excess.
  PlantParams p;
  p.lag.placement = LagPlacement::kNone;
  p.friction_force_N = 10.0 * p.mass_kg / 1000.0;
  const double hover = kTau0 - kC / kB;
  struct Case {
    double z0, net;
    PlantMode mode;
  };
  for (const Case& c :
       {Case{500.0, 9.0, PlantMode::kStuck}, Case{500.0, -9.0, PlantMode::kStuck},
        Case{500.0, 11.0, PlantMode::kFree}, Case{500.0, -11.0, PlantMode::kFree},
        Case{0.0, 9.0, PlantMode::kOnGround}, Case{0.0, 11.0, PlantMode::kFree},
        Case{1000.0, -9.0, PlantMode::kAtTopStop}, Case{1000.0, -11.0, PlantMode::kFree}}) {
    const double pwm = hover + c.net / kB;
    auto plant = make(p);
    plant->reset(state_at(c.z0, 0.0, pwm));
    EXPECT_EQ(plant->state().mode, c.mode) << "z0 " << c.z0 << " net " << c.net;
    hold(*plant, pwm, 1.0, 1e-3);
    const double excess = c.net > 0 ? c.net - 10.0 : c.net + 10.0;
    const double dz = c.mode == PlantMode::kFree ? 0.5 * excess : 0.0;
    EXPECT_NEAR(plant->state().z_mm, c.z0 + dz, 1e-9) << "z0 " << c.z0 << " net " << c.net;
  }
}

TEST_P(BothIntegrators, StickSlipUnderASineDisturbanceHasNoEventChatter) {
  // Hover command, default friction F = 0.209 mm/s^2 and d_sys = -0.5 sin t: the vehicle sticks
  // while |d_sys| <= F and slides otherwise. A release leaves it exactly on the z' = 0 boundary
  // with zero net acceleration, where rounding noise used to re-fire the z' = 0 event at the same
  // instant thousands of times.
  PlantParams p = free_params();
  p.friction_force_N = PlantParams{}.friction_force_N;
  const double F = p.friction_accel_mm_s2();
  const double hover = kTau0 - kC / kB;
  auto plant = make(p, Disturbance({sine(0.5, 1.0, M_PI)}));
  plant->reset(state_at(500.0, 0.0, hover));
  EXPECT_EQ(plant->state().mode, PlantMode::kStuck);
  // First release (downward) where -0.5 sin t falls through -F: t_r = asin(F / 0.5).
  const double t_r = std::asin(F / 0.5);
  hold(*plant, hover, t_r - 1e-4, 1e-3);
  EXPECT_EQ(plant->state().mode, PlantMode::kStuck);
  EXPECT_EQ(plant->state().z_mm, 500.0);
  hold(*plant, hover, t_r + 0.1, 1e-3);
  EXPECT_EQ(plant->state().mode, PlantMode::kFree);
  EXPECT_LT(plant->state().zdot_mm_s, 0.0);
  // Its velocity F (t - t_r) + 0.5 (cos t - cos t_r) is 0 again at t_s, where d_sys = 0.40 > F:
  // it turns and slides up (a reversal, not a stop).
  double t_s = M_PI;
  for (int i = 0; i < 60; ++i) {
    t_s -= (F * (t_s - t_r) + 0.5 * (std::cos(t_s) - std::cos(t_r))) / (F - 0.5 * std::sin(t_s));
  }
  ASSERT_GT(t_s, t_r + 0.2);
  hold(*plant, hover, t_s - 1e-3, 1e-3);
  EXPECT_EQ(plant->state().mode, PlantMode::kFree);
  EXPECT_LT(plant->state().zdot_mm_s, 0.0);
  hold(*plant, hover, t_s + 1e-3, 1e-3);
  EXPECT_EQ(plant->state().mode, PlantMode::kFree);
  EXPECT_GT(plant->state().zdot_mm_s, 0.0);
  EXPECT_EQ(plant->stats().root_events, 2);
  // Five periods: a few events each (release, stop, possibly a reversal), never a burst.
  hold(*plant, hover, 10.0 * M_PI, 1e-3);
  EXPECT_LE(plant->stats().root_events, 30);
}

TEST(PlantFriction, DefaultFrictionIsTheDocumentedAssumption) {
  // docs/model.md: fbar_b = 0.0005 N on m = 2.39 kg is 0.2092 mm/s^2.
  const PlantParams p;
  EXPECT_NEAR(p.friction_accel_mm_s2(), 1000.0 * 0.0005 / 2.39, 1e-15);
  EXPECT_NEAR(p.friction_accel_mm_s2(), 0.2092, 1e-4);
  EXPECT_NEAR(p.hover_tau_u_us(), 17.94, 5e-3);
}

// ----------------------------------------------------------------------------------------------
// Ground and top stops

TEST_P(BothIntegrators, Eq30InitialStateRestsOnTheGround) {
  // tau_u = 0 gives z'' = c < 0 on the ground: the vehicle stays put (eq. 30).
  auto plant = make(PlantParams{}, Disturbance({sine(0.5, 1.0)}));
  plant->reset(PlantState{});
  EXPECT_EQ(plant->state().mode, PlantMode::kOnGround);
  hold(*plant, kTau0, 10.0, 1e-3, [](const PlantState& s) {
    ASSERT_EQ(s.z_mm, 0.0);
    ASSERT_EQ(s.zdot_mm_s, 0.0);
    ASSERT_EQ(s.mode, PlantMode::kOnGround);
  });
}

TEST_P(BothIntegrators, GroundContactIsInelasticAndHoldsUnderDownwardThrust) {
  // From 50 mm at rest with the minimum command: z'' = b (1000 - 1580) + c, contact at
  // t_c = sqrt(2 50 / |z''|), then z stays on the ground whatever the thrust pushes.
  PlantParams p;
  p.lag.placement = LagPlacement::kNone;
  auto plant = make(p, Disturbance({sine(0.5, 1.0)}));
  plant->reset(state_at(50.0, 0.0, 1000.0));
  // Moving down, kinetic friction pushes up: z'' = b (1000 - 1580) + c + fbar_b/m + 0.5 sin t.
  const double a = kB * (1000.0 - kTau0) + kC + p.friction_accel_mm_s2();
  // The disturbance shifts the contact a little; solve 50 + a t^2/2 + 0.5 (t - sin t) = 0.
  double t_c = std::sqrt(-100.0 / a);
  for (int i = 0; i < 50; ++i) {
    const double f = 50.0 + 0.5 * a * t_c * t_c + 0.5 * (t_c - std::sin(t_c));
    const double df = a * t_c + 0.5 * (1.0 - std::cos(t_c));
    t_c -= f / df;
  }
  hold(*plant, 1000.0, t_c - 1e-6, 1e-3, [](const PlantState& s) { ASSERT_GT(s.z_mm, 0.0); });
  EXPECT_EQ(plant->state().mode, PlantMode::kFree);
  EXPECT_LT(plant->state().z_mm, 1e-4);  // 1 us before contact at about 19 mm/s
  plant->advance_to(t_c + 1e-6, 1000.0);
  EXPECT_EQ(plant->state().mode, PlantMode::kOnGround);
  hold(*plant, 1000.0, 20.0, 1e-3, [](const PlantState& s) {
    ASSERT_EQ(s.z_mm, 0.0);
    ASSERT_EQ(s.zdot_mm_s, 0.0);
    ASSERT_EQ(s.mode, PlantMode::kOnGround);
  });
  EXPECT_GE(plant->stats().root_events, 1);
}

TEST_P(BothIntegrators, LiftOffHappensWhenTheLaggedThrustBeatsWeightAndFriction) {
  // Eq. (30) start on the ground, command 1700 us through 1/(s+1): the net upward acceleration
  // b (p(t) - 1580) + c exceeds fbar_b/m when p(t) = 1580 + 120 (1 - exp(-t)) reaches
  // 1580 + (F - c)/b, i.e. at t_l = -ln(1 - (F - c)/(120 b)).
  PlantParams p;
  p.lag.placement = LagPlacement::kActuator;
  const double F = p.friction_accel_mm_s2();
  auto plant = make(p);
  plant->reset(PlantState{});
  const double t_l = -std::log(1.0 - (F - kC) / (120.0 * kB));
  hold(*plant, 1700.0, t_l - 1e-6, 1e-3);
  EXPECT_EQ(plant->state().mode, PlantMode::kOnGround);
  EXPECT_EQ(plant->state().z_mm, 0.0);
  plant->advance_to(t_l + 1e-3, 1700.0);
  EXPECT_EQ(plant->state().mode, PlantMode::kFree);
  EXPECT_GT(plant->state().z_mm, 0.0);
  EXPECT_GT(plant->state().zdot_mm_s, 0.0);
}

TEST_P(BothIntegrators, TopStopHoldsUnderUpwardThrustAndReleasesDownward) {
  PlantParams p;
  p.lag.placement = LagPlacement::kNone;
  p.friction_force_N = 0.0;
  auto plant = make(p);
  plant->reset(state_at(950.0, 0.0, 2000.0));
  const double a = kB * (2000.0 - kTau0) + kC;
  const double t_c = std::sqrt(2.0 * 50.0 / a);
  hold(*plant, 2000.0, t_c - 1e-6, 1e-3, [&](const PlantState& s) { ASSERT_LT(s.z_mm, 1000.0); });
  EXPECT_EQ(plant->state().mode, PlantMode::kFree);
  plant->advance_to(t_c + 1e-6, 2000.0);
  EXPECT_EQ(plant->state().mode, PlantMode::kAtTopStop);
  hold(*plant, 2000.0, 10.0, 1e-3, [&](const PlantState& s) {
    ASSERT_EQ(s.z_mm, p.top_stop_z_mm);
    ASSERT_EQ(s.zdot_mm_s, 0.0);
  });
  // Below hover (tau_u = 10 < 17.94) the vehicle leaves the stop at once (no lag):
  // z = 1000 + (b 10 + c) t^2/2.
  const double a_down = kB * 10.0 + kC;
  ASSERT_LT(a_down, 0.0);
  hold(*plant, kTau0 + 10.0, 11.0, 1e-3);
  EXPECT_EQ(plant->state().mode, PlantMode::kFree);
  EXPECT_NEAR(plant->state().z_mm, 1000.0 + 0.5 * a_down, 1e-9);
}

// ----------------------------------------------------------------------------------------------
// The integrators against each other and against the exact discretisation

// A PD law with an integrator, inline so that these tests depend on the plant only.
struct InlinePid {
  double integral = 0.0, last_z = 0.0;
  double operator()(double t, double z, double dt) {
    const double ref = t < 10.0 ? 20.0 * t : 200.0;
    const double ref_rate = t < 10.0 ? 20.0 : 0.0;
    const double zdot = t == 0.0 ? 0.0 : (z - last_z) / dt;
    last_z = z;
    const double e = z - ref;
    integral += e * dt;
    const double pwm = kTau0 - (2.809 * e + 0.118 * integral + 4.858 * (zdot - ref_rate));
    return std::min(2000.0, std::max(1000.0, pwm));
  }
};

std::vector<double> fly(Plant& plant, const PlantState& initial, double duration_s, double dt_s) {
  plant.reset(initial);
  InlinePid pid;
  std::vector<double> z;
  const auto n = static_cast<int>(std::llround(duration_s / dt_s));
  for (int k = 0; k < n; ++k) {
    const double t = k * dt_s;
    const double pwm = pid(t, plant.state().sensed_z_mm, dt_s);
    plant.advance_to((k + 1) * dt_s, pwm);
    z.push_back(plant.state().z_mm);
  }
  return z;
}

double max_abs_diff(const std::vector<double>& a, const std::vector<double>& b) {
  double m = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

class ExactReference : public ::testing::TestWithParam<LagPlacement> {};

INSTANTIATE_TEST_SUITE_P(Plant, ExactReference,
                         ::testing::Values(LagPlacement::kActuator, LagPlacement::kSensor,
                                           LagPlacement::kNone),
                         [](const auto& info) {
                           switch (info.param) {
                             case LagPlacement::kActuator:
                               return std::string("Actuator");
                             case LagPlacement::kSensor:
                               return std::string("Sensor");
                             default:
                               return std::string("None");
                           }
                         });

TEST_P(ExactReference, CvodeAndRk4MatchTheExactDiscretisationInClosedLoop) {
  // No friction and no reachable stops: the ZOH loop is linear between samples and the matrix
  // exponential is exact. d_sys has every kind of term, the step switching inside a sample.
  const PlantParams p = free_params(GetParam());
  const Disturbance d(
      {sine(0.5, 1.0), sine(0.2, 3.0, 0.4), constant(0.1), step(-0.3, 12.3456, 20.0)});
  const PlantState s0 = state_at(0.0, 0.0, kTau0);
  auto exact = make_exact_linear_plant(p, d);
  auto cv = make_plant(p, d, cvode());
  auto rk = make_plant(p, d, rk4());
  auto ark = make_plant(p, d, arkode());
  const auto z_exact = fly(*exact, s0, 30.0, 1e-3);
  const auto z_cv = fly(*cv, s0, 30.0, 1e-3);
  const auto z_rk = fly(*rk, s0, 30.0, 1e-3);
  const auto z_ark = fly(*ark, s0, 30.0, 1e-3);
  EXPECT_LT(max_abs_diff(z_ark, z_exact), 5e-6);
  EXPECT_EQ(ark->stats().root_events, 0);
  // CVODE at rtol = atol = 1e-8 keeps the altitude within 1e-6 mm over these 30 s (measured:
  // 2e-7 to 7e-7 mm); RK4 at 1 ms to near rounding (h^4 terms; measured 7e-11 to 2e-10 mm).
  EXPECT_LT(max_abs_diff(z_cv, z_exact), 5e-6);
  EXPECT_LT(max_abs_diff(z_rk, z_exact), 2e-9);
  EXPECT_EQ(cv->stats().root_events, 0);
}

TEST(PlantCrossCheck, Rk4AgreesWithCvodeWithFrictionAndStops) {
  // The default plant (friction 0.0005 N, ground at 0 mm, eq. 30 start on the ground): lift-off,
  // stick-slip and the ground are events in both integrators, located independently.
  const PlantParams p;
  const Disturbance d({sine(0.5, 1.0)});
  auto cv = make_plant(p, d, cvode());
  auto rk = make_plant(p, d, rk4(4));
  const auto z_cv = fly(*cv, PlantState{}, 40.0, 1e-3);
  const auto z_rk = fly(*rk, PlantState{}, 40.0, 1e-3);
  EXPECT_LT(max_abs_diff(z_cv, z_rk), 1e-6);  // measured 9e-8 mm
  auto ark = make_plant(p, d, arkode());
  EXPECT_LT(max_abs_diff(fly(*ark, PlantState{}, 40.0, 1e-3), z_rk), 1e-6);
  EXPECT_EQ(ark->stats().root_events, rk->stats().root_events);
  EXPECT_GE(cv->stats().root_events, 1);  // at least the lift-off
  EXPECT_EQ(cv->stats().root_events, rk->stats().root_events);
  EXPECT_GT(z_cv.back(), 150.0);  // it flew
}

// z_d of eq. (31), written out.
double eq31(double t) {
  if (t < 30) return 10 * t;
  if (t < 60) return 300;
  if (t < 90) return 10 * t - 300;
  if (t < 130) return 600;
  if (t < 160) return -20.0 / 3 * t + 4400.0 / 3;
  if (t < 190) return 400;
  if (t < 220) return -20.0 / 3 * t + 5000.0 / 3;
  if (t < 250) return 200;
  return -20.0 / 3 * t + 5600.0 / 3;
}

TEST(PlantCrossCheck, PaperLoopWithFrictionHasOnlyPhysicalEvents) {
  // The 280-s eq. (31) loop under Table 3's PID with the default friction and d_sys of eq. (29):
  // the case in which restarts on the z' = 0 boundary once chattered (95 000 events at one
  // instant, t = 241.5 s). Both integrators must see the same few physical events.
  const PlantParams p = [] {
    PlantParams q;
    q.lag.placement = LagPlacement::kNone;
    return q;
  }();
  const Disturbance d({sine(0.5, 1.0)});
  std::vector<std::unique_ptr<Plant>> plants;
  plants.push_back(make_plant(p, d, cvode()));
  plants.push_back(make_plant(p, d, rk4()));
  plants.push_back(make_plant(p, d, arkode()));
  std::vector<std::vector<double>> z(plants.size());
  const double dt = 1e-3;
  for (std::size_t i = 0; i < plants.size(); ++i) {
    Plant& plant = *plants[i];
    plant.reset(PlantState{});
    double integral = 0.0, last_z = 0.0;
    for (int k = 0; k < 280000; ++k) {
      const double t = k * dt, zm = plant.state().z_mm;
      const double e = zm - eq31(t);
      const double zdot = k == 0 ? 0.0 : (zm - last_z) / dt;
      last_z = zm;
      integral += e * dt;
      const double ref_rate = (eq31(t + 1e-9) - eq31(t)) / 1e-9;
      const double pwm = kTau0 - (2.809 * e + 0.118 * integral + 4.858 * (zdot - ref_rate));
      plant.advance_to((k + 1) * dt, std::min(2000.0, std::max(1000.0, pwm)));
      z[i].push_back(plant.state().z_mm);
    }
  }
  const IntegratorStats cv = plants[0]->stats(), rk = plants[1]->stats();
  EXPECT_EQ(plants[2]->stats().root_events, rk.root_events);
  EXPECT_LT(max_abs_diff(z[2], z[1]), 1e-5);
  EXPECT_LT(cv.root_events, 100);
  EXPECT_EQ(cv.root_events, rk.root_events);
  // Restarts: one per sample whose command differs from the last one (the ZOH jump), plus one per
  // event; never more.
  EXPECT_LE(cv.reinits, 280000 + 1 + cv.root_events);
  EXPECT_LT(max_abs_diff(z[0], z[1]), 1e-5);
}

TEST(PlantStats, CvodeRestartsOnlyWhereTheRightHandSideJumps) {
  // A held command is no discontinuity: one start, then CVODE keeps its history across samples
  // (and takes fewer steps than there are samples only because the stop time cuts each step at
  // the sample). A command that changes every sample restarts CVODE at every sample.
  const PlantParams p = free_params(LagPlacement::kActuator);
  auto cv = make_plant(p, Disturbance({sine(0.5, 1.0)}), cvode());
  cv->reset(state_at(0.0, 0.0));
  hold(*cv, 1600.0, 2.0, 1e-3);
  EXPECT_EQ(cv->stats().reinits, 1);
  EXPECT_EQ(cv->stats().root_events, 0);
  cv->reset(state_at(0.0, 0.0));
  for (int k = 1; k <= 2000; ++k) cv->advance_to(k * 1e-3, 1600.0 + (k % 2));
  EXPECT_EQ(cv->stats().reinits, 2000);
}

TEST(PlantStats, Rk4CountsFourRhsEvaluationsPerSubstep) {
  auto rk = make_plant(free_params(), Disturbance(), rk4(3));
  rk->reset(state_at(0.0, 0.0));
  hold(*rk, 1600.0, 1.0, 1e-2);
  EXPECT_EQ(rk->stats().steps, 300);
  EXPECT_EQ(rk->stats().rhs_evals, 1200);
}

// ----------------------------------------------------------------------------------------------
// The exact reference itself, and errors

TEST(ExactLinearPlant, ReproducesTheParabolaToRounding) {
  auto exact = make_exact_linear_plant(free_params(), Disturbance());
  exact->reset(state_at(0.0, 0.0, kTau0 + 120.0));
  const double a = kB * 120.0 + kC;
  hold(*exact, kTau0 + 120.0, 10.0, 1e-3, [&](const PlantState& s) {
    const double z = 0.5 * a * s.t_s * s.t_s;
    ASSERT_NEAR(s.z_mm, z, 1e-12 * z + 1e-13);
  });
}

TEST(ExactLinearPlant, RefusesFrictionAndTheStops) {
  EXPECT_THROW(make_exact_linear_plant(PlantParams{}, Disturbance()), InvalidArgument);
  PlantParams p;
  p.friction_force_N = 0.0;
  auto exact = make_exact_linear_plant(p, Disturbance());
  exact->reset(PlantState{});  // on the ground with z'' = c < 0: the linear model sinks
  EXPECT_THROW(exact->advance_to(1e-3, kTau0), Error);
}

TEST(PlantErrors, BadTolerancesRaiseSolverErrorWithTheCvodeFlag) {
  IntegratorParams i;
  i.rtol = -1.0;
  try {
    make_plant(PlantParams{}, Disturbance(), i);
    FAIL() << "expected SolverError";
  } catch (const SolverError& e) {
    EXPECT_EQ(e.flag(), -22);  // CV_ILL_INPUT
    EXPECT_NE(std::string(e.what()).find("CVodeSStolerances"), std::string::npos) << e.what();
  }
}

TEST(PlantErrors, Rk4NeedsAtLeastOneSubstep) {
  EXPECT_THROW(make_plant(PlantParams{}, Disturbance(), rk4(0)), InvalidArgument);
}

TEST_P(BothIntegrators, RejectsTimeGoingBackwardsAndNonFiniteCommands) {
  auto plant = make(PlantParams{});
  plant->reset(PlantState{});
  plant->advance_to(1.0, kTau0);
  EXPECT_THROW(plant->advance_to(0.5, kTau0), InvalidArgument);
  EXPECT_THROW(plant->advance_to(2.0, std::numeric_limits<double>::quiet_NaN()), InvalidArgument);
  EXPECT_DOUBLE_EQ(plant->state().t_s, 1.0);
}

TEST_P(BothIntegrators, RejectsAnInitialStateOutsideTheStops) {
  auto plant = make(PlantParams{});
  EXPECT_THROW(plant->reset(state_at(-1.0, 0.0)), Error);
  EXPECT_THROW(plant->reset(state_at(1000.5, 0.0)), Error);
}

TEST_P(BothIntegrators, ResetStartsAFreshRun) {
  auto plant = make(PlantParams{}, Disturbance({sine(0.5, 1.0)}));
  plant->reset(PlantState{});
  hold(*plant, 1700.0, 5.0, 1e-3);
  const PlantState first = plant->state();
  EXPECT_GT(first.z_mm, 0.0);
  plant->reset(PlantState{});
  EXPECT_EQ(plant->stats().steps, 0);
  EXPECT_EQ(plant->state().z_mm, 0.0);
  hold(*plant, 1700.0, 5.0, 1e-3);
  EXPECT_EQ(plant->state().z_mm, first.z_mm);  // same run, bit for bit
}

}  // namespace
}  // namespace duav
