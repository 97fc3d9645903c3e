/* Compile-time configuration of the duav firmware for the Arduino Mega 2560 (ATmega2560).
 * Every value can be overridden from the build with -D (firmware/CMakeLists.txt exposes them as
 * cache variables); docs/firmware.md says why each default was chosen. */
#ifndef DUAV_FW_CONFIG_H
#define DUAV_FW_CONFIG_H

/* The Mega's 16 MHz crystal. */
#ifndef F_CPU
#define F_CPU 16000000UL
#endif

/* UART0 (the USB link through the Mega's 16U2). 1 Mbaud is exact at 16 MHz with U2X
 * (UBRR = 1); 115200 is 2.1 % fast (UBRR = 16), within the 8N1 tolerance. */
#ifndef DUAV_FW_BAUD
#define DUAV_FW_BAUD 1000000UL
#endif

/* ESC pulse period (Timer1 TOP). 2500 us = 400 Hz keeps the ESC's input delay below the 2 ms
 * control tick; 20000 us gives the 50 Hz of a servo-style ESC. Must exceed the 2000 us pulse. */
#ifndef DUAV_FW_PWM_FRAME_US
#define DUAV_FW_PWM_FRAME_US 2500u
#endif

/* The ADC samples both channels every DUAV_FW_SAMPLE_PERIOD_MS ticks of the 1 ms clock. */
#ifndef DUAV_FW_SAMPLE_PERIOD_MS
#define DUAV_FW_SAMPLE_PERIOD_MS 1u
#endif
#define DUAV_FW_SAMPLE_PERIOD_US (DUAV_FW_SAMPLE_PERIOD_MS * 1000u)

/* 10-bit ADC referenced to AVcc = 5 V (the sensors' 0-10 V reach it through a 1:2 divider). */
#define DUAV_FW_ADC_BITS 10u
#define DUAV_FW_ADC_REFERENCE_MV 5000u

/* Reported in DEVICE_INFO; the build passes the project version. */
#ifndef DUAV_FW_VERSION_MAJOR
#define DUAV_FW_VERSION_MAJOR 1u
#endif
#ifndef DUAV_FW_VERSION_MINOR
#define DUAV_FW_VERSION_MINOR 0u
#endif

/* Timer1 runs at F_CPU / 8: two ticks per microsecond at 16 MHz. */
#define DUAV_FW_PWM_PRESCALER 8UL
#define DUAV_FW_PWM_TICKS_PER_US (F_CPU / DUAV_FW_PWM_PRESCALER / 1000000UL)

/* Timer0 in CTC mode at F_CPU / 64 interrupts every 250 counts = 1 ms at 16 MHz. */
#define DUAV_FW_CLOCK_PRESCALER 64UL
#define DUAV_FW_CLOCK_TOP ((uint8_t)(F_CPU / DUAV_FW_CLOCK_PRESCALER / 1000UL - 1UL))
#define DUAV_FW_CLOCK_US_PER_COUNT ((uint8_t)(DUAV_FW_CLOCK_PRESCALER * 1000000UL / F_CPU))

#if F_CPU % (DUAV_FW_PWM_PRESCALER * 1000000UL) != 0
#error "F_CPU must give a whole number of Timer1 ticks per microsecond"
#endif
#if (F_CPU / DUAV_FW_CLOCK_PRESCALER) % 1000UL != 0 || \
    F_CPU / DUAV_FW_CLOCK_PRESCALER / 1000UL > 256
#error "F_CPU must give a whole number of Timer0 counts (at most 256) per millisecond"
#endif
/* Where in each frame the next pulse width is loaded (main.c): just after the longest pulse. */
#define DUAV_FW_PWM_LOAD_US 2010u

#if DUAV_FW_PWM_FRAME_US <= DUAV_FW_PWM_LOAD_US + 10u || \
    DUAV_FW_PWM_FRAME_US * DUAV_FW_PWM_TICKS_PER_US > 65536UL
#error "DUAV_FW_PWM_FRAME_US must leave room after the 2000 us pulse and fit Timer1's 16 bits"
#endif
#if DUAV_FW_SAMPLE_PERIOD_MS < 1u || DUAV_FW_SAMPLE_PERIOD_MS > 65u
#error "DUAV_FW_SAMPLE_PERIOD_MS must be 1..65 (sample_period_us is a u16 in DEVICE_INFO)"
#endif

#endif /* DUAV_FW_CONFIG_H */
