// SimulatedProcess: the sampled plant with the seeded sensing noise d_s of eq. (3).

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "duav/error.hpp"
#include "duav/plant.hpp"
#include "duav/process.hpp"

namespace duav {
namespace {

constexpr double kTau0 = 1580.0;

std::unique_ptr<SimulatedProcess> make_process(double std_mm, std::uint64_t seed,
                                               IntegratorMethod method = IntegratorMethod::kCvode,
                                               double dt_s = 1e-3) {
  PlantParams p;
  p.lag.placement = LagPlacement::kActuator;
  IntegratorParams i;
  i.method = method;
  return std::make_unique<SimulatedProcess>(make_plant(p, Disturbance(), i), PlantState{}, dt_s,
                                            NoiseParams{std_mm}, seed);
}

std::int64_t counter(const Counters& c, const std::string& name) {
  for (const auto& [key, value] : c) {
    if (key == name) return value;
  }
  ADD_FAILURE() << "no counter " << name;
  return -1;
}

TEST(SimulatedProcess, StartReturnsTheEq30State) {
  auto proc = make_process(0.0, 1);
  const Measurement m = proc->start();
  EXPECT_EQ(m.t_s, 0.0);
  EXPECT_EQ(m.z_mm, 0.0);
  EXPECT_EQ(m.z_true_mm, 0.0);
  EXPECT_EQ(m.zdot_true_mm_s, 0.0);
  EXPECT_EQ(m.applied_pwm_us, kTau0);
  EXPECT_EQ(m.status, SampleStatus::kOk);
  EXPECT_EQ(proc->plant().state().mode, PlantMode::kOnGround);
  EXPECT_FALSE(proc->is_realtime());
  EXPECT_DOUBLE_EQ(proc->sample_time_s(), 1e-3);
}

TEST(SimulatedProcess, StepAdvancesOneSampleUnderTheHeldCommand) {
  // 2000 us through the 1-s actuator lag: applied = 2000 - 420 exp(-t) at each tick.
  auto proc = make_process(0.0, 1, IntegratorMethod::kCvode, 0.01);
  proc->start();
  Measurement m;
  for (int k = 1; k <= 300; ++k) {
    m = proc->step(2000.0);
    ASSERT_EQ(m.t_s, k * 0.01);  // tick count times the sample time, no accumulated rounding
    // CVODE integrates the lag state at rtol 1e-12 of its ~1600 us (measured: 2e-9 us).
    ASSERT_NEAR(m.applied_pwm_us, 2000.0 - 420.0 * std::exp(-m.t_s), 1e-8);
  }
  EXPECT_GT(m.z_true_mm, 0.0);
  EXPECT_GT(m.zdot_true_mm_s, 0.0);
  EXPECT_EQ(m.z_mm, m.z_true_mm);  // no noise configured
  EXPECT_EQ(counter(proc->counters(), "samples"), 300);
}

TEST(SimulatedProcess, CountersReportTheIntegratorWork) {
  auto proc = make_process(0.0, 1);
  proc->start();
  for (int k = 0; k < 2000; ++k) proc->step(1700.0);
  const Counters c = proc->counters();
  EXPECT_GT(counter(c, "integrator_steps"), 0);
  EXPECT_GT(counter(c, "integrator_rhs_evals"), 0);
  EXPECT_GE(counter(c, "integrator_root_events"), 1);  // the lift-off
  EXPECT_GE(counter(c, "integrator_reinits"), 1);      // CVODE restarts at the lift-off
  const IntegratorStats s = proc->plant().stats();
  EXPECT_EQ(counter(c, "integrator_steps"), s.steps);
  EXPECT_EQ(counter(c, "integrator_root_events"), s.root_events);
}

std::vector<double> measured(SimulatedProcess& proc, int n, double pwm) {
  std::vector<double> z;
  z.push_back(proc.start().z_mm);
  for (int k = 0; k < n; ++k) z.push_back(proc.step(pwm).z_mm);
  return z;
}

TEST(SimulatedProcess, SameSeedGivesABitIdenticalRun) {
  auto a = make_process(2.0, 42);
  auto b = make_process(2.0, 42);
  const auto za = measured(*a, 3000, 1700.0);
  const auto zb = measured(*b, 3000, 1700.0);
  ASSERT_EQ(za.size(), zb.size());
  for (std::size_t i = 0; i < za.size(); ++i) ASSERT_EQ(za[i], zb[i]) << "sample " << i;
  // A second start() of the same process replays the same noise too.
  const auto za2 = measured(*a, 3000, 1700.0);
  for (std::size_t i = 0; i < za.size(); ++i) ASSERT_EQ(za[i], za2[i]) << "sample " << i;
}

TEST(SimulatedProcess, DifferentSeedsGiveDifferentNoise) {
  auto a = make_process(2.0, 1);
  auto b = make_process(2.0, 2);
  const auto za = measured(*a, 100, kTau0);
  const auto zb = measured(*b, 100, kTau0);
  int differ = 0;
  for (std::size_t i = 0; i < za.size(); ++i) differ += za[i] != zb[i];
  EXPECT_EQ(differ, static_cast<int>(za.size()));
}

TEST(SimulatedProcess, NoiseIsZeroMeanGaussianWithTheConfiguredStd) {
  // On the ground z_true = 0, so z_mm is the noise itself. N = 40000 samples: the sample mean has
  // a standard error of std/200 and the sample std a relative one of 1/sqrt(2N) = 0.35 %; the
  // bounds are five of those.
  const double sigma = 3.0;
  auto proc = make_process(sigma, 7);
  proc->start();
  const int n = 40000;
  double sum = 0.0, sum2 = 0.0;
  int within_one_sigma = 0;
  for (int k = 0; k < n; ++k) {
    const Measurement m = proc->step(kTau0);
    ASSERT_EQ(m.z_true_mm, 0.0);  // the noise never reaches the dynamics
    const double e = m.z_mm - m.z_true_mm;
    sum += e;
    sum2 += e * e;
    within_one_sigma += std::abs(e) <= sigma;
  }
  const double mean = sum / n;
  const double sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 5.0 * sigma / std::sqrt(n));
  EXPECT_NEAR(sd / sigma, 1.0, 5.0 / std::sqrt(2.0 * n));
  // Gaussian, not merely the right variance: P(|e| <= sigma) = 0.6827, binomial se 0.0023.
  EXPECT_NEAR(static_cast<double>(within_one_sigma) / n, 0.6827, 5.0 * 0.0023);
}

TEST(SimulatedProcess, NoiseDoesNotChangeTheTrueTrajectory) {
  auto clean = make_process(0.0, 3);
  auto noisy = make_process(5.0, 3);
  clean->start();
  noisy->start();
  for (int k = 0; k < 3000; ++k) {
    const Measurement a = clean->step(1750.0);
    const Measurement b = noisy->step(1750.0);
    ASSERT_EQ(a.z_true_mm, b.z_true_mm);
    ASSERT_EQ(a.zdot_true_mm_s, b.zdot_true_mm_s);
  }
}

TEST(SimulatedProcess, SensorLagIsWhatTheMeasurementSees) {
  PlantParams p;
  p.lag.placement = LagPlacement::kSensor;
  p.ground_z_mm = 100.0;
  PlantState s0;
  s0.z_mm = 100.0;
  s0.sensed_z_mm = 0.0;
  SimulatedProcess proc(make_plant(p, Disturbance(), IntegratorParams{}), s0, 0.01, NoiseParams{},
                        1);
  EXPECT_EQ(proc.start().z_mm, 0.0);
  for (int k = 1; k <= 100; ++k) {
    const Measurement m = proc.step(kTau0);
    ASSERT_NEAR(m.z_mm, 100.0 * (1.0 - std::exp(-m.t_s)), 1e-9);
    ASSERT_EQ(m.z_true_mm, 100.0);
  }
}

TEST(SimulatedProcess, Rk4PlantBehindTheSameInterface) {
  auto proc = make_process(0.0, 1, IntegratorMethod::kRk4);
  proc->start();
  for (int k = 0; k < 1000; ++k) proc->step(1700.0);
  // One RK4 step per sample, plus the partial steps that located the lift-off.
  EXPECT_GT(counter(proc->counters(), "integrator_steps"), 1000);
  EXPECT_LT(counter(proc->counters(), "integrator_steps"), 1100);
  EXPECT_EQ(counter(proc->counters(), "integrator_root_events"), 1);
  EXPECT_EQ(counter(proc->counters(), "integrator_reinits"), 0);  // RK4 has no history to restart
  EXPECT_EQ(proc->plant().state().mode, PlantMode::kFree);
}

TEST(SimulatedProcess, RejectsBadConstruction) {
  PlantParams p;
  EXPECT_THROW(SimulatedProcess(nullptr, PlantState{}, 1e-3, NoiseParams{}, 1), InvalidArgument);
  EXPECT_THROW(SimulatedProcess(make_plant(p, Disturbance(), IntegratorParams{}), PlantState{}, 0.0,
                                NoiseParams{}, 1),
               InvalidArgument);
  EXPECT_THROW(SimulatedProcess(make_plant(p, Disturbance(), IntegratorParams{}), PlantState{},
                                1e-3, NoiseParams{-1.0}, 1),
               InvalidArgument);
}

}  // namespace
}  // namespace duav
