/* Framing, CRC and message coding of the duav serial protocol (docs/protocol.md). */
#include "duav/protocol.h"

#if defined(__AVR__) && !defined(DUAV_CRC16_PORTABLE)
#include <util/crc16.h>
#endif

const char* duav_status_name(duav_status_t status) {
  switch (status) {
    case DUAV_OK:
      return "ok";
    case DUAV_NEED_MORE:
      return "need_more";
    case DUAV_ERR_COBS:
      return "cobs";
    case DUAV_ERR_TOO_SHORT:
      return "too_short";
    case DUAV_ERR_CRC:
      return "crc";
    case DUAV_ERR_VERSION:
      return "version";
    case DUAV_ERR_UNKNOWN_TYPE:
      return "unknown_type";
    case DUAV_ERR_LENGTH:
      return "length";
    case DUAV_ERR_OVERFLOW:
      return "overflow";
    case DUAV_ERR_BUFFER:
      return "buffer";
    case DUAV_ERR_ARGUMENT:
      return "argument";
  }
  return "invalid_status";
}

const char* duav_msg_type_name(uint8_t type) {
  switch (type) {
    case DUAV_MSG_HELLO:
      return "hello";
    case DUAV_MSG_ARM:
      return "arm";
    case DUAV_MSG_DISARM:
      return "disarm";
    case DUAV_MSG_SET_PWM:
      return "set_pwm";
    case DUAV_MSG_HEARTBEAT:
      return "heartbeat";
    case DUAV_MSG_DEVICE_INFO:
      return "device_info";
    case DUAV_MSG_TELEMETRY:
      return "telemetry";
    case DUAV_MSG_ERROR:
      return "error";
    default:
      return "unknown";
  }
}

/* ------------------------------------------------------------------------------------------- */

/* CRC-16/CCITT-FALSE, one byte at a time (docs/protocol.md, "Frames").
 *
 * On the AVR: avr-libc's _crc_xmodem_update (<util/crc16.h>), the byte step of this CRC in
 * hand-scheduled assembly (polynomial 0x1021, MSB first, not reflected; started at 0xFFFF it is
 * CRC-16/CCITT-FALSE, at 0 XMODEM). The portable step below costs the AVR 2.2 times the cycles: it
 * has no barrel shifter, so avr-gcc turns the 4- and 5-bit shifts into loops (docs/firmware.md
 * has both measured on the chip). DUAV_CRC16_PORTABLE selects the portable step on the AVR too,
 * for that comparison.
 *
 * Elsewhere: the byte step without a table (512 bytes of table would cost a quarter of what the
 * firmware may spend on RAM); the shifts fold the eight polynomial divisions of one byte into
 * closed form, x^16 + x^12 + x^5 + 1 giving the 4-, 12- and 5-bit terms. */
#if defined(__AVR__) && !defined(DUAV_CRC16_PORTABLE)
#define DUAV_CRC16_STEP(crc, byte) _crc_xmodem_update((crc), (byte))
#else
static uint16_t crc16_step(uint16_t crc, uint8_t byte) {
  crc = (uint16_t)((crc >> 8) | (crc << 8));
  crc ^= byte;
  crc ^= (uint16_t)((crc & 0xFFu) >> 4);
  crc ^= (uint16_t)(crc << 12);
  crc ^= (uint16_t)((crc & 0xFFu) << 5);
  return crc;
}
#define DUAV_CRC16_STEP(crc, byte) crc16_step((crc), (byte))
#endif

/* The one place that steps the CRC: avr-gcc -Os inlines _crc_xmodem_update into a single
 * caller only, and the frame loop is where it matters. */
static uint16_t crc16_run(uint16_t crc, const uint8_t* data, uint8_t length) {
  uint8_t i;
  for (i = 0; i < length; ++i) crc = DUAV_CRC16_STEP(crc, data[i]);
  return crc;
}

uint16_t duav_crc16_update(uint16_t crc, uint8_t byte) {
  return crc16_run(crc, &byte, 1);
}

uint16_t duav_crc16(const uint8_t* data, uint8_t length) {
  return crc16_run(DUAV_CRC16_INIT, data, length);
}

/* ------------------------------------------------------------------------------------------- */

int duav_cobs_encode(const uint8_t* input, uint8_t length, uint8_t* output, uint8_t capacity) {
  uint8_t code_index = 0; /* where the code byte of the current block goes */
  uint8_t code = 1;       /* 1 + number of data bytes in the current block */
  uint8_t out = 1;
  uint8_t i;
  if ((input == NULL && length > 0) || output == NULL || length > 253 || capacity < 1) return -1;
  for (i = 0; i < length; ++i) {
    if (input[i] == 0) {
      output[code_index] = code;
      if (out >= capacity) return -1;
      code_index = out++;
      code = 1;
    } else {
      if (out >= capacity) return -1;
      output[out++] = input[i];
      ++code;
      if (code == 0xFF) { /* a full block of 254 data bytes carries no implied zero */
        output[code_index] = code;
        if (out >= capacity) return -1;
        code_index = out++;
        code = 1;
      }
    }
  }
  output[code_index] = code;
  return out;
}

int duav_cobs_decode(const uint8_t* input, uint8_t length, uint8_t* output, uint8_t capacity) {
  uint8_t in = 0;
  uint8_t out = 0;
  if ((input == NULL && length > 0) || output == NULL) return -1;
  while (in < length) {
    const uint8_t code = input[in++];
    uint8_t k;
    if (code == 0) return -1;
    if ((unsigned)in + code - 1u > length) return -1;
    for (k = 1; k < code; ++k) {
      const uint8_t b = input[in++];
      if (b == 0 || out >= capacity) return -1;
      output[out++] = b;
    }
    if (code != 0xFF && in < length) {
      if (out >= capacity) return -1;
      output[out++] = 0;
    }
  }
  return out;
}

/* ------------------------------------------------------------------------------------------- */

int duav_body_size(uint8_t type) {
  switch (type) {
    case DUAV_MSG_HELLO:
      return 4;
    case DUAV_MSG_ARM:
      return 8;
    case DUAV_MSG_DISARM:
    case DUAV_MSG_HEARTBEAT:
      return 0;
    case DUAV_MSG_SET_PWM:
      return 2;
    case DUAV_MSG_DEVICE_INFO:
      return 15;
    case DUAV_MSG_TELEMETRY:
      return 13;
    case DUAV_MSG_ERROR:
      return 4;
    default:
      return -1;
  }
}

static uint8_t* put_u8(uint8_t* p, uint8_t v) {
  *p = v;
  return p + 1;
}
static uint8_t* put_u16(uint8_t* p, uint16_t v) {
  p[0] = (uint8_t)(v & 0xFFu);
  p[1] = (uint8_t)(v >> 8);
  return p + 2;
}
static uint8_t* put_u32(uint8_t* p, uint32_t v) {
  p[0] = (uint8_t)(v & 0xFFu);
  p[1] = (uint8_t)((v >> 8) & 0xFFu);
  p[2] = (uint8_t)((v >> 16) & 0xFFu);
  p[3] = (uint8_t)(v >> 24);
  return p + 4;
}
static uint16_t get_u16(const uint8_t* p) {
  return (uint16_t)(p[0] | ((uint16_t)p[1] << 8));
}
static uint32_t get_u32(const uint8_t* p) {
  return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

duav_status_t duav_encode_payload(const duav_message_t* msg, uint8_t* out, uint8_t capacity,
                                  uint8_t* length) {
  int body;
  uint8_t size;
  uint8_t* p;
  uint16_t crc;
  if (msg == NULL || out == NULL || length == NULL) return DUAV_ERR_ARGUMENT;
  body = duav_body_size(msg->type);
  if (body < 0) return DUAV_ERR_ARGUMENT;
  size = (uint8_t)(DUAV_HEADER_SIZE + (uint8_t)body + DUAV_CRC_SIZE);
  if (capacity < size) return DUAV_ERR_BUFFER;
  p = out;
  p = put_u8(p, DUAV_PROTOCOL_VERSION);
  p = put_u8(p, msg->type);
  p = put_u16(p, msg->seq);
  switch (msg->type) {
    case DUAV_MSG_HELLO:
      p = put_u32(p, msg->body.hello.nonce);
      break;
    case DUAV_MSG_ARM:
      p = put_u16(p, msg->body.arm.watchdog_ms);
      p = put_u16(p, msg->body.arm.arming_ms);
      p = put_u16(p, msg->body.arm.pwm_min_us);
      p = put_u16(p, msg->body.arm.pwm_max_us);
      break;
    case DUAV_MSG_SET_PWM:
      p = put_u16(p, msg->body.set_pwm.pwm_us);
      break;
    case DUAV_MSG_DEVICE_INFO:
      p = put_u32(p, msg->body.device_info.nonce);
      p = put_u8(p, msg->body.device_info.firmware_major);
      p = put_u8(p, msg->body.device_info.firmware_minor);
      p = put_u8(p, msg->body.device_info.adc_bits);
      p = put_u16(p, msg->body.device_info.adc_reference_mv);
      p = put_u16(p, msg->body.device_info.sample_period_us);
      p = put_u16(p, msg->body.device_info.pwm_hard_min_us);
      p = put_u16(p, msg->body.device_info.pwm_hard_max_us);
      break;
    case DUAV_MSG_TELEMETRY:
      p = put_u16(p, msg->body.telemetry.ack_seq);
      p = put_u32(p, msg->body.telemetry.device_time_us);
      p = put_u16(p, msg->body.telemetry.laser_adc);
      p = put_u16(p, msg->body.telemetry.load_adc);
      p = put_u16(p, msg->body.telemetry.pwm_us);
      p = put_u8(p, msg->body.telemetry.flags);
      break;
    case DUAV_MSG_ERROR:
      p = put_u8(p, msg->body.error.code);
      p = put_u8(p, msg->body.error.detail);
      p = put_u16(p, msg->body.error.ref_seq);
      break;
    default: /* DISARM, HEARTBEAT: no body */
      break;
  }
  crc = duav_crc16(out, (uint8_t)(p - out));
  put_u16(p, crc);
  *length = size;
  return DUAV_OK;
}

duav_status_t duav_decode_payload(const uint8_t* payload, uint8_t length, duav_message_t* msg) {
  const uint8_t* b;
  int body;
  if (payload == NULL || msg == NULL) return DUAV_ERR_ARGUMENT;
  if (length < DUAV_HEADER_SIZE + DUAV_CRC_SIZE) return DUAV_ERR_TOO_SHORT;
  if (duav_crc16(payload, (uint8_t)(length - DUAV_CRC_SIZE)) !=
      get_u16(payload + length - DUAV_CRC_SIZE)) {
    return DUAV_ERR_CRC;
  }
  msg->version = payload[0];
  msg->type = payload[1];
  msg->seq = get_u16(payload + 2);
  if (msg->version != DUAV_PROTOCOL_VERSION) return DUAV_ERR_VERSION;
  body = duav_body_size(msg->type);
  if (body < 0) return DUAV_ERR_UNKNOWN_TYPE;
  if (length != DUAV_HEADER_SIZE + (uint8_t)body + DUAV_CRC_SIZE) return DUAV_ERR_LENGTH;
  b = payload + DUAV_HEADER_SIZE;
  switch (msg->type) {
    case DUAV_MSG_HELLO:
      msg->body.hello.nonce = get_u32(b);
      break;
    case DUAV_MSG_ARM:
      msg->body.arm.watchdog_ms = get_u16(b);
      msg->body.arm.arming_ms = get_u16(b + 2);
      msg->body.arm.pwm_min_us = get_u16(b + 4);
      msg->body.arm.pwm_max_us = get_u16(b + 6);
      break;
    case DUAV_MSG_SET_PWM:
      msg->body.set_pwm.pwm_us = get_u16(b);
      break;
    case DUAV_MSG_DEVICE_INFO:
      msg->body.device_info.nonce = get_u32(b);
      msg->body.device_info.firmware_major = b[4];
      msg->body.device_info.firmware_minor = b[5];
      msg->body.device_info.adc_bits = b[6];
      msg->body.device_info.adc_reference_mv = get_u16(b + 7);
      msg->body.device_info.sample_period_us = get_u16(b + 9);
      msg->body.device_info.pwm_hard_min_us = get_u16(b + 11);
      msg->body.device_info.pwm_hard_max_us = get_u16(b + 13);
      break;
    case DUAV_MSG_TELEMETRY:
      msg->body.telemetry.ack_seq = get_u16(b);
      msg->body.telemetry.device_time_us = get_u32(b + 2);
      msg->body.telemetry.laser_adc = get_u16(b + 6);
      msg->body.telemetry.load_adc = get_u16(b + 8);
      msg->body.telemetry.pwm_us = get_u16(b + 10);
      msg->body.telemetry.flags = b[12];
      break;
    case DUAV_MSG_ERROR:
      msg->body.error.code = b[0];
      msg->body.error.detail = b[1];
      msg->body.error.ref_seq = get_u16(b + 2);
      break;
    default:
      break;
  }
  return DUAV_OK;
}

uint8_t duav_encode_frame(const duav_message_t* msg, uint8_t* out, uint8_t capacity) {
  uint8_t payload[DUAV_MAX_PAYLOAD_SIZE];
  uint8_t length = 0;
  int encoded;
  if (out == NULL || capacity < 3) return 0;
  if (duav_encode_payload(msg, payload, sizeof payload, &length) != DUAV_OK) return 0;
  out[0] = 0;
  encoded = duav_cobs_encode(payload, length, out + 1, (uint8_t)(capacity - 2));
  if (encoded < 0) return 0;
  out[1 + encoded] = 0;
  return (uint8_t)(encoded + 2);
}

/* ------------------------------------------------------------------------------------------- */

void duav_decoder_init(duav_decoder_t* decoder) {
  uint8_t* p = (uint8_t*)decoder;
  size_t i;
  for (i = 0; i < sizeof *decoder; ++i) p[i] = 0;
}

duav_status_t duav_decoder_push(duav_decoder_t* decoder, uint8_t byte, duav_message_t* msg) {
  uint8_t payload[DUAV_MAX_PAYLOAD_SIZE];
  uint8_t length;
  int decoded;
  duav_status_t status;
  if (byte != 0) {
    if (decoder->overflowed) {
      ++decoder->stats.bytes_discarded;
      return DUAV_NEED_MORE;
    }
    if (decoder->length >= sizeof decoder->buffer) {
      /* Longer than any valid frame: drop it now rather than wait for a CRC to fail. */
      decoder->stats.bytes_discarded += (uint32_t)decoder->length + 1u;
      decoder->length = 0;
      decoder->overflowed = 1;
      ++decoder->stats.overflow_errors;
      return DUAV_ERR_OVERFLOW;
    }
    decoder->buffer[decoder->length++] = byte;
    return DUAV_NEED_MORE;
  }

  /* A delimiter: whatever was collected is one frame. */
  length = decoder->length;
  decoder->length = 0;
  if (decoder->overflowed) {
    decoder->overflowed = 0;
    return DUAV_NEED_MORE;
  }
  if (length == 0) return DUAV_NEED_MORE; /* the leading delimiter of the next frame */

  decoded = duav_cobs_decode(decoder->buffer, length, payload, sizeof payload);
  if (decoded < 0) {
    status = DUAV_ERR_COBS;
  } else {
    status = duav_decode_payload(payload, (uint8_t)decoded, msg);
  }
  switch (status) {
    case DUAV_OK:
      ++decoder->stats.frames_ok;
      return DUAV_OK;
    case DUAV_ERR_COBS:
      ++decoder->stats.cobs_errors;
      break;
    case DUAV_ERR_TOO_SHORT:
      ++decoder->stats.short_errors;
      break;
    case DUAV_ERR_CRC:
      ++decoder->stats.crc_errors;
      break;
    case DUAV_ERR_VERSION:
      ++decoder->stats.version_errors;
      break;
    case DUAV_ERR_UNKNOWN_TYPE:
      ++decoder->stats.type_errors;
      break;
    default:
      ++decoder->stats.length_errors;
      break;
  }
  decoder->stats.bytes_discarded += length;
  return status;
}
