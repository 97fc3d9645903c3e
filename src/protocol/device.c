/* The device side of the protocol: arming, command watchdog, failsafe and PWM clamping
 * (docs/protocol.md, "Device"). Hardware-free, so that the firmware, the emulator and the host's
 * unit tests run the same state machine. Times are uint32 microseconds that wrap; every
 * comparison is a difference, which stays correct across the wrap. */
#include "duav/protocol.h"

static uint32_t elapsed_us(uint32_t now_us, uint32_t then_us) {
  return now_us - then_us;
}

void duav_device_init(duav_device_t* device, const duav_device_config_t* config, uint32_t now_us) {
  uint8_t* p = (uint8_t*)device;
  size_t i;
  for (i = 0; i < sizeof *device; ++i) p[i] = 0;
  device->config = *config;
  device->state = DUAV_DEVICE_DISARMED;
  device->pwm_us = DUAV_PWM_HARD_MIN_US;
  device->armed.pwm_min_us = DUAV_PWM_HARD_MIN_US;
  device->armed.pwm_max_us = DUAV_PWM_HARD_MIN_US;
  device->last_valid_us = now_us;
  device->last_tx_us = now_us;
}

static uint16_t next_seq(duav_device_t* device) {
  return device->tx_seq++;
}

/* The ESC minimum of the accepted ARM (the hard minimum before any ARM). */
static uint16_t minimum_us(const duav_device_t* device) {
  return device->armed.pwm_min_us;
}

static void run_timers(duav_device_t* device, uint32_t now_us) {
  if (device->state != DUAV_DEVICE_ARMING && device->state != DUAV_DEVICE_ARMED) return;
  if (elapsed_us(now_us, device->last_valid_us) > (uint32_t)device->armed.watchdog_ms * 1000u) {
    device->state = DUAV_DEVICE_FAILSAFE;
    device->latched_flags = DUAV_FLAG_FAILSAFE | DUAV_FLAG_WATCHDOG;
    device->pwm_us = minimum_us(device);
    ++device->watchdog_trips;
    return;
  }
  if (device->state == DUAV_DEVICE_ARMING &&
      elapsed_us(now_us, device->arming_start_us) >= (uint32_t)device->armed.arming_ms * 1000u) {
    device->state = DUAV_DEVICE_ARMED;
  }
}

uint8_t duav_device_flags(const duav_device_t* device) {
  uint8_t flags = device->latched_flags | device->event_flags;
  if (device->state == DUAV_DEVICE_ARMED) flags |= DUAV_FLAG_ARMED;
  if (device->state == DUAV_DEVICE_ARMING) flags |= DUAV_FLAG_ARMING;
  if (device->clamped_last) flags |= DUAV_FLAG_PWM_CLAMPED;
  return flags;
}

uint16_t duav_device_pwm_us(const duav_device_t* device) {
  return device->pwm_us;
}

static void make_telemetry(duav_device_t* device, uint32_t now_us, const duav_sample_t* latest,
                           duav_message_t* reply) {
  reply->version = DUAV_PROTOCOL_VERSION;
  reply->type = DUAV_MSG_TELEMETRY;
  reply->seq = next_seq(device);
  reply->body.telemetry.ack_seq = device->ack_seq;
  reply->body.telemetry.device_time_us = latest ? latest->time_us : now_us;
  reply->body.telemetry.laser_adc = latest ? latest->laser_adc : 0;
  reply->body.telemetry.load_adc = latest ? latest->load_adc : 0;
  reply->body.telemetry.pwm_us = device->pwm_us;
  reply->body.telemetry.flags = duav_device_flags(device);
  /* PWM_CLAMPED stays with the command it belongs to; RX_ERROR is reported once. */
  device->event_flags = 0;
  device->last_tx_us = now_us;
}

static void make_error(duav_device_t* device, uint8_t code, uint8_t detail, uint16_t ref_seq,
                       duav_message_t* reply) {
  reply->version = DUAV_PROTOCOL_VERSION;
  reply->type = DUAV_MSG_ERROR;
  reply->seq = next_seq(device);
  reply->body.error.code = code;
  reply->body.error.detail = detail;
  reply->body.error.ref_seq = ref_seq;
}

static int arm_is_valid(const duav_arm_t* arm) {
  return arm->pwm_min_us >= DUAV_PWM_HARD_MIN_US && arm->pwm_max_us <= DUAV_PWM_HARD_MAX_US &&
         arm->pwm_min_us < arm->pwm_max_us && arm->watchdog_ms >= DUAV_WATCHDOG_MIN_MS &&
         arm->watchdog_ms <= DUAV_WATCHDOG_MAX_MS && arm->arming_ms <= DUAV_ARMING_MAX_MS;
}

int duav_device_handle(duav_device_t* device, const duav_message_t* msg, uint32_t now_us,
                       const duav_sample_t* latest, duav_message_t* reply) {
  /* The watchdog judges the gap before this frame, so a late frame cannot rescue a tripped
   * device. */
  run_timers(device, now_us);
  if (msg->type >= 0x80) return 0;
  if (msg->type == DUAV_MSG_HELLO &&
      (device->state == DUAV_DEVICE_ARMING || device->state == DUAV_DEVICE_ARMED)) {
    /* A pilot sends HELLO only before its ARM, so a HELLO while armed comes from a second
     * session: refusing it keeps that session from ever reaching DISARM or ARM while the first
     * one flies (docs/protocol.md, "One pilot"). It neither feeds the watchdog nor moves
     * ack_seq, so a second session can neither keep the vehicle armed for a pilot that died nor
     * confuse the flying pilot's latency bookkeeping. */
    make_error(device, DUAV_ERR_CODE_BAD_STATE, device->state, msg->seq, reply);
    device->last_tx_us = now_us;
    return 1;
  }
  device->last_valid_us = now_us;
  device->ack_seq = msg->seq;

  switch (msg->type) {
    case DUAV_MSG_HELLO:
      reply->version = DUAV_PROTOCOL_VERSION;
      reply->type = DUAV_MSG_DEVICE_INFO;
      reply->seq = next_seq(device);
      reply->body.device_info.nonce = msg->body.hello.nonce;
      reply->body.device_info.firmware_major = device->config.firmware_major;
      reply->body.device_info.firmware_minor = device->config.firmware_minor;
      reply->body.device_info.adc_bits = device->config.adc_bits;
      reply->body.device_info.adc_reference_mv = device->config.adc_reference_mv;
      reply->body.device_info.sample_period_us = device->config.sample_period_us;
      reply->body.device_info.pwm_hard_min_us = DUAV_PWM_HARD_MIN_US;
      reply->body.device_info.pwm_hard_max_us = DUAV_PWM_HARD_MAX_US;
      device->last_tx_us = now_us;
      return 1;

    case DUAV_MSG_ARM:
      if (device->state == DUAV_DEVICE_ARMING || device->state == DUAV_DEVICE_ARMED) {
        /* Re-arming in flight would drop the ESC to minimum for the arming time. */
        make_error(device, DUAV_ERR_CODE_BAD_STATE, device->state, msg->seq, reply);
      } else if (!arm_is_valid(&msg->body.arm)) {
        make_error(device, DUAV_ERR_CODE_BAD_ARGUMENT, 0, msg->seq, reply);
      } else {
        device->armed = msg->body.arm;
        device->state = DUAV_DEVICE_ARMING;
        device->arming_start_us = now_us;
        device->latched_flags = 0;
        device->clamped_last = 0;
        device->pwm_us = device->armed.pwm_min_us;
        run_timers(device, now_us); /* arming_ms = 0 arms at once */
        make_telemetry(device, now_us, latest, reply);
      }
      device->last_tx_us = now_us;
      return 1;

    case DUAV_MSG_DISARM:
      device->state = DUAV_DEVICE_DISARMED;
      device->pwm_us = minimum_us(device);
      device->clamped_last = 0;
      make_telemetry(device, now_us, latest, reply);
      return 1;

    case DUAV_MSG_SET_PWM:
      if (device->state == DUAV_DEVICE_ARMED) {
        uint16_t pwm = msg->body.set_pwm.pwm_us;
        device->clamped_last = 0;
        if (pwm < device->armed.pwm_min_us) {
          pwm = device->armed.pwm_min_us;
          device->clamped_last = 1;
        } else if (pwm > device->armed.pwm_max_us) {
          pwm = device->armed.pwm_max_us;
          device->clamped_last = 1;
        }
        device->pwm_us = pwm;
      }
      /* Disarmed, arming or failsafe: the ESC stays at minimum; the flags say why. */
      make_telemetry(device, now_us, latest, reply);
      return 1;

    case DUAV_MSG_HEARTBEAT:
      make_telemetry(device, now_us, latest, reply);
      return 1;

    default: /* duav_decode_payload accepts no other host type */
      make_error(device, DUAV_ERR_CODE_UNKNOWN_TYPE, msg->type, msg->seq, reply);
      device->last_tx_us = now_us;
      return 1;
  }
}

int duav_device_rx_error(duav_device_t* device, duav_status_t status, const duav_message_t* seen,
                         duav_message_t* reply) {
  device->event_flags |= DUAV_FLAG_RX_ERROR;
  switch (status) {
    case DUAV_ERR_VERSION:
      make_error(device, DUAV_ERR_CODE_BAD_VERSION, seen->version, seen->seq, reply);
      return 1;
    case DUAV_ERR_UNKNOWN_TYPE:
      make_error(device, DUAV_ERR_CODE_UNKNOWN_TYPE, seen->type, seen->seq, reply);
      return 1;
    case DUAV_ERR_LENGTH:
      make_error(device, DUAV_ERR_CODE_BAD_FRAME, (uint8_t)(int8_t)status, seen->seq, reply);
      return 1;
    default:
      return 0;
  }
}

int duav_device_poll(duav_device_t* device, uint32_t now_us, const duav_sample_t* latest,
                     duav_message_t* reply) {
  run_timers(device, now_us);
  if (elapsed_us(now_us, device->last_tx_us) >= (uint32_t)DUAV_IDLE_TELEMETRY_MS * 1000u) {
    make_telemetry(device, now_us, latest, reply);
    return 1;
  }
  return 0;
}
