// The fixed command path: PWM = tau_ESC0 + tau_u -> saturation -> rate limit -> finite check.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "duav/command_chain.hpp"
#include "duav/error.hpp"

namespace duav {
namespace {

ActuatorLimits paper_limits(double max_rate_us_per_s = 0.0) {
  ActuatorLimits l;  // 1580 us at tau_u = 0 (eq. 30), PWM 1000..2000 us
  l.max_rate_us_per_s = max_rate_us_per_s;
  return l;
}

TEST(CommandChain, PassesAnInRangeCommandThrough) {
  CommandChain chain(paper_limits());
  EXPECT_EQ(chain.last_pwm_us(), 1580.0);  // eq. (30): tau_ESC(0) = 1580
  const CommandOutput out = chain.process(100.0, 0.01);
  EXPECT_EQ(out.tau_u_requested_us, 100.0);
  EXPECT_EQ(out.pwm_us, 1680.0);
  EXPECT_EQ(out.tau_u_applied_us, 100.0);
  EXPECT_FALSE(out.saturated);
  EXPECT_FALSE(out.rate_limited);
  EXPECT_EQ(out.status, CommandStatus::kOk);
  EXPECT_EQ(chain.last_pwm_us(), 1680.0);
}

TEST(CommandChain, SaturatesToThePwmLimits) {
  CommandChain chain(paper_limits());
  CommandOutput out = chain.process(600.0, 0.01);  // 2180 us requested
  EXPECT_EQ(out.pwm_us, 2000.0);
  EXPECT_EQ(out.tau_u_applied_us, 420.0);
  EXPECT_TRUE(out.saturated);
  EXPECT_EQ(out.status, CommandStatus::kSaturated);
  out = chain.process(-700.0, 0.01);  // 880 us requested
  EXPECT_EQ(out.pwm_us, 1000.0);
  EXPECT_EQ(out.tau_u_applied_us, -580.0);
  EXPECT_EQ(out.status, CommandStatus::kSaturated);
  out = chain.process(420.0, 0.01);  // exactly at the limit is not saturation
  EXPECT_EQ(out.pwm_us, 2000.0);
  EXPECT_EQ(out.status, CommandStatus::kOk);
}

TEST(CommandChain, RateLimitsRelativeToTheLastCommand) {
  CommandChain chain(paper_limits(1000.0));  // 1000 us/s * 0.01 s = 10 us per sample
  CommandOutput out = chain.process(100.0, 0.01);
  EXPECT_EQ(out.pwm_us, 1590.0);
  EXPECT_TRUE(out.rate_limited);
  EXPECT_FALSE(out.saturated);
  EXPECT_EQ(out.status, CommandStatus::kRateLimited);
  out = chain.process(100.0, 0.01);
  EXPECT_EQ(out.pwm_us, 1600.0);
  out = chain.process(25.0, 0.01);  // 1605 is within 10 us of 1600
  EXPECT_EQ(out.pwm_us, 1605.0);
  EXPECT_EQ(out.status, CommandStatus::kOk);
  out = chain.process(-100.0, 0.005);  // half the sample time, half the step: 1600
  EXPECT_EQ(out.pwm_us, 1600.0);
  out = chain.process(-100.0, 0.0);  // no time has passed: no change allowed
  EXPECT_EQ(out.pwm_us, 1600.0);
  EXPECT_TRUE(out.rate_limited);
}

TEST(CommandChain, SaturationComesBeforeTheRateLimit) {
  // From 1995 us, a request of 2580 us: saturating first gives 2000, 5 us away, within the 10 us
  // step: saturated, not rate limited. The other order would give min(1995 + 10, 2580) = 2005,
  // then 2000, and report a rate limit.
  CommandChain chain(paper_limits(1000.0));
  chain.reset(1995.0);
  CommandOutput out = chain.process(1000.0, 0.01);
  EXPECT_EQ(out.pwm_us, 2000.0);
  EXPECT_TRUE(out.saturated);
  EXPECT_FALSE(out.rate_limited);
  EXPECT_EQ(out.status, CommandStatus::kSaturated);
  // Both at once: from 1580 a request of 0 us PWM saturates to 1000, then is limited to 1570.
  chain.reset(1580.0);
  out = chain.process(-1580.0, 0.01);
  EXPECT_EQ(out.pwm_us, 1570.0);
  EXPECT_TRUE(out.saturated);
  EXPECT_TRUE(out.rate_limited);
  EXPECT_EQ(out.status, CommandStatus::kRateLimited);  // the rate limit outranks saturation
  EXPECT_EQ(out.tau_u_applied_us, -10.0);
}

TEST(CommandChain, NonFiniteCommandsHoldTheLastCommand) {
  CommandChain chain(paper_limits());
  chain.process(100.0, 0.01);  // 1680 us sent
  for (double bad :
       {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
        -std::numeric_limits<double>::infinity()}) {
    const CommandOutput out = chain.process(bad, 0.01);
    // +Inf must not pass as a saturated 2000 us: the finite check looks at the request.
    EXPECT_EQ(out.pwm_us, 1680.0) << bad;
    EXPECT_EQ(out.tau_u_applied_us, 100.0) << bad;
    EXPECT_EQ(out.status, CommandStatus::kNonFinite) << bad;
    EXPECT_FALSE(out.saturated);
    EXPECT_FALSE(out.rate_limited);
    EXPECT_EQ(chain.last_pwm_us(), 1680.0);
  }
  EXPECT_TRUE(std::isnan(chain.process(std::nan(""), 0.01).tau_u_requested_us));
  // The next finite command goes through as usual.
  EXPECT_EQ(chain.process(-80.0, 0.01).pwm_us, 1500.0);
}

TEST(CommandChain, NonFiniteHoldWithRateLimitAndNonFiniteDt) {
  CommandChain chain(paper_limits(1000.0));
  const CommandOutput out = chain.process(std::nan(""), 0.01);
  EXPECT_EQ(out.pwm_us, 1580.0);
  EXPECT_EQ(out.status, CommandStatus::kNonFinite);
  // A non-finite dt allows no change rather than an unbounded one.
  EXPECT_EQ(chain.process(100.0, std::nan("")).pwm_us, 1580.0);
}

TEST(CommandChain, ResetClampsIntoTheLimitsAndValidates) {
  CommandChain chain(paper_limits(1000.0));
  chain.reset(2500.0);
  EXPECT_EQ(chain.last_pwm_us(), 2000.0);
  EXPECT_THROW(chain.reset(std::nan("")), InvalidArgument);
  ActuatorLimits bad = paper_limits();
  bad.pwm_min_us = 2000.0;
  EXPECT_THROW(CommandChain{bad}, InvalidArgument);
  bad = paper_limits(-1.0);
  EXPECT_THROW(CommandChain{bad}, InvalidArgument);
}

TEST(CommandChain, UnclippedCommandIsReportedExactlyForAntiWindup) {
  // 1580 + 0.1 - 1580 is 0.10000000000002274 in doubles; a PID reading that back would see a
  // saturation of 2e-14 us and freeze its integrator.
  CommandChain chain{ActuatorLimits{}};
  chain.reset(1580.0);
  for (double tau : {0.1, 17.942, -3.3, 123.456789}) {
    const CommandOutput out = chain.process(tau, 0.001);
    EXPECT_EQ(out.tau_u_applied_us, tau);
    EXPECT_FALSE(out.saturated);
  }
}

}  // namespace
}  // namespace duav
