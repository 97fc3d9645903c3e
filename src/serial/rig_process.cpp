// The rig as a duav::Process: handshake, arming, one SET_PWM per tick on absolute deadlines,
// telemetry -> Measurement through the calibration, and the descent in safe_stop()
// (docs/rig.md, "Arming and landing").
#include <sys/prctl.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>

#include "duav/config.hpp"
#include "duav/error.hpp"
#include "duav/realtime.hpp"
#include "duav/rig_process.hpp"
#include "duav/serial_port.hpp"

namespace duav {

namespace {

/// Replies to ARM and DISARM come within a few ms on any baud rate we support.
constexpr double kCommandReplyTimeout_s = 0.2;

/// The last stretch before a deadline is slept with clock_nanosleep (TIMER_ABSTIME), whose
/// wake-up is more precise than ppoll's timeout; input arriving in it is read right after.
constexpr std::int64_t kPreciseSleep_ns = 200'000;

std::int64_t percentile(std::vector<std::int64_t> v, double p) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::size_t>(std::ceil(p / 100.0 * static_cast<double>(v.size())));
  const std::size_t idx = std::min(v.size() - 1, k == 0 ? 0 : k - 1);
  std::nth_element(v.begin(), v.begin() + static_cast<long>(idx), v.end());
  return v[idx];
}

std::string flags_text(std::uint8_t flags) {
  std::string s;
  const std::pair<std::uint8_t, const char*> names[] = {
      {DUAV_FLAG_ARMED, "armed"},         {DUAV_FLAG_ARMING, "arming"},
      {DUAV_FLAG_FAILSAFE, "failsafe"},   {DUAV_FLAG_WATCHDOG, "watchdog"},
      {DUAV_FLAG_PWM_CLAMPED, "clamped"}, {DUAV_FLAG_RX_ERROR, "rx_error"}};
  for (const auto& [bit, name] : names) {
    if (flags & bit) s += (s.empty() ? "" : "|") + std::string(name);
  }
  return s.empty() ? "disarmed" : s;
}

}  // namespace

RigConnector serial_port_connector() {
  RigConnector c;
  c.open = [](const RigParams& p) -> std::unique_ptr<RigTransport> {
    return std::make_unique<SerialPort>(p.device, p.baud);
  };
  c.wall_clock = true;
  return c;
}

RigProcess::RigProcess(RigParams params, RigConnector connector,
                       std::optional<std::uint32_t> nonce_seed)
    : params_(std::move(params)),
      connector_(std::move(connector)),
      calibration_(params_.adc, params_.laser, params_.load_cell),
      period_ns_(std::llround(params_.sample_time_s * 1e9)),
      spin_ns_(std::llround(params_.spin_wait_us * 1e3)),
      load_kgf_(std::numeric_limits<double>::quiet_NaN()) {
  if (!(params_.sample_time_s > 0.0)) throw SerialError("rig sample time must be positive");
  // A spin of a whole period would never sleep: the loop would own a core outright.
  if (!(spin_ns_ >= 0 && spin_ns_ < period_ns_)) {
    std::ostringstream os;
    os << "rig spin wait " << params_.spin_wait_us << " us must lie in [0, "
       << params_.sample_time_s * 1e6 << ") us, the sample period";
    throw SerialError(os.str());
  }
  std::mt19937 nonces(nonce_seed ? *nonce_seed : std::random_device{}());
  nonce_ = [nonces]() mutable { return static_cast<std::uint32_t>(nonces()); };
  errors_per_tick_.assign(static_cast<std::size_t>(std::max(1, params_.error_storm_window_ticks)),
                          0);
}

RigProcess::~RigProcess() {
  safe_stop();
}

std::int64_t RigProcess::now_ns() const {
  return link_->transport().now_ns();
}

std::uint16_t RigProcess::to_wire_pwm(double pwm_us) const {
  if (!std::isfinite(pwm_us)) pwm_us = params_.pwm_min_us;
  pwm_us = std::clamp(pwm_us, params_.pwm_min_us, params_.pwm_max_us);
  return static_cast<std::uint16_t>(std::lround(pwm_us));
}

void RigProcess::handshake() {
  const std::string& dev = params_.device;
  for (int attempt = 0; attempt < params_.handshake_attempts; ++attempt) {
    duav_message_t hello{};
    hello.type = DUAV_MSG_HELLO;
    hello.body.hello.nonce = nonce_();
    const std::uint16_t hello_seq = link_->send(hello);
    std::optional<duav_device_info_t> info;
    std::optional<duav_error_t> refused;
    const std::int64_t deadline = now_ns() + std::llround(params_.handshake_timeout_s * 1e9);
    link_->receive_until(deadline, [&](const duav_message_t& m) {
      if (m.type == DUAV_MSG_DEVICE_INFO && m.body.device_info.nonce == hello.body.hello.nonce) {
        info = m.body.device_info;
        return true;
      }
      if (m.type == DUAV_MSG_ERROR && m.body.error.ref_seq == hello_seq &&
          m.body.error.code == DUAV_ERR_CODE_BAD_STATE) {
        refused = m.body.error;
        return true;
      }
      return false;
    });
    if (refused) {
      // The device is armed by another session that is still feeding its watchdog: another
      // pilot flies it (docs/protocol.md, "One pilot"). Nothing more is sent.
      throw SafetyError("device at " + dev + " is armed by another session (HELLO refused, " +
                        (refused->detail == DUAV_DEVICE_ARMING ? "arming" : "armed") +
                        "): another pilot is flying it; this one sends nothing more");
    }
    if (link_->foreign_version()) {
      throw SerialError("device at " + dev + " speaks protocol version " +
                        std::to_string(*link_->foreign_version()) + "; this host speaks version " +
                        std::to_string(DUAV_PROTOCOL_VERSION) +
                        " (flash the firmware of this duav release)");
    }
    if (!info) continue;
    DeviceInfo d;
    d.firmware_major = info->firmware_major;
    d.firmware_minor = info->firmware_minor;
    d.adc_bits = info->adc_bits;
    d.adc_reference_mv = info->adc_reference_mv;
    d.sample_period_us = info->sample_period_us;
    d.pwm_hard_min_us = info->pwm_hard_min_us;
    d.pwm_hard_max_us = info->pwm_hard_max_us;
    device_info_ = d;
    if (d.adc_bits != params_.adc.bits) {
      throw SafetyError("device at " + dev + " has a " + std::to_string(d.adc_bits) +
                        "-bit ADC; hardware.adc.bits is " + std::to_string(params_.adc.bits));
    }
    if (params_.pwm_min_us < d.pwm_hard_min_us || params_.pwm_max_us > d.pwm_hard_max_us) {
      std::ostringstream os;
      os << "actuator PWM range [" << params_.pwm_min_us << ", " << params_.pwm_max_us
         << "] us exceeds the device's limits [" << d.pwm_hard_min_us << ", " << d.pwm_hard_max_us
         << "] us";
      throw SafetyError(os.str());
    }
    return;
  }
  std::ostringstream os;
  os << "no reply to HELLO from " << dev << " after " << params_.handshake_attempts << " x "
     << params_.handshake_timeout_s << " s at " << params_.baud
     << " baud (is it the rig, at this baud rate? an Arduino resets when its port opens: raise "
        "hardware.handshake.attempts if it boots slowly)";
  throw SerialError(os.str());
}

void RigProcess::arm() {
  duav_message_t arm{};
  arm.type = DUAV_MSG_ARM;
  arm.body.arm.watchdog_ms =
      static_cast<std::uint16_t>(std::lround(params_.watchdog_timeout_s * 1000.0));
  arm.body.arm.arming_ms =
      static_cast<std::uint16_t>(std::lround(params_.esc_arming_time_s * 1000.0));
  arm.body.arm.pwm_min_us = to_wire_pwm(params_.pwm_min_us);
  arm.body.arm.pwm_max_us = to_wire_pwm(params_.pwm_max_us);

  bool accepted = false;
  const int attempts = std::max(3, params_.handshake_attempts);
  for (int attempt = 0; attempt < attempts && !accepted; ++attempt) {
    const std::uint16_t seq = link_->send(arm);
    std::optional<duav_message_t> reply;
    link_->receive_until(now_ns() + std::llround(kCommandReplyTimeout_s * 1e9),
                         [&](const duav_message_t& m) {
                           if ((m.type == DUAV_MSG_TELEMETRY && m.body.telemetry.ack_seq == seq) ||
                               (m.type == DUAV_MSG_ERROR && m.body.error.ref_seq == seq)) {
                             reply = m;
                             return true;
                           }
                           return false;
                         });
    if (!reply) continue;
    if (reply->type == DUAV_MSG_TELEMETRY) {
      accepted = (reply->body.telemetry.flags & (DUAV_FLAG_ARMING | DUAV_FLAG_ARMED)) != 0;
      continue;
    }
    if (reply->body.error.code == DUAV_ERR_CODE_BAD_STATE) {
      // Already arming or armed. After an earlier ARM of ours, that one got through and only
      // its reply was lost: no other session can have armed it since (the lock, and the device
      // refuses another session's HELLO once armed), so it is ours. On our first ARM, another
      // session armed it after our HELLO: a host never disarms a vehicle it did not arm (it may
      // be in the air); a session that died leaves the device in FAILSAFE, which ARM accepts.
      if (attempt > 0) {
        accepted = true;
        continue;
      }
      throw SafetyError("device at " + params_.device +
                        " was armed by another session during the handshake; not touching it");
    }
    throw SafetyError("device refused ARM (error code " + std::to_string(reply->body.error.code) +
                      "): check hardware.watchdog_timeout_s, hardware.esc_arming_time_s and the "
                      "actuator PWM range against docs/protocol.md");
  }
  if (!accepted) throw SerialError("device at " + params_.device + " did not accept ARM");
  armed_ = true;

  // ESC arming: the device holds the minimum pulse; the heartbeats feed its watchdog meanwhile.
  const std::int64_t give_up = now_ns() + std::llround((params_.esc_arming_time_s + 1.0) * 1e9);
  for (;;) {
    duav_message_t hb{};
    hb.type = DUAV_MSG_HEARTBEAT;
    link_->send(hb);
    link_->receive_until(now_ns() + period_ns_);
    const auto& t = link_->latest_telemetry();
    if (t && (t->body.flags & DUAV_FLAG_FAILSAFE)) {
      throw SafetyError("device went to failsafe while arming (flags " + flags_text(t->body.flags) +
                        ")");
    }
    if (t && (t->body.flags & DUAV_FLAG_ARMED)) return;
    if (now_ns() > give_up) {
      throw SerialError("device did not report ARMED within hardware.esc_arming_time_s + 1 s");
    }
  }
}

Measurement RigProcess::start() {
  if (link_) throw SerialError("RigProcess::start called twice");
  // Timer slack defaults to 50 us, which would show up as tick jitter of the same size.
  prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  if (params_.realtime_priority > 0) {
    try {
      enter_realtime(params_.realtime_priority);
    } catch (const Error& e) {
      throw Error(std::string("control loop: ") + e.what() +
                  " (grant rtprio and an unlimited memlock in /etc/security/limits.conf, or "
                  "set hardware.realtime_priority: 0)");
    }
  }
  link_ = std::make_unique<RigLink>(connector_.open(params_));
  handshake();
  if (params_.dry_run) {
    duav_message_t hb{};
    hb.type = DUAV_MSG_HEARTBEAT;
    link_->send(hb);
    link_->receive_until(now_ns() + std::llround(kCommandReplyTimeout_s * 1e9),
                         [](const duav_message_t& m) { return m.type == DUAV_MSG_TELEMETRY; });
  } else {
    arm();
  }
  if (!link_->latest_telemetry()) throw SerialError("no telemetry from " + params_.device);
  start_ns_ = now_ns();
  tick_ = 0;
  // The storm window judges the flight; what the handshake weathered is in the counters.
  errors_seen_ = link_threats();
  last_ = measure();
  last_.status = SampleStatus::kOk;
  last_pwm_us_ = last_.applied_pwm_us;
  return last_;
}

void RigProcess::wait_for_tick(std::int64_t tick) {
  const std::int64_t deadline = start_ns_ + tick * period_ns_;
  const std::int64_t precise_ns = std::min(kPreciseSleep_ns, period_ns_ / 4);
  link_->receive_until(deadline - std::max(precise_ns, spin_ns_));
  // hardware.spin_wait_us: a timer wake-up is only as punctual as the kernel's timer interrupt,
  // which on a virtual machine comes through the hypervisor (up to ~580 us late at p99 on the
  // 2-vCPU KVM guest of docs/performance.md, "bare sleep lateness", even at SCHED_FIFO). Waking
  // spin_ns_ early and polling the clock (the vDSO: no system call, no sleep) absorbs that; the
  // price is spin_ns_ / period of one core, e.g. 300 us at 500 Hz = 15 %. Input arriving meanwhile
  // is read right after.
  const std::int64_t late = link_->transport().wait_until(deadline, spin_ns_) - deadline;
  lateness_ns_.push_back(late);
  if (late > period_ns_ / 2) ++missed_ticks_;
  link_->receive_until(0);  // what arrived during the precise sleep
}

Measurement RigProcess::measure() {
  const auto& t = link_->latest_telemetry();
  Measurement m = last_;
  m.t_s = static_cast<double>(tick_) * params_.sample_time_s;
  m.z_true_mm = std::numeric_limits<double>::quiet_NaN();
  m.zdot_true_mm_s = std::numeric_limits<double>::quiet_NaN();
  if (!t) {
    m.status = SampleStatus::kStale;
    return m;
  }
  const bool fresh = t->serial != returned_serial_;
  returned_serial_ = t->serial;
  const std::uint8_t flags = t->body.flags;
  m.z_mm = calibration_.z_mm(t->body.laser_adc);
  m.applied_pwm_us = t->body.pwm_us;
  load_kgf_ = calibration_.load_kgf(t->body.load_adc);

  const bool watchdog = (flags & DUAV_FLAG_WATCHDOG) != 0;
  if (watchdog && !was_watchdog_) ++watchdog_trips_;
  was_watchdog_ = watchdog;
  if (fresh && (flags & DUAV_FLAG_RX_ERROR)) ++device_rx_error_ticks_;
  if (fresh && (flags & DUAV_FLAG_PWM_CLAMPED)) ++clamped_ticks_;

  // A device that is no longer armed (failsafe, or a reset that lost the arming) does not
  // follow the commands any more: the loop must land and stop.
  const bool following = params_.dry_run || (flags & DUAV_FLAG_ARMED);
  if ((flags & DUAV_FLAG_FAILSAFE) || !following) {
    m.status = SampleStatus::kFailsafe;
    ++failsafe_ticks_;
  } else if (!fresh) {
    m.status = SampleStatus::kStale;
    ++stale_ticks_;
  } else {
    m.status = SampleStatus::kOk;
  }
  return m;
}

std::int64_t RigProcess::link_threats() const {
  // What threatens the link is a frame that did not get through, not the bytes the decoder
  // discarded while resynchronising: noise between frames (1.6 kB/s of it was seen to end
  // flights) costs no telemetry. Counted are the device's frames lost or corrupted (a gap in its
  // seq), the ERROR replies, and the telemetry that says the device rejected one of ours.
  const LinkCounters& c = link_->counters();
  return c.lost_device_frames + c.device_errors + device_rx_error_ticks_;
}

void RigProcess::check_error_storm() {
  const std::int64_t total = link_threats();
  // A tick counts once however many frames it lost: a host that was held off the CPU and works
  // off its backlog at once makes the device drop a burst of replies (its transmit queue is
  // full), which is one event, not a storm; a link that loses frames tick after tick is.
  const std::int64_t now = total - errors_seen_ > 0 ? 1 : 0;
  errors_seen_ = total;
  errors_per_tick_[static_cast<std::size_t>(tick_) % errors_per_tick_.size()] = now;
  std::int64_t sum = 0;
  for (std::int64_t e : errors_per_tick_) sum += e;
  if (sum > params_.error_storm_max_errors) {
    storm_ = true;
    std::ostringstream os;
    os << "protocol error storm: " << sum << " of the last " << errors_per_tick_.size()
       << " ticks lost or had rejected frames (hardware.error_storm.max_errors is "
       << params_.error_storm_max_errors << "); check the cable, the baud rate and the ground";
    throw SerialError(os.str());
  }
}

Measurement RigProcess::step(double pwm_us) {
  if (!link_ || !link_->is_open()) throw SerialError("rig link is not open");
  try {
    duav_message_t cmd{};
    if (params_.dry_run) {
      cmd.type = DUAV_MSG_HEARTBEAT;
    } else {
      cmd.type = DUAV_MSG_SET_PWM;
      cmd.body.set_pwm.pwm_us = to_wire_pwm(pwm_us);
    }
    last_pwm_us_ = params_.dry_run ? params_.pwm_min_us : cmd.body.set_pwm.pwm_us;
    link_->send(cmd);
    ++tick_;
    wait_for_tick(tick_);
  } catch (const SerialError& e) {
    disconnected_ = true;
    if (params_.dry_run || !armed_) throw;
    // Nothing reaches the device any more: say what brings the vehicle down instead.
    std::ostringstream os;
    os << e.what() << "; the device's watchdog sets the ESC to minimum "
       << params_.watchdog_timeout_s << " s after the last command it received";
    throw SerialError(os.str());
  }
  last_ = measure();
  check_error_storm();
  return last_;
}

void RigProcess::safe_stop() noexcept {
  if (stopped_) return;
  stopped_ = true;
  if (!link_ || !link_->is_open()) return;
  if (disconnected_) {
    // Nothing reaches the device any more; its watchdog brings the ESC to minimum.
    link_->close();
    return;
  }
  try {
    const auto& t = link_->latest_telemetry();
    const bool following = t && (t->body.flags & DUAV_FLAG_ARMED);
    if (armed_ && !params_.dry_run && following && last_pwm_us_ > params_.pwm_min_us) {
      // The loop did not fly its descent (it ends each descent at the ESC minimum): fly the same
      // law here, on the telemetry, one SET_PWM per tick. The deadlines continue from now: the
      // exception that led here may have come mid-tick.
      Descent descent(params_.landing, DescentVehicle{params_.hover_pwm_us, params_.pwm_min_us,
                                                      params_.pwm_max_us, params_.sample_time_s});
      descent.start(0.0);
      start_ns_ = now_ns() - tick_ * period_ns_;
      Measurement m = last_;
      for (;;) {
        const DescentCommand d = descent.update(m.z_mm, m.status != SampleStatus::kStale);
        duav_message_t cmd{};
        cmd.type = DUAV_MSG_SET_PWM;
        cmd.body.set_pwm.pwm_us = to_wire_pwm(d.pwm_us);
        link_->send(cmd);
        last_pwm_us_ = cmd.body.set_pwm.pwm_us;
        ++tick_;
        ++safe_stop_ticks_;
        wait_for_tick(tick_);
        m = measure();
        if (d.done) break;
      }
    }
    // Repeated until confirmed: a noisy link loses some; the watchdog would act later anyway.
    for (int attempt = 0; attempt < 10; ++attempt) {
      duav_message_t disarm{};
      disarm.type = DUAV_MSG_DISARM;
      const std::uint16_t seq = link_->send(disarm);
      const bool ok = link_->receive_until(
          now_ns() + std::llround(kCommandReplyTimeout_s * 1e9), [&](const duav_message_t& m) {
            return m.type == DUAV_MSG_TELEMETRY && m.body.telemetry.ack_seq == seq &&
                   !(m.body.telemetry.flags & (DUAV_FLAG_ARMED | DUAV_FLAG_ARMING));
          });
      if (ok) {
        armed_ = false;
        break;
      }
    }
  } catch (...) {
    // safe_stop never throws; the device's watchdog covers whatever did not get through.
  }
  link_->close();
}

std::optional<SensorRange> RigProcess::sensor_range() const {
  const double lsb = calibration_.z_resolution_mm();
  const auto top_code = static_cast<std::uint16_t>((1u << params_.adc.bits) - 1u);
  const double z_near = calibration_.z_mm(0);        // 200 mm: the range's start
  const double z_far = calibration_.z_mm(top_code);  // saturated: at or past 1000 mm
  // Half a code inside the saturated one, a whole code beyond the near end's.
  if (z_far > z_near) return SensorRange{z_near - lsb, z_far - 0.5 * lsb};
  return SensorRange{z_far + 0.5 * lsb, z_near + lsb};
}

Counters RigProcess::counters() const {
  Counters c;
  if (link_) {
    const LinkCounters& l = link_->counters();
    c.emplace_back("link_frames_sent", l.frames_sent);
    c.emplace_back("link_bytes_sent", l.bytes_sent);
    c.emplace_back("link_frames_received", l.frames_received);
    c.emplace_back("link_bytes_received", l.bytes_received);
    c.emplace_back("link_telemetry_received", l.telemetry_received);
    c.emplace_back("link_acked_commands", l.acked_commands);
    c.emplace_back("link_lost_device_frames", l.lost_device_frames);
    c.emplace_back("link_device_errors", l.device_errors);
    c.emplace_back("link_rejected_frames", l.rejected_frames());
    c.emplace_back("link_cobs_errors", l.decoder.cobs_errors);
    c.emplace_back("link_short_errors", l.decoder.short_errors);
    c.emplace_back("link_crc_errors", l.decoder.crc_errors);
    c.emplace_back("link_version_errors", l.decoder.version_errors);
    c.emplace_back("link_type_errors", l.decoder.type_errors);
    c.emplace_back("link_length_errors", l.decoder.length_errors);
    c.emplace_back("link_overflow_errors", l.decoder.overflow_errors);
    c.emplace_back("link_bytes_discarded", l.decoder.bytes_discarded);
    const auto& lat = link_->latencies_ns();
    c.emplace_back("link_latency_p50_us", percentile(lat, 50.0) / 1000);
    c.emplace_back("link_latency_p99_us", percentile(lat, 99.0) / 1000);
    c.emplace_back("link_latency_max_us", percentile(lat, 100.0) / 1000);
  }
  c.emplace_back("rig_stale_ticks", stale_ticks_);
  c.emplace_back("rig_failsafe_ticks", failsafe_ticks_);
  c.emplace_back("rig_watchdog_trips", watchdog_trips_);
  c.emplace_back("rig_device_rx_error_ticks", device_rx_error_ticks_);
  c.emplace_back("rig_pwm_clamped_ticks", clamped_ticks_);
  c.emplace_back("rig_missed_ticks", missed_ticks_);
  c.emplace_back("rig_tick_late_p50_us", percentile(lateness_ns_, 50.0) / 1000);
  c.emplace_back("rig_tick_late_p99_us", percentile(lateness_ns_, 99.0) / 1000);
  c.emplace_back("rig_tick_late_max_us", percentile(lateness_ns_, 100.0) / 1000);
  c.emplace_back("rig_error_storm", storm_ ? 1 : 0);
  c.emplace_back("rig_link_lost", disconnected_ ? 1 : 0);
  c.emplace_back("rig_safe_stop_ticks", safe_stop_ticks_);
  c.emplace_back("rig_disarmed", (stopped_ && !armed_) ? 1 : 0);
  return c;
}

}  // namespace duav

namespace duav {

std::unique_ptr<RigProcess> make_rig_process(const ExperimentConfig& config,
                                             const RigCommandLine& cli) {
  return std::make_unique<RigProcess>(parse_rig_params(config, cli));
}

}  // namespace duav
