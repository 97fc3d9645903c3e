/* See fw_timing.h. */
#include "fw_timing.h"

#include "duav/protocol.h"

uint16_t fw_pwm_top(uint16_t frame_us, uint8_t ticks_per_us) {
  return (uint16_t)((uint32_t)frame_us * ticks_per_us - 1u);
}

uint16_t fw_pwm_compare(uint16_t pulse_us, uint8_t ticks_per_us) {
  if (pulse_us < DUAV_PWM_HARD_MIN_US) pulse_us = DUAV_PWM_HARD_MIN_US;
  if (pulse_us > DUAV_PWM_HARD_MAX_US) pulse_us = DUAV_PWM_HARD_MAX_US;
  return (uint16_t)((uint32_t)pulse_us * ticks_per_us - 1u);
}

uint16_t fw_pwm_pulse_us(uint16_t compare, uint8_t ticks_per_us) {
  return (uint16_t)(((uint32_t)compare + 1u) / ticks_per_us);
}

uint32_t fw_time_us(uint32_t tick_ms, uint8_t count, uint8_t compare_pending, uint8_t top,
                    uint8_t us_per_count) {
  if (compare_pending && count < (uint8_t)(top / 2u)) ++tick_ms;
  return tick_ms * 1000u + (uint32_t)count * us_per_count;
}

uint16_t fw_ubrr_u2x(uint32_t f_cpu, uint32_t baud) {
  return (uint16_t)FW_UBRR_U2X(f_cpu, baud);
}
