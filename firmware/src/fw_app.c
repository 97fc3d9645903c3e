/* See fw_app.h. */
#include "fw_app.h"

#include "fw_config.h"

duav_device_config_t fw_app_device_config(void) {
  duav_device_config_t config;
  config.firmware_major = DUAV_FW_VERSION_MAJOR;
  config.firmware_minor = DUAV_FW_VERSION_MINOR;
  config.adc_bits = DUAV_FW_ADC_BITS;
  config.adc_reference_mv = DUAV_FW_ADC_REFERENCE_MV;
  config.sample_period_us = DUAV_FW_SAMPLE_PERIOD_US;
  return config;
}

void fw_app_init(fw_app_t* app, uint32_t now_us) {
  const duav_device_config_t config = fw_app_device_config();
  duav_decoder_init(&app->decoder);
  duav_device_init(&app->device, &config, now_us);
  fw_ring_init(&app->tx);
  app->stats.tx_frames = 0;
  app->stats.tx_dropped_frames = 0;
}

uint8_t fw_app_send(fw_app_t* app, const duav_message_t* msg) {
  uint8_t frame[DUAV_MAX_FRAME_SIZE];
  uint8_t i;
  const uint8_t size = duav_encode_frame(msg, frame, sizeof frame);
  if (size == 0 || fw_ring_space(&app->tx) < size) {
    ++app->stats.tx_dropped_frames;
    return 0;
  }
  /* Only this side pushes, so the space checked above cannot shrink meanwhile. */
  for (i = 0; i < size; ++i) fw_ring_push(&app->tx, frame[i]);
  ++app->stats.tx_frames;
  return 1;
}

void fw_app_receive(fw_app_t* app, uint8_t byte, uint32_t now_us, const duav_sample_t* latest) {
  duav_message_t msg;
  duav_message_t reply;
  duav_status_t status;
  msg.version = 0;
  msg.type = 0;
  msg.seq = 0;
  status = duav_decoder_push(&app->decoder, byte, &msg);
  if (status == DUAV_OK) {
    if (duav_device_handle(&app->device, &msg, now_us, latest, &reply)) fw_app_send(app, &reply);
  } else if (status < 0) {
    if (duav_device_rx_error(&app->device, status, &msg, &reply)) fw_app_send(app, &reply);
  }
}

void fw_app_poll(fw_app_t* app, uint32_t now_us, const duav_sample_t* latest) {
  duav_message_t reply;
  if (duav_device_poll(&app->device, now_us, latest, &reply)) fw_app_send(app, &reply);
}

uint16_t fw_app_pwm_us(const fw_app_t* app) {
  uint16_t pwm_us = duav_device_pwm_us(&app->device);
  if (pwm_us < DUAV_PWM_HARD_MIN_US) pwm_us = DUAV_PWM_HARD_MIN_US;
  if (pwm_us > DUAV_PWM_HARD_MAX_US) pwm_us = DUAV_PWM_HARD_MAX_US;
  return pwm_us;
}
