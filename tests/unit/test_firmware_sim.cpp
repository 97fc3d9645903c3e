// The real firmware ELF (build/firmware/duav.elf) on simavr's ATmega2560, driven through its
// pins in simulated time: protocol bytes into UART0, voltages into ADC0/ADC1, and the ESC pulse
// measured on OC1A (PB5). Nothing here calls firmware code directly; what is checked is what an
// Arduino Mega flashed with duav.hex would do on the bench, with the expected numbers worked
// out from docs/protocol.md and the ATmega2560 datasheet.

#include <gtest/gtest.h>

#ifndef DUAV_NO_FIRMWARE_BUILD

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <boost/crc.hpp>

#include "board.hpp"
#include "duav/protocol.h"
#include "hil_rig.hpp"

extern "C" {
#include <simavr/sim_avr.h>
#include <simavr/sim_io.h>
}

// simavr 1.6 does not free its IRQ bookkeeping in avr_terminate(): the pool array and the IRQ
// names (avr_init_irq) and some notify hooks (avr_irq_register_notify). The board frees
// everything it allocates itself; these two allocation sites inside libsimavr are the only ones
// the leak checker of the sanitizer build (scripts/test.sh) is told to ignore.
extern "C" const char* __lsan_default_suppressions() {
  return "leak:avr_init_irq\nleak:avr_irq_register_notify\n";
}

namespace {

using duav::hil::SimulatedBoard;

struct Received {
  double t_s;  ///< simulated time when the frame's last byte left the device
  duav_message_t msg;
};

// A host on the other end of UART0, in simulated time.
class Firmware : public ::testing::Test {
 protected:
  Firmware() : board_(DUAV_FIRMWARE_ELF) { duav_decoder_init(&decoder_); }

  std::uint16_t send(duav_message_t msg) {
    msg.version = DUAV_PROTOCOL_VERSION;
    msg.seq = seq_++;
    std::uint8_t frame[DUAV_MAX_FRAME_SIZE];
    const std::uint8_t n = duav_encode_frame(&msg, frame, sizeof frame);
    EXPECT_GT(n, 0);
    board_.host_write(frame, n);
    return msg.seq;
  }
  std::uint16_t send_type(std::uint8_t type) {
    duav_message_t m{};
    m.type = type;
    return send(m);
  }
  std::uint16_t send_pwm(std::uint16_t pwm_us) {
    duav_message_t m{};
    m.type = DUAV_MSG_SET_PWM;
    m.body.set_pwm.pwm_us = pwm_us;
    return send(m);
  }
  std::uint16_t send_arm(std::uint16_t watchdog_ms, std::uint16_t arming_ms, std::uint16_t min_us,
                         std::uint16_t max_us) {
    duav_message_t m{};
    m.type = DUAV_MSG_ARM;
    m.body.arm = {watchdog_ms, arming_ms, min_us, max_us};
    return send(m);
  }

  // Runs for `seconds` of simulated time in 20 us slices, collecting what the device sends.
  void run_for(double seconds) {
    const std::uint64_t end = board_.cycle() + SimulatedBoard::cycles_from_us(seconds * 1e6);
    while (board_.cycle() < end) {
      board_.run_until(std::min(end, board_.cycle() + SimulatedBoard::cycles_from_us(20)));
      for (std::uint8_t b : board_.host_read()) {
        duav_message_t msg{};
        if (duav_decoder_push(&decoder_, b, &msg) == DUAV_OK) {
          received_.push_back({board_.time_s(), msg});
        }
      }
    }
  }

  // Runs until a received frame satisfies `pred` (returns a copy: received_ grows meanwhile) or
  // `timeout_s` passes.
  std::optional<Received> run_until_frame(const std::function<bool(const duav_message_t&)>& pred,
                                          double timeout_s) {
    const double end = board_.time_s() + timeout_s;
    std::size_t seen = received_.size();
    while (board_.time_s() < end) {
      run_for(0.0002);
      for (; seen < received_.size(); ++seen) {
        if (pred(received_[seen].msg)) return received_[seen];
      }
    }
    return std::nullopt;
  }
  std::optional<Received> reply_to(std::uint16_t seq, double timeout_s = 0.01) {
    return run_until_frame(
        [seq](const duav_message_t& m) {
          return (m.type == DUAV_MSG_TELEMETRY && m.body.telemetry.ack_seq == seq) ||
                 (m.type == DUAV_MSG_ERROR && m.body.error.ref_seq == seq);
        },
        timeout_s);
  }

  // Arms with heartbeats every 10 ms until the device reports ARMED.
  void arm(std::uint16_t watchdog_ms, std::uint16_t arming_ms, std::uint16_t min_us,
           std::uint16_t max_us) {
    const std::optional<Received> r = reply_to(send_arm(watchdog_ms, arming_ms, min_us, max_us));
    ASSERT_TRUE(r);
    ASSERT_EQ(r->msg.type, DUAV_MSG_TELEMETRY);
    for (int i = 0; i < arming_ms / 10 + 10; ++i) {
      run_for(0.01);
      const std::optional<Received> hb = reply_to(send_type(DUAV_MSG_HEARTBEAT));
      ASSERT_TRUE(hb);
      if (hb->msg.body.telemetry.flags & DUAV_FLAG_ARMED) return;
    }
    FAIL() << "the device never reported ARMED";
  }

  double pulse_us() const { return board_.esc_signal().last_pulse_us().value_or(-1.0); }

  SimulatedBoard board_;
  duav_decoder_t decoder_{};
  std::vector<Received> received_;
  std::uint16_t seq_ = 1;
};

// One cycle of the 16 MHz core is 0.0625 us. simavr runs its timers between instructions, so an
// edge that falls inside an instruction comes at its end: up to 5 cycles late (CALL, RET and an
// interrupt's entry take 5 on the ATmega2560). The chip itself is exact; most edges fall while
// the firmware sleeps and are exact in simavr too.
constexpr double kCycleUs = 1.0 / 16.0;
constexpr double kEdgeUs = 5 * kCycleUs;

TEST_F(Firmware, BootsIntoMinimumThrottleAt400Hz) {
  run_for(0.05);
  // 20 frames of 2500 us in 50 ms, every one a 1000 us pulse (docs/firmware.md).
  EXPECT_GE(board_.esc_signal().pulses(), 19);
  EXPECT_NEAR(pulse_us(), 1000.0, kCycleUs);
  ASSERT_TRUE(board_.esc_signal().last_period_us());
  EXPECT_NEAR(*board_.esc_signal().last_period_us(), 2500.0, kCycleUs);
}

TEST_F(Firmware, HelloIsAnsweredWithDeviceInfoWithinAMillisecond) {
  run_for(0.01);
  duav_message_t hello{};
  hello.type = DUAV_MSG_HELLO;
  hello.body.hello.nonce = 0x5EED1234u;
  const double t0 = board_.time_s();
  send(hello);
  const std::optional<Received> r =
      run_until_frame([](const duav_message_t& m) { return m.type == DUAV_MSG_DEVICE_INFO; }, 0.01);
  ASSERT_TRUE(r);
  const duav_device_info_t& info = r->msg.body.device_info;
  EXPECT_EQ(info.nonce, 0x5EED1234u);
  EXPECT_EQ(info.firmware_major, 1);
  EXPECT_EQ(info.firmware_minor, 0);
  EXPECT_EQ(info.adc_bits, 10);
  EXPECT_EQ(info.adc_reference_mv, 5000);
  EXPECT_EQ(info.sample_period_us, 1000);
  EXPECT_EQ(info.pwm_hard_min_us, 1000);
  EXPECT_EQ(info.pwm_hard_max_us, 2000);
  // 13 bytes in and 24 out at 1 Mbaud: simavr counts 11 bits a byte, 37 x 11 us = 0.41 ms of
  // wire time; the firmware's own processing is the rest.
  EXPECT_LT(r->t_s - t0, 0.001);
}

TEST_F(Firmware, UnsolicitedTelemetryEvery100msWhileIdle) {
  run_for(1.05);
  std::vector<double> times;
  for (const Received& r : received_) {
    if (r.msg.type == DUAV_MSG_TELEMETRY) times.push_back(r.t_s);
  }
  ASSERT_EQ(times.size(), 10u);  // at 0.1, 0.2, ..., 1.0 s
  for (std::size_t i = 1; i < times.size(); ++i) {
    // The state machine is polled on every 1 ms tick, so an interval is 100 ms to within one.
    EXPECT_NEAR(times[i] - times[i - 1], 0.100, 0.0011);
  }
}

TEST_F(Firmware, AdcCountsArePinVoltagesQuantisedByTheChip) {
  // code = floor(V_in * 1024 / V_ref) with V_ref = AVcc = 5 V (datasheet, "ADC Conversion
  // Result"): 2.5 V -> 512 exactly, 1.234 V -> 252.7 -> 252, 4.999 V -> 1023.8 -> 1023, and at
  // or above V_ref the code saturates at 1023. Laser on A0, load cell on A1, never swapped.
  struct Case {
    double laser_v, load_v;
    std::uint16_t laser_code, load_code;
  };
  for (const Case c : {Case{2.5, 1.234, 512, 252}, Case{0.0, 4.999, 0, 1023},
                       Case{5.0, 0.004, 1023, 0}, Case{3.75, 0.6, 768, 122}}) {
    EXPECT_EQ(board_.set_adc_volts(0, c.laser_v), c.laser_code);
    EXPECT_EQ(board_.set_adc_volts(1, c.load_v), c.load_code);
    run_for(0.003);  // a full sample (two conversions of 104 us) after the change
    const std::optional<Received> r = reply_to(send_type(DUAV_MSG_HEARTBEAT));
    ASSERT_TRUE(r);
    EXPECT_EQ(r->msg.body.telemetry.laser_adc, c.laser_code) << c.laser_v << " V";
    EXPECT_EQ(r->msg.body.telemetry.load_adc, c.load_code) << c.load_v << " V";
  }
}

TEST_F(Firmware, DeviceClockKeepsSimulatedTime) {
  run_for(0.5);
  const std::optional<Received> a = reply_to(send_type(DUAV_MSG_HEARTBEAT));
  run_for(2.0);
  const std::optional<Received> b = reply_to(send_type(DUAV_MSG_HEARTBEAT));
  ASSERT_TRUE(a);
  ASSERT_TRUE(b);
  // A reply carries the newest complete sample: taken on a 1 ms tick and published 0.21 ms
  // later (two conversions), so up to 1.21 ms old when the command arrives; then the firmware's
  // processing (about 0.35 ms) and the reply's 22 bytes (0.24 ms). The device clock starts a few
  // microseconds after reset, with the firmware.
  const double ta = a->msg.body.telemetry.device_time_us * 1e-6;
  const double tb = b->msg.body.telemetry.device_time_us * 1e-6;
  EXPECT_GT(a->t_s - ta, 0.0);
  EXPECT_LT(a->t_s - ta, 0.0025);
  EXPECT_GT(b->t_s - tb, 0.0);
  EXPECT_LT(b->t_s - tb, 0.0025);
  // And the clock runs at the crystal's rate: 2 s of simulated time are 2 s of device time.
  EXPECT_NEAR(tb - ta, b->t_s - a->t_s, 0.0011);
}

TEST_F(Firmware, SetPwmChangesThePulseOnOC1AFromTheNextFrame) {
  arm(100, 200, 1100, 1900);
  EXPECT_NEAR(pulse_us(), 1100.0, kEdgeUs);  // arming holds pwm_min_us

  struct Case {
    std::uint16_t command_us;
    double pulse_us;
    bool clamped;
  };
  for (const Case c : {Case{1500, 1500, false}, Case{1234, 1234, false}, Case{2500, 1900, true},
                       Case{900, 1100, true}, Case{1899, 1899, false}}) {
    const std::optional<Received> r = reply_to(send_pwm(c.command_us));
    ASSERT_TRUE(r);
    EXPECT_EQ(r->msg.body.telemetry.pwm_us, c.pulse_us);
    EXPECT_EQ((r->msg.body.telemetry.flags & DUAV_FLAG_PWM_CLAMPED) != 0, c.clamped);
    // The firmware loads the next width 2.01 ms into a frame (<= 2.5 ms from now), the timer
    // applies it at the following BOTTOM (0.49 ms later), and it is measured at that pulse's
    // falling edge (<= 1.9 ms): at most 4.9 ms after the command was processed.
    run_for(0.0049);
    EXPECT_NEAR(pulse_us(), c.pulse_us, kEdgeUs) << "command " << c.command_us;
  }
}

TEST_F(Firmware, WatchdogDropsTheEscToMinimumWithinItsTimeout) {
  constexpr double kWatchdogS = 0.1;
  arm(100, 50, 1050, 2000);
  // Commands every 10 ms for 0.5 s keep it armed (the watchdog never trips in between).
  for (int i = 0; i < 50; ++i) {
    ASSERT_TRUE(reply_to(send_pwm(1600)));
    run_for(0.01);
  }
  EXPECT_NEAR(pulse_us(), 1600.0, kEdgeUs);
  const double last_command_s = board_.time_s();  // the host writes its last command now
  const std::optional<Received> r = reply_to(send_pwm(1600));
  ASSERT_TRUE(r);
  ASSERT_EQ(r->msg.body.telemetry.flags, DUAV_FLAG_ARMED);

  // Silence from the host. Find the first minimum-width pulse and when it ended.
  double first_min_end_s = -1.0;
  std::int64_t pulses = board_.esc_signal().pulses();
  while (board_.time_s() < last_command_s + 0.2) {
    run_for(0.0002);
    if (board_.esc_signal().pulses() == pulses) continue;
    pulses = board_.esc_signal().pulses();
    if (std::abs(pulse_us() - 1050.0) <= kEdgeUs) {
      first_min_end_s =
          static_cast<double>(*board_.esc_signal().last_fall_cycle()) / SimulatedBoard::kCpuHz;
      break;
    }
    ASSERT_NEAR(pulse_us(), 1600.0, kEdgeUs);
  }
  ASSERT_GT(first_min_end_s, 0.0) << "the ESC never went back to minimum";
  // The command reaches the firmware after its 11 bytes on the wire (0.12 ms); the watchdog
  // trips when more than 100 ms passed since (judged at the latest on the next 1 ms tick); the
  // minimum is loaded at the next load point (<= 2.5 ms), applied at the following BOTTOM
  // (0.49 ms) and measured at the end of that 1.05 ms pulse: 101.05 to 105.3 ms after the host's
  // last write.
  const double delay_s = first_min_end_s - last_command_s;
  EXPECT_GE(delay_s, kWatchdogS + 0.00105);
  EXPECT_LE(delay_s, kWatchdogS + 0.00012 + 0.001 + 0.0025 + 0.00049 + 0.00105 + 0.0001);
  std::printf("watchdog: last command to the end of the first minimum pulse %.2f ms\n",
              delay_s * 1e3);

  // The next unsolicited telemetry reports the failsafe, and the ESC stays at minimum.
  const std::optional<Received> t = run_until_frame(
      [](const duav_message_t& m) {
        return m.type == DUAV_MSG_TELEMETRY && (m.body.telemetry.flags & DUAV_FLAG_FAILSAFE);
      },
      0.15);
  ASSERT_TRUE(t);
  EXPECT_EQ(t->msg.body.telemetry.flags, DUAV_FLAG_FAILSAFE | DUAV_FLAG_WATCHDOG);
  EXPECT_EQ(t->msg.body.telemetry.pwm_us, 1050);
  // Commands resuming do not revive it (docs/protocol.md: latched until the next ARM).
  const std::optional<Received> late = reply_to(send_pwm(1700));
  ASSERT_TRUE(late);
  EXPECT_EQ(late->msg.body.telemetry.pwm_us, 1050);
  run_for(0.006);
  EXPECT_NEAR(pulse_us(), 1050.0, kEdgeUs);
}

TEST_F(Firmware, AnswersEveryCommandAt500HzAndEveryPulseIsACommandedWidth) {
  arm(100, 20, 1000, 2000);
  std::vector<double> latency_s;
  std::vector<std::uint16_t> commanded = {1000};
  std::uint32_t last_device_us = 0;
  std::uint16_t last_device_seq = 0;
  std::int64_t pulses_checked = 0;
  std::int64_t pulses_seen = board_.esc_signal().pulses();
  for (int i = 0; i < 1000; ++i) {  // 2 s of 500 Hz control ticks, a new width every tick
    const double sent = board_.time_s();
    const auto pwm = static_cast<std::uint16_t>(1200 + (i * 37) % 600);
    commanded.push_back(pwm);
    const std::optional<Received> r = reply_to(send_pwm(pwm), 0.002);
    ASSERT_TRUE(r) << "tick " << i;
    latency_s.push_back(r->t_s - sent);
    const duav_telemetry_t& t = r->msg.body.telemetry;
    EXPECT_EQ(t.flags, DUAV_FLAG_ARMED) << "tick " << i;
    EXPECT_EQ(t.pwm_us, pwm);
    if (i > 0) {
      // A reset (the hardware watchdog, a crash) would restart the clock and the seq.
      EXPECT_GE(t.device_time_us, last_device_us);
      EXPECT_EQ(static_cast<std::uint16_t>(last_device_seq + 1), r->msg.seq);
    }
    last_device_us = t.device_time_us;
    last_device_seq = r->msg.seq;
    run_for(std::max(0.0, sent + 0.002 - board_.time_s()));
    // A pulse lasts as the latest one for a 2.5 ms frame, longer than this 2 ms tick, so every
    // pulse is looked at. Changing the width at any point of a frame must never stretch or cut
    // one: each is exactly a width that was commanded.
    if (board_.esc_signal().pulses() != pulses_seen) {
      pulses_seen = board_.esc_signal().pulses();
      const double width = pulse_us();
      const bool commanded_width = std::any_of(commanded.begin(), commanded.end(), [&](double c) {
        return std::abs(width - c) <= kEdgeUs;
      });
      EXPECT_TRUE(commanded_width) << "pulse of " << width << " us at tick " << i;
      ++pulses_checked;
    }
  }
  EXPECT_GE(pulses_checked, 790);  // 2 s at 400 Hz
  std::sort(latency_s.begin(), latency_s.end());
  // SET_PWM (11 bytes) in and TELEMETRY (22 bytes) out at 11 us a byte in simavr: 0.36 ms on
  // the wire; the firmware's processing (CRC and COBS both ways, about 0.35 ms) is the rest.
  EXPECT_LT(latency_s[latency_s.size() * 99 / 100], 0.001);
  std::printf("command-to-telemetry in simulated time: median %.3f ms, p99 %.3f ms, max %.3f ms\n",
              latency_s[latency_s.size() / 2] * 1e3, latency_s[latency_s.size() * 99 / 100] * 1e3,
              latency_s.back() * 1e3);
}

TEST_F(Firmware, AbsorbsABurstOfCommandsWithoutLosingBytes) {
  // A host held off the CPU for 0.2 s at 100 Hz writes its 20 queued SET_PWM frames at once:
  // 220 bytes at the wire rate, faster than the firmware decodes them (about 0.25 ms a frame
  // against 0.12 ms on the wire). The 255-byte receive queue holds the backlog.
  arm(1000, 20, 1000, 2000);
  received_.clear();
  const double t0 = board_.time_s();
  std::uint16_t last_seq = 0;
  for (int i = 0; i < 20; ++i) last_seq = send_pwm(static_cast<std::uint16_t>(1300 + i));
  const std::optional<Received> last = reply_to(last_seq, 0.02);
  ASSERT_TRUE(last);
  EXPECT_EQ(last->msg.body.telemetry.pwm_us, 1319);
  int replies = 0;
  for (const Received& r : received_) {
    if (r.msg.type != DUAV_MSG_TELEMETRY) continue;
    ++replies;
    EXPECT_EQ(r.msg.body.telemetry.flags & DUAV_FLAG_RX_ERROR, 0) << "a byte was lost";
  }
  // Replies queue up too (22 bytes each); any that did not fit were dropped whole, never cut.
  EXPECT_GE(replies, 15);
  // The deepest the stack went, with a full receive queue and replies being built: well inside
  // the 1024 bytes the size check keeps free of static data (firmware/CMakeLists.txt).
  EXPECT_LT(board_.stack_high_water_bytes(), 1024u);
  std::printf("stack high-water mark: %zu bytes\n", board_.stack_high_water_bytes());
  std::printf("burst of 20 commands: %d replies, the last %.2f ms after the burst was written\n",
              replies, (last->t_s - t0) * 1e3);
}

TEST_F(Firmware, ResynchronisesAfterLineNoise) {
  run_for(0.01);
  std::mt19937 rng(4);
  std::vector<std::uint8_t> noise(300);
  for (auto& b : noise) b = static_cast<std::uint8_t>(rng());
  board_.host_write(noise.data(), noise.size());
  run_for(0.01);
  duav_message_t hello{};
  hello.type = DUAV_MSG_HELLO;
  hello.body.hello.nonce = 99;
  send(hello);
  const std::optional<Received> r =
      run_until_frame([](const duav_message_t& m) { return m.type == DUAV_MSG_DEVICE_INFO; }, 0.01);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->msg.body.device_info.nonce, 99u);
  const std::optional<Received> t = reply_to(send_type(DUAV_MSG_HEARTBEAT));
  ASSERT_TRUE(t);
  EXPECT_TRUE(t->msg.body.telemetry.flags & DUAV_FLAG_RX_ERROR);
}

// The rig around the board: the ESC model and the plant see the firmware's real pulses.
TEST(FirmwareOnRig, EscArmsOnIdlePulsesAndTheVehicleStaysOnTheGround) {
  SimulatedBoard board(DUAV_FIRMWARE_ELF);
  duav::hil::HilParams params;  // eq. (30) initial state, paper's plant, default ESC
  duav::hil::HilRig rig(board, params);
  board.run_until(SimulatedBoard::cycles_from_us(0.9e6));
  EXPECT_FALSE(rig.last().esc_armed);
  board.run_until(SimulatedBoard::cycles_from_us(1.1005e6));
  // 1.0 s of continuous 1000 us pulses (EscParams::arming_s) arm it, to within one frame.
  EXPECT_TRUE(rig.last().esc_armed);
  EXPECT_EQ(rig.stats().esc_armings, 1);
  EXPECT_EQ(rig.stats().out_of_range_pulses, 0);
  EXPECT_NEAR(rig.stats().min_pulse_us, 1000.0, kCycleUs);
  EXPECT_NEAR(rig.stats().max_pulse_us, 1000.0, kCycleUs);
  // At 1000 us eq. (1) gives b (1000 - 1580) + c = -14.75 mm/s^2: the vehicle rests at z = 0.
  EXPECT_EQ(rig.last().z_mm, 0.0);
  EXPECT_EQ(rig.stats().plant_steps, 1100);
}

// ---------------------------------------------------------------------------------------------
// The CRC on the chip: firmware/probe/crc_probe.c, built from the firmware's own protocol.c with
// avr-libc's byte step (what duav.elf runs) and with the portable one.

/// Watches the probe's reports: GPIOR0 takes a marker, GPIOR2:GPIOR1 a value.
class CrcProbe {
 public:
  static constexpr avr_io_addr_t kGpior0 = 0x1E + 0x20;  // I/O address + 0x20 = data address
  static constexpr avr_io_addr_t kGpior1 = 0x2A + 0x20;
  static constexpr avr_io_addr_t kGpior2 = 0x2B + 0x20;
  enum : std::uint8_t { kStart = 1, kStop = 2, kValue = 3, kDone = 4 };

  explicit CrcProbe(const char* elf) : board_(elf) {
    for (avr_io_addr_t a : {kGpior0, kGpior1, kGpior2}) {
      avr_register_io_write(board_.core(), a, &CrcProbe::on_write, this);
    }
    // A few thousand cycles at most; the bound only keeps a broken probe from hanging the test.
    while (!done_ && board_.cycle() < 1'000'000) board_.run_until(board_.cycle() + 1000);
  }
  bool done() const { return done_; }
  const std::vector<std::uint16_t>& values() const { return values_; }
  /// Cycles of each timed call of duav_crc16 (argument set-up, call and return included), less
  /// what the markers themselves take (the probe's first, empty START/STOP pair).
  std::vector<std::int64_t> crc_cycles() const {
    std::vector<std::int64_t> net;
    for (std::size_t k = 1; k < sections_.size(); ++k) net.push_back(sections_[k] - sections_[0]);
    return net;
  }

 private:
  static void on_write(avr_t* avr, avr_io_addr_t addr, std::uint8_t v, void* param) {
    auto* self = static_cast<CrcProbe*>(param);
    avr->data[addr] = v;  // a write hook stores the value itself
    if (addr != kGpior0) return;
    // The cycle counter at a write is the cycle the OUT instruction starts in.
    const auto cycle = static_cast<std::int64_t>(avr->cycle);
    switch (v) {
      case kStart:
        self->start_ = cycle;
        break;
      case kStop:
        self->sections_.push_back(cycle - self->start_);
        break;
      case kValue:
        self->values_.push_back(
            static_cast<std::uint16_t>(avr->data[kGpior1] | (avr->data[kGpior2] << 8)));
        break;
      case kDone:
        self->done_ = true;
        break;
      default:
        ADD_FAILURE() << "unknown probe marker " << int{v};
    }
  }

  SimulatedBoard board_;
  std::int64_t start_ = 0;
  std::vector<std::int64_t> sections_;
  std::vector<std::uint16_t> values_;
  bool done_ = false;
};

/// The probe's input pattern, byte i = 37 i + 11 (mod 256), and its CRC from Boost.CRC's
/// generic CRC-16/CCITT-FALSE (not from the code under test).
std::uint16_t reference_crc(std::size_t length) {
  boost::crc_optimal<16, 0x1021, 0xFFFF, 0, false, false> crc;
  for (std::size_t i = 0; i < length; ++i) crc.process_byte(static_cast<std::uint8_t>(37 * i + 11));
  return crc.checksum();
}

TEST(FirmwareCrc, CheckValueAndFrameCrcsOnTheChipAndAvrLibcIsFaster) {
  const std::size_t set_pwm = DUAV_HEADER_SIZE + duav_body_size(DUAV_MSG_SET_PWM);
  const std::size_t telemetry = DUAV_HEADER_SIZE + duav_body_size(DUAV_MSG_TELEMETRY);
  const std::size_t device_info = DUAV_HEADER_SIZE + duav_body_size(DUAV_MSG_DEVICE_INFO);
  const std::vector<std::size_t> lengths = {9, set_pwm, telemetry, device_info};
  std::vector<std::int64_t> cycles[2];
  const char* elves[2] = {DUAV_CRC_PROBE_ELF, DUAV_CRC_PROBE_PORTABLE_ELF};
  for (int v = 0; v < 2; ++v) {
    SCOPED_TRACE(elves[v]);
    const CrcProbe probe(elves[v]);
    ASSERT_TRUE(probe.done());
    ASSERT_EQ(probe.values().size(), 4u);
    EXPECT_EQ(probe.values()[0], 0x29B1);  // the catalogue's check value of "123456789"
    for (std::size_t k = 1; k < 4; ++k) EXPECT_EQ(probe.values()[k], reference_crc(lengths[k]));
    cycles[v] = probe.crc_cycles();
    ASSERT_EQ(cycles[v].size(), 4u);
    // Both byte steps are branch-free: a frame's cost is a + b n, so the per-byte cost between
    // any two frame lengths is the same whole number of cycles (and no interrupt ran between
    // the markers). (The check string's call sets up its arguments differently.)
    const std::int64_t per_byte =
        (cycles[v][2] - cycles[v][1]) / static_cast<std::int64_t>(telemetry - set_pwm);
    EXPECT_EQ(cycles[v][2] - cycles[v][1],
              per_byte * static_cast<std::int64_t>(telemetry - set_pwm));
    EXPECT_EQ(cycles[v][3] - cycles[v][2],
              per_byte * static_cast<std::int64_t>(device_info - telemetry));
    std::printf(
        "%s: per byte %lld cycles; SET_PWM (%zu bytes) %lld, TELEMETRY (%zu) %lld, "
        "DEVICE_INFO (%zu) %lld cycles at 16 MHz\n",
        v == 0 ? "avr-libc _crc_xmodem_update" : "portable C", static_cast<long long>(per_byte),
        set_pwm, static_cast<long long>(cycles[v][1]), telemetry,
        static_cast<long long>(cycles[v][2]), device_info, static_cast<long long>(cycles[v][3]));
  }
  // The reason the firmware uses avr-libc's step: fewer cycles for every frame.
  for (std::size_t k = 0; k < 4; ++k) EXPECT_LT(cycles[0][k], cycles[1][k]) << lengths[k];
  ::testing::Test::RecordProperty("crc_telemetry_cycles_avr_libc", std::to_string(cycles[0][2]));
  ::testing::Test::RecordProperty("crc_telemetry_cycles_portable", std::to_string(cycles[1][2]));
}

}  // namespace

#else

TEST(Firmware, NotBuilt) {
  GTEST_SKIP() << "configured with -DDUAV_BUILD_FIRMWARE=OFF: no firmware ELF, no simavr";
}

#endif
