/* libFuzzer target for the protocol's receive path: the streaming decoder, the COBS decoder and
 * the device state machine, i.e. everything a byte from the serial line can reach on the host and
 * on the firmware. Built by fuzz/CMakeLists.txt (clang, -fsanitize=fuzzer,address,undefined) and
 * run by fuzz/run.sh decoder.
 *
 * Besides memory and UB errors (the sanitizers), it checks the properties a crash-free decoder
 * could still violate:
 *   - every accepted message re-encodes to a frame that decodes to the same message;
 *   - COBS decode -> encode -> decode is the identity on what decoded;
 *   - the device never reports a PWM outside the hard limits, and never leaves the minimum while
 *     not armed. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "duav/protocol.h"

static void check(int condition) {
  if (!condition) abort();
}

static int same_message(const duav_message_t* a, const duav_message_t* b) {
  duav_message_t ca, cb;
  uint8_t pa[DUAV_MAX_PAYLOAD_SIZE], pb[DUAV_MAX_PAYLOAD_SIZE];
  uint8_t la = 0, lb = 0;
  ca = *a;
  cb = *b;
  if (duav_encode_payload(&ca, pa, sizeof pa, &la) != DUAV_OK) return 0;
  if (duav_encode_payload(&cb, pb, sizeof pb, &lb) != DUAV_OK) return 0;
  return la == lb && memcmp(pa, pb, la) == 0;
}

static void check_round_trip(const duav_message_t* msg) {
  uint8_t frame[DUAV_MAX_FRAME_SIZE];
  duav_decoder_t decoder;
  duav_message_t again;
  uint8_t n, i;
  int decoded = 0;
  check(msg->version == DUAV_PROTOCOL_VERSION);
  n = duav_encode_frame(msg, frame, sizeof frame);
  check(n > 2);
  duav_decoder_init(&decoder);
  for (i = 0; i < n; ++i) {
    const duav_status_t s = duav_decoder_push(&decoder, frame[i], &again);
    check(s == DUAV_OK || s == DUAV_NEED_MORE);
    if (s == DUAV_OK) {
      check(same_message(msg, &again));
      ++decoded;
    }
  }
  check(decoded == 1);
}

static void check_cobs(const uint8_t* data, size_t size) {
  uint8_t raw[256], encoded[256], again[256];
  int n, m, k;
  if (size > 255) size = 255;
  n = duav_cobs_decode(data, (uint8_t)size, raw, 255);
  if (n < 0 || n > 253) return;
  m = duav_cobs_encode(raw, (uint8_t)n, encoded, 255);
  check(m >= 0);
  for (k = 0; k < m; ++k) check(encoded[k] != 0);
  check(duav_cobs_decode(encoded, (uint8_t)m, again, 255) == n);
  check(memcmp(raw, again, (size_t)n) == 0);
}

static void check_device(const duav_device_t* dev) {
  const uint16_t pwm = duav_device_pwm_us(dev);
  check(pwm >= DUAV_PWM_HARD_MIN_US && pwm <= DUAV_PWM_HARD_MAX_US);
  if (dev->state != DUAV_DEVICE_ARMED) check(pwm == dev->armed.pwm_min_us);
}

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const duav_device_config_t config = {1, 0, 10, 5000, 1000};
  duav_decoder_t decoder;
  duav_device_t device;
  duav_sample_t sample = {0, 512, 100};
  uint32_t now_us = 0;
  size_t i;

  check_cobs(data, size);

  duav_decoder_init(&decoder);
  duav_device_init(&device, &config, now_us);
  for (i = 0; i < size; ++i) {
    duav_message_t msg, reply;
    const duav_status_t status = duav_decoder_push(&decoder, data[i], &msg);
    /* Each byte also advances the device clock by a data-dependent step (0-127 ms in 1 ms
     * units for bytes with the top bit clear, else 0), so the watchdog and arming timers fire. */
    now_us += (data[i] & 0x80u) ? 0u : (uint32_t)(data[i] & 0x7Fu) * 1000u;
    sample.time_us = now_us;
    sample.laser_adc = (uint16_t)(data[i] * 4u);
    if (status == DUAV_OK) {
      check_round_trip(&msg);
      if (duav_device_handle(&device, &msg, now_us, &sample, &reply)) {
        check(reply.type >= 0x80);
        if (reply.type == DUAV_MSG_TELEMETRY) {
          check(reply.body.telemetry.pwm_us == duav_device_pwm_us(&device));
        }
      }
    } else if (status != DUAV_NEED_MORE) {
      check(status < 0);
      duav_device_rx_error(&device, status, &msg, &reply);
    }
    duav_device_poll(&device, now_us, &sample, &reply);
    check_device(&device);
  }
  return 0;
}
