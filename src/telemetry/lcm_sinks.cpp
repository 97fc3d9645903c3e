// The LCM publisher and the LCM log writer. Both are one LcmSink: the control loop copies each
// published tick, as the plain TickRecord it already has, into a lock-free single-producer ring;
// a thread of the sink's own turns it into the duav messages (one encoder for both) and hands
// the bytes to a Transport, the bus or the log file. The loop thread never encodes a tick, makes
// a system call or takes a lock for it.

#include "duav/lcm_sinks.hpp"

#include <arpa/inet.h>
#include <endian.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <pthread.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <functional>
#include <sstream>
#include <thread>
#include <tuple>
#include <type_traits>
#include <vector>

#include <lcm/lcm.h>

#include "duav/command_t.hpp"
#include "duav/error.hpp"
#include "duav/external_controller.hpp"
#include "duav/gains_t.hpp"
#include "duav/run_info_t.hpp"
#include "duav/state_t.hpp"
#include "duav/status_t.hpp"
#include "duav/summary_t.hpp"
#include "duav/telemetry_fields.inc"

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
// The loop hands a tick to the writing thread as a plain copy of its bytes.
static_assert(std::is_trivially_copyable_v<TickRecord>);

// LCM's built-in default (lcm.c); ttl=0 keeps multicast on this host.
constexpr const char* kLcmDefaultUrl = "udpm://239.255.76.67:7667?ttl=0";
constexpr const char* kLcmDefaultGroup = "239.255.76.67";
constexpr int kLcmDefaultPort = 7667;

// Ring sizes in published ticks (a slot is 320 bytes). The bus: 1024 ticks are 1 s of every-tick
// telemetry at 1 kHz, far more than a scheduling hiccup; beyond that the bus cannot keep up and
// ticks are dropped. The ring is also what is still sent after the run ends (at most about 10 ms
// of sendmsg). The log: 16384 ticks (5 MiB) before the loop waits for the disk.
constexpr std::size_t kBusQueueTicks = 1024;
constexpr std::size_t kLogQueueTicks = 16384;
// The bus thread is best effort: when the machine is busy it yields to the control loop and to
// the log thread (nice 10 has a tenth of the CPU share of nice 0). It needs about 9 us per tick
// (three sendmsg), under 1 % of a core at 1 kHz in real time, which it gets at any nice value;
// only a run faster than real time, which it could never keep up with, loses to it.
constexpr int kBusThreadNice = 10;
// The log thread collects events and hands them to the kernel in one write(2) when this much is
// buffered, or whenever it has caught up with the loop (at least every kPoll).
constexpr std::size_t kLogWriteBytes = 1 << 20;

// LCM's log file format (lcm-proj.github.io/lcm, "LCM Log File format"): each event is the sync
// word, then big-endian int64 event number (0, 1, ...), int64 timestamp, int32 channel length,
// int32 data length, then the channel (no terminator) and the data.
constexpr std::uint32_t kLogSyncWord = 0xEDA1DA01u;
constexpr std::size_t kLogEventHeaderBytes = 4 + 8 + 8 + 4 + 4;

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

/// The value of the counter `name`, 0 when there is none.
std::int64_t counter(const Counters& counters, const char* name) {
  for (const auto& [n, value] : counters) {
    if (n == name) return value;
  }
  return 0;
}

// One byte swap and one store each (a byte-by-byte loop compiles to a stack round trip that
// stalls store forwarding, which cost the log thread 5 % of its time).
void put_be32(std::uint8_t* p, std::uint32_t v) {
  v = htobe32(v);
  std::memcpy(p, &v, sizeof v);
}

void put_be64(std::uint8_t* p, std::uint64_t v) {
  v = htobe64(v);
  std::memcpy(p, &v, sizeof v);
}

// A telemetry field's value into its LCM message member. One overload per table type, and no
// conversions (the deleted template wins over any), so that a table row whose record and field do
// not fit (a double into an int8_t, a flag into a double) does not compile.
template <class Field, class Value>
void set_field(Field&, Value) = delete;
void set_field(double& field, double value) {
  field = value;
}
void set_field(std::int8_t& field, bool value) {  // an LCM boolean
  field = value ? 1 : 0;
}
void set_field(std::int8_t& field, RunPhase value) {
  field = static_cast<std::int8_t>(value);
}

/// Where the encoded messages go; used by the sink's own thread only. A message is encoded in
/// place: begin_message gives room for it, end_message sends it.
class Transport {
 public:
  virtual ~Transport() = default;
  /// Room for one message of `size` bytes on `channel`, valid until end_message(). `utime` is
  /// the message's own timestamp.
  virtual std::uint8_t* begin_message(const std::string& channel, std::int64_t utime,
                                      std::size_t size) = 0;
  virtual void end_message() = 0;
  /// The thread has caught up with the loop for now: pass on what is buffered.
  virtual void idle() {}
  /// The run ended: pass on everything sent so far.
  virtual void flush() { idle(); }
};

/// A message that is encoded on the loop thread (run info, phase changes, summary: a few per run,
/// so their cost does not matter) and queued as bytes.
struct EncodedMessage {
  const std::string* channel = nullptr;  // a channel name of the LcmSink, which outlives it
  std::int64_t utime = 0;
  std::vector<std::uint8_t> bytes;
  std::string controller;  // run_info_t only: the controller named in every gains_t
};

/// One slot of the ring: five cache lines of their own, so that the loop filling one slot and
/// the thread reading the one before never write to the same line.
struct alignas(64) Slot {
  enum class Kind : std::uint8_t { kTick, kMessage, kFlush };
  TickRecord tick;         // kTick
  std::int64_t utime = 0;  // kTick: the tick's utime
  union {
    EncodedMessage* message;  // kMessage: owned by the slot until the thread takes it
    std::uint64_t flush_id;   // kFlush
  };
  Kind kind = Kind::kTick;
};
static_assert(sizeof(Slot) == 5 * 64);

/// A single-producer, single-consumer ring of slots that the producer fills in place (one copy
/// of a tick, straight into shared memory) and the consumer reads in place. Lamport's queue, with
/// each side caching the other's index so that it reads the other core's cache line only when
/// the ring looks full (producer) or empty (consumer). boost::lockfree::spsc_queue has neither:
/// its push copies a finished element and reloads the consumer's index every time.
class SlotRing {
 public:
  explicit SlotRing(std::size_t capacity) : slots_(capacity + 1) {}  // every page touched now

  /// Producer: the next free slot, or nullptr when the ring is full.
  Slot* claim() {
    const std::size_t next = advance(head_);
    if (next == tail_seen_) {
      tail_seen_ = tail_.load(std::memory_order_acquire);
      if (next == tail_seen_) return nullptr;
    }
    return &slots_[head_];
  }
  /// Producer: hands the claimed slot to the consumer, and asks for the next slot's cache lines
  /// for writing. They were last read by the consumer's core (or have left the caches, the ring
  /// being larger than L2): fetching them now overlaps that miss with the loop's own work until
  /// the next tick, where it would otherwise stall the copy (about 60 ns of a 0.4 us tick).
  void publish() {
    head_ = advance(head_);
    head_shared_.store(head_, std::memory_order_release);
    const char* next = reinterpret_cast<const char*>(&slots_[head_]);
    for (std::size_t line = 0; line < sizeof(Slot); line += 64) {
      __builtin_prefetch(next + line, 1 /* for writing */, 3);
    }
  }

  /// Consumer: the oldest published slot, or nullptr when there is none.
  Slot* front() {
    if (tail_local_ == head_seen_) {
      head_seen_ = head_shared_.load(std::memory_order_acquire);
      if (tail_local_ == head_seen_) return nullptr;
    }
    return &slots_[tail_local_];
  }
  /// Consumer: gives the front slot back to the producer.
  void pop() {
    tail_local_ = advance(tail_local_);
    tail_.store(tail_local_, std::memory_order_release);
  }

 private:
  std::size_t advance(std::size_t i) const { return i + 1 == slots_.size() ? 0 : i + 1; }

  std::vector<Slot> slots_;
  // One cache line per writer and per shared index.
  alignas(64) std::size_t head_ = 0, tail_seen_ = 0;        // producer only
  alignas(64) std::size_t tail_local_ = 0, head_seen_ = 0;  // consumer only
  alignas(64) std::atomic<std::size_t> head_shared_{0};
  alignas(64) std::atomic<std::size_t> tail_{0};
};

/// The loop's events as duav_*_t messages on one Transport. The loop side (on_*) only copies a
/// tick into the ring; encoding and sending happen on the thread, in the order of the events.
class LcmSink final : public TelemetrySink {
 public:
  enum class WhenFull {
    kWait,       ///< the loop waits for room: nothing is lost (the log file)
    kDropTicks,  ///< a tick that finds no room is dropped and counted (the bus: best effort,
                 ///< like UDP itself); run info, phase changes and the summary still wait
  };
  /// Called at destruction when messages were dropped.
  using DropReport = std::function<void(std::int64_t dropped, std::int64_t total)>;

  /// transport == nullptr: the sink is inert (no bus, or publish: false) and starts no thread.
  /// thread_name: shown by top -H and gdb (<= 15 characters). thread_nice: added to the thread's
  /// nice value (0: the loop's own priority).
  LcmSink(const TelemetryParams& params, std::unique_ptr<Transport> transport, WhenFull when_full,
          std::size_t capacity_ticks, const char* thread_name, int thread_nice = 0,
          DropReport on_close = {})
      : channel_state_(params.channel_prefix + kChannelState),
        channel_command_(params.channel_prefix + kChannelCommand),
        channel_gains_(params.channel_prefix + kChannelGains),
        channel_status_(params.channel_prefix + kChannelStatus),
        channel_run_info_(params.channel_prefix + kChannelRunInfo),
        channel_summary_(params.channel_prefix + kChannelSummary),
        rate_hz_(params.rate_hz),
        when_full_(when_full),
        on_close_(std::move(on_close)),
        transport_(std::move(transport)),
        ring_(transport_ ? capacity_ticks : 1) {
    if (!transport_) return;
    worker_ = std::thread([this, thread_nice] {
      // Linux keeps a nice value per thread; raising it needs no privilege. A failure leaves the
      // thread at the loop's priority, which only costs the loop more of a shared core.
      if (thread_nice != 0) setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), thread_nice);
      run();
    });
    pthread_setname_np(worker_.native_handle(), thread_name);
  }

  ~LcmSink() override {
    if (!worker_.joinable()) return;
    stop_.store(true, std::memory_order_release);
    worker_.join();  // the thread sends what is still queued first
    if (dropped_ > 0 && on_close_) on_close_(dropped_, total_);
  }

  void on_run_start(const RunInfo& info) override {
    wall_clock_ = info.utime_is_wall_clock;
    decimation_ = telemetry_decimation(rate_hz_, info.sample_time_s);
    if (!transport_) return;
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
    emit(channel_run_info_, msg, msg.utime, info.controller);
  }

  void on_tick(const TickRecord& tick) override {
    if (!transport_ || (decimation_ != 1 && tick.tick % decimation_ != 0)) return;
    rethrow_if_failed();
    const std::int64_t utime = wall_clock_ ? tick.wall_time_us : experiment_time_to_utime(tick.t_s);
    last_utime_ = utime;
    total_ += 3;  // state_t, command_t, gains_t
    Slot* slot = ring_.claim();
    if (slot == nullptr) {
      if (when_full_ == WhenFull::kDropTicks) {
        dropped_ += 3;
        return;
      }
      slot = claim_waiting();
    }
    slot->tick = tick;  // the loop's whole cost: one copy
    slot->utime = utime;
    slot->kind = Slot::Kind::kTick;
    ring_.publish();
  }

  void on_phase(const PhaseEvent& event) override {
    if (!transport_) return;
    status_t msg;
    msg.utime = wall_clock_ ? wall_clock_now_us() : experiment_time_to_utime(event.t_s);
    msg.t_s = event.t_s;
    msg.phase = static_cast<std::int8_t>(event.phase);
    msg.phase_name = to_string(event.phase);
    msg.message = event.message;
    // A built-in controller has none of these counters: 0.
    msg.external_missed_ticks = counter(event.controller_counters, kExternalMissedTicks);
    msg.external_late_replies = counter(event.controller_counters, kExternalLateReplies);
    msg.external_rejected_replies = counter(event.controller_counters, kExternalRejectedReplies);
    emit(channel_status_, msg, msg.utime);
  }

  void on_run_end(const RunSummary& summary) override {
    if (!transport_) return;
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
    flush();
  }

 private:
  static constexpr std::chrono::milliseconds kPoll{2};

  void rethrow_if_failed() const {
    if (failed_.load(std::memory_order_acquire)) std::rethrow_exception(error_);
  }

  /// Only the thread makes room, and it waits for nothing but time (and the disk).
  Slot* claim_waiting() {
    Slot* slot = nullptr;
    while ((slot = ring_.claim()) == nullptr) {
      std::this_thread::sleep_for(std::chrono::microseconds(50));
      rethrow_if_failed();
    }
    return slot;
  }

  template <class Message>
  void emit(const std::string& channel, const Message& msg, std::int64_t utime,
            std::string controller = {}) {
    rethrow_if_failed();
    auto encoded = std::make_unique<EncodedMessage>();
    encoded->channel = &channel;
    encoded->utime = utime;
    encoded->controller = std::move(controller);
    const int size = msg.getEncodedSize();
    encoded->bytes.resize(static_cast<std::size_t>(size));
    if (msg.encode(encoded->bytes.data(), 0, size) != size) {
      throw Error("LCM encoding of a message for " + channel + " failed");
    }
    last_utime_ = utime;
    ++total_;
    Slot* slot = claim_waiting();
    slot->message = encoded.release();  // the thread deletes it
    slot->kind = Slot::Kind::kMessage;
    ring_.publish();
  }

  /// Returns once the thread has sent everything queued before and flushed the transport.
  void flush() {
    const std::uint64_t id = ++flush_requested_;
    Slot* slot = claim_waiting();
    slot->flush_id = id;
    slot->kind = Slot::Kind::kFlush;
    ring_.publish();
    while (flushed_.load(std::memory_order_acquire) < id) {
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
    rethrow_if_failed();
  }

  // --- The sink's thread ------------------------------------------------------------------------

  void run() {
    while (true) {
      const bool stopping = stop_.load(std::memory_order_acquire);
      bool any = false;
      while (Slot* slot = ring_.front()) {
        handle(*slot);
        ring_.pop();
        any = true;
      }
      if (any) guarded([this] { transport_->idle(); });
      if (stopping) return;  // stop_ was set before this last drain
      std::this_thread::sleep_for(kPoll);
    }
  }

  /// Runs an action of the transport; after a failure it runs none (but the ring is still
  /// drained, so that a waiting loop wakes to the error, not to a full ring).
  template <class Action>
  void guarded(Action&& action) {
    if (failed_.load(std::memory_order_relaxed)) return;
    try {
      action();
    } catch (...) {
      error_ = std::current_exception();
      failed_.store(true, std::memory_order_release);
    }
  }

  void handle(Slot& slot) {
    switch (slot.kind) {
      case Slot::Kind::kTick:
        guarded([&] { send_tick(slot.tick, slot.utime); });
        break;
      case Slot::Kind::kMessage: {
        const std::unique_ptr<EncodedMessage> m(slot.message);
        if (!m->controller.empty()) std::get<gains_t>(messages_).controller = m->controller;
        guarded([&] {
          std::uint8_t* dst = transport_->begin_message(*m->channel, m->utime, m->bytes.size());
          std::memcpy(dst, m->bytes.data(), m->bytes.size());
          transport_->end_message();
        });
        break;
      }
      case Slot::Kind::kFlush:
        guarded([this] { transport_->flush(); });
        flushed_.store(slot.flush_id, std::memory_order_release);
        break;
    }
  }

  template <class Message>
  void send(const std::string& channel, const Message& msg, std::int64_t utime) {
    const int size = msg.getEncodedSize();
    std::uint8_t* dst = transport_->begin_message(channel, utime, static_cast<std::size_t>(size));
    if (msg.encode(dst, 0, size) != size) {
      throw Error("LCM encoding of a message for " + channel + " failed");
    }
    transport_->end_message();
  }

  void send_tick(const TickRecord& tick, std::int64_t utime) {
    auto& [state, command, gains] = messages_;
    // The fields the telemetry field table (python/duav/columns.csv) does not hold: each
    // message's header, and the enumerations that are not timeseries.csv columns.
    state.utime = command.utime = gains.utime = utime;
    state.tick = command.tick = gains.tick = tick.tick;
    state.sample_status = static_cast<std::int8_t>(tick.meas.status);
    command.status = static_cast<std::int8_t>(tick.command.status);
    // Every field of the table, each into the message member it names.
#define DUAV_SET(name, type, record, message, field) \
  set_field(std::get<message>(messages_).field, tick.record);
    DUAV_TELEMETRY_FIELDS(DUAV_SET)
#undef DUAV_SET
    send(channel_state_, state, utime);
    send(channel_command_, command, utime);
    send(channel_gains_, gains, utime);
  }

  // Fixed at construction, read by both sides.
  const std::string channel_state_, channel_command_, channel_gains_, channel_status_,
      channel_run_info_, channel_summary_;
  const double rate_hz_;
  const WhenFull when_full_;
  DropReport on_close_;
  std::unique_ptr<Transport> transport_;  // used by the thread only
  SlotRing ring_;

  // The loop's side.
  bool wall_clock_ = false;
  int decimation_ = 1;
  std::int64_t last_utime_ = 0;
  std::int64_t total_ = 0, dropped_ = 0;  // messages
  std::uint64_t flush_requested_ = 0;

  // The thread's side. Reused every tick so that encoding does not allocate; gains_t::controller
  // is set once, from the run info.
  std::tuple<state_t, command_t, gains_t> messages_;

  // Shared. Each has one writer; the thread's acknowledgement sits on its own cache line.
  alignas(64) std::atomic<std::uint64_t> flushed_{0};
  std::atomic<bool> stop_{false}, failed_{false};
  std::exception_ptr error_;  // written by the thread before failed_ turns true
  std::thread worker_;        // last: starts once everything above exists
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

/// lcm_publish, one datagram (one sendmsg, about 3 us of CPU) per message.
class BusTransport final : public Transport {
 public:
  /// owned: destroy lcm with the transport. warnings: where the one warning goes (may be null
  /// when the caller owns a working instance).
  BusTransport(lcm_t* lcm, bool owned, std::string url, std::ostream* warnings)
      : lcm_(lcm), owned_(owned), url_(std::move(url)), warnings_(warnings) {}
  ~BusTransport() override {
    if (owned_) lcm_destroy(lcm_);
  }

  std::uint8_t* begin_message(const std::string& channel, std::int64_t /*utime*/,
                              std::size_t size) override {
    channel_ = &channel;
    buffer_.resize(size);
    return buffer_.data();
  }

  void end_message() override {
    if (lcm_publish(lcm_, channel_->c_str(), buffer_.data(),
                    static_cast<unsigned>(buffer_.size())) != 0 &&
        !warned_) {
      warned_ = true;
      if (warnings_ != nullptr) {
        // One write: this runs on the publishing thread, beside the loop's own output.
        std::ostringstream text;
        text << "duav: warning: publishing on the LCM bus " << url_ << " failed (channel "
             << *channel_ << "); telemetry messages that cannot be sent are dropped, the run "
             << "goes on.\n"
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
  bool warned_ = false;
  const std::string* channel_ = nullptr;
  std::vector<std::uint8_t> buffer_;
};

/// An LCM event log written directly: each event is laid out in a buffer (header, channel and
/// the message encoded in place) and the buffer goes to the kernel in one write(2) per about
/// 1 MiB. LCM's own lcm_eventlog_write_event makes seven stdio calls per event.
class LogFileTransport final : public Transport {
 public:
  explicit LogFileTransport(const std::string& path) : path_(path), fd_(open_new(path)) {
    if (fd_ < 0) {
      throw Error("cannot create the LCM log file " + path + ": " + std::strerror(errno));
    }
    buffer_.resize(kLogWriteBytes);
  }
  ~LogFileTransport() override {
    try {
      write_out();
    } catch (const Error&) {
      // A failed write has already been reported, or the run is unwinding from another error.
    }
    ::close(fd_);
  }

  std::uint8_t* begin_message(const std::string& channel, std::int64_t utime,
                              std::size_t size) override {
    const std::size_t event_bytes = kLogEventHeaderBytes + channel.size() + size;
    if (used_ + event_bytes > buffer_.size()) {
      write_out();
      if (event_bytes > buffer_.size()) buffer_.resize(event_bytes);
    }
    std::uint8_t* p = buffer_.data() + used_;
    put_be32(p, kLogSyncWord);
    put_be64(p + 4, static_cast<std::uint64_t>(event_number_));
    put_be64(p + 12, static_cast<std::uint64_t>(utime));
    put_be32(p + 20, static_cast<std::uint32_t>(channel.size()));
    put_be32(p + 24, static_cast<std::uint32_t>(size));
    std::memcpy(p + kLogEventHeaderBytes, channel.data(), channel.size());
    pending_ = event_bytes;
    return p + kLogEventHeaderBytes + channel.size();
  }

  void end_message() override {
    used_ += pending_;
    pending_ = 0;
    ++event_number_;
  }

  void idle() override { write_out(); }

 private:
  /// A regular file from an earlier run into the same folder is removed rather than truncated:
  /// ext4 (auto_da_alloc) writes a file that was truncated to zero and written again out to disk
  /// when it is closed, which stalls the end of a run by tens of milliseconds per 100 MiB of
  /// log; a new file is written back in the background as usual. Anything else (a device such
  /// as /dev/full, a link) is opened as it is.
  static int open_new(const std::string& path) {
    struct stat st {};
    if (::lstat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode)) ::unlink(path.c_str());
    return ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  }

  void write_out() {
    std::size_t done = 0;
    while (done < used_) {
      const ssize_t n = ::write(fd_, buffer_.data() + done, used_ - done);
      if (n < 0) {
        if (errno == EINTR) continue;
        used_ = 0;  // the bytes are lost either way; do not report them twice
        throw Error("writing the LCM log file " + path_ + " failed: " + std::strerror(errno));
      }
      done += static_cast<std::size_t>(n);
    }
    used_ = 0;
  }

  std::string path_;
  int fd_;
  std::vector<std::uint8_t> buffer_;
  std::size_t used_ = 0, pending_ = 0;
  std::int64_t event_number_ = 0;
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
  auto inert = [&params] {
    return std::make_unique<LcmSink>(params, nullptr, LcmSink::WhenFull::kDropTicks, 0, "");
  };
  if (params.publish == TelemetryParams::Publish::kNever) return inert();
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
    return inert();
  }
  std::ostream* out = &warnings;
  auto report = [out, url](std::int64_t dropped, std::int64_t total) {
    std::ostringstream text;
    text << "duav: note: the LCM bus " << url << " could not keep up with the run: " << dropped
         << " of " << total << " telemetry messages were not published (run.lcmlog has them "
         << "all; to watch live use --realtime or a lower telemetry.rate_hz).\n";
    *out << text.str() << std::flush;
  };
  return std::make_unique<LcmSink>(params, std::make_unique<BusTransport>(lcm, true, url, out),
                                   LcmSink::WhenFull::kDropTicks, kBusQueueTicks, "duav-lcm-bus",
                                   kBusThreadNice, report);
}

std::unique_ptr<TelemetrySink> make_lcm_publisher(lcm_t* lcm, const TelemetryParams& params) {
  if (lcm == nullptr) throw Error("make_lcm_publisher: no LCM instance given");
  return std::make_unique<LcmSink>(
      params, std::make_unique<BusTransport>(lcm, false, "(caller's instance)", nullptr),
      LcmSink::WhenFull::kDropTicks, kBusQueueTicks, "duav-lcm-bus", kBusThreadNice);
}

std::unique_ptr<TelemetrySink> make_lcm_log_writer(const std::string& path,
                                                   const TelemetryParams& params) {
  return std::make_unique<LcmSink>(params, std::make_unique<LogFileTransport>(path),
                                   LcmSink::WhenFull::kWait, kLogQueueTicks, "duav-lcm-log");
}

}  // namespace duav
