// The firmware's hardware-free logic compiled for the host from the firmware's own sources
// (firmware/src/fw_app.c, fw_timing.c, fw_ring.h) and the shared protocol code: what a byte
// stream from the host makes the device send and put on the ESC pin, the watchdog, the PWM
// clamping and the register arithmetic. Expected values come from docs/protocol.md and the
// ATmega2560 datasheet, worked out by hand in the comments.

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <vector>

#include "duav/protocol.h"
#include "duav/rig_emulator.hpp"
#include "fw_app.h"
#include "fw_config.h"
#include "fw_ring.h"
#include "fw_timing.h"

namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes frame_of(duav_message_t msg) {
  Bytes out(DUAV_MAX_FRAME_SIZE);
  const std::uint8_t n = duav_encode_frame(&msg, out.data(), DUAV_MAX_FRAME_SIZE);
  EXPECT_GT(n, 0);
  out.resize(n);
  return out;
}

duav_message_t host_msg(std::uint8_t type, std::uint16_t seq) {
  duav_message_t m{};
  m.version = DUAV_PROTOCOL_VERSION;
  m.type = type;
  m.seq = seq;
  return m;
}

duav_message_t arm_msg(std::uint16_t seq, std::uint16_t watchdog_ms, std::uint16_t arming_ms,
                       std::uint16_t min_us, std::uint16_t max_us) {
  duav_message_t m = host_msg(DUAV_MSG_ARM, seq);
  m.body.arm.watchdog_ms = watchdog_ms;
  m.body.arm.arming_ms = arming_ms;
  m.body.arm.pwm_min_us = min_us;
  m.body.arm.pwm_max_us = max_us;
  return m;
}

duav_message_t pwm_msg(std::uint16_t seq, std::uint16_t pwm_us) {
  duav_message_t m = host_msg(DUAV_MSG_SET_PWM, seq);
  m.body.set_pwm.pwm_us = pwm_us;
  return m;
}

// The firmware's application layer with a host on the other end of its transmit queue.
class FirmwareApp : public ::testing::Test {
 protected:
  void SetUp() override {
    fw_app_init(&app_, 0);
    duav_decoder_init(&host_decoder_);
    sample_.time_us = 0;
    sample_.laser_adc = 321;
    sample_.load_adc = 654;
  }

  void send_bytes(const Bytes& bytes, std::uint32_t now_us) {
    for (std::uint8_t b : bytes) fw_app_receive(&app_, b, now_us, &sample_);
  }
  void send(const duav_message_t& msg, std::uint32_t now_us) { send_bytes(frame_of(msg), now_us); }
  void poll(std::uint32_t now_us) { fw_app_poll(&app_, now_us, &sample_); }

  // Drains the transmit queue the way the UART interrupt does and decodes it like a host.
  std::vector<duav_message_t> replies() {
    std::vector<duav_message_t> out;
    std::uint8_t byte;
    while (fw_ring_pop(&app_.tx, &byte)) {
      duav_message_t msg{};
      if (duav_decoder_push(&host_decoder_, byte, &msg) == DUAV_OK) out.push_back(msg);
    }
    EXPECT_EQ(host_decoder_.stats.crc_errors + host_decoder_.stats.cobs_errors, 0u);
    return out;
  }

  duav_message_t only_reply() {
    const std::vector<duav_message_t> r = replies();
    EXPECT_EQ(r.size(), 1u);
    return r.empty() ? duav_message_t{} : r.front();
  }

  // ARM at t = 0 and go through arming with heartbeats every 10 ms; returns the time ARMED
  // was reported.
  std::uint32_t arm(std::uint16_t watchdog_ms, std::uint16_t arming_ms, std::uint16_t min_us,
                    std::uint16_t max_us) {
    send(arm_msg(seq_++, watchdog_ms, arming_ms, min_us, max_us), 0);
    const duav_message_t r = only_reply();
    EXPECT_EQ(r.type, DUAV_MSG_TELEMETRY);
    for (std::uint32_t t = 10000;; t += 10000) {
      send(host_msg(DUAV_MSG_HEARTBEAT, seq_++), t);
      const duav_message_t hb = only_reply();
      if (hb.body.telemetry.flags & DUAV_FLAG_ARMED) return t;
      EXPECT_LT(t, 100000u * arming_ms);
    }
  }

  fw_app_t app_{};
  duav_decoder_t host_decoder_{};
  duav_sample_t sample_{};
  std::uint16_t seq_ = 100;
};

TEST_F(FirmwareApp, HelloIsAnsweredWithTheFirmwaresDeviceInfo) {
  duav_message_t hello = host_msg(DUAV_MSG_HELLO, 7);
  hello.body.hello.nonce = 0xC0FFEE42u;
  send(hello, 1234);
  const duav_message_t r = only_reply();
  ASSERT_EQ(r.type, DUAV_MSG_DEVICE_INFO);
  EXPECT_EQ(r.body.device_info.nonce, 0xC0FFEE42u);
  EXPECT_EQ(r.body.device_info.firmware_major, DUAV_FW_VERSION_MAJOR);
  EXPECT_EQ(r.body.device_info.firmware_minor, DUAV_FW_VERSION_MINOR);
  // The ATmega2560's ADC: 10 bits, AVcc = 5 V; both channels sampled every 1 ms.
  EXPECT_EQ(r.body.device_info.adc_bits, 10);
  EXPECT_EQ(r.body.device_info.adc_reference_mv, 5000);
  EXPECT_EQ(r.body.device_info.sample_period_us, 1000);
  EXPECT_EQ(r.body.device_info.pwm_hard_min_us, 1000);
  EXPECT_EQ(r.body.device_info.pwm_hard_max_us, 2000);
}

TEST_F(FirmwareApp, TelemetryCarriesTheLatestSampleAndTheGeneratedPulse) {
  sample_.time_us = 41000;
  send(host_msg(DUAV_MSG_HEARTBEAT, 9), 41500);
  const duav_message_t r = only_reply();
  ASSERT_EQ(r.type, DUAV_MSG_TELEMETRY);
  EXPECT_EQ(r.body.telemetry.ack_seq, 9);
  EXPECT_EQ(r.body.telemetry.device_time_us, 41000u);  // the sample's time, not the reply's
  EXPECT_EQ(r.body.telemetry.laser_adc, 321);
  EXPECT_EQ(r.body.telemetry.load_adc, 654);
  EXPECT_EQ(r.body.telemetry.pwm_us, 1000);  // disarmed: the hard minimum
  EXPECT_EQ(r.body.telemetry.flags, 0);
  EXPECT_EQ(fw_app_pwm_us(&app_), 1000);
}

TEST_F(FirmwareApp, IdleTelemetryEvery100ms) {
  // docs/protocol.md: unsolicited TELEMETRY when no frame was sent for 100 ms.
  poll(99999);
  EXPECT_TRUE(replies().empty());
  poll(100000);
  EXPECT_EQ(only_reply().type, DUAV_MSG_TELEMETRY);
  poll(150000);
  EXPECT_TRUE(replies().empty());
  // A reply restarts the interval.
  send(host_msg(DUAV_MSG_HEARTBEAT, 1), 160000);
  EXPECT_EQ(replies().size(), 1u);
  poll(259999);
  EXPECT_TRUE(replies().empty());
  poll(260000);
  EXPECT_EQ(replies().size(), 1u);
}

TEST_F(FirmwareApp, SetPwmIsIgnoredUntilArmedThenClippedToTheArmedRange) {
  send(pwm_msg(1, 1500), 0);
  EXPECT_EQ(only_reply().body.telemetry.pwm_us, 1000);
  EXPECT_EQ(fw_app_pwm_us(&app_), 1000);

  // ARM holds pwm_min_us for arming_ms = 50 ms, and SET_PWM does nothing until then.
  send(arm_msg(2, 100, 50, 1100, 1900), 1000000);
  duav_message_t r = only_reply();
  EXPECT_EQ(r.body.telemetry.flags, DUAV_FLAG_ARMING);
  EXPECT_EQ(fw_app_pwm_us(&app_), 1100);
  send(pwm_msg(3, 1500), 1049999);
  r = only_reply();
  EXPECT_EQ(r.body.telemetry.flags, DUAV_FLAG_ARMING);
  EXPECT_EQ(fw_app_pwm_us(&app_), 1100);

  send(pwm_msg(4, 1500), 1050000);
  r = only_reply();
  EXPECT_EQ(r.body.telemetry.flags, DUAV_FLAG_ARMED);
  EXPECT_EQ(r.body.telemetry.pwm_us, 1500);
  EXPECT_EQ(fw_app_pwm_us(&app_), 1500);

  send(pwm_msg(5, 2500), 1060000);
  r = only_reply();
  EXPECT_EQ(r.body.telemetry.pwm_us, 1900);
  EXPECT_EQ(r.body.telemetry.flags, DUAV_FLAG_ARMED | DUAV_FLAG_PWM_CLAMPED);
  send(pwm_msg(6, 900), 1070000);
  r = only_reply();
  EXPECT_EQ(r.body.telemetry.pwm_us, 1100);
  EXPECT_EQ(r.body.telemetry.flags, DUAV_FLAG_ARMED | DUAV_FLAG_PWM_CLAMPED);
  send(pwm_msg(7, 1234), 1080000);
  r = only_reply();
  EXPECT_EQ(r.body.telemetry.pwm_us, 1234);
  EXPECT_EQ(r.body.telemetry.flags, DUAV_FLAG_ARMED);  // the clamp flag belongs to one command
}

TEST_F(FirmwareApp, WatchdogTripsJustAfterItsTimeoutAndLatchesUntilRearmed) {
  const std::uint32_t armed_at = arm(100, 20, 1000, 2000);
  send(pwm_msg(seq_++, 1600), armed_at);
  EXPECT_EQ(only_reply().body.telemetry.pwm_us, 1600);

  // No valid frame for exactly 100 ms is still within the watchdog; 1 us more is not. (Both
  // polls also send the idle telemetry that is due after 100 ms of silence.)
  poll(armed_at + 100000);
  EXPECT_EQ(fw_app_pwm_us(&app_), 1600);
  EXPECT_EQ(only_reply().body.telemetry.flags, DUAV_FLAG_ARMED);
  poll(armed_at + 100001);
  EXPECT_EQ(fw_app_pwm_us(&app_), 1000);
  EXPECT_EQ(app_.device.state, DUAV_DEVICE_FAILSAFE);
  EXPECT_TRUE(replies().empty());  // the trip itself sends nothing; the next reply reports it

  // Commands resuming do not revive the ESC; every reply says why.
  send(pwm_msg(seq_++, 1700), armed_at + 120000);
  duav_message_t r = only_reply();
  EXPECT_EQ(r.body.telemetry.pwm_us, 1000);
  EXPECT_EQ(r.body.telemetry.flags, DUAV_FLAG_FAILSAFE | DUAV_FLAG_WATCHDOG);
  EXPECT_EQ(fw_app_pwm_us(&app_), 1000);

  // A new ARM clears the latch.
  send(arm_msg(seq_++, 100, 0, 1000, 2000), armed_at + 130000);
  r = only_reply();
  EXPECT_EQ(r.body.telemetry.flags, DUAV_FLAG_ARMED);
  send(pwm_msg(seq_++, 1700), armed_at + 140000);
  EXPECT_EQ(only_reply().body.telemetry.pwm_us, 1700);
}

TEST_F(FirmwareApp, WatchdogRunsAcrossTheDeviceClockWrap) {
  // device_time_us wraps after 2^32 us; the watchdog must not see a 71-minute gap there.
  const std::uint32_t t0 = 0xFFFFFFFFu - 30000u;
  send(arm_msg(1, 100, 0, 1000, 2000), t0);
  replies();
  send(pwm_msg(2, 1500), t0);
  replies();
  poll(t0 + 60000u);  // wrapped: 29999 us after the wrap
  EXPECT_EQ(fw_app_pwm_us(&app_), 1500);
  poll(t0 + 100001u);
  EXPECT_EQ(fw_app_pwm_us(&app_), 1000);
}

TEST_F(FirmwareApp, LineNoiseSetsRxErrorWithoutAReplyAndTheNextFrameIsUnderstood) {
  std::mt19937 rng(6);
  Bytes garbage(200);
  for (auto& b : garbage) b = static_cast<std::uint8_t>(rng() % 255 + 1);  // no delimiter
  garbage.push_back(0);
  send_bytes(garbage, 1000);
  EXPECT_TRUE(replies().empty());  // noise is never answered (docs/protocol.md)

  duav_message_t hello = host_msg(DUAV_MSG_HELLO, 3);
  hello.body.hello.nonce = 77;
  send(hello, 2000);
  const duav_message_t info = only_reply();
  EXPECT_EQ(info.type, DUAV_MSG_DEVICE_INFO);
  EXPECT_EQ(info.body.device_info.nonce, 77u);

  send(host_msg(DUAV_MSG_HEARTBEAT, 4), 3000);
  EXPECT_EQ(only_reply().body.telemetry.flags, DUAV_FLAG_RX_ERROR);
  send(host_msg(DUAV_MSG_HEARTBEAT, 5), 4000);
  EXPECT_EQ(only_reply().body.telemetry.flags, 0);  // reported once
}

TEST_F(FirmwareApp, IntactFrameOfAnotherVersionIsAnsweredWithError) {
  // A version the firmware does not speak (the next one) | HEARTBEAT | seq 0x0102 |
  // CRC-16/CCITT-FALSE, little-endian.
  constexpr std::uint8_t kOtherVersion = DUAV_PROTOCOL_VERSION + 1;
  Bytes payload = {kOtherVersion, DUAV_MSG_HEARTBEAT, 0x02, 0x01};
  const std::uint16_t crc = duav_crc16(payload.data(), static_cast<std::uint8_t>(payload.size()));
  payload.push_back(static_cast<std::uint8_t>(crc & 0xFF));
  payload.push_back(static_cast<std::uint8_t>(crc >> 8));
  Bytes frame(32);
  frame[0] = 0;
  const int n = duav_cobs_encode(payload.data(), static_cast<std::uint8_t>(payload.size()),
                                 frame.data() + 1, 30);
  ASSERT_GT(n, 0);
  frame[static_cast<std::size_t>(n) + 1] = 0;
  frame.resize(static_cast<std::size_t>(n) + 2);
  send_bytes(frame, 500);
  const duav_message_t r = only_reply();
  ASSERT_EQ(r.type, DUAV_MSG_ERROR);
  EXPECT_EQ(r.body.error.code, DUAV_ERR_CODE_BAD_VERSION);
  EXPECT_EQ(r.body.error.detail, kOtherVersion);
  EXPECT_EQ(r.body.error.ref_seq, 0x0102);
}

TEST_F(FirmwareApp, RepliesThatDoNotFitTheTransmitQueueAreDroppedWhole) {
  // A TELEMETRY frame is 22 bytes on the wire (docs/protocol.md): eleven fit in 255 bytes (242),
  // the twelfth would not, and must not be started.
  for (std::uint16_t i = 0; i < 12; ++i) send(host_msg(DUAV_MSG_HEARTBEAT, i), 1000u * i);
  EXPECT_EQ(fw_ring_count(&app_.tx), 242u);
  EXPECT_EQ(app_.stats.tx_frames, 11u);
  EXPECT_EQ(app_.stats.tx_dropped_frames, 1u);
  const std::vector<duav_message_t> r = replies();
  ASSERT_EQ(r.size(), 11u);
  for (std::uint16_t i = 0; i < 11; ++i) EXPECT_EQ(r[i].body.telemetry.ack_seq, i);
  // The host sees the loss as a gap in the device's seq: the dropped reply used seq 11.
  send(host_msg(DUAV_MSG_HEARTBEAT, 12), 13000);
  EXPECT_EQ(only_reply().seq, 12);
}

// ---------------------------------------------------------------------------------------------
// Register arithmetic (fw_timing.c).

TEST(FirmwareTiming, Timer1TopAndCompareForTheEscPulse) {
  // 16 MHz / 8 = 2 ticks per us. Fast PWM: period = TOP + 1 ticks, high for OCR1A + 1 ticks.
  EXPECT_EQ(DUAV_FW_PWM_TICKS_PER_US, 2u);
  EXPECT_EQ(fw_pwm_top(2500, 2), 4999);    // 400 Hz
  EXPECT_EQ(fw_pwm_top(20000, 2), 39999);  // 50 Hz still fits 16 bits
  EXPECT_EQ(fw_pwm_compare(1000, 2), 1999);
  EXPECT_EQ(fw_pwm_compare(1500, 2), 2999);
  EXPECT_EQ(fw_pwm_compare(2000, 2), 3999);
  EXPECT_EQ(fw_pwm_pulse_us(2999, 2), 1500);
}

TEST(FirmwareTiming, CompareValueNeverLeavesTheHardLimits) {
  EXPECT_EQ(fw_pwm_compare(0, 2), 1999);
  EXPECT_EQ(fw_pwm_compare(999, 2), 1999);
  EXPECT_EQ(fw_pwm_compare(2001, 2), 3999);
  EXPECT_EQ(fw_pwm_compare(65535, 2), 3999);
  for (std::uint32_t us = 0; us <= 65535; us += 7) {
    const std::uint16_t pulse =
        fw_pwm_pulse_us(fw_pwm_compare(static_cast<std::uint16_t>(us), 2), 2);
    ASSERT_GE(pulse, 1000);
    ASSERT_LE(pulse, 2000);
  }
}

TEST(FirmwareTiming, MicrosecondClockFromTickCountAndTimer0) {
  // Timer0 at 16 MHz / 64 counts 4 us per step, 0..249, and interrupts at 249 -> 0.
  EXPECT_EQ(DUAV_FW_CLOCK_TOP, 249);
  EXPECT_EQ(DUAV_FW_CLOCK_US_PER_COUNT, 4);
  EXPECT_EQ(fw_time_us(5, 10, 0, 249, 4), 5040u);
  EXPECT_EQ(fw_time_us(5, 249, 0, 249, 4), 5996u);
  // The counter wrapped but the tick interrupt has not run yet: a low count belongs to the
  // next millisecond; a flag seen at the top count does not (the wrap is one count away).
  EXPECT_EQ(fw_time_us(5, 3, 1, 249, 4), 6012u);
  EXPECT_EQ(fw_time_us(5, 249, 1, 249, 4), 5996u);
  // Wraps modulo 2^32 = 4294967296 us like device_time_us: 4294967 ms + 996 us is 700 us past
  // the wrap, 4294968 ms + 4 us is 708 us past it.
  EXPECT_EQ(fw_time_us(4294966u, 249, 0, 249, 4), 4294966996u);
  EXPECT_EQ(fw_time_us(4294967u, 249, 0, 249, 4), 700u);
  EXPECT_EQ(fw_time_us(4294968u, 1, 0, 249, 4), 708u);
}

TEST(FirmwareTiming, UartDivisorForDoubleSpeedMode) {
  // Datasheet: baud = f / (8 (UBRR + 1)) with U2X.
  EXPECT_EQ(fw_ubrr_u2x(16000000, 1000000), 1);  // exactly 1 Mbaud
  EXPECT_EQ(fw_ubrr_u2x(16000000, 500000), 3);
  EXPECT_EQ(fw_ubrr_u2x(16000000, 115200), 16);  // 117647 baud: +2.1 %
  const double actual = 16e6 / (8.0 * (16 + 1));
  EXPECT_NEAR(actual / 115200.0 - 1.0, 0.0212, 0.0001);
}

// ---------------------------------------------------------------------------------------------
// The interrupt-to-loop queue (fw_ring.h).

TEST(FirmwareRing, TheEmulatorModelsTheSameTransmitQueue) {
  // duav_emulator drops a reply that does not fit, as the firmware does: at the same fill level.
  EXPECT_EQ(duav::EmulatorParams{}.tx_buffer_bytes, FW_RING_CAPACITY);
}

TEST(FirmwareRing, HoldsExactlyItsCapacityInOrderAcrossIndexWrap) {
  fw_ring_t ring{};
  fw_ring_init(&ring);
  std::uint8_t b = 0;
  EXPECT_EQ(fw_ring_pop(&ring, &b), 0);
  // 256 bytes of storage, one kept free: 255 fit.
  for (unsigned i = 0; i < 255; ++i)
    ASSERT_EQ(fw_ring_push(&ring, static_cast<std::uint8_t>(i)), 1);
  EXPECT_EQ(fw_ring_count(&ring), 255u);
  EXPECT_EQ(fw_ring_space(&ring), 0);
  EXPECT_EQ(fw_ring_push(&ring, 0xAA), 0);  // full: dropped
  for (unsigned i = 0; i < 255; ++i) {
    ASSERT_EQ(fw_ring_pop(&ring, &b), 1);
    ASSERT_EQ(b, static_cast<std::uint8_t>(i));
  }
  EXPECT_EQ(fw_ring_pop(&ring, &b), 0);
  // 1000 bytes through a half-full queue: the 8-bit indices wrap several times.
  std::uint8_t next_in = 0;
  std::uint8_t next_out = 0;
  for (int i = 0; i < 100; ++i) fw_ring_push(&ring, next_in++);
  for (int i = 0; i < 1000; ++i) {
    ASSERT_EQ(fw_ring_push(&ring, next_in++), 1);
    ASSERT_EQ(fw_ring_pop(&ring, &b), 1);
    ASSERT_EQ(b, next_out++);
    ASSERT_EQ(fw_ring_count(&ring), 100);
  }
}

}  // namespace
