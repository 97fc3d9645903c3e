// Seeded property tests over random states, and the closed-loop behaviour the stability analysis
// of docs/controllers.md predicts, on an ideal sampled double integrator (the nominal eq. 1 with
// no friction, disturbance or saturation).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <memory>
#include <random>
#include <vector>

#include "duav/controller.hpp"

namespace duav {
namespace {

constexpr double kB = 0.024674;   // eq. (1)
constexpr double kC = -0.442705;  // eq. (1)
constexpr double kHover = -kC / kB;
constexpr std::uint64_t kSeed = 20210531;

struct Draw {
  ControllerInput in;
  double e, edot;
};

// Bounded random states: z, z_d in the rig's 0..1000 mm, |z'| <= 200 mm/s, |z_d'| <= 20 mm/s,
// |z_d''| <= 2 mm/s^2, sample times 0.5..20 ms.
Draw random_state(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> z(0.0, 1000.0), v(-200.0, 200.0), vd(-20.0, 20.0),
      ad(-2.0, 2.0), dt(5e-4, 2e-2);
  Draw d;
  d.in.dt_s = dt(rng);
  d.in.z_mm = z(rng);
  d.in.zdot_mm_s = v(rng);
  d.in.ref.z_mm = z(rng);
  d.in.ref.zdot_mm_s = vd(rng);
  d.in.ref.zddot_mm_s2 = ad(rng);
  d.e = d.in.z_mm - d.in.ref.z_mm;
  d.edot = d.in.zdot_mm_s - d.in.ref.zdot_mm_s;
  return d;
}

PidParams pid_params(bool feedforward) {
  PidParams p;
  p.anti_windup = AntiWindup::kNone;
  p.hover_feedforward = feedforward;
  return p;
}

SmcParams smc_with_friction() {
  SmcParams p;
  p.model.friction_accel_mm_s2 = 0.3;
  return p;
}

FsmfcParams fsmfc_with_friction() {
  FsmfcParams p = paper_fsmfc_params();
  p.model.friction_accel_mm_s2 = 0.3;
  return p;
}

// Over a long random sequence every command is finite and within the bound the control law
// implies by the triangle inequality, given the running sum of |e| dt (the integrators).
TEST(ControllerProperties, FiniteAndBoundedOverRandomSequences) {
  std::mt19937_64 rng(kSeed);
  auto pid = make_pid(pid_params(true));
  auto smc = make_smc(smc_with_friction());
  auto fsmfc = make_fsmfc(fsmfc_with_friction());
  const FsmfcParams fp = fsmfc_with_friction();
  double abs_integral = 0.0;  // sum |e| dt >= |int e dt|
  for (int k = 0; k < 20000; ++k) {
    const Draw d = random_state(rng);
    abs_integral += std::abs(d.e) * d.in.dt_s;
    const double ae = std::abs(d.e), aed = std::abs(d.edot), add = std::abs(d.in.ref.zddot_mm_s2);

    const double u_pid = pid->update(d.in);
    ASSERT_TRUE(std::isfinite(u_pid)) << k;
    ASSERT_LE(std::abs(u_pid), 2.809 * ae + 0.118 * abs_integral + 4.858 * aed + kHover + 1e-9);

    const double u_smc = smc->update(d.in);
    ASSERT_TRUE(std::isfinite(u_smc)) << k;
    ASSERT_LE(std::abs(u_smc), (add + std::abs(kC) + 0.3 + 0.705 + 0.126 * aed) / kB + 1e-9);

    const double u_f = fsmfc->update(d.in);
    ASSERT_TRUE(std::isfinite(u_f)) << k;
    // |delta |s| s / (|s| + xi)| <= delta |s| and |s| <= |e'| + k2 |int e dt|.
    const double sigma_bound = aed + fp.k2_max * abs_integral;
    const double tau_v_bound = add + fp.delta2_max * sigma_bound + fp.k2_max * ae;
    ASSERT_LE(std::abs(fsmfc->telemetry().tau_v), tau_v_bound + 1e-9) << k;
    ASSERT_LE(std::abs(u_f), (tau_v_bound + std::abs(kC) + 0.3) / kB + 1e-9) << k;
    const double k2 = fsmfc->telemetry().k, delta2 = fsmfc->telemetry().delta;
    ASSERT_TRUE(k2 >= fp.k2_min && k2 <= fp.k2_max) << k2;
    ASSERT_TRUE(delta2 >= fp.delta2_min && delta2 <= fp.delta2_max) << delta2;
  }
}

// Zero tracking error with z_d'' = 0 must give the hover command -c/b (17.942 us): the controller
// then only cancels the nominal weight term c of eq. (1).
TEST(ControllerProperties, ZeroErrorGivesTheEquilibriumCommand) {
  std::mt19937_64 rng(kSeed + 1);
  for (int k = 0; k < 2000; ++k) {
    Draw d = random_state(rng);
    d.in.z_mm = d.in.ref.z_mm;
    d.in.zdot_mm_s = d.in.ref.zdot_mm_s;
    d.in.ref.zddot_mm_s2 = 0.0;
    const double tol = 1e-12 * kHover;
    EXPECT_NEAR(make_smc(SmcParams{})->update(d.in), kHover, tol);
    EXPECT_NEAR(make_fsmfc(paper_fsmfc_params())->update(d.in), kHover, tol);
    EXPECT_NEAR(make_pid(pid_params(true))->update(d.in), kHover, tol);
    EXPECT_NEAR(make_pid(pid_params(false))->update(d.in), 0.0, 1e-12);
    // With a nominal friction the hover command also cancels f_b(z') = -0.3 sign(z').
    const double fb = -0.3 * (d.in.zdot_mm_s > 0 ? 1.0 : (d.in.zdot_mm_s < 0 ? -1.0 : 0.0));
    EXPECT_NEAR(make_smc(smc_with_friction())->update(d.in), (-kC - fb) / kB, tol);
    EXPECT_NEAR(make_fsmfc(fsmfc_with_friction())->update(d.in), (-kC - fb) / kB, tol);
  }
}

// e = z - z_d (eq. 4, 14): a vehicle above the reference and not moving relative to it gets less
// than the hover command, one below gets more.
TEST(ControllerProperties, SignConventionAboveGetsLessThrust) {
  std::mt19937_64 rng(kSeed + 2);
  std::uniform_real_distribution<double> err(0.01, 200.0);
  for (int k = 0; k < 2000; ++k) {
    Draw d = random_state(rng);
    d.in.zdot_mm_s = d.in.ref.zdot_mm_s;
    d.in.ref.zddot_mm_s2 = 0.0;
    for (double s : {1.0, -1.0}) {
      d.in.z_mm = d.in.ref.z_mm + s * err(rng);
      const std::vector<double> u = {make_smc(SmcParams{})->update(d.in),
                                     make_fsmfc(paper_fsmfc_params())->update(d.in),
                                     make_pid(pid_params(true))->update(d.in)};
      for (double v : u) {
        if (s > 0) {
          EXPECT_LT(v, kHover);
        } else {
          EXPECT_GT(v, kHover);
        }
      }
    }
  }
}

TEST(ControllerProperties, ResetRestoresTheInitialBehaviour) {
  std::vector<std::unique_ptr<Controller>> cs;
  PidParams pf = pid_params(false);
  pf.derivative_filter_time_constant_s = 0.05;
  pf.anti_windup = AntiWindup::kBackCalculation;
  cs.push_back(make_pid(pf));
  cs.push_back(make_smc(SmcParams{}));
  cs.push_back(make_fsmfc(paper_fsmfc_params()));
  for (auto& c : cs) {
    std::vector<double> first, second;
    for (auto* out : {&first, &second}) {
      c->reset();
      std::mt19937_64 rng(kSeed + 3);
      for (int k = 0; k < 500; ++k) {
        out->push_back(c->update(random_state(rng).in));
        c->on_applied(out->back() * 0.5);  // pretend the chain clipped half of it
      }
    }
    EXPECT_EQ(first, second) << c->name();
  }
}

// ---------------------------------------------------------------------------------------------
// Closed loop on the ideal sampled plant z'' = b u_applied + c with exact ZOH discretisation,
// optionally behind the first-order actuator lag 1/(s + 1) of section 4.

class SampledDoubleIntegrator {
 public:
  SampledDoubleIntegrator(double z0_mm, bool lag) : z_(z0_mm), lag_(lag) {}

  void step(double tau_u_us, double dt_s) {
    if (!lag_) {
      const double a = kB * tau_u_us + kC;  // exact for a held input
      z_ += zdot_ * dt_s + 0.5 * a * dt_s * dt_s;
      zdot_ += a * dt_s;
      return;
    }
    // State (z, z', u_f) with u_f' = u - u_f (T = 1 s): RK4, 20 substeps per sample.
    const int n = 20;
    const double h = dt_s / n;
    for (int i = 0; i < n; ++i) {
      auto f = [&](double zd, double uf, double* dz, double* dzd, double* duf) {
        *dz = zd;
        *dzd = kB * uf + kC;
        *duf = tau_u_us - uf;
      };
      double k1[3], k2[3], k3[3], k4[3];
      f(zdot_, uf_, &k1[0], &k1[1], &k1[2]);
      f(zdot_ + 0.5 * h * k1[1], uf_ + 0.5 * h * k1[2], &k2[0], &k2[1], &k2[2]);
      f(zdot_ + 0.5 * h * k2[1], uf_ + 0.5 * h * k2[2], &k3[0], &k3[1], &k3[2]);
      f(zdot_ + h * k3[1], uf_ + h * k3[2], &k4[0], &k4[1], &k4[2]);
      z_ += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]);
      zdot_ += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]);
      uf_ += h / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2]);
    }
  }
  double z() const { return z_; }
  double zdot() const { return zdot_; }

 private:
  double z_, zdot_ = 0.0, uf_ = kHover;  // the lag starts at hover, as the loop does
  bool lag_;
};

// Error samples e_k of a regulation run at z_d = 300 mm from z(0) = 300 + e0.
std::vector<double> regulate(Controller& c, double e0_mm, double dt_s, double duration_s,
                             bool lag) {
  SampledDoubleIntegrator plant(300.0 + e0_mm, lag);
  std::vector<double> e;
  const long n = std::lround(duration_s / dt_s);
  for (long k = 0; k < n; ++k) {
    ControllerInput in;
    in.t_s = k * dt_s;
    in.dt_s = dt_s;
    in.z_mm = plant.z();
    in.zdot_mm_s = plant.zdot();  // true velocity: the analysis assumes no estimator lag
    in.ref.z_mm = 300.0;
    e.push_back(in.z_mm - 300.0);
    plant.step(c.update(in), dt_s);
  }
  return e;
}

struct Peaks {
  std::vector<long> index;
  std::vector<double> value;
};

Peaks positive_peaks(const std::vector<double>& e, long from) {
  Peaks p;
  for (long k = std::max(1L, from); k + 1 < static_cast<long>(e.size()); ++k) {
    if (e[k] > 0 && e[k] > e[k - 1] && e[k] >= e[k + 1]) {
      p.index.push_back(k);
      p.value.push_back(e[k]);
    }
  }
  return p;
}

// F-SMFC with kInverseDynamics makes e'' + k2 e + delta2 phi(sigma2) = 0; the sliding surface of
// eq. (16) is itself the undamped oscillator e'' = -k2 e (sigma2' = e'' + k2 e). Sampled with a
// zero-order hold, u_k = -k2 e_k gives eigenvalues with |lambda|^2 = 1 + k2 T^2 / 2: growth.
void expect_zoh_growth(double dt_s, double duration_s, double rel_tol) {
  auto c = make_fsmfc(paper_fsmfc_params());
  const std::vector<double> e = regulate(*c, 2.0, dt_s, duration_s, false);
  const Peaks p = positive_peaks(e, 0);
  ASSERT_GE(p.value.size(), 5u);
  const double k2 = 12.65;  // |e| stays below 5 mm: only L fires, k2 = k_M1
  const double lambda = std::sqrt(1.0 + k2 * dt_s * dt_s / 2.0);
  const long span = p.index.back() - p.index.front();
  const double measured = std::log(p.value.back() / p.value.front());
  const double predicted = span * std::log(lambda);
  EXPECT_NEAR(measured, predicted, rel_tol * predicted) << "dt = " << dt_s;
  // Oscillation at omega = sqrt(k2) = 3.557 rad/s (period 1.767 s).
  const double period_s = span * dt_s / (p.index.size() - 1);
  EXPECT_NEAR(period_s, 2 * M_PI / std::sqrt(k2), 0.002) << "dt = " << dt_s;
  EXPECT_LT(p.value.back(), 5.0);  // the premise k2 = k_M1 held
}

TEST(ClosedLoopAnalysis, FsmfcGrowsAsPredictedAtTenMilliseconds) {
  // 20 s: |lambda| = 1.000316 per sample, amplitude x ~1.8.
  expect_zoh_growth(0.01, 20.0, 0.01);
}

TEST(ClosedLoopAnalysis, FsmfcGrowsAsPredictedAtOneMillisecond) {
  // 20 s: |lambda| = 1 + 3.16e-6 per sample, amplitude x ~1.065.
  expect_zoh_growth(0.001, 20.0, 0.02);
}

TEST(ClosedLoopAnalysis, FsmfcBehindTheActuatorLagDivergesAtTheRouthRate) {
  // s^2 (s + 1) + k2 = 0: Routh's first column 1, 1, -k2, k2 has two sign changes; the roots are
  // -2.7155 and 0.8578 +- 1.9806j, so the error grows like exp(0.858 t).
  auto c = make_fsmfc(paper_fsmfc_params());
  const double dt = 0.001;
  const std::vector<double> e = regulate(*c, 1e-5, dt, 12.0, true);
  const Peaks p = positive_peaks(e, std::lround(1.0 / dt));  // past the fast real mode
  ASSERT_GE(p.value.size(), 3u);
  const double rate =
      std::log(p.value.back() / p.value.front()) / ((p.index.back() - p.index.front()) * dt);
  EXPECT_NEAR(rate, 0.8583, 0.01);  // discrete-time value at 1 ms: 0.85826
  EXPECT_LT(p.value.back(), 5.0);
}

FsmfcParams damped_fsmfc(double tolerated_lag_s) {
  FsmfcParams p = paper_fsmfc_params();
  p.surface = FsmfcSurface::kDamped;
  p.tolerated_lag_s = tolerated_lag_s;
  return p;
}

/// Decay (< 0) or growth rate of the positive peaks of e after `from_s`.
double peak_rate(const std::vector<double>& e, double dt, double from_s) {
  const Peaks p = positive_peaks(e, std::lround(from_s / dt));
  EXPECT_GE(p.value.size(), 3u);
  if (p.value.size() < 2) return NAN;
  return std::log(p.value.back() / p.value.front()) / ((p.index.back() - p.index.front()) * dt);
}

TEST(ClosedLoopAnalysis, FsmfcDampedLambdaFollowsItsRule) {
  // lambda = max(2 sqrt(k2), 2 T_L k2): critical damping of s^2 + lambda s + k2, raised until
  // Routh's lambda > T_L k2 for s^2 (T_L s + 1) + lambda s + k2 holds twice over.
  EXPECT_DOUBLE_EQ(fsmfc_damping_lambda(12.65, 0.0), 2.0 * std::sqrt(12.65));   // 7.1133
  EXPECT_DOUBLE_EQ(fsmfc_damping_lambda(12.65, 0.05), 2.0 * std::sqrt(12.65));  // motor lag
  EXPECT_DOUBLE_EQ(fsmfc_damping_lambda(12.65, 1.0), 25.3);                     // section 4
  EXPECT_DOUBLE_EQ(fsmfc_damping_lambda(4.0, 0.5), 4.0);  // both terms meet at T_L = 1/sqrt(k2)
}

// The damped surface on the nominal plant: sigma_2' = -delta_2 phi(sigma_2) makes e obey
// e'' + lambda e' + k2 e = sigma_2' ~ 0 (delta_2 phi <= 1.3e-3 mm/s^2 here, 2e-4 of k2 e0), so a
// step e(0) = e0, e'(0) = 0 follows the second-order response of the roots of
// s^2 + lambda s + k2: e0 (1 + w t) e^(-w t) for a double root -w, and
// e0 (r2 e^(r1 t) - r1 e^(r2 t)) / (r2 - r1) for two real roots.
void expect_second_order_step(double tolerated_lag_s) {
  auto c = make_fsmfc(damped_fsmfc(tolerated_lag_s));
  const double e0 = 0.5, dt = 0.001, k2 = 12.65;  // |e| < 3 mm: only L fires, k2 = k_M1
  const std::vector<double> e = regulate(*c, e0, dt, 20.0, false);
  const double lambda = fsmfc_damping_lambda(k2, tolerated_lag_s);
  const double disc = lambda * lambda - 4.0 * k2;
  ASSERT_GE(disc, -1e-12);
  const double r1 = (-lambda + std::sqrt(std::max(disc, 0.0))) / 2.0;
  const double r2 = (-lambda - std::sqrt(std::max(disc, 0.0))) / 2.0;
  double worst = 0.0;
  for (std::size_t k = 0; k < e.size(); ++k) {
    const double t = k * dt;
    const double analytic = disc < 1e-9
                                ? e0 * (1.0 - r1 * t) * std::exp(r1 * t)
                                : e0 * (r2 * std::exp(r1 * t) - r1 * std::exp(r2 * t)) / (r2 - r1);
    worst = std::max(worst, std::abs(e[k] - analytic));
  }
  // Sampling at 1 ms (the command is one sample late against the continuous law) and the
  // reaching term bound the difference.
  EXPECT_LT(worst, 2e-3 * e0) << "T_L = " << tolerated_lag_s;
  EXPECT_LT(std::abs(e.back()), 1e-3 * e0);
}

TEST(ClosedLoopAnalysis, FsmfcDampedStepIsTheCriticallyDampedResponse) {
  // T_L = 0: lambda = 2 sqrt(k2) = 7.113, a double pole at -sqrt(k2) = -3.557.
  expect_second_order_step(0.0);
}

TEST(ClosedLoopAnalysis, FsmfcDampedStepIsTheOverdampedResponse) {
  // T_L = 1 s: lambda = 2 k2 = 25.3, poles -k2 +- sqrt(k2^2 - k2) = -0.5103 and -24.790.
  expect_second_order_step(1.0);
}

TEST(ClosedLoopAnalysis, FsmfcDampedBehindTheActuatorLagConvergesAtTheRouthRate) {
  // s^2 (s + 1) + lambda s + k2 with lambda = 2 k2 = 25.3: Routh's first column 1, 1,
  // lambda - k2 = 12.65, k2 is positive; roots -0.5050 and -0.2475 +- 4.999j. At 10 ms the
  // error decays, where the printed law (lambda = 0) grows at 0.86 1/s.
  const double dt = 0.01;
  auto damped = make_fsmfc(damped_fsmfc(1.0));
  // A small e0: the reaching term leaves an offset delta_2 phi(sigma_2) / k2 ~ e0^2 / 1e4 mm
  // (sigma_2 = lambda e0 at the start decays only at delta_2 phi'(sigma_2)).
  const double e0 = 0.05;
  const std::vector<double> e = regulate(*damped, e0, dt, 30.0, true);
  auto window_max = [&](double from_s, double to_s) {
    double m = 0.0;
    for (long k = std::lround(from_s / dt); k < std::lround(to_s / dt); ++k)
      m = std::max(m, std::abs(e[k]));
    return m;
  };
  // The slowest pole decays by exp(-0.184 x 10) = 0.16 per 10 s at 10 ms (discrete-time real
  // part -0.184; both modes are excited, so the envelope falls at least that fast).
  EXPECT_LT(window_max(20.0, 30.0), 0.16 * window_max(10.0, 20.0));
  EXPECT_LT(window_max(20.0, 30.0), 0.03 * e0);
  // The printed law at the same 10 ms behind the same lag.
  auto printed = make_fsmfc(paper_fsmfc_params());
  const std::vector<double> ep = regulate(*printed, 1e-5, dt, 12.0, true);
  EXPECT_NEAR(peak_rate(ep, dt, 1.0), 0.8633, 0.02);
  // Critical damping alone (T_L = 0, lambda = 7.113 < k2) fails Routh: roots -1.577 and
  // 0.2884 +- 2.818j.
  auto critical = make_fsmfc(damped_fsmfc(0.0));
  const std::vector<double> ec = regulate(*critical, 1e-3, dt, 20.0, true);
  EXPECT_NEAR(peak_rate(ec, dt, 5.0), 0.2884, 0.02);
}

TEST(ClosedLoopAnalysis, FsmfcDerivativeSurfaceHasNoPositionStiffness) {
  // Eq. (17)'s surface sigma_2 = e' + k2 e with eq. (21): e'' + k2 e' = -delta_2 phi(sigma_2),
  // linearised s (s + k2): a pole at 0. From e(0) = e0, e'(0) = 0 nothing but the reaching term
  // moves e: sigma_2 = k2 e0 = 6.3 mm/s gives delta_2 phi(sigma_2) = 3e-4 mm/s^2, which would
  // move e by 3e-4 mm/s, reduced further by the e' feedback; an offset is never corrected.
  FsmfcParams p = paper_fsmfc_params();
  p.surface = FsmfcSurface::kDerivative;
  auto c = make_fsmfc(p);
  const std::vector<double> e = regulate(*c, 0.5, 0.001, 10.0, false);
  EXPECT_NEAR(e.back(), 0.5, 1e-3);  // a Hurwitz surface would have removed 0.5 mm in 10 s
}

TEST(ClosedLoopAnalysis, SmcSlidesOnItsSurfaceWithTimeConstantOneOverK1) {
  // sigma1 = e' + k1 e reaches 0 after sigma1(0) / delta1 = 0.252 / 0.705 = 0.36 s, then
  // e' = -k1 e: e(30) / e(10) = exp(-0.126 * 20) = 0.0805.
  auto c = make_smc(SmcParams{});
  const double dt = 0.001;
  const std::vector<double> e = regulate(*c, 2.0, dt, 30.0 + dt, false);
  EXPECT_NEAR(e[30000] / e[10000], std::exp(-0.126 * 20.0), 0.02 * std::exp(-0.126 * 20.0));
}

TEST(ClosedLoopAnalysis, PidConvergesWithTheTable3Gains) {
  // s^3 + b K_D s^2 + b K_P s + b K_I: roots -0.0379 +- 0.254j and -0.0441, all stable
  // (Routh: 0.1199 * 0.0693 = 0.00831 > 0.00291). After 150 s the error is below 1 % of e0.
  auto c = make_pid(pid_params(true));
  const std::vector<double> e = regulate(*c, 2.0, 0.01, 150.0, false);
  double tail = 0.0;
  for (std::size_t k = e.size() - 1000; k < e.size(); ++k) tail = std::max(tail, std::abs(e[k]));
  EXPECT_LT(tail, 0.02);
}

}  // namespace
}  // namespace duav
