// The serial protocol (include/duav/protocol.h, docs/protocol.md): CRC, COBS, message coding,
// the streaming decoder and the device state machine. Reference values come from the CRC
// catalogue, the COBS paper's examples and Boost.CRC, never from this implementation.

#include <gtest/gtest.h>

#include <algorithm>
#include <boost/crc.hpp>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "duav/protocol.h"

namespace {

using Bytes = std::vector<std::uint8_t>;

// CRC-16/CCITT-FALSE as a generic parameterised CRC: width 16, poly 0x1021, init 0xFFFF, no
// reflection, no final XOR.
using BoostCcittFalse = boost::crc_optimal<16, 0x1021, 0xFFFF, 0, false, false>;

std::uint16_t boost_crc(const Bytes& data) {
  BoostCcittFalse crc;
  crc.process_bytes(data.data(), data.size());
  return crc.checksum();
}

Bytes cobs_encode(const Bytes& in) {
  Bytes out(256);
  const int n = duav_cobs_encode(in.data(), static_cast<std::uint8_t>(in.size()), out.data(),
                                 static_cast<std::uint8_t>(255));
  EXPECT_GE(n, 0);
  out.resize(static_cast<std::size_t>(std::max(n, 0)));
  return out;
}

Bytes cobs_decode(const Bytes& in, int* status = nullptr) {
  Bytes out(256);
  const int n = duav_cobs_decode(in.data(), static_cast<std::uint8_t>(in.size()), out.data(),
                                 static_cast<std::uint8_t>(255));
  if (status) *status = n;
  out.resize(static_cast<std::size_t>(std::max(n, 0)));
  return out;
}

Bytes frame_of(const duav_message_t& msg) {
  Bytes out(DUAV_MAX_FRAME_SIZE);
  const std::uint8_t n = duav_encode_frame(&msg, out.data(), DUAV_MAX_FRAME_SIZE);
  EXPECT_GT(n, 0);
  out.resize(n);
  return out;
}

// A frame built by hand around an arbitrary payload (valid CRC appended), for the rejection
// tests that need intact frames a correct sender would never produce.
Bytes frame_around(Bytes payload_without_crc) {
  const std::uint16_t crc = boost_crc(payload_without_crc);
  payload_without_crc.push_back(static_cast<std::uint8_t>(crc & 0xFF));
  payload_without_crc.push_back(static_cast<std::uint8_t>(crc >> 8));
  Bytes frame{0};
  const Bytes encoded = cobs_encode(payload_without_crc);
  frame.insert(frame.end(), encoded.begin(), encoded.end());
  frame.push_back(0);
  return frame;
}

struct Fed {
  std::vector<duav_message_t> messages;
  std::vector<duav_status_t> errors;
};

Fed feed(duav_decoder_t* decoder, const Bytes& bytes) {
  Fed fed;
  for (std::uint8_t b : bytes) {
    duav_message_t msg{};
    const duav_status_t status = duav_decoder_push(decoder, b, &msg);
    if (status == DUAV_OK) {
      fed.messages.push_back(msg);
    } else if (status != DUAV_NEED_MORE) {
      fed.errors.push_back(status);
    }
  }
  return fed;
}

// One message of every type, with field values that differ in every byte so that a swapped or
// shifted field cannot round-trip by accident.
std::vector<duav_message_t> every_message() {
  std::vector<duav_message_t> all;
  duav_message_t m{};
  m.version = DUAV_PROTOCOL_VERSION;

  m.type = DUAV_MSG_HELLO;
  m.seq = 0x0102;
  m.body.hello.nonce = 0xA1B2C3D4u;
  all.push_back(m);

  m = duav_message_t{};
  m.type = DUAV_MSG_ARM;
  m.seq = 0x0304;
  m.body.arm = {250, 3000, 1050, 1950};
  all.push_back(m);

  m = duav_message_t{};
  m.type = DUAV_MSG_DISARM;
  m.seq = 0xFFFF;
  all.push_back(m);

  m = duav_message_t{};
  m.type = DUAV_MSG_SET_PWM;
  m.seq = 0x0506;
  m.body.set_pwm.pwm_us = 1597;
  all.push_back(m);

  m = duav_message_t{};
  m.type = DUAV_MSG_HEARTBEAT;
  m.seq = 0;
  all.push_back(m);

  m = duav_message_t{};
  m.type = DUAV_MSG_DEVICE_INFO;
  m.seq = 0x0708;
  m.body.device_info = {0x11223344u, 2, 7, 10, 5000, 1000, 1000, 2000};
  all.push_back(m);

  m = duav_message_t{};
  m.type = DUAV_MSG_TELEMETRY;
  m.seq = 0x090A;
  m.body.telemetry = {0x0B0C, 0xDEADBEEFu, 1023,
                      517,    1580,        DUAV_FLAG_ARMED | DUAV_FLAG_PWM_CLAMPED};
  all.push_back(m);

  m = duav_message_t{};
  m.type = DUAV_MSG_ERROR;
  m.seq = 0x0D0E;
  m.body.error = {DUAV_ERR_CODE_BAD_ARGUMENT, 0x5A, 0x0F10};
  all.push_back(m);
  for (auto& msg : all) msg.version = DUAV_PROTOCOL_VERSION;
  return all;
}

void expect_same(const duav_message_t& a, const duav_message_t& b) {
  ASSERT_EQ(a.type, b.type);
  EXPECT_EQ(a.version, b.version);
  EXPECT_EQ(a.seq, b.seq);
  switch (a.type) {
    case DUAV_MSG_HELLO:
      EXPECT_EQ(a.body.hello.nonce, b.body.hello.nonce);
      break;
    case DUAV_MSG_ARM:
      EXPECT_EQ(a.body.arm.watchdog_ms, b.body.arm.watchdog_ms);
      EXPECT_EQ(a.body.arm.arming_ms, b.body.arm.arming_ms);
      EXPECT_EQ(a.body.arm.pwm_min_us, b.body.arm.pwm_min_us);
      EXPECT_EQ(a.body.arm.pwm_max_us, b.body.arm.pwm_max_us);
      break;
    case DUAV_MSG_SET_PWM:
      EXPECT_EQ(a.body.set_pwm.pwm_us, b.body.set_pwm.pwm_us);
      break;
    case DUAV_MSG_DEVICE_INFO: {
      const auto &x = a.body.device_info, &y = b.body.device_info;
      EXPECT_EQ(x.nonce, y.nonce);
      EXPECT_EQ(x.firmware_major, y.firmware_major);
      EXPECT_EQ(x.firmware_minor, y.firmware_minor);
      EXPECT_EQ(x.adc_bits, y.adc_bits);
      EXPECT_EQ(x.adc_reference_mv, y.adc_reference_mv);
      EXPECT_EQ(x.sample_period_us, y.sample_period_us);
      EXPECT_EQ(x.pwm_hard_min_us, y.pwm_hard_min_us);
      EXPECT_EQ(x.pwm_hard_max_us, y.pwm_hard_max_us);
      break;
    }
    case DUAV_MSG_TELEMETRY: {
      const auto &x = a.body.telemetry, &y = b.body.telemetry;
      EXPECT_EQ(x.ack_seq, y.ack_seq);
      EXPECT_EQ(x.device_time_us, y.device_time_us);
      EXPECT_EQ(x.laser_adc, y.laser_adc);
      EXPECT_EQ(x.load_adc, y.load_adc);
      EXPECT_EQ(x.pwm_us, y.pwm_us);
      EXPECT_EQ(x.flags, y.flags);
      break;
    }
    case DUAV_MSG_ERROR:
      EXPECT_EQ(a.body.error.code, b.body.error.code);
      EXPECT_EQ(a.body.error.detail, b.body.error.detail);
      EXPECT_EQ(a.body.error.ref_seq, b.body.error.ref_seq);
      break;
    default:
      break;
  }
}

// --------------------------------------------------------------------------------------------
// CRC-16/CCITT-FALSE

TEST(Crc16, CatalogueCheckValue) {
  // The "check" of CRC-16/CCITT-FALSE (a.k.a. CRC-16/IBM-3740) in Greg Cook's CRC catalogue.
  const char* check = "123456789";
  EXPECT_EQ(duav_crc16(reinterpret_cast<const std::uint8_t*>(check), 9), 0x29B1);
}

TEST(Crc16, EmptyInputIsTheInitialValue) {
  EXPECT_EQ(duav_crc16(nullptr, 0), 0xFFFF);
}

TEST(Crc16, MatchesBoostCrcOnRandomData) {
  std::mt19937 rng(12345);
  for (int trial = 0; trial < 500; ++trial) {
    Bytes data(rng() % 256);
    for (auto& b : data) b = static_cast<std::uint8_t>(rng());
    if (data.size() > 255) data.resize(255);
    EXPECT_EQ(duav_crc16(data.data(), static_cast<std::uint8_t>(data.size())), boost_crc(data));
  }
}

TEST(Crc16, DetectsEverySingleBitError) {
  // A CRC with x+1 as a factor of its generator (0x11021 = (x+1)(...)) catches all odd numbers of
  // bit errors; here, every single-bit flip of a telemetry payload.
  const Bytes payload = {1, 0x82, 7, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13};
  const std::uint16_t good = duav_crc16(payload.data(), static_cast<std::uint8_t>(payload.size()));
  for (std::size_t i = 0; i < payload.size() * 8; ++i) {
    Bytes flipped = payload;
    flipped[i / 8] ^= static_cast<std::uint8_t>(1u << (i % 8));
    EXPECT_NE(duav_crc16(flipped.data(), static_cast<std::uint8_t>(flipped.size())), good);
  }
}

// --------------------------------------------------------------------------------------------
// COBS: the examples of Cheshire and Baker (1999) as tabulated on Wikipedia's COBS article.

TEST(Cobs, PaperExamples) {
  const std::vector<std::pair<Bytes, Bytes>> cases = {
      {{0x00}, {0x01, 0x01}},
      {{0x00, 0x00}, {0x01, 0x01, 0x01}},
      {{0x00, 0x11, 0x00}, {0x01, 0x02, 0x11, 0x01}},
      {{0x11, 0x22, 0x00, 0x33}, {0x03, 0x11, 0x22, 0x02, 0x33}},
      {{0x11, 0x22, 0x33, 0x44}, {0x05, 0x11, 0x22, 0x33, 0x44}},
      {{0x11, 0x00, 0x00, 0x00}, {0x02, 0x11, 0x01, 0x01, 0x01}},
      {{}, {0x01}},
  };
  for (const auto& [raw, encoded] : cases) {
    EXPECT_EQ(cobs_encode(raw), encoded);
    EXPECT_EQ(cobs_decode(encoded), raw);
  }
}

TEST(Cobs, LongestInputUsesOneFullBlock) {
  // 253 non-zero bytes: one block with code 0xFE (253 data bytes + the implied end).
  Bytes raw(253);
  for (std::size_t i = 0; i < raw.size(); ++i) raw[i] = static_cast<std::uint8_t>(i + 1);
  const Bytes encoded = cobs_encode(raw);
  ASSERT_EQ(encoded.size(), 254u);
  EXPECT_EQ(encoded[0], 0xFE);
  EXPECT_EQ(cobs_decode(encoded), raw);
}

TEST(Cobs, RandomRoundTripNeverEmitsZero) {
  std::mt19937 rng(777);
  for (int trial = 0; trial < 2000; ++trial) {
    Bytes raw(rng() % 254);
    // Bias towards zeros so that runs of them are common.
    for (auto& b : raw) b = (rng() % 4 == 0) ? 0 : static_cast<std::uint8_t>(rng());
    const Bytes encoded = cobs_encode(raw);
    EXPECT_EQ(std::count(encoded.begin(), encoded.end(), 0), 0);
    EXPECT_LE(encoded.size(), raw.size() + 1);
    EXPECT_EQ(cobs_decode(encoded), raw);
  }
}

TEST(Cobs, RejectsInvalidInput) {
  int status = 0;
  cobs_decode({0x05, 0x11, 0x22}, &status);  // code promises 4 data bytes, 2 follow
  EXPECT_EQ(status, -1);
  cobs_decode({0x03, 0x11, 0x00}, &status);  // a delimiter inside a frame
  EXPECT_EQ(status, -1);
  cobs_decode({0x00}, &status);  // code 0 does not exist
  EXPECT_EQ(status, -1);
  std::uint8_t small[2];
  const std::uint8_t raw[3] = {1, 2, 3};
  EXPECT_EQ(duav_cobs_encode(raw, 3, small, 2), -1);  // output too small
  const std::uint8_t enc[4] = {4, 1, 2, 3};
  EXPECT_EQ(duav_cobs_decode(enc, 4, small, 2), -1);
  Bytes too_long(254, 1);
  Bytes out(300);
  EXPECT_EQ(duav_cobs_encode(too_long.data(), 254, out.data(), 255), -1);
}

// --------------------------------------------------------------------------------------------
// Messages

TEST(Messages, EveryTypeRoundTripsThroughAFrame) {
  for (const duav_message_t& sent : every_message()) {
    SCOPED_TRACE(duav_msg_type_name(sent.type));
    const Bytes frame = frame_of(sent);
    EXPECT_EQ(frame.front(), 0);
    EXPECT_EQ(frame.back(), 0);
    EXPECT_EQ(std::count(frame.begin(), frame.end(), 0), 2);
    // Header + body + CRC, plus one COBS code byte and the two delimiters.
    EXPECT_EQ(frame.size(), 4u + static_cast<unsigned>(duav_body_size(sent.type)) + 2u + 3u);
    EXPECT_LE(frame.size(), DUAV_MAX_FRAME_SIZE);
    duav_decoder_t decoder;
    duav_decoder_init(&decoder);
    const Fed fed = feed(&decoder, frame);
    ASSERT_EQ(fed.messages.size(), 1u);
    EXPECT_TRUE(fed.errors.empty());
    expect_same(fed.messages[0], sent);
  }
}

TEST(Messages, SetPwmWireBytesByHand) {
  duav_message_t m{};
  m.type = DUAV_MSG_SET_PWM;
  m.seq = 0x0102;
  m.body.set_pwm.pwm_us = 1500;  // 0x05DC
  std::uint8_t payload[DUAV_MAX_PAYLOAD_SIZE];
  std::uint8_t length = 0;
  ASSERT_EQ(duav_encode_payload(&m, payload, sizeof payload, &length), DUAV_OK);
  const Bytes head = {DUAV_PROTOCOL_VERSION, 0x04, 0x02, 0x01, 0xDC, 0x05};
  ASSERT_EQ(length, 8);
  EXPECT_EQ(Bytes(payload, payload + 6), head);
  const std::uint16_t crc = boost_crc(head);
  EXPECT_EQ(payload[6], crc & 0xFF);  // little-endian like every other field
  EXPECT_EQ(payload[7], crc >> 8);
  // No zero in the payload: COBS adds a single code byte 0x09 (8 data bytes + 1).
  const Bytes frame = frame_of(m);
  ASSERT_EQ(frame.size(), 11u);
  EXPECT_EQ(frame[1], 0x09);
  EXPECT_EQ(Bytes(frame.begin() + 2, frame.begin() + 10), Bytes(payload, payload + 8));
}

TEST(Messages, TelemetryFrameIsTwentyTwoBytes) {
  // docs/protocol.md and docs/performance.md compute wire time from this size.
  duav_message_t m{};
  m.type = DUAV_MSG_TELEMETRY;
  EXPECT_EQ(frame_of(m).size(), 22u);
}

TEST(Messages, EncoderRejectsUnknownTypeAndSmallBuffer) {
  duav_message_t m{};
  m.type = 0x42;
  std::uint8_t out[DUAV_MAX_FRAME_SIZE];
  std::uint8_t length = 0;
  EXPECT_EQ(duav_encode_payload(&m, out, sizeof out, &length), DUAV_ERR_ARGUMENT);
  EXPECT_EQ(duav_encode_frame(&m, out, sizeof out), 0);
  m.type = DUAV_MSG_TELEMETRY;
  EXPECT_EQ(duav_encode_payload(&m, out, 18, &length), DUAV_ERR_BUFFER);
  EXPECT_EQ(duav_encode_frame(&m, out, 21), 0);
  EXPECT_EQ(duav_encode_frame(&m, out, 22), 22);
}

// --------------------------------------------------------------------------------------------
// Streaming decoder: rejection

class Decoder : public ::testing::Test {
 protected:
  void SetUp() override { duav_decoder_init(&decoder_); }
  duav_decoder_t decoder_;
};

TEST_F(Decoder, RejectsBadCrc) {
  duav_message_t m = every_message()[6];  // telemetry
  std::uint8_t payload[DUAV_MAX_PAYLOAD_SIZE];
  std::uint8_t length = 0;
  ASSERT_EQ(duav_encode_payload(&m, payload, sizeof payload, &length), DUAV_OK);
  payload[9] ^= 0x10;  // one bit of laser_adc
  Bytes frame{0};
  const Bytes enc = cobs_encode(Bytes(payload, payload + length));
  frame.insert(frame.end(), enc.begin(), enc.end());
  frame.push_back(0);
  const Fed fed = feed(&decoder_, frame);
  EXPECT_TRUE(fed.messages.empty());
  ASSERT_EQ(fed.errors.size(), 1u);
  EXPECT_EQ(fed.errors[0], DUAV_ERR_CRC);
  EXPECT_EQ(decoder_.stats.crc_errors, 1u);
  EXPECT_EQ(decoder_.stats.bytes_discarded, enc.size());
}

TEST_F(Decoder, RejectsBadLengthWithIntactCrc) {
  // SET_PWM with a 3-byte body.
  const Fed fed = feed(
      &decoder_, frame_around({DUAV_PROTOCOL_VERSION, DUAV_MSG_SET_PWM, 9, 0, 0xDC, 0x05, 0x77}));
  ASSERT_EQ(fed.errors.size(), 1u);
  EXPECT_EQ(fed.errors[0], DUAV_ERR_LENGTH);
  EXPECT_EQ(decoder_.stats.length_errors, 1u);
}

TEST_F(Decoder, RejectsTooShort) {
  const Fed fed = feed(&decoder_, frame_around({DUAV_PROTOCOL_VERSION, DUAV_MSG_SET_PWM, 9}));
  ASSERT_EQ(fed.errors.size(), 1u);
  EXPECT_EQ(fed.errors[0], DUAV_ERR_TOO_SHORT);
}

TEST_F(Decoder, RejectsOverlongFrameAsOverflowAndRecovers) {
  Bytes stream(40, 0x55);  // no delimiter for 40 bytes: longer than any frame
  const Bytes good = frame_of(every_message()[3]);
  stream.insert(stream.end(), good.begin(), good.end());
  const Fed fed = feed(&decoder_, stream);
  ASSERT_EQ(fed.errors.size(), 1u);
  EXPECT_EQ(fed.errors[0], DUAV_ERR_OVERFLOW);
  ASSERT_EQ(fed.messages.size(), 1u);
  expect_same(fed.messages[0], every_message()[3]);
  EXPECT_EQ(decoder_.stats.bytes_discarded, 40u);
}

TEST_F(Decoder, RejectsUnknownTypeAndReportsIt) {
  duav_message_t seen{};
  Fed fed;
  for (std::uint8_t b : frame_around({DUAV_PROTOCOL_VERSION, 0x42, 0x34, 0x12})) {
    const duav_status_t s = duav_decoder_push(&decoder_, b, &seen);
    if (s != DUAV_NEED_MORE) fed.errors.push_back(s);
  }
  ASSERT_EQ(fed.errors.size(), 1u);
  EXPECT_EQ(fed.errors[0], DUAV_ERR_UNKNOWN_TYPE);
  EXPECT_EQ(seen.type, 0x42);
  EXPECT_EQ(seen.seq, 0x1234);
  EXPECT_EQ(decoder_.stats.type_errors, 1u);
}

TEST_F(Decoder, RejectsOldVersionAndReportsIt) {
  // A version-0 SET_PWM: intact, of known layout, but not this protocol.
  duav_message_t seen{};
  duav_status_t last = DUAV_NEED_MORE;
  for (std::uint8_t b : frame_around({0, DUAV_MSG_SET_PWM, 1, 0, 0xDC, 0x05})) {
    const duav_status_t s = duav_decoder_push(&decoder_, b, &seen);
    if (s != DUAV_NEED_MORE) last = s;
  }
  EXPECT_EQ(last, DUAV_ERR_VERSION);
  EXPECT_EQ(seen.version, 0);
  EXPECT_EQ(decoder_.stats.version_errors, 1u);
  EXPECT_EQ(decoder_.stats.frames_ok, 0u);
}

TEST_F(Decoder, RejectsInvalidCobs) {
  const Fed fed = feed(&decoder_, {0x00, 0x09, 0x01, 0x02, 0x00});  // code 9, only 2 bytes
  ASSERT_EQ(fed.errors.size(), 1u);
  EXPECT_EQ(fed.errors[0], DUAV_ERR_COBS);
}

// --------------------------------------------------------------------------------------------
// Streaming decoder: resynchronisation

TEST_F(Decoder, ResyncsAfterRandomGarbage) {
  std::mt19937 rng(2024);
  const auto all = every_message();
  for (int trial = 0; trial < 200; ++trial) {
    Bytes stream(rng() % 100);
    for (auto& b : stream) b = static_cast<std::uint8_t>(rng() % 3 == 0 ? 0 : rng());
    const duav_message_t& sent = all[static_cast<std::size_t>(trial) % all.size()];
    const Bytes good = frame_of(sent);
    stream.insert(stream.end(), good.begin(), good.end());
    duav_decoder_init(&decoder_);
    const Fed fed = feed(&decoder_, stream);
    // The good frame is the last one decoded; garbage may (with p ~ 2^-16) pass its own CRC.
    ASSERT_FALSE(fed.messages.empty());
    expect_same(fed.messages.back(), sent);
  }
}

TEST_F(Decoder, ResyncsAfterTruncatedFrame) {
  const auto all = every_message();
  const Bytes first = frame_of(all[6]);   // telemetry, 22 bytes
  const Bytes second = frame_of(all[3]);  // set_pwm
  for (std::size_t cut = 2; cut + 1 < first.size(); ++cut) {
    // The sender died after `cut` bytes; the next frame's leading delimiter ends the fragment.
    Bytes stream(first.begin(), first.begin() + static_cast<long>(cut));
    stream.insert(stream.end(), second.begin(), second.end());
    duav_decoder_init(&decoder_);
    const Fed fed = feed(&decoder_, stream);
    ASSERT_EQ(fed.messages.size(), 1u) << "cut at " << cut;
    expect_same(fed.messages[0], all[3]);
    EXPECT_EQ(fed.errors.size(), 1u) << "cut at " << cut;
  }
}

TEST_F(Decoder, BackToBackFramesShareNothing) {
  Bytes stream;
  const auto all = every_message();
  for (int repeat = 0; repeat < 3; ++repeat) {
    for (const auto& m : all) {
      const Bytes f = frame_of(m);
      stream.insert(stream.end(), f.begin(), f.end());
    }
  }
  const Fed fed = feed(&decoder_, stream);
  ASSERT_EQ(fed.messages.size(), 3 * all.size());
  EXPECT_TRUE(fed.errors.empty());
  for (std::size_t i = 0; i < fed.messages.size(); ++i)
    expect_same(fed.messages[i], all[i % all.size()]);
  EXPECT_EQ(decoder_.stats.bytes_discarded, 0u);
}

// Seeded randomized test: a long stream of valid frames, 30 % of them mutated (bit flips, byte
// insertions, deletions, truncation) between intact delimiters. Every unmutated frame must decode
// exactly; mutated frames must be rejected except for CRC collisions, which for a 16-bit CRC
// occur at about 2^-16 per corrupted frame.
TEST_F(Decoder, RandomizedMutatedStream) {
  std::mt19937_64 rng(0xD0A5);
  const auto all = every_message();
  Bytes stream;
  std::vector<duav_message_t> expected_intact;
  int mutated = 0;
  for (int i = 0; i < 30000; ++i) {
    duav_message_t m = all[rng() % all.size()];
    m.seq = static_cast<std::uint16_t>(i);
    Bytes f = frame_of(m);
    if (rng() % 10 < 3) {
      ++mutated;
      Bytes inner(f.begin() + 1, f.end() - 1);
      switch (rng() % 4) {
        case 0:
          inner[rng() % inner.size()] ^= static_cast<std::uint8_t>(1u << (rng() % 8));
          break;
        case 1:
          inner.insert(inner.begin() + static_cast<long>(rng() % inner.size()),
                       static_cast<std::uint8_t>(rng()));
          break;
        case 2:
          inner.erase(inner.begin() + static_cast<long>(rng() % inner.size()));
          break;
        default:
          inner.resize(rng() % inner.size());
          break;
      }
      f = Bytes{0};
      f.insert(f.end(), inner.begin(), inner.end());
      f.push_back(0);
    } else {
      expected_intact.push_back(m);
    }
    stream.insert(stream.end(), f.begin(), f.end());
  }
  const Fed fed = feed(&decoder_, stream);
  // Every intact frame comes out, in order, unchanged.
  std::size_t next = 0;
  int unexpected = 0;
  for (const auto& got : fed.messages) {
    if (next < expected_intact.size() && got.seq == expected_intact[next].seq &&
        got.type == expected_intact[next].type) {
      expect_same(got, expected_intact[next]);
      ++next;
    } else {
      ++unexpected;
    }
  }
  EXPECT_EQ(next, expected_intact.size());
  // ~9000 mutated frames x 2^-16 = 0.14 expected collisions.
  EXPECT_LE(unexpected, 2);
  EXPECT_GE(static_cast<int>(fed.errors.size()), mutated * 9 / 10);
  EXPECT_EQ(decoder_.stats.frames_ok, fed.messages.size());
}

TEST_F(Decoder, PureNoiseNeverOverrunsAndCountsEveryByte) {
  std::mt19937 rng(99);
  Bytes noise(200000);
  for (auto& b : noise) b = static_cast<std::uint8_t>(rng());
  const Fed fed = feed(&decoder_, noise);
  const duav_decoder_stats_t& s = decoder_.stats;
  // Every non-delimiter byte is either pending, discarded, or part of a (colliding) good frame.
  const auto zeros = static_cast<std::uint64_t>(std::count(noise.begin(), noise.end(), 0));
  EXPECT_LE(s.bytes_discarded + decoder_.length, noise.size() - zeros);
  EXPECT_LE(fed.messages.size(), 2u);
  EXPECT_EQ(s.cobs_errors + s.short_errors + s.crc_errors + s.version_errors + s.type_errors +
                s.length_errors + s.overflow_errors,
            fed.errors.size());
}

// --------------------------------------------------------------------------------------------
// Device state machine

class Device : public ::testing::Test {
 protected:
  void SetUp() override {
    const duav_device_config_t config{1, 0, 10, 5000, 1000};
    duav_device_init(&dev_, &config, t_us_);
  }
  duav_message_t handle(duav_message_t msg) {
    msg.seq = host_seq_++;
    duav_message_t reply{};
    EXPECT_EQ(duav_device_handle(&dev_, &msg, t_us_, &sample_, &reply), 1);
    return reply;
  }
  duav_message_t arm(std::uint16_t watchdog_ms, std::uint16_t arming_ms, std::uint16_t lo = 1000,
                     std::uint16_t hi = 2000) {
    duav_message_t m{};
    m.type = DUAV_MSG_ARM;
    m.body.arm = {watchdog_ms, arming_ms, lo, hi};
    return handle(m);
  }
  duav_message_t set_pwm(std::uint16_t pwm_us) {
    duav_message_t m{};
    m.type = DUAV_MSG_SET_PWM;
    m.body.set_pwm.pwm_us = pwm_us;
    return handle(m);
  }
  duav_message_t heartbeat() {
    duav_message_t m{};
    m.type = DUAV_MSG_HEARTBEAT;
    return handle(m);
  }
  void advance_ms(std::uint32_t ms) {
    t_us_ += ms * 1000u;
    duav_message_t ignored{};
    duav_device_poll(&dev_, t_us_, &sample_, &ignored);
  }
  duav_device_t dev_;
  std::uint32_t t_us_ = 5000;
  std::uint16_t host_seq_ = 100;
  duav_sample_t sample_{4000, 321, 123};
};

TEST_F(Device, HelloEchoesNonceAndReportsLimits) {
  duav_message_t m{};
  m.type = DUAV_MSG_HELLO;
  m.body.hello.nonce = 0xCAFEF00Du;
  const duav_message_t r = handle(m);
  ASSERT_EQ(r.type, DUAV_MSG_DEVICE_INFO);
  EXPECT_EQ(r.body.device_info.nonce, 0xCAFEF00Du);
  EXPECT_EQ(r.body.device_info.adc_bits, 10);
  EXPECT_EQ(r.body.device_info.pwm_hard_min_us, 1000);
  EXPECT_EQ(r.body.device_info.pwm_hard_max_us, 2000);
}

TEST_F(Device, DisarmedIgnoresSetPwm) {
  const duav_message_t r = set_pwm(1700);
  ASSERT_EQ(r.type, DUAV_MSG_TELEMETRY);
  EXPECT_EQ(r.body.telemetry.pwm_us, 1000);
  EXPECT_EQ(r.body.telemetry.flags & (DUAV_FLAG_ARMED | DUAV_FLAG_ARMING), 0);
  EXPECT_EQ(r.body.telemetry.ack_seq, host_seq_ - 1);
  EXPECT_EQ(r.body.telemetry.laser_adc, 321);
  EXPECT_EQ(r.body.telemetry.device_time_us, 4000u);
}

TEST_F(Device, ArmingHoldsMinimumForArmingTime) {
  const duav_message_t r = arm(200, 1500, 1100, 1900);
  ASSERT_EQ(r.type, DUAV_MSG_TELEMETRY);
  EXPECT_TRUE(r.body.telemetry.flags & DUAV_FLAG_ARMING);
  EXPECT_EQ(r.body.telemetry.pwm_us, 1100);
  for (int i = 0; i < 14; ++i) {  // 1400 ms of 100 ms heartbeats: still arming
    advance_ms(100);
    const duav_message_t t = set_pwm(1600);
    EXPECT_TRUE(t.body.telemetry.flags & DUAV_FLAG_ARMING) << i;
    EXPECT_EQ(t.body.telemetry.pwm_us, 1100);
  }
  advance_ms(100);  // 1500 ms
  const duav_message_t t = set_pwm(1600);
  EXPECT_TRUE(t.body.telemetry.flags & DUAV_FLAG_ARMED);
  EXPECT_FALSE(t.body.telemetry.flags & DUAV_FLAG_ARMING);
  EXPECT_EQ(t.body.telemetry.pwm_us, 1600);
  EXPECT_EQ(duav_device_pwm_us(&dev_), 1600);
}

TEST_F(Device, ClampsToArmedRangeAndFlagsIt) {
  arm(200, 0, 1100, 1900);
  duav_message_t t = set_pwm(2000);
  EXPECT_EQ(t.body.telemetry.pwm_us, 1900);
  EXPECT_TRUE(t.body.telemetry.flags & DUAV_FLAG_PWM_CLAMPED);
  t = set_pwm(900);
  EXPECT_EQ(t.body.telemetry.pwm_us, 1100);
  EXPECT_TRUE(t.body.telemetry.flags & DUAV_FLAG_PWM_CLAMPED);
  t = set_pwm(1500);
  EXPECT_EQ(t.body.telemetry.pwm_us, 1500);
  EXPECT_FALSE(t.body.telemetry.flags & DUAV_FLAG_PWM_CLAMPED);
}

TEST_F(Device, WatchdogTripsAfterConfiguredTimeNotBefore) {
  arm(250, 0);
  set_pwm(1650);
  advance_ms(250);  // exactly the timeout: not yet ("more than watchdog_ms")
  EXPECT_EQ(dev_.state, DUAV_DEVICE_ARMED);
  EXPECT_EQ(duav_device_pwm_us(&dev_), 1650);
  advance_ms(1);
  EXPECT_EQ(dev_.state, DUAV_DEVICE_FAILSAFE);
  EXPECT_EQ(duav_device_pwm_us(&dev_), 1000);
  // Latched: commands do not move the ESC, telemetry says failsafe + watchdog.
  const duav_message_t t = set_pwm(1700);
  EXPECT_EQ(t.body.telemetry.pwm_us, 1000);
  EXPECT_EQ(t.body.telemetry.flags & (DUAV_FLAG_FAILSAFE | DUAV_FLAG_WATCHDOG),
            DUAV_FLAG_FAILSAFE | DUAV_FLAG_WATCHDOG);
  EXPECT_FALSE(t.body.telemetry.flags & DUAV_FLAG_ARMED);
  EXPECT_EQ(dev_.watchdog_trips, 1u);
  // Re-arming clears the latch.
  const duav_message_t r = arm(250, 0);
  EXPECT_EQ(r.body.telemetry.flags & DUAV_FLAG_FAILSAFE, 0);
  EXPECT_EQ(set_pwm(1620).body.telemetry.pwm_us, 1620);
}

TEST_F(Device, LateFrameDoesNotRescueTrippedWatchdog) {
  // No poll in between: the frame that arrives after the timeout is judged by the gap before it.
  arm(100, 0);
  set_pwm(1650);
  t_us_ += 150000;
  const duav_message_t t = set_pwm(1650);
  EXPECT_TRUE(t.body.telemetry.flags & DUAV_FLAG_FAILSAFE);
  EXPECT_EQ(t.body.telemetry.pwm_us, 1000);
}

TEST_F(Device, WatchdogRunsDuringArming) {
  arm(100, 2000);
  advance_ms(101);
  EXPECT_EQ(dev_.state, DUAV_DEVICE_FAILSAFE);
}

TEST_F(Device, HeartbeatsKeepItArmedAcrossClockWrap) {
  t_us_ = 0xFFFFFFFFu - 30000u;  // 30 ms before the 32-bit microsecond clock wraps
  arm(50, 0);
  set_pwm(1600);
  for (int i = 0; i < 10; ++i) {
    advance_ms(20);
    heartbeat();
  }
  EXPECT_EQ(dev_.state, DUAV_DEVICE_ARMED);
  EXPECT_EQ(duav_device_pwm_us(&dev_), 1600);
}

TEST_F(Device, RejectsArmOutsideLimitsAndWhileArmed) {
  duav_message_t r = arm(5, 0);  // watchdog below 10 ms
  ASSERT_EQ(r.type, DUAV_MSG_ERROR);
  EXPECT_EQ(r.body.error.code, DUAV_ERR_CODE_BAD_ARGUMENT);
  r = arm(100, 0, 900, 2000);
  EXPECT_EQ(r.body.error.code, DUAV_ERR_CODE_BAD_ARGUMENT);
  r = arm(100, 0, 1500, 1500);
  EXPECT_EQ(r.body.error.code, DUAV_ERR_CODE_BAD_ARGUMENT);
  r = arm(100, 0, 1000, 2100);
  EXPECT_EQ(r.body.error.code, DUAV_ERR_CODE_BAD_ARGUMENT);
  EXPECT_EQ(dev_.state, DUAV_DEVICE_DISARMED);
  r = arm(100, 0);
  ASSERT_EQ(r.type, DUAV_MSG_TELEMETRY);
  set_pwm(1700);
  r = arm(100, 0);
  ASSERT_EQ(r.type, DUAV_MSG_ERROR);
  EXPECT_EQ(r.body.error.code, DUAV_ERR_CODE_BAD_STATE);
  EXPECT_EQ(r.body.error.ref_seq, host_seq_ - 1);
  EXPECT_EQ(duav_device_pwm_us(&dev_), 1700);  // the refused ARM did not drop the ESC
}

TEST_F(Device, RefusesHelloOfASecondSessionWhileArmed) {
  // One pilot per device (docs/protocol.md): a HELLO while arming or armed is a second session.
  duav_message_t hello{};
  hello.type = DUAV_MSG_HELLO;
  hello.body.hello.nonce = 7;
  arm(100, 50);  // arming
  duav_message_t r = handle(hello);
  ASSERT_EQ(r.type, DUAV_MSG_ERROR);
  EXPECT_EQ(r.body.error.code, DUAV_ERR_CODE_BAD_STATE);
  EXPECT_EQ(r.body.error.detail, DUAV_DEVICE_ARMING);
  advance_ms(50);
  set_pwm(1700);
  const std::uint16_t flying_ack = host_seq_ - 1;
  r = handle(hello);
  ASSERT_EQ(r.type, DUAV_MSG_ERROR);
  EXPECT_EQ(r.body.error.code, DUAV_ERR_CODE_BAD_STATE);
  EXPECT_EQ(r.body.error.detail, DUAV_DEVICE_ARMED);
  EXPECT_EQ(r.body.error.ref_seq, host_seq_ - 1);
  EXPECT_EQ(dev_.state, DUAV_DEVICE_ARMED);
  EXPECT_EQ(duav_device_pwm_us(&dev_), 1700);
  EXPECT_EQ(dev_.ack_seq, flying_ack);  // the flying pilot's acks are not disturbed
  // A refused HELLO does not feed the watchdog: HELLOs alone cannot keep a dead pilot's vehicle
  // armed. The last SET_PWM came at t; HELLOs at t + 60 and t + 90 ms; trip after t + 100 ms.
  advance_ms(60);
  handle(hello);
  advance_ms(30);
  handle(hello);
  EXPECT_EQ(dev_.state, DUAV_DEVICE_ARMED);
  advance_ms(11);
  EXPECT_EQ(dev_.state, DUAV_DEVICE_FAILSAFE);
  // In failsafe (or disarmed) a new session is welcome again.
  r = handle(hello);
  ASSERT_EQ(r.type, DUAV_MSG_DEVICE_INFO);
  EXPECT_EQ(r.body.device_info.nonce, 7u);
}

TEST_F(Device, DisarmDropsToMinimum) {
  arm(100, 0, 1050, 2000);
  set_pwm(1700);
  duav_message_t m{};
  m.type = DUAV_MSG_DISARM;
  const duav_message_t t = handle(m);
  EXPECT_EQ(t.body.telemetry.pwm_us, 1050);
  EXPECT_EQ(t.body.telemetry.flags & (DUAV_FLAG_ARMED | DUAV_FLAG_ARMING), 0);
  advance_ms(500);  // no watchdog while disarmed
  EXPECT_EQ(dev_.state, DUAV_DEVICE_DISARMED);
}

TEST_F(Device, IdleTelemetryEveryHundredMilliseconds) {
  duav_message_t reply{};
  t_us_ += 99000;
  EXPECT_EQ(duav_device_poll(&dev_, t_us_, &sample_, &reply), 0);
  t_us_ += 1000;
  ASSERT_EQ(duav_device_poll(&dev_, t_us_, &sample_, &reply), 1);
  EXPECT_EQ(reply.type, DUAV_MSG_TELEMETRY);
  EXPECT_EQ(duav_device_poll(&dev_, t_us_ + 1000, &sample_, &reply), 0);
}

TEST_F(Device, RxErrorsAnswerIntactFramesOnlyAndFlagOnce) {
  duav_message_t reply{};
  duav_message_t seen{};
  seen.version = 7;
  seen.seq = 42;
  EXPECT_EQ(duav_device_rx_error(&dev_, DUAV_ERR_CRC, &seen, &reply), 0);
  ASSERT_EQ(duav_device_rx_error(&dev_, DUAV_ERR_VERSION, &seen, &reply), 1);
  EXPECT_EQ(reply.type, DUAV_MSG_ERROR);
  EXPECT_EQ(reply.body.error.code, DUAV_ERR_CODE_BAD_VERSION);
  EXPECT_EQ(reply.body.error.detail, 7);
  EXPECT_EQ(reply.body.error.ref_seq, 42);
  EXPECT_TRUE(heartbeat().body.telemetry.flags & DUAV_FLAG_RX_ERROR);
  EXPECT_FALSE(heartbeat().body.telemetry.flags & DUAV_FLAG_RX_ERROR);
}

TEST_F(Device, IgnoresDeviceToHostTypes) {
  duav_message_t m{};
  m.type = DUAV_MSG_TELEMETRY;
  duav_message_t reply{};
  EXPECT_EQ(duav_device_handle(&dev_, &m, t_us_, &sample_, &reply), 0);
}

}  // namespace
