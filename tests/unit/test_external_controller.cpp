// controller.type: external (include/duav/external_controller.hpp, docs/offboard.md) in virtual
// time: a scripted ControllerLink whose clock moves only when the controller waits, so that
// deadlines, holds, rejections and the failsafe are checked with exact counts.

#include <gtest/gtest.h>

#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <cmath>
#include <deque>
#include <functional>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/external_controller.hpp"
#include "duav/lcm_sinks.hpp"
#include "duav/runner.hpp"
#include "duav/status_t.hpp"

namespace duav {
namespace {

constexpr std::int64_t kMs = 1'000'000;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const std::string kConfigs = std::string(DUAV_SOURCE_DIR) + "/configs/";

/// What the scripted controller does with one request: answer after latency_ns (or not at all),
/// with a reply of its choice or a message that is not a controller_output_t.
struct Answer {
  bool silent = false;
  bool undecodable = false;
  std::int64_t latency_ns = 0;
  ControllerReply reply;
};

/// A ControllerLink on a virtual clock. `respond` sees every request (also the resends).
class ScriptedLink final : public ControllerLink {
 public:
  struct Shared {
    std::int64_t now_ns = 0;
    std::vector<ControllerRequest> sent;
    std::function<Answer(const ControllerRequest&)> respond;
    std::string peer_failure;
  };
  explicit ScriptedLink(Shared& s) : s_(s) {}

  void send(const ControllerRequest& r) override {
    s_.sent.push_back(r);
    Answer a = s_.respond(r);
    if (a.silent) return;
    queue_.push_back({s_.now_ns + a.latency_ns, a});
    std::stable_sort(queue_.begin(), queue_.end(),
                     [](const Queued& x, const Queued& y) { return x.at_ns < y.at_ns; });
  }
  Received receive(std::int64_t deadline_ns, ControllerReply& reply) override {
    if (!queue_.empty() && queue_.front().at_ns <= deadline_ns) {
      const Queued q = queue_.front();
      queue_.pop_front();
      s_.now_ns = std::max(s_.now_ns, q.at_ns);
      if (q.answer.undecodable) return Received::kUndecodable;
      reply = q.answer.reply;
      return Received::kReply;
    }
    s_.now_ns = std::max(s_.now_ns, deadline_ns);
    return Received::kNothing;
  }
  std::int64_t now_ns() const override { return s_.now_ns; }
  std::string describe() const override { return "the scripted link"; }
  std::string peer_failure() override { return s_.peer_failure; }

 private:
  struct Queued {
    std::int64_t at_ns;
    Answer answer;
  };
  Shared& s_;
  std::deque<Queued> queue_;
};

/// No answer at all: the request is lost, or the controller is gone.
Answer silence() {
  Answer a;
  a.silent = true;
  return a;
}

Answer reply(std::int64_t tick, double tau_u_us, std::int64_t latency_ns = 100'000) {
  Answer a;
  a.latency_ns = latency_ns;
  a.reply.tick = tick;
  a.reply.tau_u_us = tau_u_us;
  return a;
}

ExternalControllerParams params(ExternalControllerParams::Timing timing) {
  ExternalControllerParams p;
  p.timing = timing;
  p.timeout_s = 1.0;
  p.deadline_s = 0.0005;  // 0.5 ms of a 1 ms period
  p.hold_ticks = 3;
  p.max_abs_tau_u_us = 1000.0;
  p.initial_hold_tau_u_us = -580.0;
  return p;
}

ControllerInput input_at(std::int64_t tick) {
  ControllerInput in;
  in.t_s = 0.001 * static_cast<double>(tick);
  in.dt_s = 0.001;
  in.z_mm = 10.0 + static_cast<double>(tick);
  in.zdot_mm_s = 2.0;
  in.ref.z_mm = 20.0;
  in.ref.zdot_mm_s = 10.0;
  in.ref.zddot_mm_s2 = 0.5;
  return in;
}

std::int64_t counter(const Counters& c, const std::string& name) {
  for (const auto& [k, v] : c) {
    if (k == name) return v;
  }
  ADD_FAILURE() << "no counter " << name;
  return -1;
}

/// The scripted link's shared state and the controller's log. make() builds the controller of
/// params(timing) on the link; start() also resets it, which pings the link (tick -1).
struct Fixture {
  ScriptedLink::Shared shared;
  std::ostringstream log;
  std::unique_ptr<Controller> make(ExternalControllerParams::Timing timing) {
    return make_external_controller(params(timing), std::make_unique<ScriptedLink>(shared), log);
  }
  std::unique_ptr<Controller> start(ExternalControllerParams::Timing timing) {
    auto c = make(timing);
    c->reset();
    return c;
  }
  /// How many times tick was sent (the first send and the resends).
  std::ptrdiff_t sends_of(std::int64_t tick) const {
    return std::count_if(shared.sent.begin(), shared.sent.end(),
                         [tick](const ControllerRequest& s) { return s.tick == tick; });
  }
};

TEST(ExternalController, LockstepAppliesEachTicksReplyAndCarriesTheInputs) {
  Fixture f;
  // tau_u = 3 * tick, after 0.2 ms.
  f.shared.respond = [](const ControllerRequest& r) {
    return reply(r.tick, 3.0 * r.tick, 200'000);
  };
  auto c = f.start(ExternalControllerParams::Timing::kLockstep);  // the ping
  ASSERT_EQ(f.shared.sent.size(), 1u);
  EXPECT_EQ(f.shared.sent[0].tick, -1);
  for (std::int64_t k = 0; k < 5; ++k) {
    EXPECT_EQ(c->update(input_at(k)), 3.0 * k);
    c->on_applied(3.0 * k - 0.5);  // as if the chain clipped half a microsecond
  }
  ASSERT_EQ(f.shared.sent.size(), 6u);  // one send per tick: no resend when replies are prompt
  const ControllerRequest& r3 = f.shared.sent[4];
  EXPECT_EQ(r3.tick, 3);
  EXPECT_EQ(r3.input.z_mm, 13.0);
  EXPECT_EQ(r3.input.zdot_mm_s, 2.0);
  EXPECT_EQ(r3.input.ref.z_mm, 20.0);
  EXPECT_EQ(r3.input.ref.zdot_mm_s, 10.0);
  EXPECT_EQ(r3.input.ref.zddot_mm_s2, 0.5);
  EXPECT_EQ(r3.input.dt_s, 0.001);
  EXPECT_EQ(r3.last_tau_u_requested_us, 6.0);                // tick 2's reply
  EXPECT_EQ(r3.last_tau_u_applied_us, 5.5);                  // what the chain applied of it
  EXPECT_EQ(f.shared.sent[1].last_tau_u_requested_us, 0.0);  // tick 0: nothing before
  EXPECT_EQ(f.shared.sent[1].last_tau_u_applied_us, 0.0);
  EXPECT_EQ(f.shared.now_ns, 6 * 200'000);  // the ping and five ticks, 0.2 ms each
  EXPECT_EQ(counter(c->counters(), "external_missed_ticks"), 0);
  EXPECT_FALSE(c->faulted());
}

TEST(ExternalController, LockstepWaitsForASlowControllerResendingEvery50ms) {
  Fixture f;
  // The reply to the first send of tick 0 is lost; each send is answered 0.12 s later.
  f.shared.respond = [&](const ControllerRequest& r) {
    if (r.tick == 0 && f.sends_of(0) == 1) return silence();
    return reply(r.tick, 7.0, 120 * kMs);
  };
  auto c = f.start(ExternalControllerParams::Timing::kLockstep);
  const std::int64_t t0 = f.shared.now_ns;
  EXPECT_EQ(t0, 120 * kMs);  // the ping: sends at 0 and 50 and 100 ms, the first answer at 120
  EXPECT_EQ(c->update(input_at(0)), 7.0);
  // Tick 0 sent at t0 (lost), then every 50 ms; the send at t0+50 is answered at t0+170.
  EXPECT_EQ(f.shared.now_ns - t0, 170 * kMs);
  // The duplicate answers (ping at 170 and 220 ms, tick 0 at t0+220) are not late replies.
  EXPECT_EQ(c->update(input_at(1)), 7.0);
  EXPECT_EQ(counter(c->counters(), "external_late_replies"), 0);
  EXPECT_EQ(counter(c->counters(), "external_missed_ticks"), 0);
}

TEST(ExternalController, LockstepEndsTheRunWhenNoReplyComesWithinTheTimeout) {
  Fixture f;
  f.shared.respond = [](const ControllerRequest& r) {
    if (r.tick == 2) return silence();
    return reply(r.tick, 1.0);
  };
  auto c = f.start(ExternalControllerParams::Timing::kLockstep);
  c->update(input_at(0));
  c->update(input_at(1));
  const std::int64_t before = f.shared.now_ns;
  try {
    c->update(input_at(2));
    FAIL() << "expected duav::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no reply for tick 2"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("timeout_s"), std::string::npos) << e.what();
  }
  EXPECT_EQ(f.shared.now_ns - before, 1000 * kMs);  // exactly timeout_s
  // Sent at 0, 50, ..., 950 ms: 20 times.
  EXPECT_EQ(f.sends_of(2), 20);
}

TEST(ExternalController, AStartedControllerThatExitsEndsLockstepAtOnce) {
  Fixture f;
  f.shared.respond = [&](const ControllerRequest& r) {
    if (r.tick == 1) {
      f.shared.peer_failure = "the controller process (pid 1) exited with status 3";
      return silence();
    }
    return reply(r.tick, 1.0);
  };
  auto c = f.start(ExternalControllerParams::Timing::kLockstep);
  c->update(input_at(0));
  const std::int64_t before = f.shared.now_ns;
  EXPECT_THROW(c->update(input_at(1)), Error);
  EXPECT_EQ(f.shared.now_ns - before, 50 * kMs);  // the first wake-up, not the 1 s timeout
}

TEST(ExternalController, NoAnswerToThePingIsAnErrorBeforeTheRun) {
  Fixture f;
  f.shared.respond = [](const ControllerRequest&) { return silence(); };
  auto c = f.make(ExternalControllerParams::Timing::kDeadline);
  EXPECT_THROW(c->reset(), Error);
  EXPECT_EQ(f.shared.now_ns, 1000 * kMs);
}

TEST(ExternalController, DeadlineHoldsTheAppliedCommandThenFaults) {
  Fixture f;
  // Ticks 0-1 answered in 0.1 ms; from tick 2 on the controller answers 0.7 ms late.
  f.shared.respond = [](const ControllerRequest& r) {
    return reply(r.tick, 10.0 + r.tick, r.tick >= 2 ? 700'000 : 100'000);
  };
  auto c = f.start(ExternalControllerParams::Timing::kDeadline);
  EXPECT_EQ(c->update(input_at(0)), 10.0);
  c->on_applied(10.0);
  EXPECT_EQ(c->update(input_at(1)), 11.0);
  c->on_applied(9.0);  // the rate limit cut it
  // Ticks 2, 3, 4: misses; the held command is what the actuator applies (9), not the request.
  for (std::int64_t k = 2; k <= 4; ++k) {
    const std::int64_t start = f.shared.now_ns;
    EXPECT_EQ(c->update(input_at(k)), 9.0) << k;
    c->on_applied(9.0);
    EXPECT_EQ(f.shared.now_ns - start, 500'000) << "waits exactly the deadline";
    EXPECT_FALSE(c->faulted()) << k;  // hold_ticks = 3 consecutive misses are held
  }
  EXPECT_EQ(c->update(input_at(5)), 9.0);
  EXPECT_TRUE(c->faulted());  // the fourth
  EXPECT_NE(c->fault().find("4 consecutive ticks"), std::string::npos) << c->fault();
  EXPECT_EQ(counter(c->counters(), "external_missed_ticks"), 4);
  // Each late reply (tick 2 at +0.7 ms) arrives during a later tick's wait and is counted late.
  EXPECT_EQ(counter(c->counters(), "external_late_replies"), 3);
  EXPECT_EQ(counter(c->counters(), "external_rejected_replies"), 0);
}

TEST(ExternalController, AValidReplyEndsTheRunOfMisses) {
  Fixture f;
  f.shared.respond = [](const ControllerRequest& r) {
    if (r.tick == 1 || r.tick == 2 || r.tick == 3 || r.tick == 5) return silence();
    return reply(r.tick, 5.0);
  };
  auto c = f.start(ExternalControllerParams::Timing::kDeadline);
  for (std::int64_t k = 0; k < 8; ++k) {
    c->update(input_at(k));
    c->on_applied(5.0);
  }
  EXPECT_FALSE(c->faulted());  // at most 3 in a row
  EXPECT_EQ(counter(c->counters(), "external_missed_ticks"), 4);
}

TEST(ExternalController, BadRepliesAreCountedAndNeverApplied) {
  Fixture f;
  f.shared.respond = [](const ControllerRequest& r) {
    switch (r.tick) {
      case 1:
        return reply(r.tick + 5, 123.0);  // a tick never asked
      case 2:
        return reply(r.tick, kNaN);
      case 3:
        return reply(r.tick, 1.0e6);  // beyond max_abs_tau_u_us
      case 4: {
        Answer a;
        a.undecodable = true;  // another type on the reply channel
        return a;
      }
      case 5:
        return reply(r.tick, -std::numeric_limits<double>::infinity());
      default:
        return reply(r.tick, 20.0);
    }
  };
  auto c = f.start(ExternalControllerParams::Timing::kDeadline);
  EXPECT_EQ(c->update(input_at(0)), 20.0);
  c->on_applied(20.0);
  // Every bad reply is a miss: ticks 1-5 hold tick 0's applied command; the fourth in a row
  // (tick 4, hold_ticks 3) faults.
  for (std::int64_t k = 1; k <= 5; ++k) {
    EXPECT_EQ(c->update(input_at(k)), 20.0) << k;
    c->on_applied(20.0);
  }
  EXPECT_EQ(counter(c->counters(), "external_rejected_replies"), 5);
  EXPECT_EQ(counter(c->counters(), "external_missed_ticks"), 5);
  EXPECT_TRUE(c->faulted());
  EXPECT_NE(f.log.str().find("tick 1: rejected a reply for tick 6"), std::string::npos)
      << f.log.str();
  EXPECT_NE(f.log.str().find("tick 2: rejected a non-finite tau_u"), std::string::npos);
  EXPECT_NE(f.log.str().find("tick 3: rejected tau_u 1e+06 us"), std::string::npos);
  EXPECT_NE(f.log.str().find("tick 4: rejected a message that is not a controller_output_t"),
            std::string::npos);
}

TEST(ExternalController, LockstepRejectsABadReplyWithoutWaitingForAnother) {
  Fixture f;
  f.shared.respond = [](const ControllerRequest& r) {
    return reply(r.tick, r.tick == 1 ? kNaN : 4.0);
  };
  auto c = f.start(ExternalControllerParams::Timing::kLockstep);
  c->update(input_at(0));
  c->on_applied(4.0);
  const std::int64_t start = f.shared.now_ns;
  EXPECT_EQ(c->update(input_at(1)), 4.0);  // held
  EXPECT_EQ(f.shared.now_ns - start, 100'000);
  EXPECT_EQ(counter(c->counters(), "external_rejected_replies"), 1);
  EXPECT_EQ(counter(c->counters(), "external_missed_ticks"), 1);
}

TEST(ExternalController, BeforeAnyReplyAMissHoldsTheEscMinimum) {
  Fixture f;
  f.shared.respond = [](const ControllerRequest& r) {
    if (r.tick >= 0) return silence();
    return reply(r.tick, 0.0);
  };
  auto c = f.start(ExternalControllerParams::Timing::kDeadline);
  EXPECT_EQ(c->update(input_at(0)), -580.0);  // initial_hold_tau_u_us
}

/// The built-in PID behind the scripted link: it sees only what the wire carries.
Answer remote_pid(Controller& pid, const ControllerRequest& r) {
  if (r.tick < 0) return reply(r.tick, 0.0);
  if (r.tick == 0) {
    pid.reset();
  } else {
    pid.on_applied(r.last_tau_u_applied_us);
  }
  return reply(r.tick, pid.update(r.input), 50'000);
}

/// Records what reached the actuator.
class CommandLog final : public TelemetrySink {
 public:
  void on_run_start(const RunInfo&) override {}
  void on_tick(const TickRecord& t) override {
    requested.push_back(t.command.tau_u_requested_us);
    pwm.push_back(t.command.pwm_us);
    phases.push_back(t.phase);
  }
  void on_phase(const PhaseEvent& e) override {
    phase_changes.emplace_back(e.phase, e.message);
    phase_counters.push_back(e.controller_counters);
  }
  void on_run_end(const RunSummary&) override {}
  std::vector<double> requested, pwm;
  std::vector<RunPhase> phases;
  std::vector<std::pair<RunPhase, std::string>> phase_changes;
  std::vector<Counters> phase_counters;  ///< the controller's, at each phase change
};

RunSummary fly(const ExperimentConfig& cfg, Controller& controller, CommandLog* log = nullptr,
               TelemetrySink* also = nullptr) {
  auto process = make_simulated_process(cfg);
  auto reference = make_reference(cfg.reference);
  ExperimentOptions options = make_experiment_options(cfg, RunSettings{});
  options.sink_decimation = 1;  // every tick, so that the log is indexed by tick
  Experiment exp(*process, controller, *reference, CommandChain(cfg.actuator),
                 VelocityEstimator(cfg.estimator), options);
  if (log) exp.add_sink(log);
  if (also) exp.add_sink(also);
  return exp.run(RunInfo{}).summary;
}

/// sim_pid.yaml holding 100 mm for duration_s, on RK4.
ExperimentConfig pid_hover(int duration_s) {
  return load_config(kConfigs + "sim_pid.yaml",
                     {"run.duration_s=" + std::to_string(duration_s), "reference.type=hold",
                      "reference.z_mm=100", "integrator.method=rk4"});
}

// The wire carries enough for the built-in PID's conditional anti-windup: with the ESC capped at
// 1650 us the command saturates for seconds, and the remote PID still flies bit for bit the same.
TEST(ExternalControllerLoop, TheRemotePidReproducesTheBuiltInOneExactlyThroughSaturation) {
  const ExperimentConfig cfg = load_config(
      kConfigs + "sim_pid.yaml",
      {"run.duration_s=30", "reference.type=step", "reference.z0_mm=0", "reference.height_mm=300",
       "reference.t_step_s=1", "actuator.pwm_max_us=1650", "integrator.method=rk4"});
  auto builtin = make_controller(cfg.controller);
  const RunSummary a = fly(cfg, *builtin);
  ASSERT_GT(a.overall.time_saturated_s, 1.0);

  Fixture f;
  auto pid = make_controller(cfg.controller);
  f.shared.respond = [&](const ControllerRequest& r) { return remote_pid(*pid, r); };
  auto external = f.make(ExternalControllerParams::Timing::kLockstep);
  const RunSummary b = fly(cfg, *external);
  EXPECT_EQ(b.outcome, "completed");
  EXPECT_EQ(b.overall.rmse_mm, a.overall.rmse_mm);
  EXPECT_EQ(b.overall.time_saturated_s, a.overall.time_saturated_s);
  EXPECT_EQ(counter(b.counters, "external_missed_ticks"), 0);
}

// A controller that stops answering mid-flight in deadline timing: the loop holds its last
// command for hold_ticks ticks, then lands through the failsafe; a bad reply never reaches the
// actuator.
TEST(ExternalControllerLoop, AControllerThatStopsAnsweringIsHeldThenLandedInFailsafe) {
  const ExperimentConfig cfg = pid_hover(10);
  Fixture f;
  auto pid = make_controller(cfg.controller);
  f.shared.respond = [&](const ControllerRequest& r) {
    if (r.tick == 1000) return reply(r.tick, 5.0e4);  // out of range: rejected
    if (r.tick == 1001) return reply(r.tick, kNaN);   // rejected
    if (r.tick >= 3000) return silence();             // the controller is gone
    return remote_pid(*pid, r);
  };
  auto external = f.make(ExternalControllerParams::Timing::kDeadline);
  CommandLog log;
  const RunSummary s = fly(cfg, *external, &log);
  EXPECT_EQ(s.outcome.rfind("aborted: external controller: no valid reply for 4 consecutive", 0),
            0u)
      << s.outcome;
  EXPECT_EQ(counter(s.counters, "external_missed_ticks"), 2 + 4);
  EXPECT_EQ(counter(s.counters, "external_rejected_replies"), 2);
  ASSERT_GT(log.requested.size(), 3004u);
  // Ticks 1000-1001 and 3000-3003 requested the held applied command of the tick before.
  EXPECT_EQ(log.requested[1000], log.requested[999]);
  EXPECT_EQ(log.requested[1001], log.requested[999]);
  for (std::size_t k = 3000; k <= 3003; ++k) EXPECT_EQ(log.requested[k], log.requested[2999]);
  for (double tau : log.requested) EXPECT_TRUE(std::isfinite(tau) && std::fabs(tau) < 1000.0);
  // Failsafe at tick 3003 (the fourth miss): its command is never sent, the descent
  // (duav/descent.hpp) records it with its own first command, lands and ends at the ESC minimum.
  EXPECT_EQ(log.phases[3002], RunPhase::kRunning);
  EXPECT_EQ(log.phases[3003], RunPhase::kLanding);
  ASSERT_GE(log.phase_changes.size(), 3u);
  EXPECT_EQ(log.phase_changes[1].first, RunPhase::kFailsafe);
  EXPECT_EQ(log.pwm.back(), cfg.actuator.pwm_min_us);
}

/// The status_t messages of a run, in order.
struct StatusLog {
  void handle(const lcm::ReceiveBuffer*, const std::string&, const status_t* m) {
    messages.push_back(*m);
  }
  std::vector<status_t> messages;
};

// Every status_t carries the external controller's counts at its phase change (issue 17): a user
// watching DUAV_STATUS sees the misses that led to the failsafe, as summary.json counts them.
TEST(ExternalControllerLoop, StatusCarriesTheMissedLateAndRejectedCountsAtEachPhaseChange) {
  const ExperimentConfig cfg = pid_hover(5);
  Fixture f;
  auto pid = make_controller(cfg.controller);
  f.shared.respond = [&](const ControllerRequest& r) {
    if (r.tick == 1000) return reply(r.tick, 5.0e4);  // out of range: rejected, a miss
    if (r.tick >= 2000) return silence();             // the controller is gone
    Answer a = remote_pid(*pid, r);
    // 0.7 ms after its publish, past the 0.5 ms deadline: a miss, and a late reply once it
    // arrives (during tick 1504's wait, after the replies of ticks 1501-1504 at 0.05 ms each).
    if (r.tick == 1500) a.latency_ns = 700'000;
    return a;
  };
  auto external = f.make(ExternalControllerParams::Timing::kDeadline);

  lcm::LCM bus("memq://");
  ASSERT_TRUE(bus.good());
  StatusLog statuses;
  bus.subscribe(kChannelStatus, &StatusLog::handle, &statuses);
  TelemetryParams telemetry;
  telemetry.rate_hz = 10.0;  // the ticks are not what this test reads
  auto publisher = make_lcm_publisher(bus.getUnderlyingLCM(), telemetry);
  const RunSummary s = fly(cfg, *external, nullptr, publisher.get());
  publisher.reset();  // sends what is queued
  while (bus.handleTimeout(0) > 0) {
  }

  // Misses: tick 1000 (rejected), 1500 (late), then 2000-2003, the fourth of which faults
  // (hold_ticks 3).
  EXPECT_EQ(s.outcome.rfind("aborted: external controller: no valid reply for 4 consecutive", 0),
            0u)
      << s.outcome;
  EXPECT_EQ(counter(s.counters, kExternalMissedTicks), 1 + 1 + 4);
  EXPECT_EQ(counter(s.counters, kExternalLateReplies), 1);
  EXPECT_EQ(counter(s.counters, kExternalRejectedReplies), 1);

  const std::vector<std::int8_t> phases = {status_t::PHASE_RUNNING, status_t::PHASE_FAILSAFE,
                                           status_t::PHASE_LANDING, status_t::PHASE_DONE};
  ASSERT_EQ(statuses.messages.size(), phases.size());
  for (std::size_t i = 0; i < phases.size(); ++i) {
    const status_t& m = statuses.messages[i];
    EXPECT_EQ(m.phase, phases[i]) << i;
    // At the start nothing has been missed; from the failsafe on, the counts of the summary (the
    // descent no longer asks the controller).
    const bool start = i == 0;
    EXPECT_EQ(m.external_missed_ticks, start ? 0 : 6) << m.phase_name;
    EXPECT_EQ(m.external_late_replies, start ? 0 : 1) << m.phase_name;
    EXPECT_EQ(m.external_rejected_replies, start ? 0 : 1) << m.phase_name;
  }
  EXPECT_DOUBLE_EQ(statuses.messages[1].t_s, 2.003);  // the fourth miss of the silence
}

TEST(ExternalControllerConfig, KeysAreValidatedOnceWithTheirDefaultsFromTheActuator) {
  const ExperimentConfig cfg = load_config(
      kConfigs + "sim_offboard_pid.yaml", {"actuator.pwm_min_us=1100", "actuator.pwm_max_us=1900"});
  EXPECT_EQ(cfg.controller.kind, ControllerParams::Kind::kExternal);
  const ExternalControllerParams& p = cfg.controller.external;
  EXPECT_EQ(p.command, (std::vector<std::string>{"python3", "examples/offboard_pid.py"}));
  EXPECT_EQ(p.max_abs_tau_u_us, 80000.0);
  EXPECT_EQ(p.initial_hold_tau_u_us, 1100.0 - 1580.0);
  EXPECT_EQ(p.hold_ticks, 10);
  EXPECT_EQ(p.timing, ExternalControllerParams::Timing::kAuto);

  const std::vector<std::pair<std::string, std::string>> bad = {
      {"controller.external.timing=soon", "timing"},
      {"controller.external.hold_ticks=-1", "hold_ticks"},
      {"controller.external.timeout_s=0", "timeout_s"},
      {"controller.external.lcm_url=udpm://239.255.76.67:7667?ttl=1", "lcm_url"},
      {"controller.external.command=python3", "command"},
      {"controller.external.chanel=X", "chanel"},
  };
  for (const auto& [set, key] : bad) {
    try {
      load_config(kConfigs + "sim_offboard_pid.yaml", {set});
      ADD_FAILURE() << "accepted " << set;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace duav
