// The emulated Arduino of duav_emulator (include/duav/rig_emulator.hpp, docs/rig.md).
#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>

#include "duav/error.hpp"
#include "duav/pacer.hpp"
#include "duav/plant_thrust.hpp"
#include "duav/rig_emulator.hpp"

namespace duav {

namespace {
constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();
/// Bytes between delimiters kept for the per-frame fault decision; longer runs are garbage and
/// go to the decoder unjudged.
constexpr std::size_t kMaxJudgedFrame = 64;
/// A wake-up this much later than the emulator's 1 ms event period means it was starved.
constexpr std::int64_t kStarved_ns = 20'000'000;
}  // namespace

double load_cell_thrust_kgf(const PlantParams& plant, double applied_pwm_us, double z_mm) {
  // The plant model's own thrust (eq. (1) or the configured rig effects): T = m G(z) (g + A(p)).
  return thrust_kgf(plant, applied_pwm_us, z_mm);
}

double EscModel::on_pulse(double t_s, double pulse_us) {
  if (pulse_us <= idle_max_us_) {
    if (idle_since_s_ < 0.0) idle_since_s_ = t_s;
    // 1e-9: a pulse exactly arming_s after the first idle one arms, despite rounding of t_s.
    if (t_s - idle_since_s_ >= arming_s_ - 1e-9) armed_ = true;
  } else {
    idle_since_s_ = -1.0;
  }
  output_us_ = armed_ ? pulse_us : static_cast<double>(DUAV_PWM_HARD_MIN_US);
  return output_us_;
}

void EscModel::disarm() {
  armed_ = false;
  idle_since_s_ = -1.0;
  output_us_ = DUAV_PWM_HARD_MIN_US;
}

EmulatedRig::EmulatedRig(EmulatorParams params, RigCalibration calibration,
                         PlantParams plant_params, std::unique_ptr<Plant> plant, PlantState initial,
                         std::int64_t start_ns)
    : params_(params),
      calibration_(calibration),
      plant_params_(plant_params),
      plant_(std::move(plant)),
      start_ns_(start_ns),
      byte_ns_(std::llround(byte_time_s(params.baud) * 1e9)),
      period_ns_(static_cast<std::int64_t>(params.sample_period_us) * 1000),
      rng_(params.seed),
      rx_wire_free_ns_(start_ns),
      tx_wire_free_ns_(start_ns),
      next_sample_ns_(start_ns + period_ns_),
      esc_(params.esc_arming_s, params.esc_idle_max_us) {
  const duav_device_config_t config{
      1, 0, static_cast<std::uint8_t>(calibration_.adc().bits),
      static_cast<std::uint16_t>(std::lround(calibration_.adc().reference_v * 1000.0)),
      params_.sample_period_us};
  duav_device_init(&device_, &config, 0);
  duav_decoder_init(&decoder_);
  initial.t_s = 0.0;
  plant_->reset(initial);
  adc_.time_us = 0;
  adc_.laser_adc = calibration_.laser_code(plant_->state().sensed_z_mm);
  adc_.load_adc = calibration_.load_code(0.0);
  last_.z_true_mm = plant_->state().z_mm;
  last_.device_pwm_us = duav_device_pwm_us(&device_);
  last_.esc_pwm_us = esc_.output_us();
  last_.laser_adc = adc_.laser_adc;
  last_.load_adc = adc_.load_adc;
}

double EmulatedRig::since_start_s(std::int64_t t_ns) const {
  return static_cast<double>(t_ns - start_ns_) * 1e-9;
}

double EmulatedRig::since_first_frame_s(std::int64_t t_ns) const {
  if (!first_frame_ns_) return -1.0;
  return static_cast<double>(t_ns - *first_frame_ns_) * 1e-9;
}

bool EmulatedRig::stalled(std::int64_t t_ns) const {
  const EmulatorFaults& f = params_.faults;
  if (f.stall_at_s < 0.0 || !first_frame_ns_) return false;
  const double s = since_first_frame_s(t_ns);
  return s >= f.stall_at_s && s < f.stall_at_s + f.stall_duration_s;
}

std::uint32_t EmulatedRig::device_us(std::int64_t t_ns) const {
  // The device clock wraps like micros() on the AVR.
  return static_cast<std::uint32_t>(static_cast<std::uint64_t>((t_ns - start_ns_) / 1000));
}

bool EmulatedRig::chance(double p) {
  if (p <= 0.0) return false;
  return std::uniform_real_distribution<double>(0.0, 1.0)(rng_) < p;
}

void EmulatedRig::receive_from_host(const std::uint8_t* data, std::size_t size,
                                    std::int64_t now_ns) {
  if (disconnected_) return;
  for (std::size_t i = 0; i < size; ++i) {
    if (stalled(now_ns) && rx_wire_.size() >= params_.rx_overrun_bytes) {
      ++stats_.rx_overruns;
      continue;
    }
    const std::int64_t at = std::max(now_ns, rx_wire_free_ns_) + byte_ns_;
    rx_wire_free_ns_ = at;
    rx_wire_.emplace_back(at, data[i]);
  }
}

void EmulatedRig::send(const duav_message_t& msg, std::int64_t t_ns) {
  TxFrame f;
  f.bytes.resize(DUAV_MAX_FRAME_SIZE);
  f.bytes.resize(duav_encode_frame(&msg, f.bytes.data(), DUAV_MAX_FRAME_SIZE));
  const EmulatorFaults& faults = params_.faults;
  if (chance(faults.drop_fraction)) {
    ++stats_.dropped_to_host;
    return;
  }
  if (chance(faults.corrupt_fraction)) {
    ++stats_.corrupted_to_host;
    const std::size_t at = 1 + rng_() % (f.bytes.size() - 2);  // not the delimiters
    f.bytes[at] ^= static_cast<std::uint8_t>(1u << (rng_() % 8));
  }
  // Transmit queue: bytes not yet on the wire at t, as the firmware's queue holds them (the
  // frame being sent counts only with its unsent bytes).
  std::size_t backlog = 0;
  for (const TxFrame& q : tx_wire_) {
    if (q.done_ns <= t_ns) continue;
    const auto unsent = static_cast<std::size_t>((q.done_ns - t_ns + byte_ns_ - 1) / byte_ns_);
    backlog += std::min(unsent, q.bytes.size());
  }
  if (backlog + f.bytes.size() > params_.tx_buffer_bytes) {
    ++stats_.tx_overruns;
    return;
  }
  const std::int64_t start = std::max(t_ns, tx_wire_free_ns_);
  f.done_ns = start + static_cast<std::int64_t>(f.bytes.size()) * byte_ns_;
  tx_wire_free_ns_ = f.done_ns;
  // A delay models the USB bridge or the host holding data back after the wire; later frames
  // cannot overtake it.
  f.deliver_ns = f.done_ns;
  if (chance(faults.delay_fraction)) {
    ++stats_.delayed;
    f.deliver_ns += std::llround(faults.delay_s * 1e9);
  }
  if (!tx_wire_.empty()) f.deliver_ns = std::max(f.deliver_ns, tx_wire_.back().deliver_ns);
  ++stats_.frames_to_host;
  tx_wire_.push_back(std::move(f));
}

void EmulatedRig::handle_frame_bytes(std::vector<std::uint8_t>& frame, std::int64_t t_ns) {
  const EmulatorFaults& faults = params_.faults;
  if (!frame.empty()) {
    if (chance(faults.drop_fraction)) {
      ++stats_.dropped_from_host;
      frame.clear();
    } else if (chance(faults.corrupt_fraction)) {
      ++stats_.corrupted_from_host;
      frame[rng_() % frame.size()] ^= static_cast<std::uint8_t>(1u << (rng_() % 8));
    }
  }
  frame.push_back(0);
  for (std::uint8_t b : frame) {
    duav_message_t msg{};
    duav_message_t reply{};
    const duav_status_t status = duav_decoder_push(&decoder_, b, &msg);
    if (status == DUAV_OK) {
      if (!first_frame_ns_) first_frame_ns_ = t_ns;
      ++stats_.frames_from_host;
      if (duav_device_handle(&device_, &msg, device_us(t_ns), &adc_, &reply)) send(reply, t_ns);
    } else if (status != DUAV_NEED_MORE) {
      ++stats_.rejected_from_host;
      if (duav_device_rx_error(&device_, status, &msg, &reply)) send(reply, t_ns);
    }
  }
  frame.clear();
}

void EmulatedRig::process_byte(std::uint8_t byte, std::int64_t t_ns) {
  if (byte == 0) {
    handle_frame_bytes(rx_frame_, t_ns);
    return;
  }
  rx_frame_.push_back(byte);
  if (rx_frame_.size() > kMaxJudgedFrame) {
    for (std::uint8_t b : rx_frame_) {
      duav_message_t msg{};
      if (duav_decoder_push(&decoder_, b, &msg) < 0) ++stats_.rejected_from_host;
    }
    rx_frame_.clear();
  }
}

void EmulatedRig::sample(std::int64_t t_ns) {
  const double t_s = since_start_s(t_ns);
  const EmulatorFaults& faults = params_.faults;
  const double since_first = since_first_frame_s(t_ns);

  // ESC: arms after a continuous idle pulse; the motor stays off until then. An ESC that
  // ignores its input keeps the output it had.
  const bool ignoring = faults.esc_ignore_at_s >= 0.0 && since_first >= faults.esc_ignore_at_s;
  if (!ignoring) esc_.on_pulse(t_s, duav_device_pwm_us(&device_));
  plant_->advance_to(t_s, esc_.output_us());
  const PlantState& x = plant_->state();

  const bool running = !stalled(t_ns);
  if (running) {
    double z_sensed = x.sensed_z_mm + params_.noise_std_mm * gauss_(rng_);
    if (faults.laser_offset_at_s >= 0.0 && since_first >= faults.laser_offset_at_s) {
      z_sensed += faults.laser_offset_mm;
    }
    std::uint16_t laser = calibration_.laser_code(z_sensed);
    if (faults.stuck_sensor_at_s >= 0.0 && since_first >= faults.stuck_sensor_at_s) {
      if (!stuck_laser_) stuck_laser_ = laser;
      laser = *stuck_laser_;
    }
    // Nothing on the load cell while the motor is off.
    const double load_kgf =
        esc_.armed() ? load_cell_thrust_kgf(plant_params_, x.applied_pwm_us, x.z_mm) : 0.0;
    adc_.time_us = device_us(t_ns);
    adc_.laser_adc = laser;
    adc_.load_adc = calibration_.load_code(load_kgf);
    duav_message_t reply{};
    if (duav_device_poll(&device_, device_us(t_ns), &adc_, &reply)) send(reply, t_ns);
    if (faults.garbage_bytes_per_s > 0.0 && !disconnected_) {
      // Whole chunks queue on the wire between frames, as noise on the line would arrive.
      garbage_due_ += faults.garbage_bytes_per_s * static_cast<double>(period_ns_) * 1e-9;
      if (garbage_due_ >= 1.0) {
        TxFrame g;
        g.bytes.resize(static_cast<std::size_t>(garbage_due_));
        garbage_due_ -= static_cast<double>(g.bytes.size());
        for (auto& b : g.bytes) b = static_cast<std::uint8_t>(rng_() & 0xFF);
        const std::int64_t start = std::max(t_ns, tx_wire_free_ns_);
        g.done_ns = start + static_cast<std::int64_t>(g.bytes.size()) * byte_ns_;
        tx_wire_free_ns_ = g.done_ns;
        g.deliver_ns = g.done_ns;
        if (!tx_wire_.empty()) g.deliver_ns = std::max(g.deliver_ns, tx_wire_.back().deliver_ns);
        tx_wire_.push_back(std::move(g));
      }
    }
    if (device_.watchdog_trips != last_watchdog_trips_) {
      stats_.watchdog_trips += device_.watchdog_trips - last_watchdog_trips_;
      last_watchdog_trips_ = device_.watchdog_trips;
    }
  }

  last_.t_s = t_s;
  last_.z_true_mm = x.z_mm;
  last_.zdot_true_mm_s = x.zdot_mm_s;
  last_.device_pwm_us = duav_device_pwm_us(&device_);
  last_.esc_pwm_us = esc_.output_us();
  last_.esc_armed = esc_.armed();
  last_.device_state = device_.state;
  last_.flags = duav_device_flags(&device_);
  last_.laser_adc = adc_.laser_adc;
  last_.load_adc = adc_.load_adc;
  last_.last_rx_s = static_cast<double>(device_.last_valid_us) * 1e-6;
  if (tracing_) trace_.push_back(last_);

  if (faults.disconnect_after_s >= 0.0 && since_first >= faults.disconnect_after_s) {
    disconnected_ = true;
    rx_wire_.clear();
    tx_wire_.clear();
  }
}

void EmulatedRig::advance(std::int64_t now_ns) {
  const EmulatorFaults& f = params_.faults;
  for (;;) {
    std::int64_t t_rx = rx_wire_.empty() ? kNever : rx_wire_.front().first;
    if (t_rx != kNever && stalled(t_rx)) {
      // The firmware is not running: the bytes wait in the receive FIFO until it resumes.
      t_rx = *first_frame_ns_ + std::llround((f.stall_at_s + f.stall_duration_s) * 1e9);
    }
    const std::int64_t t = std::min(t_rx, next_sample_ns_);
    if (t > now_ns) break;
    if (t_rx <= next_sample_ns_) {
      const std::uint8_t b = rx_wire_.front().second;
      rx_wire_.pop_front();
      process_byte(b, t_rx);
    } else {
      sample(next_sample_ns_);
      next_sample_ns_ += period_ns_;
    }
  }
}

std::vector<std::uint8_t> EmulatedRig::take_output(std::int64_t now_ns) {
  std::vector<std::uint8_t> out;
  if (disconnected_) return out;
  while (!tx_wire_.empty() && tx_wire_.front().deliver_ns <= now_ns) {
    out.insert(out.end(), tx_wire_.front().bytes.begin(), tx_wire_.front().bytes.end());
    tx_wire_.pop_front();
  }
  return out;
}

std::int64_t EmulatedRig::next_event_ns() const {
  std::int64_t t = next_sample_ns_;
  // Bytes before a delimiter only collect in the frame buffer; nothing observable happens until
  // the delimiter, so that is the byte worth waking for (one wake-up per frame, not per byte).
  auto delimiter =
      std::find_if(rx_wire_.begin(), rx_wire_.end(), [](const auto& b) { return b.second == 0; });
  if (delimiter != rx_wire_.end()) {
    std::int64_t t_rx = delimiter->first;
    if (stalled(t_rx)) {
      const EmulatorFaults& f = params_.faults;
      t_rx = *first_frame_ns_ + std::llround((f.stall_at_s + f.stall_duration_s) * 1e9);
    }
    t = std::min(t, t_rx);
  }
  if (!tx_wire_.empty()) t = std::min(t, tx_wire_.front().deliver_ns);
  return t;
}

// ---------------------------------------------------------------------------------------------

PtyEmulator::PtyEmulator() {
  master_ = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (master_ < 0 || grantpt(master_) != 0 || unlockpt(master_) != 0) {
    const int err = errno;
    if (master_ >= 0) ::close(master_);
    throw SerialError(std::string("cannot open a pseudo-terminal: ") + std::strerror(err));
  }
  char name[128];
  if (ptsname_r(master_, name, sizeof name) != 0) {
    ::close(master_);
    throw SerialError(std::string("ptsname: ") + std::strerror(errno));
  }
  path_ = name;
  slave_ = ::open(name, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (slave_ < 0) {
    ::close(master_);
    throw SerialError("cannot open " + path_ + ": " + std::strerror(errno));
  }
  // Raw from the start: a line discipline that echoes would bounce the host's frames back.
  termios tio{};
  tcgetattr(slave_, &tio);
  cfmakeraw(&tio);
  tcsetattr(slave_, TCSANOW, &tio);
}

PtyEmulator::~PtyEmulator() {
  close_pty();
}

void PtyEmulator::close_pty() {
  if (master_ >= 0) ::close(master_);
  if (slave_ >= 0) ::close(slave_);
  master_ = slave_ = -1;
}

void PtyEmulator::run(EmulatedRig& rig, const std::atomic<bool>& stop, double duration_s,
                      double linger_s) {
  const std::int64_t start_ns = monotonic_ns();
  std::int64_t disconnected_ns = 0;
  std::int64_t last_advance_ns = start_ns;
  std::vector<std::uint8_t> pending;
  std::vector<std::uint8_t> buf(4096);
  while (!stop.load()) {
    const std::int64_t now = monotonic_ns();
    if (duration_s > 0.0 && now - start_ns > std::llround(duration_s * 1e9)) break;
    if (rig.disconnected()) {
      if (master_ >= 0) {
        close_pty();
        disconnected_ns = now;
      }
      if (now - disconnected_ns > std::llround(linger_s * 1e9)) break;
    }
    // Wake for the next device event, but at least every 10 ms to notice `stop`.
    const std::int64_t wake = std::min(std::max(now, rig.next_event_ns()), now + 10'000'000);
    pollfd p{master_, static_cast<short>(POLLIN | (pending.empty() ? 0 : POLLOUT)), 0};
    const std::int64_t wait_ns = wake - now;
    const timespec ts{static_cast<time_t>(wait_ns / 1000000000),
                      static_cast<long>(wait_ns % 1000000000)};
    const int r = ::ppoll(master_ >= 0 ? &p : nullptr, master_ >= 0 ? 1 : 0, &ts, nullptr);
    if (r < 0 && errno != EINTR) throw SerialError(std::string("poll: ") + std::strerror(errno));
    const std::int64_t t = monotonic_ns();
    if (master_ >= 0 && r > 0 && (p.revents & POLLIN)) {
      const ssize_t n = ::read(master_, buf.data(), buf.size());
      // The loop wakes at least every millisecond. Much later means this process was held off
      // the CPU (a loaded machine), not the host: the bytes waited in the pty, sent at unknown
      // times since the last wake-up. Spreading them evenly over that gap (a host sends once per
      // tick) keeps a starved emulator from tripping the device's watchdog on a host that sent
      // on time; a host that really stopped sent nothing to spread.
      if (n > 0 && t - last_advance_ns > kStarved_ns) {
        for (ssize_t i = 0; i < n; ++i) {
          const std::int64_t at = last_advance_ns + (t - last_advance_ns) * (i + 1) / n;
          rig.receive_from_host(buf.data() + i, 1, at);
        }
      } else if (n > 0) {
        rig.receive_from_host(buf.data(), static_cast<std::size_t>(n), t);
      }
    }
    rig.advance(t);
    last_advance_ns = t;
    const std::vector<std::uint8_t> out = rig.take_output(t);
    pending.insert(pending.end(), out.begin(), out.end());
    if (master_ < 0) {
      pending.clear();
    } else if (!pending.empty()) {
      const ssize_t n = ::write(master_, pending.data(), pending.size());
      if (n > 0) pending.erase(pending.begin(), pending.begin() + n);
      // Nobody reads the other end: a real UART would lose the bytes as well.
      if (pending.size() > 65536) pending.clear();
    }
  }
}

}  // namespace duav
