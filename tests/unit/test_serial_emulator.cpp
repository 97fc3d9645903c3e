// The emulated Arduino (include/duav/rig_emulator.hpp) in virtual time: wire-time model against
// hand-computed byte times, the watchdog and ESC timing, plant physics against the analytic
// solution of eq. (1), and every injected fault.

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <utility>
#include <vector>

#include "duav/plant.hpp"
#include "duav/protocol.h"
#include "duav/rig.hpp"
#include "duav/rig_emulator.hpp"

namespace duav {
namespace {

constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kUs = 1'000;

PlantParams plant_params() {
  PlantParams p;
  p.lag.placement = LagPlacement::kNone;
  return p;
}

RigCalibration calibration() {
  return RigCalibration(AdcParams{}, LaserParams{}, LoadCellParams{});
}

/// A host in virtual time: encodes frames into the emulator and decodes what comes back.
class Bench {
 public:
  explicit Bench(EmulatorParams params = {}) {
    IntegratorParams integrator;
    integrator.method = IntegratorMethod::kRk4;
    integrator.rk4_substeps = 4;
    const PlantParams pp = plant_params();
    rig_ = std::make_unique<EmulatedRig>(
        params, calibration(), pp, make_plant(pp, Disturbance(), integrator), PlantState{}, 0);
    rig_->set_tracing(true);
    duav_decoder_init(&decoder_);
  }

  std::uint16_t send(duav_message_t msg) {
    msg.seq = seq_++;
    std::uint8_t frame[DUAV_MAX_FRAME_SIZE];
    const std::uint8_t n = duav_encode_frame(&msg, frame, sizeof frame);
    rig_->receive_from_host(frame, n, now_);
    return msg.seq;
  }
  void send_type(std::uint8_t type) {
    duav_message_t m{};
    m.type = type;
    send(m);
  }
  void set_pwm(std::uint16_t pwm) {
    duav_message_t m{};
    m.type = DUAV_MSG_SET_PWM;
    m.body.set_pwm.pwm_us = pwm;
    send(m);
  }
  void arm(std::uint16_t watchdog_ms, std::uint16_t arming_ms) {
    duav_message_t m{};
    m.type = DUAV_MSG_ARM;
    m.body.arm = {watchdog_ms, arming_ms, 1000, 2000};
    send(m);
  }

  /// Advances virtual time in steps of at most 10 us, collecting every frame with its arrival.
  void run_to(std::int64_t t_ns) {
    while (now_ < t_ns) {
      now_ = std::min(t_ns, std::min(now_ + 10 * kUs, std::max(now_ + 1, rig_->next_event_ns())));
      rig_->advance(now_);
      for (std::uint8_t b : rig_->take_output(now_)) {
        duav_message_t msg{};
        const duav_status_t s = duav_decoder_push(&decoder_, b, &msg);
        if (s == DUAV_OK) {
          received_.push_back(msg);
          arrival_ns_.push_back(now_);
        } else if (s != DUAV_NEED_MORE) {
          ++rejected_;
        }
      }
    }
  }

  EmulatedRig& rig() { return *rig_; }
  std::int64_t now() const { return now_; }
  std::vector<duav_message_t> received_;
  std::vector<std::int64_t> arrival_ns_;
  int rejected_ = 0;

 private:
  std::unique_ptr<EmulatedRig> rig_;
  duav_decoder_t decoder_;
  std::int64_t now_ = 0;
  std::uint16_t seq_ = 0;
};

TEST(EmulatorWire, ByteTimeIsTenBitsPerByte) {
  EXPECT_DOUBLE_EQ(EmulatedRig::byte_time_s(115200), 10.0 / 115200.0);
  EXPECT_NEAR(EmulatedRig::byte_time_s(1000000), 10e-6, 1e-15);
}

TEST(EmulatorWire, HelloReplyArrivesAfterBothWireTimes) {
  // HELLO is 13 bytes (4 + 4 + 2 payload, COBS byte, two delimiters) = 130 us at 1 Mbaud; the
  // DEVICE_INFO reply is 24 bytes = 240 us: the last byte is readable 370 us after the send.
  Bench b;
  b.run_to(5 * kMs);
  const std::int64_t t0 = b.now();
  duav_message_t hello{};
  hello.type = DUAV_MSG_HELLO;
  hello.body.hello.nonce = 77;
  b.send(hello);
  b.run_to(t0 + 369 * kUs);
  EXPECT_TRUE(b.received_.empty());
  b.run_to(t0 + 371 * kUs);
  ASSERT_EQ(b.received_.size(), 1u);
  EXPECT_EQ(b.received_[0].type, DUAV_MSG_DEVICE_INFO);
  EXPECT_EQ(b.received_[0].body.device_info.nonce, 77u);
  EXPECT_EQ(b.arrival_ns_[0] - t0, 370 * kUs);
}

TEST(EmulatorWire, CommandToTelemetryAt115200) {
  // SET_PWM 11 bytes + TELEMETRY 22 bytes = 33 bytes x 10 bits / 115200 baud = 2.8646 ms.
  EmulatorParams p;
  p.baud = 115200;
  Bench b(p);
  b.run_to(5 * kMs);
  const std::int64_t t0 = b.now();
  b.set_pwm(1500);
  b.run_to(t0 + 10 * kMs);
  ASSERT_EQ(b.received_.size(), 1u);
  EXPECT_EQ(b.received_[0].type, DUAV_MSG_TELEMETRY);
  EXPECT_NEAR(static_cast<double>(b.arrival_ns_[0] - t0), 33 * 10 / 115200.0 * 1e9, 1000.0);
}

TEST(EmulatorWire, EveryCommandGetsOneReply) {
  Bench b;
  b.run_to(2 * kMs);
  for (int i = 0; i < 500; ++i) {
    b.send_type(DUAV_MSG_HEARTBEAT);
    b.run_to(b.now() + 2 * kMs);
  }
  EXPECT_EQ(b.rig().stats().frames_from_host, 500);
  EXPECT_EQ(b.rig().stats().tx_overruns, 0);
  int telemetry = 0;
  for (const auto& m : b.received_) telemetry += m.type == DUAV_MSG_TELEMETRY;
  // Every heartbeat is answered; no idle telemetry, since no 100 ms went without a frame.
  EXPECT_EQ(telemetry, 500);
  EXPECT_EQ(b.received_.back().body.telemetry.ack_seq, 499);
}

TEST(EmulatorWire, BurstBeyondTransmitQueueDropsWholeReplies) {
  // 24 HEARTBEATs written at once at 1 Mbaud: each is 9 bytes on the wire (6-byte payload, COBS
  // byte, two delimiters), so command k is complete at 90 (k + 1) us and answered then with a
  // 22-byte TELEMETRY, 220 us on the wire. The uplink is busy from the first reply on, so at
  // command k it has sent 9 k bytes of the 22 A accepted so far: 22 A - 9 k are queued, and the
  // reply fits the 255-byte queue if 22 A - 9 k + 22 <= 255. While every reply fits, A = k and
  // the queue holds 13 k bytes: k = 0..17 fit, k = 18 (234 + 22 = 256) is dropped; then
  // k = 19 fits (22 * 18 - 171 + 22 = 247), 20 is dropped (260), 21 fits (251), 22 is dropped
  // (264), 23 fits (255, exactly full).
  Bench b;
  b.run_to(2 * kMs);
  for (int i = 0; i < 24; ++i) b.send_type(DUAV_MSG_HEARTBEAT);
  b.run_to(b.now() + 20 * kMs);
  EXPECT_EQ(b.rig().stats().frames_from_host, 24);
  EXPECT_EQ(b.rig().stats().tx_overruns, 3);
  std::vector<int> acked;
  for (const auto& m : b.received_) acked.push_back(m.body.telemetry.ack_seq);
  std::vector<int> expected;
  for (int k = 0; k < 24; ++k) {
    if (k != 18 && k != 20 && k != 22) expected.push_back(k);
  }
  EXPECT_EQ(acked, expected);
}

TEST(EmulatorDevice, IdleTelemetryEveryHundredMilliseconds) {
  Bench b;
  b.run_to(1005 * kMs);
  // First at 100 ms after init, then every 100 ms: 10 by t = 1.005 s.
  EXPECT_EQ(b.received_.size(), 10u);
}

TEST(EmulatorDevice, WatchdogTripsWithinOneSampleOfTheTimeout) {
  Bench b;
  b.run_to(1 * kMs);
  b.arm(50, 0);
  b.run_to(b.now() + 1 * kMs);
  b.set_pwm(1600);
  const std::int64_t last_cmd = b.now();
  b.run_to(last_cmd + 200 * kMs);
  // The frame reaches the device 110 us after the send (11 bytes); it trips > 50 ms after that,
  // at the first 1 ms ADC/timer tick past the timeout.
  double trip_s = -1.0;
  for (const auto& s : b.rig().trace()) {
    if (s.flags & DUAV_FLAG_FAILSAFE) {
      trip_s = s.t_s;
      break;
    }
  }
  const double frame_at_s = static_cast<double>(last_cmd + 110 * kUs) * 1e-9;
  ASSERT_GT(trip_s, 0.0);
  EXPECT_GT(trip_s - frame_at_s, 0.050);
  EXPECT_LE(trip_s - frame_at_s, 0.051 + 1e-9);
  EXPECT_EQ(b.rig().stats().watchdog_trips, 1);
  EXPECT_EQ(b.rig().last_sample().device_pwm_us, 1000);
}

TEST(EmulatorDevice, EscSpinsOnlyAfterItsArmingTime) {
  EmulatorParams p;
  p.esc_arming_s = 0.5;
  Bench b(p);
  // The device holds 1000 us from power-up; the ESC arms 0.5 s later.
  b.run_to(499 * kMs);
  EXPECT_FALSE(b.rig().last_sample().esc_armed);
  b.run_to(501 * kMs);
  EXPECT_TRUE(b.rig().last_sample().esc_armed);
}

// With the ESC at a constant pulse P from rest on the ground, eq. (1)-(2) give
// z(t) = (b (P - tau_ESC0) + c - fbar/m) t^2 / 2 while z' > 0 (no disturbance, no lag).
TEST(EmulatorEsc, ArmsAfterContinuousIdlePulsesAndForgetsOnSignalLoss) {
  EscModel esc(0.5, 1050.0);
  EXPECT_DOUBLE_EQ(esc.on_pulse(0.0, 1000.0), 1000.0);
  EXPECT_DOUBLE_EQ(esc.on_pulse(0.3, 1600.0), 1000.0);  // not armed: the motor stays off
  // The 1600 us pulse restarted the count: idle from 0.4 s, armed at 0.9 s, not at 0.5 s.
  esc.on_pulse(0.4, 1000.0);
  esc.on_pulse(0.5, 1000.0);
  EXPECT_FALSE(esc.armed());
  esc.on_pulse(0.9, 1040.0);
  EXPECT_TRUE(esc.armed());
  EXPECT_DOUBLE_EQ(esc.on_pulse(1.0, 1700.0), 1700.0);
  EXPECT_TRUE(esc.armed());  // armed, a working pulse does not disarm
  esc.disarm();
  EXPECT_FALSE(esc.armed());
  EXPECT_DOUBLE_EQ(esc.output_us(), 1000.0);
  EXPECT_DOUBLE_EQ(esc.on_pulse(1.1, 1700.0), 1000.0);
}

TEST(EmulatorSensors, LoadCellCarriesTheThrustOfEquationOne) {
  const PlantParams plant;  // m = 2.39 kg, b, c of section 4
  // Hover: b tau_u + c = 0 at tau_u = -c/b, so the thrust carries the weight, 2.39 kgf.
  EXPECT_NEAR(load_cell_thrust_kgf(plant, plant.tau_esc0_us + plant.hover_tau_u_us(), 0.0), 2.39,
              1e-12);
  // At tau_ESC0 = 1580 us: m (1 + c / g) = 2.39 (1 - 0.442705 / 9806.65).
  EXPECT_NEAR(load_cell_thrust_kgf(plant, 1580.0, 0.0), 2.39 * (1.0 - 0.442705 / 9806.65), 1e-12);
}

TEST(EmulatorPlant, ClimbFollowsEquationOne) {
  EmulatorParams p;
  p.esc_arming_s = 0.0;
  Bench b(p);
  b.arm(2000, 0);
  b.run_to(2 * kMs);
  const std::int64_t t_cmd = b.now();
  b.set_pwm(1900);
  // Keep the watchdog fed for 3 s.
  for (int i = 0; i < 30; ++i) {
    b.run_to(b.now() + 100 * kMs);
    b.send_type(DUAV_MSG_HEARTBEAT);
  }
  const PlantParams pp = plant_params();
  const double a = pp.b_mm_s2_per_us * (1900 - 1580) + pp.c_mm_s2 - pp.friction_accel_mm_s2();
  // The pulse changes when the frame arrives (110 us after the send); the plant sees it from
  // the next 1 ms tick on.
  const double t_on_s = std::ceil((static_cast<double>(t_cmd) + 110e3) / 1e6) * 1e-3;
  const EmulatorSample& s = b.rig().last_sample();
  const double t = s.t_s - t_on_s;
  EXPECT_NEAR(s.z_true_mm, 0.5 * a * t * t, 0.01 * 0.5 * a * t * t + 0.05);
  EXPECT_NEAR(s.zdot_true_mm_s, a * t, 0.01 * a * t + 0.01);
  // The ADC reports that altitude through the calibration (0.78 mm per code).
  EXPECT_EQ(s.laser_adc, calibration().laser_code(s.z_true_mm));
}

TEST(EmulatorFaults, DropAllAnswersNothing) {
  EmulatorParams p;
  p.faults.drop_fraction = 1.0;
  Bench b(p);
  for (int i = 0; i < 20; ++i) {
    b.send_type(DUAV_MSG_HEARTBEAT);
    b.run_to(b.now() + 5 * kMs);
  }
  EXPECT_TRUE(b.received_.empty());
  EXPECT_EQ(b.rig().stats().frames_from_host, 0);
  EXPECT_EQ(b.rig().stats().dropped_from_host, 20);
  EXPECT_EQ(b.rig().stats().dropped_to_host, 1);  // idle telemetry at 100 ms
}

TEST(EmulatorFaults, DropFractionIsRespected) {
  EmulatorParams p;
  p.faults.drop_fraction = 0.2;
  Bench b(p);
  for (int i = 0; i < 2000; ++i) {
    b.send_type(DUAV_MSG_HEARTBEAT);
    b.run_to(b.now() + 2 * kMs);
  }
  // Each round trip survives with 0.8 x 0.8 = 0.64; binomial sd for 2000 is ~21.
  EXPECT_NEAR(static_cast<double>(b.received_.size()), 0.64 * 2000, 110.0);
}

TEST(EmulatorFaults, CorruptAllIsRejectedByBothEnds) {
  EmulatorParams p;
  p.faults.corrupt_fraction = 1.0;
  Bench b(p);
  for (int i = 0; i < 50; ++i) {
    b.send_type(DUAV_MSG_HEARTBEAT);
    b.run_to(b.now() + 5 * kMs);
  }
  // A single flipped bit never passes CRC-16 (or COBS), so nothing valid arrives either way;
  // the idle telemetry the device still sends is corrupted on the way back too.
  EXPECT_EQ(b.rig().stats().frames_from_host, 0);
  EXPECT_EQ(b.rig().stats().corrupted_from_host, 50);
  // A flipped bit that makes a 0x00 splits a frame into two rejected pieces.
  EXPECT_GE(b.rig().stats().rejected_from_host, 50);
  EXPECT_TRUE(b.received_.empty());
  EXPECT_GT(b.rejected_, 0);
}

TEST(EmulatorFaults, DelayHoldsFramesAndKeepsOrder) {
  EmulatorParams p;
  p.faults.delay_fraction = 1.0;
  p.faults.delay_s = 0.03;
  Bench b(p);
  b.run_to(1 * kMs);
  const std::int64_t t0 = b.now();
  b.send_type(DUAV_MSG_HEARTBEAT);
  b.run_to(t0 + 29 * kMs);
  EXPECT_TRUE(b.received_.empty());
  b.run_to(t0 + 40 * kMs);
  ASSERT_EQ(b.received_.size(), 1u);
  EXPECT_NEAR(static_cast<double>(b.arrival_ns_[0] - t0), 30e6 + 330e3, 20e3);
}

TEST(EmulatorFaults, StallFreezesTheDeviceThenItsWatchdogTrips) {
  EmulatorParams p;
  p.faults.stall_at_s = 0.1;
  p.faults.stall_duration_s = 0.3;
  Bench b(p);
  b.arm(100, 0);                   // the first frame: fault times count from here
  for (int i = 0; i < 300; ++i) {  // 600 ms of 2 ms commands
    b.run_to(b.now() + 2 * kMs);
    b.set_pwm(1500);
  }
  b.run_to(b.now() + 5 * kMs);
  // No reply was sent during the stall [0.1, 0.4) s after the first frame.
  for (std::int64_t at : b.arrival_ns_) {
    const double s = static_cast<double>(at) * 1e-9;
    EXPECT_FALSE(s > 0.1 + 0.001 && s < 0.4) << s;
  }
  // The PWM held its value through the stall; the first frame after it found the watchdog
  // expired (300 ms > 100 ms): failsafe, ESC to minimum.
  EXPECT_EQ(b.rig().stats().watchdog_trips, 1);
  EXPECT_EQ(b.rig().last_sample().device_pwm_us, 1000);
  bool held = false;
  for (const auto& s : b.rig().trace()) {
    if (s.t_s > 0.35 && s.t_s < 0.39) held = held || s.device_pwm_us == 1500;
  }
  EXPECT_TRUE(held);
  // The receive FIFO overflowed while stalled (150 commands x 11 bytes > 64 bytes).
  EXPECT_GT(b.rig().stats().rx_overruns, 0);
}

TEST(EmulatorFaults, DisconnectAfterSeconds) {
  EmulatorParams p;
  p.faults.disconnect_after_s = 0.2;
  Bench b(p);
  b.send_type(DUAV_MSG_HELLO);
  b.run_to(199 * kMs);
  EXPECT_FALSE(b.rig().disconnected());
  b.run_to(202 * kMs);
  EXPECT_TRUE(b.rig().disconnected());
  const std::size_t before = b.received_.size();
  b.send_type(DUAV_MSG_HEARTBEAT);
  b.run_to(400 * kMs);
  EXPECT_EQ(b.received_.size(), before);
}

TEST(EmulatorFaults, StuckSensorFreezesTheLaser) {
  EmulatorParams p;
  p.esc_arming_s = 0.0;
  p.faults.stuck_sensor_at_s = 0.5;
  Bench b(p);
  b.arm(2000, 0);
  b.run_to(2 * kMs);
  b.set_pwm(2000);
  for (int i = 0; i < 20; ++i) {
    b.run_to(b.now() + 100 * kMs);
    b.send_type(DUAV_MSG_HEARTBEAT);
  }
  const EmulatorSample& s = b.rig().last_sample();
  EXPECT_GT(s.z_true_mm, 5.0);  // climbing at ~9.7 mm/s^2 for 2 s: ~19 mm
  std::uint16_t at_stick = 0;
  for (const auto& x : b.rig().trace()) {
    if (x.t_s > 0.51) {
      at_stick = x.laser_adc;
      break;
    }
  }
  EXPECT_EQ(s.laser_adc, at_stick);
  EXPECT_LT(s.laser_adc, calibration().laser_code(s.z_true_mm));
}

TEST(EmulatorFaults, LaserOffsetShiftsTheReadingFromItsTime) {
  // On the ground (z = 0): code 0 before 0.5 s; 100 mm higher after it, floor(100 / 0.78125)
  // = code 128 (Table 5 through the 10-bit ADC); 2000 mm higher saturates at code 1023.
  for (const auto& [offset_mm, code] : {std::pair<double, int>{100.0, 128}, {2000.0, 1023}}) {
    EmulatorParams p;
    p.faults.laser_offset_at_s = 0.5;
    p.faults.laser_offset_mm = offset_mm;
    Bench b(p);
    b.send_type(DUAV_MSG_HEARTBEAT);  // the first host frame starts the fault clock
    b.run_to(1000 * kMs);
    for (const auto& x : b.rig().trace()) {
      if (x.t_s < 0.499) {
        EXPECT_EQ(x.laser_adc, 0) << x.t_s;
      } else if (x.t_s > 0.502) {
        EXPECT_EQ(x.laser_adc, code) << x.t_s;
      }
    }
  }
}

TEST(EmulatorFaults, GarbageArrivesAtItsRateAndCostsNoFrame) {
  // 1600 bytes/s of noise for 1 s between the replies to 100 heartbeats: every reply decodes
  // (no gap in the device's seq), the noise is rejected.
  EmulatorParams p;
  p.faults.garbage_bytes_per_s = 1600.0;
  Bench b(p);
  for (int i = 0; i < 100; ++i) {
    b.send_type(DUAV_MSG_HEARTBEAT);
    b.run_to(b.now() + 10 * kMs);
  }
  ASSERT_GE(b.received_.size(), 100u);
  for (std::size_t i = 1; i < b.received_.size(); ++i) {
    EXPECT_EQ(static_cast<std::uint16_t>(b.received_[i].seq - b.received_[i - 1].seq), 1) << i;
  }
  EXPECT_GT(b.rejected_, 20);  // 1600 random bytes hold some hundred delimiter-ended chunks
}

TEST(EmulatorFaults, EscIgnoresCommands) {
  EmulatorParams p;
  p.esc_arming_s = 0.0;
  p.faults.esc_ignore_at_s = 0.2;
  Bench b(p);
  b.arm(2000, 0);
  b.run_to(2 * kMs);
  b.set_pwm(1700);
  b.run_to(300 * kMs);
  b.set_pwm(1000);
  b.run_to(400 * kMs);
  EXPECT_EQ(b.rig().last_sample().device_pwm_us, 1000);
  EXPECT_EQ(b.rig().last_sample().esc_pwm_us, 1700);
}

}  // namespace
}  // namespace duav
