/* The firmware's arithmetic on its clocks and timers, free of registers so that the host's unit
 * tests check it (tests/unit/test_firmware_logic.cpp). */
#ifndef DUAV_FW_TIMING_H
#define DUAV_FW_TIMING_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ICR1 (TOP) for Timer1 fast PWM mode 14: the period is TOP + 1 ticks. */
uint16_t fw_pwm_top(uint16_t frame_us, uint8_t ticks_per_us);

/* OCR1A for a pulse of pulse_us, clipped to the protocol's hard limits (1000-2000 us) whatever
 * the caller passes, so no state of the firmware can drive the ESC outside them. In
 * non-inverting fast PWM, OC1A is high from BOTTOM through the compare match: OCR1A + 1 ticks. */
uint16_t fw_pwm_compare(uint16_t pulse_us, uint8_t ticks_per_us);

/* The pulse width, in us, that a compare value produces (the inverse of fw_pwm_compare). */
uint16_t fw_pwm_pulse_us(uint16_t compare, uint8_t ticks_per_us);

/* Microseconds since reset from the 1 ms tick count, Timer0's count (us_per_count each, 0..top)
 * and its compare flag, all read with interrupts off. A pending flag means the counter wrapped
 * but the tick interrupt has not run yet; it has only wrapped if the count is already low, since
 * the flag may be read a count before the wrap. Wraps modulo 2^32 like device_time_us. */
uint32_t fw_time_us(uint32_t tick_ms, uint8_t count, uint8_t compare_pending, uint8_t top,
                    uint8_t us_per_count);

/* UBRR for double-speed (U2X) asynchronous mode, rounded to the nearest divisor; a macro so the
 * firmware can check the resulting baud error at compile time. The rate it gives is
 * f_cpu / (8 (UBRR + 1)) (ATmega2560 datasheet, table "Equations for Calculating Baud Rate"). */
#define FW_UBRR_U2X(f_cpu, baud) (((f_cpu) + 4UL * (baud)) / (8UL * (baud)) - 1UL)
uint16_t fw_ubrr_u2x(uint32_t f_cpu, uint32_t baud);

#ifdef __cplusplus
}
#endif

#endif /* DUAV_FW_TIMING_H */
