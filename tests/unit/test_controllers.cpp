// Each controller's command at hand-computed states. The arithmetic is written out in the
// comments; the expected values are typed from it, never taken from the code.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "duav/controller.hpp"
#include "duav/error.hpp"

namespace duav {
namespace {

constexpr double kB = 0.024674;  // mm/s^2 per us, eq. (1)

// A common state: the vehicle is 5 mm below the reference and 2 mm/s slower than it.
//   z = 95, z' = 8, z_d = 100, z_d' = 10  =>  e = -5 mm, e' = -2 mm/s.
ControllerInput below_and_slower(double zddot_ref, double dt) {
  ControllerInput in;
  in.t_s = 1.0;
  in.dt_s = dt;
  in.z_mm = 95.0;
  in.zdot_mm_s = 8.0;
  in.ref.z_mm = 100.0;
  in.ref.zdot_mm_s = 10.0;
  in.ref.zddot_mm_s2 = zddot_ref;
  return in;
}

TEST(ZieglerNichols, Table1GivesTable3) {
  // K_p = 0.3053 * 13.8 / 1.5 = 2.80876, K_I = 0.0787 * 1.5 = 0.11805, K_D = 3.2384 * 1.5 = 4.8576
  const PidGains g = ziegler_nichols_table1(1.5, 13.8);
  EXPECT_NEAR(g.kp, 2.80876, 1e-12);
  EXPECT_NEAR(g.ki, 0.11805, 1e-12);
  EXPECT_NEAR(g.kd, 4.8576, 1e-12);
  // Table 3 prints them to three decimals.
  EXPECT_EQ(std::round(g.kp * 1000) / 1000, 2.809);
  EXPECT_EQ(std::round(g.ki * 1000) / 1000, 0.118);
  EXPECT_EQ(std::round(g.kd * 1000) / 1000, 4.858);
  EXPECT_THROW(ziegler_nichols_table1(0.0, 13.8), InvalidArgument);
  EXPECT_THROW(ziegler_nichols_table1(1.5, -1.0), InvalidArgument);
}

TEST(Pid, CommandAtAHandComputedState) {
  PidParams p;  // Table 3: 2.809, 0.118, 4.858
  p.anti_windup = AntiWindup::kNone;
  auto pid = make_pid(p);
  EXPECT_STREQ(pid->name(), "pid");
  // First sample, dt = 0.01: integral = -5 * 0.01 = -0.05.
  // tau = -(2.809 * -5 + 0.118 * -0.05 + 4.858 * -2) = 14.045 + 0.0059 + 9.716 = 23.7669 us.
  EXPECT_NEAR(pid->update(below_and_slower(0.0, 0.01)), 23.7669, 1e-12);
  EXPECT_NEAR(pid->telemetry().integral, -0.05, 1e-15);
  EXPECT_EQ(pid->telemetry().kp, 2.809);
  // Second identical sample: integral = -0.1, the I term doubles to 0.0118: 23.7728 us.
  EXPECT_NEAR(pid->update(below_and_slower(0.0, 0.01)), 23.7728, 1e-12);
  // z_d'' is not used by the PID.
  pid->reset();
  EXPECT_NEAR(pid->update(below_and_slower(5.0, 0.01)), 23.7669, 1e-12);
}

TEST(Pid, HoverFeedforwardAddsMinusCOverB) {
  PidParams p;
  p.anti_windup = AntiWindup::kNone;
  p.hover_feedforward = true;
  auto pid = make_pid(p);
  // -c/b = 0.442705 / 0.024674 = 17.942165842587... us on top of 23.7669.
  EXPECT_NEAR(pid->update(below_and_slower(0.0, 0.01)), 23.7669 + 0.442705 / 0.024674, 1e-12);
}

TEST(Pid, DerivativeFilterIsExactFirstOrderDiscretisation) {
  PidParams p;
  p.kp_us_per_mm = 0.0;
  p.ki_us_per_mm_s = 0.0;
  p.kd_us_s_per_mm = 2.0;
  p.derivative_filter_time_constant_s = 0.1;
  p.anti_windup = AntiWindup::kNone;
  auto pid = make_pid(p);
  ControllerInput in;
  in.dt_s = 0.01;
  in.zdot_mm_s = 1.0;  // e' = 1: the filter starts at the first raw value, tau = -2
  EXPECT_NEAR(pid->update(in), -2.0, 1e-15);
  // e' steps to 3: filtered = 1 + (1 - exp(-0.01/0.1)) (3 - 1) = 1 + 0.0951625819640404 * 2
  in.zdot_mm_s = 3.0;
  const double alpha = 1.0 - std::exp(-0.1);
  EXPECT_NEAR(pid->update(in), -2.0 * (1.0 + alpha * 2.0), 1e-12);
  // After many samples the filtered rate has converged to 3: the step response 1 - exp(-t/T).
  double tau = 0.0;
  for (int k = 0; k < 99; ++k) tau = pid->update(in);  // 100 samples = 1 s = 10 T since the step
  EXPECT_NEAR(tau, -2.0 * (3.0 - 2.0 * std::exp(-10.0)), 1e-10);
}

TEST(Pid, ConditionalAntiWindupFreezesOnlyIntoTheLimit) {
  PidParams p;  // kConditional by default
  auto pid = make_pid(p);
  ControllerInput in = below_and_slower(0.0, 0.01);  // e = -5: the integral pushes tau up
  pid->update(in);
  EXPECT_NEAR(pid->telemetry().integral, -0.05, 1e-15);
  pid->on_applied(10.0);  // the chain clipped the request (23.77) to 10: saturated high
  pid->update(in);
  EXPECT_NEAR(pid->telemetry().integral, -0.05, 1e-15);  // frozen: -K_I e dt > 0 pushes further
  pid->on_applied(10.0);
  // An error of the other sign unwinds even while saturated high.
  in.z_mm = 103.0;  // e = +3
  pid->update(in);
  EXPECT_NEAR(pid->telemetry().integral, -0.05 + 0.03, 1e-15);
  // Once the request is applied in full, integration resumes in either direction.
  const double requested = pid->update(below_and_slower(0.0, 0.01));
  EXPECT_NEAR(pid->telemetry().integral, -0.02, 1e-15);  // still frozen: last was saturated high
  pid->on_applied(requested);
  pid->update(below_and_slower(0.0, 0.01));
  EXPECT_NEAR(pid->telemetry().integral, -0.07, 1e-15);
}

TEST(Pid, BackCalculationBleedsTheIntegrator) {
  PidParams p;
  p.anti_windup = AntiWindup::kBackCalculation;
  p.back_calculation_time_s = 2.0;
  auto pid = make_pid(p);
  const double requested = pid->update(below_and_slower(0.0, 0.01));  // 23.7669, I = -0.05
  pid->on_applied(requested - 5.0);                                   // 5 us clipped
  // dI = (requested - applied) dt / (K_I T_t) = 5 * 0.01 / (0.118 * 2) = 0.21186440677966...
  EXPECT_NEAR(pid->telemetry().integral, -0.05 + 0.05 / 0.236, 1e-14);
  // Unclipped: no correction.
  pid->reset();
  pid->on_applied(pid->update(below_and_slower(0.0, 0.01)));
  EXPECT_NEAR(pid->telemetry().integral, -0.05, 1e-15);
}

TEST(Pid, RejectsNegativeGains) {
  PidParams p;
  p.kp_us_per_mm = -1.0;
  EXPECT_THROW(make_pid(p), InvalidArgument);
  p = PidParams{};
  p.derivative_filter_time_constant_s = -0.1;
  EXPECT_THROW(make_pid(p), InvalidArgument);
  p = PidParams{};
  p.anti_windup = AntiWindup::kBackCalculation;
  p.back_calculation_time_s = 0.0;
  EXPECT_THROW(make_pid(p), InvalidArgument);
}

// SMC, eq. (4)-(10), Table 3: k1 = 0.126, delta1 = 0.705.
// State below_and_slower with z_d'' = 0.5 and a nominal friction of 0.2 mm/s^2:
//   sigma1 = e' + k1 e = -2 + 0.126 * -5 = -2.63  => sign = -1
//   f_b(z' = 8 > 0) = -0.2
SmcParams smc_params_with_friction() {
  SmcParams p;
  p.model.friction_accel_mm_s2 = 0.2;
  return p;
}

TEST(Smc, WholeLawAtAHandComputedState) {
  auto smc = make_smc(smc_params_with_friction());
  EXPECT_STREQ(smc->name(), "smc");
  // tau = (z_d'' - c - f_b - delta1 sign - k1 e') / b
  //     = (0.5 + 0.442705 + 0.2 + 0.705 + 0.126 * 2) / 0.024674 = 2.099705 / 0.024674
  //     = 85.0978763...
  EXPECT_NEAR(smc->update(below_and_slower(0.5, 0.01)), 2.099705 / 0.024674, 1e-10);
  EXPECT_NEAR(smc->telemetry().sigma, -2.63, 1e-12);
  EXPECT_EQ(smc->telemetry().k, 0.126);
  EXPECT_EQ(smc->telemetry().delta, 0.705);
}

TEST(Smc, ReferenceOnlyScopeIsTheLiteralTypesetting) {
  SmcParams p = smc_params_with_friction();
  p.inverse_b_scope = InverseGainScope::kReferenceOnly;
  auto smc = make_smc(p);
  // tau = z_d'' / b - c - f_b - delta1 sign - k1 e' = 0.5 / 0.024674 + 0.442705 + 0.2 + 0.705 +
  //       0.252 = 20.2642457... + 1.599705
  EXPECT_NEAR(smc->update(below_and_slower(0.5, 0.01)), 0.5 / 0.024674 + 1.599705, 1e-10);
}

TEST(Smc, FrictionCompensationCanBeSwitchedOff) {
  SmcParams p = smc_params_with_friction();
  p.compensate_friction = false;
  auto smc = make_smc(p);
  // Without the + 0.2 of -f_b: (2.099705 - 0.2) / b.
  EXPECT_NEAR(smc->update(below_and_slower(0.5, 0.01)), 1.899705 / 0.024674, 1e-10);
}

TEST(Smc, SignOfZeroIsZeroEq10) {
  SmcParams p;
  p.k1_per_s = 0.5;  // e = 2, e' = -1: sigma1 = -1 + 0.5 * 2 = 0 exactly in binary
  auto smc = make_smc(p);
  ControllerInput in;
  in.dt_s = 0.01;
  in.z_mm = 302.0;
  in.ref.z_mm = 300.0;
  in.zdot_mm_s = -1.0;
  // tau = (0 - c - 0 - 0.705 * 0 - 0.5 * -1) / b = (0.442705 + 0.5) / b
  EXPECT_NEAR(make_smc(p)->update(in), 0.942705 / kB, 1e-10);
  EXPECT_EQ(smc->update(in), make_smc(p)->update(in));
  EXPECT_EQ(smc->telemetry().sigma, 0.0);
  // One step either side of the surface switches by delta1 / b = 0.705 / 0.024674 = 28.57 us.
  in.z_mm = 302.001;  // sigma > 0: tau drops by delta1 / b
  EXPECT_NEAR(smc->update(in), (0.942705 - 0.705) / kB, 1e-9);
}

TEST(Smc, RejectsNonPositiveGains) {
  SmcParams p;
  p.k1_per_s = 0.0;
  EXPECT_THROW(make_smc(p), InvalidArgument);
  p = SmcParams{};
  p.delta1_mm_s2 = -0.1;
  EXPECT_THROW(make_smc(p), InvalidArgument);
  p = SmcParams{};
  p.model.b_mm_s2_per_us = 0.0;
  EXPECT_THROW(make_smc(p), InvalidArgument);
}

// F-SMFC, eq. (14)-(28) with Table 3 (paper_fsmfc_params). State: z = 94, z' = 8, z_d = 100,
// z_d' = 10, z_d'' = 0.5, dt = 0.01  =>  e2 = -6, e2' = -2, fuzzy input |e2| = 6.
//   k2:     mu = (0.4, 0.2, 0)       k2 = (0.4 * 12.65 + 0.2 * 12.92) / 0.6 = 12.74
//   delta2: mu = (4/7, 1/3, 0)       delta2 = (4/7 * 3 + 1/3 * 3.5) / (4/7 + 1/3) e-3
//                                           = (121/42) / (19/21) e-3 = 121/38 e-3 = 3.18421e-3
//   int e2 dt = -6 * 0.01 = -0.06;  sigma2 = -2 + 12.74 * -0.06 = -2.7644
//   smooth sign (eq. 19) = -2.7644 / (2.7644 + 360) = -0.00762037...
//   tau_v (eq. 24) = 0.5 - delta2 * 2.7644 * (-0.00762037) - 12.74 * (-6)
//                  = 0.5 + 6.7078e-5 + 76.44 = 76.940067...
ControllerInput fsmfc_state() {
  ControllerInput in = below_and_slower(0.5, 0.01);
  in.z_mm = 94.0;
  return in;
}

double fsmfc_expected_tau_v() {
  const double delta2 = 121.0 / 38.0 * 1e-3;
  const double sigma2 = -2.0 + 12.74 * -0.06;
  return 0.5 - delta2 * std::abs(sigma2) * sigma2 / (std::abs(sigma2) + 360.0) + 12.74 * 6.0;
}

TEST(Fsmfc, InverseDynamicsAtAHandComputedState) {
  auto c = make_fsmfc(paper_fsmfc_params());
  EXPECT_STREQ(c->name(), "fsmfc");
  // tau_u = (tau_v - c - f_b) / b = (76.940067 + 0.442705) / 0.024674 = 3136.207...: F-SMFC's
  // proportional action k2 / b is ~516 us per mm of error.
  const double tau_u = c->update(fsmfc_state());
  EXPECT_NEAR(tau_u, (fsmfc_expected_tau_v() + 0.442705) / 0.024674, 1e-9);
  EXPECT_NEAR(tau_u, 3136.207, 1e-3);
  const ControllerTelemetry& t = c->telemetry();
  EXPECT_NEAR(t.k, 12.74, 1e-12);
  EXPECT_NEAR(t.delta, 121.0 / 38.0 * 1e-3, 1e-15);
  EXPECT_NEAR(t.sigma, -2.7644, 1e-12);
  EXPECT_NEAR(t.integral, -0.06, 1e-15);
  EXPECT_NEAR(t.tau_v, fsmfc_expected_tau_v(), 1e-12);
  EXPECT_NEAR(t.tau_v, 76.940067, 1e-6);
  EXPECT_NEAR(t.mu_k[0], 0.4, 1e-12);
  EXPECT_NEAR(t.mu_k[1], 0.2, 1e-12);
  EXPECT_EQ(t.mu_k[2], 0.0);
  EXPECT_NEAR(t.mu_delta[0], 4.0 / 7.0, 1e-12);
  EXPECT_NEAR(t.mu_delta[1], 1.0 / 3.0, 1e-12);
  EXPECT_EQ(t.mu_delta[2], 0.0);
}

TEST(Fsmfc, DirectMappingAppliesTauVAsTauU) {
  FsmfcParams p = paper_fsmfc_params();
  p.mapping = VirtualInputMapping::kDirect;
  auto c = make_fsmfc(p);
  EXPECT_NEAR(c->update(fsmfc_state()), fsmfc_expected_tau_v(), 1e-12);
}

TEST(Fsmfc, IntegralAccumulatesPerSample) {
  FsmfcParams p = paper_fsmfc_params();
  p.mapping = VirtualInputMapping::kDirect;
  auto c = make_fsmfc(p);
  c->update(fsmfc_state());
  c->update(fsmfc_state());
  // Second sample: int = -0.12, sigma2 = -2 + 12.74 * -0.12 = -3.5288.
  EXPECT_NEAR(c->telemetry().integral, -0.12, 1e-15);
  EXPECT_NEAR(c->telemetry().sigma, -3.5288, 1e-12);
  c->reset();
  c->update(fsmfc_state());
  EXPECT_NEAR(c->telemetry().integral, -0.06, 1e-15);
}

TEST(Fsmfc, SignedFuzzyInputPutsNegativeErrorsOnTheLowShoulder) {
  FsmfcParams p = paper_fsmfc_params();
  p.fuzzy_input = FuzzyInput::kError;
  auto c = make_fsmfc(p);
  c->update(fsmfc_state());  // e2 = -6 < 0: below L's peak, the low shoulder
  EXPECT_NEAR(c->telemetry().k, 12.65, 1e-12);
  EXPECT_NEAR(c->telemetry().delta, 0.003, 1e-15);
}

TEST(Fsmfc, ScheduledGainsAreClampedToEq25And26) {
  FsmfcParams p = paper_fsmfc_params();
  p.k_schedule.outputs = {10.0, 12.9, 20.0};  // outside [12.5, 13.2] at both ends
  p.delta_schedule.outputs = {0.001, 0.0035, 0.01};
  auto c = make_fsmfc(p);
  ControllerInput in = fsmfc_state();
  in.z_mm = in.ref.z_mm;  // |e| = 0: L alone
  c->update(in);
  EXPECT_EQ(c->telemetry().k, 12.5);
  EXPECT_EQ(c->telemetry().delta, 0.003);
  in.z_mm = in.ref.z_mm + 60.0;  // beyond 50: H alone
  c->update(in);
  EXPECT_EQ(c->telemetry().k, 13.2);
  EXPECT_EQ(c->telemetry().delta, 0.004);
}

TEST(Fsmfc, RejectsBadParameters) {
  FsmfcParams p = paper_fsmfc_params();
  p.xi2_mm_s = 0.0;
  EXPECT_THROW(make_fsmfc(p), InvalidArgument);
  p = paper_fsmfc_params();
  p.k2_min = 14.0;  // above k2_max
  EXPECT_THROW(make_fsmfc(p), InvalidArgument);
  p = paper_fsmfc_params();
  p.delta2_min = 0.0;
  EXPECT_THROW(make_fsmfc(p), InvalidArgument);
  p = paper_fsmfc_params();
  p.k_schedule.outputs.pop_back();
  EXPECT_THROW(make_fsmfc(p), InvalidArgument);
}

/// Three membership functions' breakpoints in the order Table 3 prints them: L's left and peak,
/// M's left, L's right, M's peak, H's left, M's right, H's peak and right.
std::vector<double> table3_order(const std::vector<TriangularMf>& m) {
  if (m.size() != 3) {
    ADD_FAILURE() << m.size() << " membership functions, not 3";
    return {};
  }
  return {m[0].left, m[0].peak,  m[1].left, m[0].right, m[1].peak,
          m[2].left, m[1].right, m[2].peak, m[2].right};
}

TEST(PaperFsmfcParams, AreTable3) {
  const FsmfcParams p = paper_fsmfc_params();
  EXPECT_EQ(p.xi2_mm_s, 360.0);
  EXPECT_EQ(p.k2_min, 12.5);
  EXPECT_EQ(p.k2_max, 13.2);
  EXPECT_EQ(p.delta2_min, 0.003);
  EXPECT_EQ(p.delta2_max, 0.004);
  // e_L1..e_H3 and e_L*1..e_H*3 of Table 3, as printed.
  EXPECT_EQ(table3_order(p.k_schedule.inputs),
            (std::vector<double>{0, 3, 5, 8, 10, 14, 20, 20, 50}));
  EXPECT_EQ(table3_order(p.delta_schedule.inputs),
            (std::vector<double>{0, 3, 4, 10, 10, 14, 16, 20, 50}));
  EXPECT_EQ(p.k_schedule.outputs, (std::vector<double>{12.65, 12.92, 13.15}));
  EXPECT_EQ(p.delta_schedule.outputs, (std::vector<double>{0.003, 0.0035, 0.004}));
  EXPECT_EQ(p.fuzzy_input, FuzzyInput::kAbsError);
  EXPECT_EQ(p.mapping, VirtualInputMapping::kInverseDynamics);
}

}  // namespace
}  // namespace duav
