// LCM telemetry: every duav message type published over memq:// and written to an LCM log, decoded
// again with the generated C++ types, every field compared with the hand-made events.

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <lcm/lcm.h>
#include <lcm/lcm-cpp.hpp>

#include "duav/command_t.hpp"
#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/gains_t.hpp"
#include "duav/lcm_sinks.hpp"
#include "duav/output.hpp"
#include "duav/run_info_t.hpp"
#include "duav/runner.hpp"
#include "duav/state_t.hpp"
#include "duav/status_t.hpp"
#include "duav/summary_t.hpp"

namespace duav {
namespace {

struct RawMessage {
  std::string channel;
  std::int64_t timestamp = 0;
  std::vector<std::uint8_t> data;
};

/// Every message seen on an LCM instance, in arrival order.
class Recorder {
 public:
  void handle(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
    const auto* bytes = static_cast<const std::uint8_t*>(rbuf->data);
    messages.push_back({channel, rbuf->recv_utime, {bytes, bytes + rbuf->data_size}});
  }
  std::vector<RawMessage> messages;
};

template <class Message>
Message decode(const RawMessage& raw) {
  Message msg;
  const int size = static_cast<int>(raw.data.size());
  EXPECT_EQ(msg.decode(raw.data.data(), 0, size), size) << "on " << raw.channel;
  return msg;
}

// --- The events of a short, hand-made PID run in simulation -------------------------------------

RunInfo make_run_info() {
  RunInfo info;
  info.run_id = "pid-trapezoid-42";
  info.controller = "pid";
  info.config_text = "controller: pid\npid:\n  kp_us_per_mm: 2.809\n";
  info.seed = 0xFFFFFFFFFFFFFFF0ull;  // above INT64_MAX: must survive as the same 64 bits
  info.version = "0.1.0";
  info.sample_time_s = 0.001;
  info.utime_is_wall_clock = false;
  info.start_wall_time_us = 1'700'000'000'123'456;
  return info;
}

/// Tick k of a PID run: the values are arbitrary but distinct so that a swapped field shows.
TickRecord make_tick(std::int64_t k, double t_s) {
  TickRecord r;
  r.tick = k;
  r.t_s = t_s;
  r.wall_time_us = 1'700'000'000'500'000 + 1000 * k;
  r.ref = {10.0 * t_s, 10.0, 0.0};     // the first ramp of eq. (31)
  r.tracked = {9.0 * t_s, 9.5, 0.25};  // the same ramp behind a prefilter
  r.meas.t_s = t_s;
  r.meas.z_mm = 1.25 + k;
  r.meas.z_true_mm = 1.0 + k;
  r.meas.zdot_true_mm_s = 2.5 + k;
  r.meas.applied_pwm_us = 1580.5 + k;
  r.meas.status = k == 1 ? SampleStatus::kStale : SampleStatus::kOk;
  r.zdot_estimate_mm_s = 2.25 + k;
  r.error_mm = r.meas.z_true_mm - r.ref.z_mm;         // e = z - z_d, eq. (4)
  r.control_error_mm = r.meas.z_mm - r.tracked.z_mm;  // what the controller sees
  r.command.tau_u_requested_us = 600.0 + k;
  r.command.tau_u_applied_us = 420.0;  // clipped at pwm_max 2000 = 1580 + 420
  r.command.pwm_us = 2000.0;
  r.command.saturated = true;
  r.command.rate_limited = k == 1;
  r.command.status = k == 1 ? CommandStatus::kRateLimited : CommandStatus::kSaturated;
  r.gains.kp = 2.809;  // Table 3
  r.gains.ki = 0.118;
  r.gains.kd = 4.858;
  r.gains.integral = -0.5 * (k + 1);
  r.phase = RunPhase::kRunning;
  return r;
}

RunSummary make_summary() {
  RunSummary s;
  s.run_id = "pid-trapezoid-42";
  s.controller = "pid";
  s.overall = {280001, 280.0, 12.72049, 9.5, 41.0, 2660.0, 3.1e5, 7.7e7, 410.0, 1.2e4, 3.5};
  s.segments = {{{0.0, 30.0, "ramp"},
                 {30000, 30.0, 20.5, 18.0, 41.0, 540.0, 8.1e3, 5.0e6, 395.0, 900.0, 3.5}},
                {{30.0, 60.0, "hold"},
                 {30000, 30.0, 4.25, 3.0, 9.0, 90.0, 4.0e3, 1.1e6, 180.0, 1500.0, 0.0}}};
  s.counters = {{"cvode_steps", 123456}, {"rhs_evals", 234567}};
  s.final_phase = RunPhase::kDone;
  s.outcome = "completed";
  s.wall_time_s = 1.75;
  s.ticks = 280001;
  return s;
}

/// The run a sink sees: start, two ticks, a phase change, end.
void feed(TelemetrySink& sink, const RunInfo& info) {
  sink.on_run_start(info);
  sink.on_tick(make_tick(0, 0.0));
  // 2999.6 us rounds to 3000: utime is round(t_s * 1e6), not a truncation.
  sink.on_tick(make_tick(1, 0.0029996));
  // A built-in controller has no counters: status_t's external counts are 0.
  sink.on_phase(PhaseEvent{RunPhase::kDone, "reference finished", 280.0, {}});
  sink.on_run_end(make_summary());
}

// --- Field-by-field checks, shared by the bus and the log ---------------------------------------

void expect_run_info(const run_info_t& m, const RunInfo& info, std::int64_t utime) {
  EXPECT_EQ(m.utime, utime);
  EXPECT_EQ(m.run_id, info.run_id);
  EXPECT_EQ(m.controller, "pid");
  EXPECT_EQ(m.config_yaml, info.config_text);
  EXPECT_EQ(static_cast<std::uint64_t>(m.seed), 0xFFFFFFFFFFFFFFF0ull);
  EXPECT_EQ(m.seed, -16);  // the same bits read as two's complement
  EXPECT_EQ(m.version, "0.1.0");
  EXPECT_DOUBLE_EQ(m.sample_time_s, 0.001);
  EXPECT_EQ(m.utime_is_wall_clock, info.utime_is_wall_clock);
  EXPECT_EQ(m.start_wall_time_us, 1'700'000'000'123'456);
}

void expect_state(const state_t& m, std::int64_t k, double t_s, std::int64_t utime) {
  EXPECT_EQ(m.utime, utime);
  EXPECT_EQ(m.tick, k);
  EXPECT_DOUBLE_EQ(m.t_s, t_s);
  EXPECT_DOUBLE_EQ(m.z_mm, 1.0 + k);
  EXPECT_DOUBLE_EQ(m.zdot_mm_s, 2.5 + k);
  EXPECT_DOUBLE_EQ(m.z_d_mm, 10.0 * t_s);
  EXPECT_DOUBLE_EQ(m.zdot_d_mm_s, 10.0);
  EXPECT_DOUBLE_EQ(m.zddot_d_mm_s2, 0.0);
  EXPECT_DOUBLE_EQ(m.z_cmd_mm, 9.0 * t_s);
  EXPECT_DOUBLE_EQ(m.zdot_cmd_mm_s, 9.5);
  EXPECT_DOUBLE_EQ(m.zddot_cmd_mm_s2, 0.25);
  EXPECT_DOUBLE_EQ(m.error_mm, 1.0 + k - 10.0 * t_s);
  EXPECT_DOUBLE_EQ(m.control_error_mm, 1.25 + k - 9.0 * t_s);
  EXPECT_DOUBLE_EQ(m.z_measured_mm, 1.25 + k);
  EXPECT_DOUBLE_EQ(m.zdot_estimate_mm_s, 2.25 + k);
  EXPECT_EQ(m.mode, status_t::PHASE_RUNNING);
  EXPECT_EQ(m.sample_status, k == 1 ? state_t::SAMPLE_STALE : state_t::SAMPLE_OK);
}

void expect_command(const command_t& m, std::int64_t k, std::int64_t utime) {
  EXPECT_EQ(m.utime, utime);
  EXPECT_EQ(m.tick, k);
  EXPECT_DOUBLE_EQ(m.tau_u_requested_us, 600.0 + k);
  EXPECT_DOUBLE_EQ(m.tau_u_applied_us, 420.0);
  EXPECT_DOUBLE_EQ(m.tau_esc_us, 2000.0);
  EXPECT_DOUBLE_EQ(m.applied_pwm_us, 1580.5 + k);
  EXPECT_TRUE(m.saturated);
  EXPECT_EQ(m.rate_limited, k == 1);
  EXPECT_EQ(m.status, k == 1 ? command_t::STATUS_RATE_LIMITED : command_t::STATUS_SATURATED);
}

void expect_gains(const gains_t& m, std::int64_t k, std::int64_t utime) {
  EXPECT_EQ(m.utime, utime);
  EXPECT_EQ(m.tick, k);
  EXPECT_EQ(m.controller, "pid");
  EXPECT_DOUBLE_EQ(m.kp, 2.809);
  EXPECT_DOUBLE_EQ(m.ki, 0.118);
  EXPECT_DOUBLE_EQ(m.kd, 4.858);
  EXPECT_DOUBLE_EQ(m.integral, -0.5 * (k + 1));
  // A PID has no sliding variable, no k/delta and no fuzzy memberships: NaN on the wire too.
  EXPECT_TRUE(std::isnan(m.sigma));
  EXPECT_TRUE(std::isnan(m.k));
  EXPECT_TRUE(std::isnan(m.delta));
  EXPECT_TRUE(std::isnan(m.tau_v_mm_s2));
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(std::isnan(m.mu_k[i]));
    EXPECT_TRUE(std::isnan(m.mu_delta[i]));
  }
}

void expect_status(const status_t& m, std::int64_t utime) {
  EXPECT_EQ(m.utime, utime);
  EXPECT_DOUBLE_EQ(m.t_s, 280.0);
  EXPECT_EQ(m.phase, status_t::PHASE_DONE);
  EXPECT_EQ(m.phase_name, "done");
  EXPECT_EQ(m.message, "reference finished");
  EXPECT_EQ(m.external_missed_ticks, 0);
  EXPECT_EQ(m.external_late_replies, 0);
  EXPECT_EQ(m.external_rejected_replies, 0);
}

void expect_summary(const summary_t& m, std::int64_t utime) {
  const RunSummary s = make_summary();
  EXPECT_EQ(m.utime, utime);
  EXPECT_EQ(m.run_id, s.run_id);
  EXPECT_EQ(m.controller, "pid");
  EXPECT_EQ(m.outcome, "completed");
  EXPECT_EQ(m.final_phase, status_t::PHASE_DONE);
  EXPECT_EQ(m.ticks, 280001);
  EXPECT_DOUBLE_EQ(m.wall_time_s, 1.75);
  EXPECT_EQ(m.samples, 280001);
  EXPECT_DOUBLE_EQ(m.duration_s, 280.0);
  EXPECT_DOUBLE_EQ(m.rmse_mm, 12.72049);
  EXPECT_DOUBLE_EQ(m.mae_mm, 9.5);
  EXPECT_DOUBLE_EQ(m.max_abs_error_mm, 41.0);
  EXPECT_DOUBLE_EQ(m.iae_mm_s, 2660.0);
  EXPECT_DOUBLE_EQ(m.itae_mm_s2, 3.1e5);
  EXPECT_DOUBLE_EQ(m.control_effort_us2_s, 7.7e7);
  EXPECT_DOUBLE_EQ(m.mean_abs_tau_u_us, 410.0);
  EXPECT_DOUBLE_EQ(m.chattering_us, 1.2e4);
  EXPECT_DOUBLE_EQ(m.time_saturated_s, 3.5);
  ASSERT_EQ(m.num_segments, 2);
  EXPECT_EQ(m.segment_kind, (std::vector<std::string>{"ramp", "hold"}));
  EXPECT_EQ(m.segment_start_s, (std::vector<double>{0.0, 30.0}));
  EXPECT_EQ(m.segment_end_s, (std::vector<double>{30.0, 60.0}));
  EXPECT_EQ(m.segment_samples, (std::vector<std::int64_t>{30000, 30000}));
  EXPECT_EQ(m.segment_duration_s, (std::vector<double>{30.0, 30.0}));
  EXPECT_EQ(m.segment_rmse_mm, (std::vector<double>{20.5, 4.25}));
  EXPECT_EQ(m.segment_mae_mm, (std::vector<double>{18.0, 3.0}));
  EXPECT_EQ(m.segment_max_abs_error_mm, (std::vector<double>{41.0, 9.0}));
  EXPECT_EQ(m.segment_iae_mm_s, (std::vector<double>{540.0, 90.0}));
  EXPECT_EQ(m.segment_itae_mm_s2, (std::vector<double>{8.1e3, 4.0e3}));
  EXPECT_EQ(m.segment_control_effort_us2_s, (std::vector<double>{5.0e6, 1.1e6}));
  EXPECT_EQ(m.segment_mean_abs_tau_u_us, (std::vector<double>{395.0, 180.0}));
  EXPECT_EQ(m.segment_chattering_us, (std::vector<double>{900.0, 1500.0}));
  EXPECT_EQ(m.segment_time_saturated_s, (std::vector<double>{3.5, 0.0}));
  ASSERT_EQ(m.num_counters, 2);
  EXPECT_EQ(m.counter_name, (std::vector<std::string>{"cvode_steps", "rhs_evals"}));
  EXPECT_EQ(m.counter_value, (std::vector<std::int64_t>{123456, 234567}));
}

/// The nine messages of feed() with a simulation time base: channels in order, every field.
void expect_simulation_run(const std::vector<RawMessage>& got, const std::string& prefix) {
  const std::vector<std::string> channels = {"DUAV_RUN_INFO", "DUAV_STATE",  "DUAV_COMMAND",
                                             "DUAV_GAINS",    "DUAV_STATE",  "DUAV_COMMAND",
                                             "DUAV_GAINS",    "DUAV_STATUS", "DUAV_SUMMARY"};
  ASSERT_EQ(got.size(), channels.size());
  for (std::size_t i = 0; i < channels.size(); ++i) {
    EXPECT_EQ(got[i].channel, prefix + channels[i]) << "message " << i;
  }
  const RunInfo info = make_run_info();
  expect_run_info(decode<run_info_t>(got[0]), info, 0);
  expect_state(decode<state_t>(got[1]), 0, 0.0, 0);
  expect_command(decode<command_t>(got[2]), 0, 0);
  expect_gains(decode<gains_t>(got[3]), 0, 0);
  expect_state(decode<state_t>(got[4]), 1, 0.0029996, 3000);
  expect_command(decode<command_t>(got[5]), 1, 3000);
  expect_gains(decode<gains_t>(got[6]), 1, 3000);
  expect_status(decode<status_t>(got[7]), 280'000'000);
  // In simulation the summary carries the time of the run's last event.
  expect_summary(decode<summary_t>(got[8]), 280'000'000);
}

void dispatch_all(lcm::LCM& lcm) {
  while (lcm.handleTimeout(0) > 0) {
  }
}

// --- Tests ---------------------------------------------------------------------------------------

TEST(LcmPublisher, EveryTypeCrossesMemqWithItsFieldsIntact) {
  lcm::LCM bus("memq://");
  ASSERT_TRUE(bus.good());
  Recorder recorder;
  bus.subscribe(".*", &Recorder::handle, &recorder);
  TelemetryParams params;
  params.channel_prefix = "RUN7_";  // two runs on one bus are told apart by the prefix
  auto sink = make_lcm_publisher(bus.getUnderlyingLCM(), params);
  feed(*sink, make_run_info());
  dispatch_all(bus);
  expect_simulation_run(recorder.messages, "RUN7_");
}

TEST(LcmPublisher, StatusCarriesTheExternalControllersCountsByName) {
  lcm::LCM bus("memq://");
  Recorder recorder;
  bus.subscribe("DUAV_STATUS", &Recorder::handle, &recorder);
  auto sink = make_lcm_publisher(bus.getUnderlyingLCM(), TelemetryParams{});
  RunInfo info = make_run_info();
  info.controller = "external";
  sink->on_run_start(info);
  // Found by name, in any order, among counters of other meaning.
  sink->on_phase(PhaseEvent{RunPhase::kFailsafe,
                            "external controller: no valid reply for 11 consecutive ticks",
                            12.5,
                            {{"external_rejected_replies", 3},
                             {"something_else", 99},
                             {"external_missed_ticks", 17},
                             {"external_late_replies", 5}}});
  sink.reset();
  dispatch_all(bus);
  ASSERT_EQ(recorder.messages.size(), 1u);
  const status_t m = decode<status_t>(recorder.messages[0]);
  EXPECT_EQ(m.utime, 12'500'000);
  EXPECT_EQ(m.phase, status_t::PHASE_FAILSAFE);
  EXPECT_EQ(m.message, "external controller: no valid reply for 11 consecutive ticks");
  EXPECT_EQ(m.external_missed_ticks, 17);
  EXPECT_EQ(m.external_late_replies, 5);
  EXPECT_EQ(m.external_rejected_replies, 3);
}

TEST(LcmPublisher, RigRunsStampEveryMessageWithTheWallClock) {
  lcm::LCM bus("memq://");
  Recorder recorder;
  bus.subscribe("DUAV_.*", &Recorder::handle, &recorder);
  auto sink = make_lcm_publisher(bus.getUnderlyingLCM(), TelemetryParams{});
  RunInfo info = make_run_info();
  info.utime_is_wall_clock = true;
  sink->on_run_start(info);
  sink->on_tick(make_tick(3, 0.003));
  sink.reset();  // publishing runs on the sink's thread; closing the sink sends what is queued
  dispatch_all(bus);
  ASSERT_EQ(recorder.messages.size(), 4u);
  EXPECT_EQ(decode<run_info_t>(recorder.messages[0]).utime, info.start_wall_time_us);
  const std::int64_t tick_wall_us = 1'700'000'000'503'000;  // make_tick: base + 1000 * k
  EXPECT_EQ(decode<state_t>(recorder.messages[1]).utime, tick_wall_us);
  EXPECT_EQ(decode<command_t>(recorder.messages[2]).utime, tick_wall_us);
  EXPECT_EQ(decode<gains_t>(recorder.messages[3]).utime, tick_wall_us);
}

TEST(LcmPublisher, FsmfcGainsAndMembershipsArePublished) {
  lcm::LCM bus("memq://");
  Recorder recorder;
  bus.subscribe("DUAV_GAINS", &Recorder::handle, &recorder);
  auto sink = make_lcm_publisher(bus.getUnderlyingLCM(), TelemetryParams{});
  RunInfo info = make_run_info();
  info.controller = "fsmfc";
  sink->on_run_start(info);
  TickRecord tick = make_tick(5, 0.005);
  tick.gains = ControllerTelemetry{};
  // The sink carries whatever the scheduler computed; the values are consistent with eq. (27)-(28)
  // and Table 3's weights so that the message reads as a real F-SMFC tick.
  tick.gains.sigma = -12.5;
  tick.gains.integral = 0.75;
  tick.gains.k = 12.785;        // eq. (28) with mu = (0.5, 0.5, 0): (12.65 + 12.92) / 2
  tick.gains.delta = 0.003375;  // eq. (27), mu = (0.25, 0.75, 0): 0.25*0.003 + 0.75*0.0035
  tick.gains.mu_k = {0.5, 0.5, 0.0};
  tick.gains.mu_delta = {0.25, 0.75, 0.0};
  tick.gains.tau_v = 3.5;
  sink->on_tick(tick);
  sink.reset();
  dispatch_all(bus);
  ASSERT_EQ(recorder.messages.size(), 1u);
  const gains_t m = decode<gains_t>(recorder.messages[0]);
  EXPECT_EQ(m.controller, "fsmfc");
  EXPECT_DOUBLE_EQ(m.sigma, -12.5);
  EXPECT_DOUBLE_EQ(m.integral, 0.75);
  EXPECT_DOUBLE_EQ(m.k, 12.785);
  EXPECT_DOUBLE_EQ(m.delta, 0.003375);
  EXPECT_EQ(std::vector<double>(m.mu_k, m.mu_k + 3), (std::vector<double>{0.5, 0.5, 0.0}));
  EXPECT_EQ(std::vector<double>(m.mu_delta, m.mu_delta + 3),
            (std::vector<double>{0.25, 0.75, 0.0}));
  EXPECT_DOUBLE_EQ(m.tau_v_mm_s2, 3.5);
  EXPECT_TRUE(std::isnan(m.kp));
}

TEST(LcmPublisher, ReachableBusGivesNoWarning) {
  TelemetryParams params;
  params.lcm_url = "memq://";
  std::ostringstream warnings;
  auto sink = make_lcm_publisher(params, warnings);
  feed(*sink, make_run_info());
  EXPECT_EQ(warnings.str(), "");
}

TEST(LcmPublisher, UnreachableBusWarnsOnceWithTheFixAndDropsSilently) {
  TelemetryParams params;
  params.lcm_url = "nosuchprovider://";  // lcm_create fails, as it does without a route
  std::ostringstream warnings;
  auto sink = make_lcm_publisher(params, warnings);
  ASSERT_NE(sink, nullptr);
  const std::string first = warnings.str();
  EXPECT_NE(first.find("nosuchprovider://"), std::string::npos) << first;
  EXPECT_NE(first.find("ip route add 224.0.0.0/4 dev lo"), std::string::npos) << first;
  EXPECT_NE(first.find("ttl=0"), std::string::npos) << first;
  EXPECT_NO_THROW(feed(*sink, make_run_info()));
  EXPECT_NO_THROW(feed(*sink, make_run_info()));
  EXPECT_EQ(warnings.str(), first) << "one warning, then silence";
}

TEST(LcmPublisher, PublishFalseNeitherConnectsNorWarns) {
  TelemetryParams params;
  params.publish = TelemetryParams::Publish::kNever;
  params.lcm_url = "nosuchprovider://";  // would warn if it were tried
  std::ostringstream warnings;
  auto sink = make_lcm_publisher(params, warnings);
  EXPECT_NO_THROW(feed(*sink, make_run_info()));
  EXPECT_EQ(warnings.str(), "");
}

TEST(LcmPublisher, UrlFallsBackToTheEnvironmentThenToLcmsDefault) {
  TelemetryParams params;
  const char* saved = std::getenv("LCM_DEFAULT_URL");
  const std::string saved_value = saved ? saved : "";
  ::unsetenv("LCM_DEFAULT_URL");
  EXPECT_EQ(resolve_lcm_url(params), "udpm://239.255.76.67:7667?ttl=0");
  ::setenv("LCM_DEFAULT_URL", "udpm://239.255.76.68:7668?ttl=0", 1);
  EXPECT_EQ(resolve_lcm_url(params), "udpm://239.255.76.68:7668?ttl=0");
  params.lcm_url = "memq://";
  EXPECT_EQ(resolve_lcm_url(params), "memq://");
  if (saved) {
    ::setenv("LCM_DEFAULT_URL", saved_value.c_str(), 1);
  } else {
    ::unsetenv("LCM_DEFAULT_URL");
  }
}

std::string temp_path(const std::string& name) {
  return ::testing::TempDir() + "duav_test_telemetry_" + std::to_string(::getpid()) + "_" + name;
}

std::vector<RawMessage> read_log(const std::string& path) {
  lcm::LogFile log(path, "r");
  EXPECT_TRUE(log.good()) << path;
  std::vector<RawMessage> events;
  if (!log.good()) return events;
  while (const lcm::LogEvent* e = log.readNextEvent()) {
    const auto* bytes = static_cast<const std::uint8_t*>(e->data);
    events.push_back({e->channel, e->timestamp, {bytes, bytes + e->datalen}});
  }
  return events;
}

TEST(LcmLogWriter, WritesTheSameMessagesAsThePublisher) {
  const std::string path = temp_path("run.lcmlog");
  {
    auto sink = make_lcm_log_writer(path, TelemetryParams{});
    feed(*sink, make_run_info());
  }
  const std::vector<RawMessage> events = read_log(path);
  expect_simulation_run(events, "");
  // The event timestamp is the message's utime, so lcm-logplayer replays at simulated pace.
  const std::vector<std::int64_t> timestamps = {0,    0,    0,           0,          3000,
                                                3000, 3000, 280'000'000, 280'000'000};
  ASSERT_EQ(events.size(), timestamps.size());
  for (std::size_t i = 0; i < events.size(); ++i) EXPECT_EQ(events[i].timestamp, timestamps[i]);

  // Byte-identical to what the publisher sends.
  lcm::LCM bus("memq://");
  Recorder recorder;
  bus.subscribe(".*", &Recorder::handle, &recorder);
  auto publisher = make_lcm_publisher(bus.getUnderlyingLCM(), TelemetryParams{});
  feed(*publisher, make_run_info());
  dispatch_all(bus);
  ASSERT_EQ(recorder.messages.size(), events.size());
  for (std::size_t i = 0; i < events.size(); ++i) {
    EXPECT_EQ(recorder.messages[i].data, events[i].data) << "message " << i;
  }
  std::remove(path.c_str());
}

TEST(LcmLogWriter, IsCompleteOnDiskAtRunEndBeforeTheSinkCloses) {
  const std::string path = temp_path("open.lcmlog");
  auto sink = make_lcm_log_writer(path, TelemetryParams{});
  feed(*sink, make_run_info());
  // A crash after the run must not lose its summary: read while the writer is still open.
  EXPECT_EQ(read_log(path).size(), 9u);
  sink.reset();
  std::remove(path.c_str());
}

TEST(LcmLogWriter, KeepsEveryMessageInOrderWhenTheRunOutpacesTheDisk) {
  // 50000 ticks fed without pause: three times the writer's queue of 16384 ticks, so the loop
  // must wait for room rather than drop (the log is the complete record of a run).
  const std::string path = temp_path("long.lcmlog");
  const int ticks = 50000;
  {
    auto sink = make_lcm_log_writer(path, TelemetryParams{});
    sink->on_run_start(make_run_info());
    for (int k = 0; k < ticks; ++k) sink->on_tick(make_tick(k, 0.001 * k));
    sink->on_run_end(make_summary());
  }
  const std::vector<RawMessage> events = read_log(path);
  ASSERT_EQ(events.size(), 2u + 3u * ticks);
  EXPECT_EQ(events.front().channel, "DUAV_RUN_INFO");
  EXPECT_EQ(events.back().channel, "DUAV_SUMMARY");
  for (int k = 0; k < ticks; ++k) {
    const RawMessage& raw = events[1 + 3 * k];
    ASSERT_EQ(raw.channel, "DUAV_STATE");
    const state_t m = decode<state_t>(raw);
    ASSERT_EQ(m.tick, k);
    ASSERT_EQ(m.utime, 1000 * k);  // round(0.001 k * 1e6)
    ASSERT_EQ(events[2 + 3 * k].channel, "DUAV_COMMAND");
    ASSERT_EQ(events[3 + 3 * k].channel, "DUAV_GAINS");
  }
  std::remove(path.c_str());
}

TEST(LcmLogWriter, AFullDiskFailsTheRunInsteadOfLosingTheLog) {
  // /dev/full accepts open() and fails every write with ENOSPC: the failure happens on the
  // writer's thread and must come back to the loop as duav::Error.
  auto sink = make_lcm_log_writer("/dev/full", TelemetryParams{});
  sink->on_run_start(make_run_info());
  EXPECT_THROW(
      {
        for (int k = 0; k < 100000; ++k) sink->on_tick(make_tick(k, 0.001 * k));
        sink->on_run_end(make_summary());
      },
      Error);
}

std::vector<std::uint8_t> file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::uint64_t big_endian(const std::vector<std::uint8_t>& bytes, std::size_t at, int size) {
  std::uint64_t v = 0;
  for (int i = 0; i < size; ++i) v = (v << 8) | bytes.at(at + i);
  return v;
}

TEST(LcmLogWriter, WritesLcmsLogFormatByteForByte) {
  const std::string path = temp_path("format.lcmlog");
  {
    auto sink = make_lcm_log_writer(path, TelemetryParams{});
    feed(*sink, make_run_info());
  }
  const std::vector<std::uint8_t> ours = file_bytes(path);

  // The first event by hand, from the format's documentation: sync word 0xEDA1DA01, then
  // big-endian event number 0, timestamp 0 (t = 0), channel length 13 ("DUAV_RUN_INFO"), data
  // length, the channel without terminator, and the encoded run_info_t.
  const std::vector<RawMessage> events = read_log(path);
  ASSERT_EQ(events.size(), 9u);
  ASSERT_GT(ours.size(), 28u + 13u);
  EXPECT_EQ(big_endian(ours, 0, 4), 0xEDA1DA01u);
  EXPECT_EQ(big_endian(ours, 4, 8), 0u);
  EXPECT_EQ(big_endian(ours, 12, 8), 0u);
  EXPECT_EQ(big_endian(ours, 20, 4), 13u);
  EXPECT_EQ(big_endian(ours, 24, 4), events[0].data.size());
  EXPECT_EQ(std::string(ours.begin() + 28, ours.begin() + 41), "DUAV_RUN_INFO");
  EXPECT_TRUE(std::equal(events[0].data.begin(), events[0].data.end(), ours.begin() + 41));
  // The second event follows at once, numbered 1.
  const std::size_t second = 41 + events[0].data.size();
  EXPECT_EQ(big_endian(ours, second, 4), 0xEDA1DA01u);
  EXPECT_EQ(big_endian(ours, second + 4, 8), 1u);

  // The same events written by LCM's own writer give the same file.
  const std::string theirs_path = temp_path("format_lcm.lcmlog");
  lcm_eventlog_t* log = lcm_eventlog_create(theirs_path.c_str(), "w");
  ASSERT_NE(log, nullptr);
  for (const RawMessage& e : events) {
    lcm_eventlog_event_t event{};
    event.timestamp = e.timestamp;
    event.channellen = static_cast<std::int32_t>(e.channel.size());
    event.datalen = static_cast<std::int32_t>(e.data.size());
    event.channel = const_cast<char*>(e.channel.c_str());
    event.data = const_cast<std::uint8_t*>(e.data.data());
    ASSERT_EQ(lcm_eventlog_write_event(log, &event), 0);
  }
  lcm_eventlog_destroy(log);
  EXPECT_EQ(ours, file_bytes(theirs_path));
  std::remove(path.c_str());
  std::remove(theirs_path.c_str());
}

TEST(LcmLogWriter, AMessageLargerThanItsWriteBufferIsWrittenWhole) {
  // The writer hands the kernel about 1 MiB at a time; a 3 MiB config must still be one event.
  const std::string path = temp_path("large.lcmlog");
  RunInfo info = make_run_info();
  info.config_text = std::string(3 << 20, 'x') + "\nend: true\n";
  {
    auto sink = make_lcm_log_writer(path, TelemetryParams{});
    feed(*sink, info);
  }
  const std::vector<RawMessage> events = read_log(path);
  ASSERT_EQ(events.size(), 9u);
  EXPECT_EQ(decode<run_info_t>(events[0]).config_yaml, info.config_text);
  expect_state(decode<state_t>(events[1]), 0, 0.0, 0);
  expect_summary(decode<summary_t>(events[8]), 280'000'000);
  std::remove(path.c_str());
}

/// The ticks of the DUAV_STATE messages in `messages`.
std::vector<std::int64_t> state_ticks(const std::vector<RawMessage>& messages) {
  std::vector<std::int64_t> ticks;
  for (const RawMessage& m : messages) {
    if (m.channel == "DUAV_STATE") ticks.push_back(decode<state_t>(m).tick);
  }
  return ticks;
}

std::vector<std::int64_t> every(std::int64_t step, std::int64_t end) {
  std::vector<std::int64_t> v;
  for (std::int64_t k = 0; k < end; k += step) v.push_back(k);
  return v;
}

TEST(LcmSinks, PublishAndLogEveryTickThatTheRateKeeps) {
  // At 1 ms ticks, 100 Hz keeps every 10th tick and 300 Hz every 3rd (333 Hz: the nearest whole
  // divisor of the control rate); the sinks decide by the tick's index, so they may be handed
  // every tick.
  for (const auto& [rate_hz, step] : {std::pair{100.0, 10}, std::pair{300.0, 3}}) {
    TelemetryParams params;
    params.rate_hz = rate_hz;
    lcm::LCM bus("memq://");
    Recorder recorder;
    bus.subscribe(".*", &Recorder::handle, &recorder)->setQueueCapacity(0);
    const std::string path = temp_path("rate.lcmlog");
    {
      auto log = make_lcm_log_writer(path, params);
      auto publisher = make_lcm_publisher(bus.getUnderlyingLCM(), params);
      for (TelemetrySink* sink : {log.get(), publisher.get()}) {
        sink->on_run_start(make_run_info());  // sample_time_s = 0.001
        for (int k = 0; k < 100; ++k) sink->on_tick(make_tick(k, 0.001 * k));
        sink->on_run_end(make_summary());
      }
    }
    dispatch_all(bus);
    EXPECT_EQ(state_ticks(read_log(path)), every(step, 100)) << rate_hz << " Hz";
    EXPECT_EQ(state_ticks(recorder.messages), every(step, 100)) << rate_hz << " Hz";
    std::remove(path.c_str());
  }
  EXPECT_EQ(telemetry_decimation(0.0, 0.001), 1);
  EXPECT_EQ(telemetry_decimation(1000.0, 0.001), 1);
  EXPECT_EQ(telemetry_decimation(100.0, 0.001), 10);
  EXPECT_EQ(telemetry_decimation(100.0, 0.0), 1);  // no sample time known: every tick
}

// --- The CSV beside the log: output.csv_decimation counts control ticks -------------------------

/// t_s of every row of a timeseries.csv.
std::vector<double> csv_times(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  std::vector<double> t;
  while (std::getline(in, line)) t.push_back(std::stod(line.substr(0, line.find(','))));
  return t;
}

struct RunOutputs {
  std::vector<double> csv_t_s;
  std::vector<std::int64_t> logged_ticks;
};

/// One second of the PID scenario at 1 ms (1000 ticks) through run_experiment, as duav_run runs it.
RunOutputs run_one_second(const std::string& name, double rate_hz, int csv_decimation) {
  const ExperimentConfig config =
      load_config(std::string(DUAV_SOURCE_DIR) + "/configs/sim_pid.yaml",
                  {"run.sample_time_s=0.001", "telemetry.publish=false", "output.csv=true",
                   "telemetry.rate_hz=" + std::to_string(rate_hz),
                   "output.csv_decimation=" + std::to_string(csv_decimation)});
  RunSettings settings;
  settings.output_dir = temp_path(name);
  settings.duration_s = 1.0;
  auto process = make_simulated_process(config);
  std::ostringstream log;
  const ExperimentResult result = run_experiment(config, *process, settings, log);
  EXPECT_EQ(result.summary.ticks, 1000);
  RunOutputs out{csv_times(settings.output_dir + "/timeseries.csv"),
                 state_ticks(read_log(settings.output_dir + "/run.lcmlog"))};
  std::filesystem::remove_all(settings.output_dir);
  return out;
}

std::vector<double> times_of(const std::vector<std::int64_t>& ticks) {
  std::vector<double> t;
  for (std::int64_t k : ticks) t.push_back(0.001 * static_cast<double>(k));
  return t;
}

// timeseries.csv holds the shortest text of each double that parses back to it (std::to_chars):
// every value, from the smallest subnormal to the largest double, NaN and -0 included, reads back
// bit for bit, and 0.1 is written "0.1".
TEST(CsvSink, ValuesRoundTripToTheSameDoubles) {
  std::vector<double> values = {0.1,
                                1.0 / 3.0,
                                -0.0,
                                0.0,
                                2.809,
                                1e-300,
                                std::numeric_limits<double>::denorm_min(),
                                std::numeric_limits<double>::min(),
                                -std::numeric_limits<double>::max(),
                                std::numeric_limits<double>::epsilon(),
                                123456789.125,
                                std::numeric_limits<double>::infinity(),
                                -std::numeric_limits<double>::infinity(),
                                std::nan("")};
  // Random bit patterns: every exponent and mantissa, reproducibly.
  std::mt19937_64 bits(20211);
  while (values.size() < 30 * 300) {
    const std::uint64_t b = bits();
    double v;
    std::memcpy(&v, &b, sizeof v);
    values.push_back(v);
  }
  const auto path = std::filesystem::temp_directory_path() /
                    ("duav_csv_roundtrip_" + std::to_string(getpid()) + ".csv");
  const std::size_t per_row = 30;  // t_s, 16 state and command values, 13 gains
  {
    CsvSink sink(path.string(), 1);
    for (std::size_t row = 0; row * per_row < values.size(); ++row) {
      const double* v = &values[row * per_row];
      TickRecord r;
      r.tick = static_cast<std::int64_t>(row);
      r.t_s = v[0];
      r.ref = {v[1], v[2], v[3]};
      r.tracked = {v[4], v[5], v[6]};
      r.meas.z_true_mm = v[7];
      r.meas.zdot_true_mm_s = v[8];
      r.meas.z_mm = v[9];
      r.zdot_estimate_mm_s = v[10];
      r.error_mm = v[11];
      r.control_error_mm = v[12];
      r.command.tau_u_requested_us = v[13];
      r.command.tau_u_applied_us = v[14];
      r.command.pwm_us = v[15];
      r.meas.applied_pwm_us = v[16];
      ControllerTelemetry& g = r.gains;
      double* const fields[] = {&g.sigma,   &g.k,           &g.delta,      &g.kp,      &g.ki,
                                &g.kd,      &g.integral,    &g.tau_v,      &g.mu_k[0], &g.mu_k[1],
                                &g.mu_k[2], &g.mu_delta[0], &g.mu_delta[1]};
      for (std::size_t f = 0; f < std::size(fields); ++f) *fields[f] = v[17 + f];
      g.mu_delta[2] = 0.5;
      sink.on_tick(r);
    }
    sink.on_run_end(RunSummary{});
  }
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  std::size_t row = 0;
  const std::size_t skip[] = {1, 18, 19};  // phase, saturated, rate_limited
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
    ASSERT_EQ(cells.size(), csv_columns().size()) << line;
    std::size_t i = row * per_row;
    for (std::size_t col = 0; col + 1 < cells.size(); ++col) {
      if (std::find(std::begin(skip), std::end(skip), col) != std::end(skip)) continue;
      const double expected = values[i++];
      char* end = nullptr;
      const double parsed = std::strtod(cells[col].c_str(), &end);
      ASSERT_EQ(*end, '\0') << cells[col];
      if (std::isnan(expected)) {
        EXPECT_TRUE(std::isnan(parsed)) << cells[col];
      } else {
        std::uint64_t a, b;
        std::memcpy(&a, &expected, sizeof a);
        std::memcpy(&b, &parsed, sizeof b);
        EXPECT_EQ(a, b) << "column " << csv_columns()[col] << ": " << cells[col];
      }
    }
    if (row == 0) {
      EXPECT_EQ(cells[0], "0.1");  // t_s
      EXPECT_EQ(cells[2], "0.3333333333333333");
      EXPECT_EQ(cells[3], "-0");
      EXPECT_EQ(cells[7], "5e-324");  // zddot_cmd_mm_s2: the smallest subnormal
      EXPECT_EQ(cells[8], "2.2250738585072014e-308");
      EXPECT_EQ(cells[12], "inf");  // error_mm
    }
    ++row;
  }
  EXPECT_EQ(row, values.size() / per_row);
  std::filesystem::remove(path);
}

// telemetry.publish: auto publishes only a run someone can watch (paced, or a bus named).
TEST(TelemetryPublish, AutoPublishesPacedRunsAndNamedBusesOnly) {
  using Publish = TelemetryParams::Publish;
  const std::string pid = std::string(DUAV_SOURCE_DIR) + "/configs/sim_pid.yaml";
  EXPECT_EQ(load_config(pid, {}).telemetry.publish, Publish::kAuto);
  EXPECT_EQ(load_config(pid, {"telemetry.publish=true"}).telemetry.publish, Publish::kAlways);
  EXPECT_EQ(load_config(pid, {"telemetry.publish=false"}).telemetry.publish, Publish::kNever);
  try {
    load_config(pid, {"telemetry.publish=maybe"});
    FAIL() << "telemetry.publish=maybe was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("telemetry.publish"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("auto"), std::string::npos) << e.what();
  }
  TelemetryParams t;
  // auto: unpaced and no bus named -> the log only; any one of the three -> live.
  EXPECT_FALSE(publishes_live(t, 0.0, false));
  EXPECT_TRUE(publishes_live(t, 1.0, false));  // --realtime
  EXPECT_TRUE(publishes_live(t, 4.0, false));  // --realtime 4
  EXPECT_TRUE(publishes_live(t, 0.0, true));   // the rig
  t.lcm_url = "memq://";
  EXPECT_TRUE(publishes_live(t, 0.0, false));  // --lcm-url or telemetry.lcm_url
  t.lcm_url.clear();
  t.publish = Publish::kAlways;
  EXPECT_TRUE(publishes_live(t, 0.0, false));
  t.publish = Publish::kNever;
  EXPECT_FALSE(publishes_live(t, 1.0, true));
  t.lcm_url = "memq://";
  EXPECT_FALSE(publishes_live(t, 1.0, true));
}

TEST(CsvDecimation, CountsControlTicksWhateverTheTelemetryRate) {
  // The configs' pairing: telemetry at 100 Hz, "csv_decimation: 10  # one CSV row per 10 ms".
  // Both give the ticks 0, 10, ..., 990: 100 rows, 10 ms apart (not every 10th published tick,
  // 100 ms apart).
  RunOutputs r = run_one_second("csv10", 100.0, 10);
  EXPECT_EQ(r.csv_t_s, times_of(every(10, 1000)));
  EXPECT_EQ(r.logged_ticks, every(10, 1000));

  // Every control tick in the CSV while the log keeps 100 Hz.
  r = run_one_second("csv1", 100.0, 1);
  EXPECT_EQ(r.csv_t_s, times_of(every(1, 1000)));
  EXPECT_EQ(r.logged_ticks, every(10, 1000));

  // Decimations that do not divide each other: the CSV every 7th tick (143 rows), the log every
  // 10th, each counted from tick 0.
  r = run_one_second("csv7", 100.0, 7);
  EXPECT_EQ(r.csv_t_s, times_of(every(7, 1000)));
  EXPECT_EQ(r.logged_ticks, every(10, 1000));

  // Telemetry at every tick does not change the CSV's rows.
  r = run_one_second("csv4", 0.0, 4);
  EXPECT_EQ(r.csv_t_s, times_of(every(4, 1000)));
  EXPECT_EQ(r.logged_ticks, every(1, 1000));
}

TEST(LcmPublisher, KeepsOrderAcrossItsThread) {
  lcm::LCM bus("memq://");
  Recorder recorder;
  lcm::Subscription* sub = bus.subscribe("DUAV_STATE", &Recorder::handle, &recorder);
  sub->setQueueCapacity(0);  // unlimited: dispatch happens only after the run
  const int ticks = 1000;
  {
    auto sink = make_lcm_publisher(bus.getUnderlyingLCM(), TelemetryParams{});
    sink->on_run_start(make_run_info());
    for (int k = 0; k < ticks; ++k) sink->on_tick(make_tick(k, 0.001 * k));
    sink->on_run_end(make_summary());  // returns once everything is on the bus
    dispatch_all(bus);
  }
  ASSERT_EQ(recorder.messages.size(), static_cast<std::size_t>(ticks));
  for (int k = 0; k < ticks; ++k) ASSERT_EQ(decode<state_t>(recorder.messages[k]).tick, k);
}

TEST(LcmLogWriter, ThrowsWhenTheFileCannotBeCreated) {
  EXPECT_THROW(make_lcm_log_writer("/nonexistent-duav-dir/run.lcmlog", TelemetryParams{}), Error);
}

}  // namespace
}  // namespace duav
