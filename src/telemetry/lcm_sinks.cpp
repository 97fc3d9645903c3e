// The LCM publisher and the LCM log writer. Both turn the loop's events into the same duav
// messages (one encoder, LcmMessageSink) and differ only in where the bytes go (a Transport).

#include "duav/lcm_sinks.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <pthread.h>
#include <stdio_ext.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <functional>
#include <sstream>
#include <thread>
#include <vector>

#include <boost/lockfree/spsc_queue.hpp>

#include <lcm/lcm.h>

#include "duav/command_t.hpp"
#include "duav/error.hpp"
#include "duav/gains_t.hpp"
#include "duav/run_info_t.hpp"
#include "duav/state_t.hpp"
#include "duav/status_t.hpp"
#include "duav/summary_t.hpp"

namespace duav {
namespace {

// The message constants are the wire encoding of duav's enums; they must not drift apart.
static_assert(static_cast<int>(RunPhase::kIdle) == status_t::PHASE_IDLE);
static_assert(static_cast<int>(RunPhase::kArmed) == status_t::PHASE_ARMED);
static_assert(static_cast<int>(RunPhase::kRunning) == status_t::PHASE_RUNNING);
static_assert(static_cast<int>(RunPhase::kLanding) == status_t::PHASE_LANDING);
static_assert(static_cast<int>(RunPhase::kFailsafe) == status_t::PHASE_FAILSAFE);
static_assert(static_cast<int>(RunPhase::kDone) == status_t::PHASE_DONE);
static_assert(static_cast<int>(CommandStatus::kOk) == command_t::STATUS_OK);
static_assert(static_cast<int>(CommandStatus::kSaturated) == command_t::STATUS_SATURATED);
static_assert(static_cast<int>(CommandStatus::kRateLimited) == command_t::STATUS_RATE_LIMITED);
static_assert(static_cast<int>(CommandStatus::kNonFinite) == command_t::STATUS_NON_FINITE);
static_assert(static_cast<int>(SampleStatus::kOk) == state_t::SAMPLE_OK);
static_assert(static_cast<int>(SampleStatus::kStale) == state_t::SAMPLE_STALE);
static_assert(static_cast<int>(SampleStatus::kFailsafe) == state_t::SAMPLE_FAILSAFE);

// LCM's built-in default (lcm.c); ttl=0 keeps multicast on this host.
constexpr const char* kLcmDefaultUrl = "udpm://239.255.76.67:7667?ttl=0";
constexpr const char* kLcmDefaultGroup = "239.255.76.67";
constexpr int kLcmDefaultPort = 7667;

// Queues of the publishing threads, in bytes (a tick's three messages take about 450). The bus:
// 1 MiB is about 2 s of every-tick telemetry at 1 kHz, far more than a scheduling hiccup; beyond
// that the bus cannot keep up and messages are dropped. The log: 4 MiB before the loop waits for
// the disk.
constexpr std::size_t kBusQueueBytes = 1 << 20;
constexpr std::size_t kLogQueueBytes = 4 << 20;
constexpr std::size_t kLogFileBufferBytes = 1 << 20;

constexpr const char* kMulticastFix =
    "  To publish on a machine without a network, route multicast over the loopback interface\n"
    "  and keep ?ttl=0 in the URL so that no packet leaves this machine:\n"
    "    sudo ip link set lo multicast on\n"
    "    sudo ip route add 224.0.0.0/4 dev lo\n"
    "  and run with --lcm-url 'udpm://239.255.76.67:7667?ttl=0' (see docs/telemetry.md).\n";

std::int64_t wall_clock_now_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::int64_t experiment_time_to_utime(double t_s) {
  return std::llround(t_s * 1e6);
}

/// Where encoded messages go. `utime` is the message's own timestamp.
class Transport {
 public:
  virtual ~Transport() = default;
  virtual void send(const std::string& channel, const std::vector<std::uint8_t>& data,
                    std::int64_t utime) = 0;
  /// The run ended: make everything sent so far durable.
  virtual void flush() {}
  /// False when every message would be dropped anyway (no bus): then nothing is encoded.
  virtual bool active() const { return true; }
};

/// Runs another Transport on a thread of its own. A socket send costs about 3 us of CPU and a
/// log write can stall on disk write-back; the control loop (1 ms deadlines on the rig) only
/// encodes and copies into a lock-free single-producer ring, without a lock or a system call.
/// Messages keep their order. The worker polls the ring every kPoll, which bounds the delay a
/// live viewer sees.
class AsyncTransport final : public Transport {
 public:
  enum class WhenFull {
    kWait,  ///< the producer waits for room: nothing is lost (the log file)
    kDrop,  ///< the message is dropped and counted (the bus: best effort, like UDP itself)
  };
  /// Called at destruction when messages were dropped.
  using DropReport = std::function<void(std::int64_t dropped, std::int64_t total)>;

  /// capacity_bytes: size of the ring. thread_name: shown by top -H and gdb (<= 15 characters).
  AsyncTransport(std::unique_ptr<Transport> inner, WhenFull when_full, std::size_t capacity_bytes,
                 const char* thread_name, DropReport on_close = {})
      : inner_(std::move(inner)),
        when_full_(when_full),
        on_close_(std::move(on_close)),
        ring_(capacity_bytes),
        worker_([this] { run(); }) {
    pthread_setname_np(worker_.native_handle(), thread_name);
  }

  ~AsyncTransport() override {
    stop_.store(true, std::memory_order_release);
    worker_.join();  // the worker sends what is still queued first
    if (dropped_ > 0 && on_close_) on_close_(dropped_, total_);
  }

  void send(const std::string& channel, const std::vector<std::uint8_t>& data,
            std::int64_t utime) override {
    rethrow_if_failed();
    ++total_;
    const Header header{&channel, utime, data.size()};
    record_.resize(sizeof header + data.size());
    std::memcpy(record_.data(), &header, sizeof header);
    std::memcpy(record_.data() + sizeof header, data.data(), data.size());
    if (record_.size() > ring_.write_available()) {  // the only load of the worker's index
      if (when_full_ == WhenFull::kDrop) {
        ++dropped_;
        return;
      }
      if (record_.size() > ring_.write_available() + ring_.read_available()) {
        throw Error("LCM message of " + std::to_string(data.size()) + " bytes on " + channel +
                    " is larger than the telemetry queue");
      }
      // Only the worker makes room; it is not waiting for anything but time.
      while (record_.size() > ring_.write_available()) {
        std::this_thread::sleep_for(std::chrono::microseconds(50));
        rethrow_if_failed();
      }
    }
    // One push publishes the whole record at once: the worker never sees half of one.
    ring_.push(record_.data(), record_.size());
    pushed_.store(++pushed_count_, std::memory_order_release);  // one writer: no locked add
  }

  void flush() override {
    while (done_.load(std::memory_order_acquire) != pushed_.load(std::memory_order_relaxed)) {
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
    rethrow_if_failed();
    inner_->flush();  // the worker has nothing to send and the only producer is here
  }

 private:
  struct Header {
    const std::string* channel;  // a channel name of the LcmMessageSink, which outlives us
    std::int64_t utime;
    std::size_t size;
  };
  static constexpr std::chrono::milliseconds kPoll{2};

  void rethrow_if_failed() const {
    if (failed_.load(std::memory_order_acquire)) std::rethrow_exception(error_);
  }

  void run() {
    std::vector<std::uint8_t> data;
    while (true) {
      const bool stopping = stop_.load(std::memory_order_acquire);
      Header header{};
      while (ring_.read_available() >= sizeof header) {
        ring_.pop(reinterpret_cast<std::uint8_t*>(&header), sizeof header);
        data.resize(header.size);
        ring_.pop(data.data(), header.size);
        if (!failed_.load(std::memory_order_relaxed)) {
          try {
            inner_->send(*header.channel, data, header.utime);
          } catch (...) {
            // Keep draining, so that a waiting producer wakes to the error, not to a full ring.
            error_ = std::current_exception();
            failed_.store(true, std::memory_order_release);
          }
        }
        done_.store(++done_count_, std::memory_order_release);
      }
      if (stopping) return;  // stop_ was set before this last drain
      std::this_thread::sleep_for(kPoll);
    }
  }

  std::unique_ptr<Transport> inner_;
  const WhenFull when_full_;
  DropReport on_close_;
  boost::lockfree::spsc_queue<std::uint8_t> ring_;
  std::vector<std::uint8_t> record_;  // producer's staging buffer, reused
  // Each counter has one writer; they sit on separate cache lines so that the producer and the
  // worker do not invalidate each other's line on every message.
  alignas(64) std::atomic<std::uint64_t> pushed_{0};
  std::uint64_t pushed_count_ = 0;        // producer only
  std::int64_t total_ = 0, dropped_ = 0;  // producer only
  alignas(64) std::atomic<std::uint64_t> done_{0};
  std::uint64_t done_count_ = 0;  // worker only
  std::atomic<bool> stop_{false}, failed_{false};
  std::exception_ptr error_;  // written by the worker before failed_ turns true
  std::thread worker_;        // last: starts once everything above exists
};

/// Turns sink events into duav_*_t messages and hands the encoded bytes to a Transport.
class LcmMessageSink final : public TelemetrySink {
 public:
  LcmMessageSink(const TelemetryParams& params, std::unique_ptr<Transport> transport)
      : transport_(std::move(transport)),
        channel_state_(params.channel_prefix + kChannelState),
        channel_command_(params.channel_prefix + kChannelCommand),
        channel_gains_(params.channel_prefix + kChannelGains),
        channel_status_(params.channel_prefix + kChannelStatus),
        channel_run_info_(params.channel_prefix + kChannelRunInfo),
        channel_summary_(params.channel_prefix + kChannelSummary),
        active_(transport_->active()) {}
  // An asynchronous transport still refers to the channel names: it goes first.
  ~LcmMessageSink() override { transport_.reset(); }

  void on_run_start(const RunInfo& info) override {
    wall_clock_ = info.utime_is_wall_clock;
    controller_ = info.controller;
    run_info_t msg;
    // t = 0 of the experiment, in the run's time base.
    msg.utime = wall_clock_ ? info.start_wall_time_us : 0;
    msg.run_id = info.run_id;
    msg.controller = info.controller;
    msg.config_yaml = info.config_text;
    // LCM has no unsigned types: carry the seed's 64 bits unchanged.
    std::memcpy(&msg.seed, &info.seed, sizeof msg.seed);
    msg.version = info.version;
    msg.sample_time_s = info.sample_time_s;
    msg.utime_is_wall_clock = info.utime_is_wall_clock;
    msg.start_wall_time_us = info.start_wall_time_us;
    emit(channel_run_info_, msg, msg.utime);
  }

  void on_tick(const TickRecord& tick) override {
    if (!active_) return;
    const std::int64_t utime = wall_clock_ ? tick.wall_time_us : experiment_time_to_utime(tick.t_s);

    state_.utime = utime;
    state_.tick = tick.tick;
    state_.t_s = tick.t_s;
    state_.z_mm = tick.meas.z_true_mm;
    state_.zdot_mm_s = tick.meas.zdot_true_mm_s;
    state_.z_d_mm = tick.ref.z_mm;
    state_.zdot_d_mm_s = tick.ref.zdot_mm_s;
    state_.zddot_d_mm_s2 = tick.ref.zddot_mm_s2;
    state_.z_cmd_mm = tick.tracked.z_mm;
    state_.zdot_cmd_mm_s = tick.tracked.zdot_mm_s;
    state_.zddot_cmd_mm_s2 = tick.tracked.zddot_mm_s2;
    state_.error_mm = tick.error_mm;
    state_.control_error_mm = tick.control_error_mm;
    state_.z_measured_mm = tick.meas.z_mm;
    state_.zdot_estimate_mm_s = tick.zdot_estimate_mm_s;
    state_.mode = static_cast<std::int8_t>(tick.phase);
    state_.sample_status = static_cast<std::int8_t>(tick.meas.status);
    emit(channel_state_, state_, utime);

    command_.utime = utime;
    command_.tick = tick.tick;
    command_.tau_u_requested_us = tick.command.tau_u_requested_us;
    command_.tau_u_applied_us = tick.command.tau_u_applied_us;
    command_.tau_esc_us = tick.command.pwm_us;
    command_.applied_pwm_us = tick.meas.applied_pwm_us;
    command_.saturated = tick.command.saturated;
    command_.rate_limited = tick.command.rate_limited;
    command_.status = static_cast<std::int8_t>(tick.command.status);
    emit(channel_command_, command_, utime);

    const ControllerTelemetry& g = tick.gains;
    gains_.utime = utime;
    gains_.tick = tick.tick;
    gains_.controller = controller_;
    gains_.sigma = g.sigma;
    gains_.kp = g.kp;
    gains_.ki = g.ki;
    gains_.kd = g.kd;
    gains_.integral = g.integral;
    gains_.k = g.k;
    gains_.delta = g.delta;
    for (int i = 0; i < 3; ++i) {
      gains_.mu_k[i] = g.mu_k[i];
      gains_.mu_delta[i] = g.mu_delta[i];
    }
    gains_.tau_v_mm_s2 = g.tau_v;
    emit(channel_gains_, gains_, utime);
  }

  void on_phase(RunPhase phase, const std::string& message, double t_s) override {
    status_t msg;
    msg.utime = wall_clock_ ? wall_clock_now_us() : experiment_time_to_utime(t_s);
    msg.t_s = t_s;
    msg.phase = static_cast<std::int8_t>(phase);
    msg.phase_name = to_string(phase);
    msg.message = message;
    emit(channel_status_, msg, msg.utime);
  }

  void on_run_end(const RunSummary& summary) override {
    summary_t msg;
    // In simulation the run ends with its last event; on the rig, now.
    msg.utime = wall_clock_ ? wall_clock_now_us() : last_utime_;
    msg.run_id = summary.run_id;
    msg.controller = summary.controller;
    msg.outcome = summary.outcome;
    msg.final_phase = static_cast<std::int8_t>(summary.final_phase);
    msg.ticks = summary.ticks;
    msg.wall_time_s = summary.wall_time_s;

    const MetricValues& m = summary.overall;
    msg.samples = m.samples;
    msg.duration_s = m.duration_s;
    msg.rmse_mm = m.rmse_mm;
    msg.mae_mm = m.mae_mm;
    msg.max_abs_error_mm = m.max_abs_error_mm;
    msg.iae_mm_s = m.iae_mm_s;
    msg.itae_mm_s2 = m.itae_mm_s2;
    msg.control_effort_us2_s = m.control_effort_us2_s;
    msg.mean_abs_tau_u_us = m.mean_abs_tau_u_us;
    msg.chattering_us = m.chattering_us;
    msg.time_saturated_s = m.time_saturated_s;

    msg.num_segments = static_cast<std::int32_t>(summary.segments.size());
    for (const SegmentMetrics& s : summary.segments) {
      msg.segment_kind.push_back(s.segment.kind);
      msg.segment_start_s.push_back(s.segment.start_s);
      msg.segment_end_s.push_back(s.segment.end_s);
      msg.segment_samples.push_back(s.values.samples);
      msg.segment_duration_s.push_back(s.values.duration_s);
      msg.segment_rmse_mm.push_back(s.values.rmse_mm);
      msg.segment_mae_mm.push_back(s.values.mae_mm);
      msg.segment_max_abs_error_mm.push_back(s.values.max_abs_error_mm);
      msg.segment_iae_mm_s.push_back(s.values.iae_mm_s);
      msg.segment_itae_mm_s2.push_back(s.values.itae_mm_s2);
      msg.segment_control_effort_us2_s.push_back(s.values.control_effort_us2_s);
      msg.segment_mean_abs_tau_u_us.push_back(s.values.mean_abs_tau_u_us);
      msg.segment_chattering_us.push_back(s.values.chattering_us);
      msg.segment_time_saturated_s.push_back(s.values.time_saturated_s);
    }

    msg.num_counters = static_cast<std::int32_t>(summary.counters.size());
    for (const auto& [name, value] : summary.counters) {
      msg.counter_name.push_back(name);
      msg.counter_value.push_back(value);
    }
    emit(channel_summary_, msg, msg.utime);
    transport_->flush();
  }

 private:
  template <class Message>
  void emit(const std::string& channel, const Message& msg, std::int64_t utime) {
    if (!active_) return;
    const int size = msg.getEncodedSize();
    buffer_.resize(static_cast<std::size_t>(size));
    if (msg.encode(buffer_.data(), 0, size) != size) {
      throw Error("LCM encoding of a message for " + channel + " failed");
    }
    last_utime_ = utime;
    transport_->send(channel, buffer_, utime);
  }

  std::unique_ptr<Transport> transport_;
  const std::string channel_state_, channel_command_, channel_gains_, channel_status_,
      channel_run_info_, channel_summary_;
  const bool active_;
  bool wall_clock_ = false;
  std::string controller_;
  std::int64_t last_utime_ = 0;
  // Reused every tick so that the loop does not allocate.
  std::vector<std::uint8_t> buffer_;
  state_t state_;
  command_t command_;
  gains_t gains_;
};

/// Why a udpm:// URL cannot reach its group, or "" when it can (or is not a udpm URL). LCM's
/// udpm provider performs the same connect() when it starts and, when it fails, prints a long
/// notice of its own; checking first lets duav say it once, in its own words.
std::string udpm_route_problem(const std::string& url) {
  const std::string scheme = "udpm://";
  if (url.compare(0, scheme.size(), scheme) != 0) return "";
  const std::string network = url.substr(scheme.size(), url.find('?') - scheme.size());
  std::string group = kLcmDefaultGroup;
  int port = kLcmDefaultPort;
  const std::size_t colon = network.find(':');
  if (!network.substr(0, colon).empty()) group = network.substr(0, colon);
  if (colon != std::string::npos && colon + 1 < network.size()) {
    port = std::atoi(network.c_str() + colon + 1);
  }
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  if (inet_aton(group.c_str(), &address.sin_addr) == 0) return "";  // LCM reports bad addresses

  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) return std::string("socket: ") + std::strerror(errno);
  std::string problem;
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0) {
    problem = std::string("connect: ") + std::strerror(errno);
  }
  ::close(fd);
  return problem;
}

class BusTransport final : public Transport {
 public:
  /// owned: destroy lcm with the transport. warnings: where the one warning goes (may be null
  /// when the caller owns a working instance).
  BusTransport(lcm_t* lcm, bool owned, std::string url, std::ostream* warnings, bool warned)
      : lcm_(lcm), owned_(owned), url_(std::move(url)), warnings_(warnings), warned_(warned) {}
  ~BusTransport() override {
    if (owned_ && lcm_ != nullptr) lcm_destroy(lcm_);
  }

  bool active() const override { return lcm_ != nullptr; }

  void send(const std::string& channel, const std::vector<std::uint8_t>& data,
            std::int64_t /*utime*/) override {
    if (lcm_ == nullptr) return;
    if (lcm_publish(lcm_, channel.c_str(), data.data(), static_cast<unsigned>(data.size())) != 0 &&
        !warned_) {
      warned_ = true;
      if (warnings_ != nullptr) {
        // One write: this runs on the publishing thread, beside the loop's own output.
        std::ostringstream text;
        text << "duav: warning: publishing on the LCM bus " << url_ << " failed (channel "
             << channel << "); telemetry messages that cannot be sent are dropped, the run goes "
             << "on.\n"
             << kMulticastFix;
        *warnings_ << text.str() << std::flush;
      }
    }
  }

 private:
  lcm_t* lcm_;
  bool owned_;
  std::string url_;
  std::ostream* warnings_;
  bool warned_;
};

/// A sink that drops everything (publish: false).
class NullTransport final : public Transport {
 public:
  void send(const std::string&, const std::vector<std::uint8_t>&, std::int64_t) override {}
  bool active() const override { return false; }
};

class LogTransport final : public Transport {
 public:
  explicit LogTransport(const std::string& path)
      : path_(path), log_(lcm_eventlog_create(path.c_str(), "w")) {
    if (log_ == nullptr) {
      throw Error("cannot create the LCM log file " + path + ": " + std::strerror(errno));
    }
    // LCM writes each event as seven small fwrite calls. One thread at a time uses the FILE (the
    // writer thread, or flush() once that thread is idle), so stdio's per-call lock is not needed;
    // with a larger buffer that makes writing about 30 % cheaper.
    std::setvbuf(log_->f, nullptr, _IOFBF, kLogFileBufferBytes);
    __fsetlocking(log_->f, FSETLOCKING_BYCALLER);
  }
  ~LogTransport() override { lcm_eventlog_destroy(log_); }

  void send(const std::string& channel, const std::vector<std::uint8_t>& data,
            std::int64_t utime) override {
    lcm_eventlog_event_t event{};
    event.timestamp = utime;
    event.channellen = static_cast<std::int32_t>(channel.size());
    event.datalen = static_cast<std::int32_t>(data.size());
    event.channel = const_cast<char*>(channel.c_str());
    event.data = const_cast<std::uint8_t*>(data.data());
    if (lcm_eventlog_write_event(log_, &event) != 0) {
      throw Error("writing the LCM log file " + path_ + " failed: " + std::strerror(errno));
    }
  }

  void flush() override {
    if (std::fflush(log_->f) != 0) {
      throw Error("writing the LCM log file " + path_ + " failed: " + std::strerror(errno));
    }
  }

 private:
  std::string path_;
  lcm_eventlog_t* log_;
};

}  // namespace

std::string resolve_lcm_url(const TelemetryParams& params) {
  if (!params.lcm_url.empty()) return params.lcm_url;
  const char* env = std::getenv("LCM_DEFAULT_URL");
  if (env != nullptr && *env != '\0') return env;
  return kLcmDefaultUrl;
}

std::unique_ptr<TelemetrySink> make_lcm_publisher(const TelemetryParams& params,
                                                  std::ostream& warnings) {
  if (!params.publish) {
    return std::make_unique<LcmMessageSink>(params, std::make_unique<NullTransport>());
  }
  const std::string url = resolve_lcm_url(params);
  lcm_t* lcm = nullptr;
  const std::string route_problem = udpm_route_problem(url);
  if (route_problem.empty()) lcm = lcm_create(url.c_str());
  if (lcm == nullptr) {
    warnings << "duav: warning: the LCM bus " << url << " cannot be reached ("
             << (route_problem.empty() ? "lcm_create failed, see LCM's message above"
                                       : route_problem)
             << "); telemetry is not published, the run goes on.\n"
             << kMulticastFix << std::flush;
  }
  auto bus = std::make_unique<BusTransport>(lcm, true, url, &warnings, lcm == nullptr);
  if (lcm == nullptr) return std::make_unique<LcmMessageSink>(params, std::move(bus));
  std::ostream* out = &warnings;
  auto report = [out, url](std::int64_t dropped, std::int64_t total) {
    std::ostringstream text;
    text << "duav: note: the LCM bus " << url << " could not keep up with the run: " << dropped
         << " of " << total << " telemetry messages were not published (run.lcmlog has them "
         << "all; to watch live use --realtime or a lower telemetry.rate_hz).\n";
    *out << text.str() << std::flush;
  };
  return std::make_unique<LcmMessageSink>(
      params, std::make_unique<AsyncTransport>(std::move(bus), AsyncTransport::WhenFull::kDrop,
                                               kBusQueueBytes, "duav-lcm-bus", report));
}

std::unique_ptr<TelemetrySink> make_lcm_publisher(lcm_t* lcm, const TelemetryParams& params) {
  if (lcm == nullptr) throw Error("make_lcm_publisher: no LCM instance given");
  auto bus = std::make_unique<BusTransport>(lcm, false, "(caller's instance)", nullptr, false);
  return std::make_unique<LcmMessageSink>(
      params, std::make_unique<AsyncTransport>(std::move(bus), AsyncTransport::WhenFull::kDrop,
                                               kBusQueueBytes, "duav-lcm-bus"));
}

std::unique_ptr<TelemetrySink> make_lcm_log_writer(const std::string& path,
                                                   const TelemetryParams& params) {
  return std::make_unique<LcmMessageSink>(
      params, std::make_unique<AsyncTransport>(std::make_unique<LogTransport>(path),
                                               AsyncTransport::WhenFull::kWait, kLogQueueBytes,
                                               "duav-lcm-log"));
}

}  // namespace duav
