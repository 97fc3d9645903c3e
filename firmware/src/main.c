/* duav firmware for the Arduino Mega 2560 (ATmega2560, 16 MHz): the device end of the serial
 * protocol (docs/protocol.md), the ESC's PWM and the sensors' ADC (docs/firmware.md).
 *
 * Pins (Arduino names):  D11 = PB5 = OC1A  ESC signal, 1000-2000 us pulses from Timer1
 *                        A0 = PF0 = ADC0   laser sensor, 0-10 V through a 1:2 divider
 *                        A1 = PF1 = ADC1   load cell,    0-10 V through a 1:2 divider
 *                        D0/D1 = USART0    the host, through the USB bridge
 * Timers: Timer0 = 1 ms clock and ADC trigger (CTC), Timer1 = ESC PWM (fast PWM mode 14, OC1A;
 * compare B marks the point of each frame where the next pulse width is loaded).
 *
 * Interrupt handlers only move bytes and samples; the protocol runs in the main loop (fw_app.c),
 * so a frame's CRC and COBS work never delays the UART or the clock. No dynamic allocation. */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <avr/wdt.h>
#include <util/atomic.h>

#include "fw_app.h"
#include "fw_config.h"
#include "fw_ring.h"
#include "fw_timing.h"

#define FW_UBRR FW_UBRR_U2X(F_CPU, DUAV_FW_BAUD)
#define FW_BAUD_ACTUAL (F_CPU / (8UL * (FW_UBRR + 1UL)))
/* 8N1 tolerates about +-2.5 % between both ends (datasheet, "Asynchronous Operational Range"
 * allows +-3.9 % at U2X for the receiver alone); 115200 at 16 MHz is +2.1 %. */
#if FW_BAUD_ACTUAL * 1000UL > DUAV_FW_BAUD * 1025UL || \
    FW_BAUD_ACTUAL * 1000UL < DUAV_FW_BAUD * 975UL
#error "DUAV_FW_BAUD cannot be generated from F_CPU within 2.5 %"
#endif

/* Bytes processed per loop pass, so that a burst of input cannot hold off the state machine's
 * timers: 32 bytes are three SET_PWM frames, about 0.8 ms of work at 16 MHz. */
#define FW_RX_BYTES_PER_PASS 32u

static fw_app_t app;
static fw_ring_t rx_queue;

/* Diagnostics, kept for a debugger (avr-gdb, simavr's gdb stub). */
static volatile uint16_t uart_rx_overflows; /* bytes lost because rx_queue was full */
static volatile uint16_t uart_line_errors;  /* bytes with a framing or data-overrun error */
static volatile uint16_t adc_overruns;      /* samples skipped: the previous one was not done */
uint8_t reset_cause __attribute__((section(".noinit")));

/* The 1 ms clock. */
static volatile uint32_t tick_ms;
static volatile uint8_t sample_divider;

/* The ADC sequence: the tick starts channel 0 (laser), its result starts channel 1 (load cell),
 * whose result publishes the pair with the tick's time. */
static volatile uint8_t adc_busy;
static volatile uint8_t adc_channel;
static volatile uint16_t adc_laser;
static volatile uint32_t adc_start_ms;
static volatile duav_sample_t published_sample;

/* After a watchdog reset the watchdog stays enabled at its shortest timeout (WDRF set), which
 * would reset the chip again before main() got to it; .init3 runs before the C runtime's data
 * initialisation. The reset cause is kept for diagnosis. */
void fw_early_init(void) __attribute__((naked, used, section(".init3")));
void fw_early_init(void) {
  reset_cause = MCUSR;
  MCUSR = 0;
  wdt_disable();
}

static void clock_init(void) {
  TCCR0A = _BV(WGM01); /* CTC, TOP = OCR0A */
  OCR0A = DUAV_FW_CLOCK_TOP;
  TIMSK0 = _BV(OCIE0A);
  TCCR0B = _BV(CS01) | _BV(CS00); /* F_CPU / 64 */
}

static uint32_t now_us(void) {
  uint32_t ms;
  uint8_t count;
  uint8_t pending;
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
    ms = tick_ms;
    count = TCNT0;
    pending = (TIFR0 & _BV(OCF0A)) != 0;
  }
  return fw_time_us(ms, count, pending, DUAV_FW_CLOCK_TOP, DUAV_FW_CLOCK_US_PER_COUNT);
}

/* The compare value for the next frame. The main loop sets it; the compare-B interrupt moves it
 * into OCR1A at DUAV_FW_PWM_LOAD_US into every frame, after the longest possible pulse has ended,
 * and the chip's double buffer applies it at the next BOTTOM. simavr 1.6 has no such buffer: it
 * applies OCR1A at once, which stretches or adds a pulse when the write falls between the old and
 * the new width. At the load point both have passed, so the simulated and the real chip produce
 * the same pulses, from the same frame on (docs/firmware.md, "simavr limits"). */
static volatile uint16_t pwm_next_compare;

/* Timer1 fast PWM mode 14 (WGM13:0 = 1110): TOP = ICR1 sets the frame, OCR1A the pulse,
 * double-buffered so a new width starts with the next frame and no pulse is ever cut. Modes 1-3
 * and 8-11 (phase correct) would do as well on the chip, but simavr 1.6 produces no output in
 * them (docs/firmware.md). */
static void pwm_init(void) {
  const uint8_t ticks = (uint8_t)DUAV_FW_PWM_TICKS_PER_US;
  /* Drive the pin low before the timer owns it, so the first edge the ESC sees is the start of
   * a full-width pulse (until reset ends the pin floats; a pull-down keeps the line quiet). */
  PORTB &= (uint8_t)~_BV(PORTB5);
  DDRB |= _BV(DDB5);
  ICR1 = fw_pwm_top(DUAV_FW_PWM_FRAME_US, ticks);
  pwm_next_compare = fw_pwm_compare(DUAV_PWM_HARD_MIN_US, ticks);
  OCR1A = pwm_next_compare;
  OCR1B = (uint16_t)(DUAV_FW_PWM_LOAD_US * DUAV_FW_PWM_TICKS_PER_US - 1u); /* OC1B pin not used */
  TCNT1 = 0;
  TIMSK1 = _BV(OCIE1B);
  TCCR1A = _BV(COM1A1) | _BV(WGM11);            /* clear OC1A on compare match, set at BOTTOM */
  TCCR1B = _BV(WGM13) | _BV(WGM12) | _BV(CS11); /* F_CPU / 8: starts the timer */
}

static void pwm_set(uint16_t pulse_us) {
  const uint16_t compare = fw_pwm_compare(pulse_us, (uint8_t)DUAV_FW_PWM_TICKS_PER_US);
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
    pwm_next_compare = compare;
  }
}

ISR(TIMER1_COMPB_vect) {
  OCR1A = pwm_next_compare;
}

static void adc_init(void) {
  ADMUX = _BV(REFS0);              /* AVcc reference (100 nF on AREF), channel 0, right-adjusted */
  ADCSRB = 0;                      /* MUX5 = 0: channels 0-7; no auto trigger */
  DIDR0 = _BV(ADC0D) | _BV(ADC1D); /* analog pins: digital input buffers off */
  /* F_CPU / 128 = 125 kHz, inside the 50-200 kHz the datasheet asks for 10-bit accuracy; one
   * conversion is 13 ADC clocks = 104 us, so both channels take 208 us of the 1 ms period. */
  ADCSRA = _BV(ADEN) | _BV(ADIE) | _BV(ADPS2) | _BV(ADPS1) | _BV(ADPS0);
}

static void uart_init(void) {
  /* U2X before UBRR0: the chip does not care, but simavr derives its byte time when UBRR0L is
   * written and would otherwise simulate half the baud rate. */
  UCSR0A = _BV(U2X0);
  UBRR0 = (uint16_t)FW_UBRR;
  UCSR0C = _BV(UCSZ01) | _BV(UCSZ00); /* 8N1 */
  UCSR0B = _BV(RXCIE0) | _BV(RXEN0) | _BV(TXEN0);
}

ISR(TIMER0_COMPA_vect) {
  const uint32_t ms = tick_ms + 1u;
  tick_ms = ms;
  if (++sample_divider < DUAV_FW_SAMPLE_PERIOD_MS) return;
  sample_divider = 0;
  if (adc_busy) {
    ++adc_overruns;
    return;
  }
  adc_busy = 1;
  adc_channel = 0;
  adc_start_ms = ms;
  ADMUX = _BV(REFS0); /* channel 0 */
  ADCSRA |= _BV(ADSC);
}

ISR(ADC_vect) {
  const uint16_t code = ADC;
  if (adc_channel == 0) {
    adc_laser = code;
    adc_channel = 1;
    ADMUX = _BV(REFS0) | _BV(MUX0); /* channel 1 */
    ADCSRA |= _BV(ADSC);
    return;
  }
  /* The laser's sample-and-hold closes 1.5 ADC clocks (12 us) after the tick, the load cell's
   * one conversion (104 us) later; the sample carries the tick's time. */
  published_sample.time_us = adc_start_ms * 1000u;
  published_sample.laser_adc = adc_laser;
  published_sample.load_adc = code;
  adc_busy = 0;
}

ISR(USART0_RX_vect) {
  const uint8_t status = UCSR0A; /* the error flags belong to the byte in UDR0: read them first */
  const uint8_t byte = UDR0;
  if (status & (_BV(FE0) | _BV(DOR0))) ++uart_line_errors;
  /* A damaged or lost byte needs no handling here: the frame it belongs to fails its COBS or
   * CRC check and the decoder is back in step at the next delimiter. */
  if (!fw_ring_push(&rx_queue, byte)) ++uart_rx_overflows;
}

ISR(USART0_UDRE_vect) {
  uint8_t byte;
  if (fw_ring_pop(&app.tx, &byte)) {
    UDR0 = byte;
  } else {
    UCSR0B &= (uint8_t)~_BV(UDRIE0);
  }
}

static duav_sample_t latest_sample(void) {
  duav_sample_t sample;
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
    sample.time_us = published_sample.time_us;
    sample.laser_adc = published_sample.laser_adc;
    sample.load_adc = published_sample.load_adc;
  }
  return sample;
}

int main(void) {
  clock_init();
  pwm_init();
  adc_init();
  uart_init();
  fw_ring_init(&rx_queue);
  fw_app_init(&app, now_us());
  set_sleep_mode(SLEEP_MODE_IDLE); /* the timers, the UART and the ADC keep running */
  sei();
  /* The last line of defence: a main loop that stops running resets the chip. The ESC pin
   * floats through the reset (no pulses: the ESC's own signal-loss cut-off), then the restarted
   * firmware generates the minimum pulse, disarmed, until the host arms it again. */
  wdt_enable(WDTO_60MS);

  for (;;) {
    uint8_t byte;
    uint8_t n = 0;
    const duav_sample_t sample = latest_sample();
    const uint32_t now = now_us();
    wdt_reset();
    while (n < FW_RX_BYTES_PER_PASS && fw_ring_pop(&rx_queue, &byte)) {
      fw_app_receive(&app, byte, now, &sample);
      ++n;
    }
    fw_app_poll(&app, now, &sample);
    pwm_set(fw_app_pwm_us(&app));
    if (fw_ring_count(&app.tx) != 0) {
      ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        UCSR0B |= _BV(UDRIE0);
      }
    }
    /* Idle until the next interrupt (at the latest the 1 ms tick, so the watchdog and the state
     * machine's timers are served every millisecond). Interrupts stay off from the check to the
     * SLEEP: the instruction after SEI runs before any pending interrupt, so a byte that arrives
     * after the check still wakes the loop instead of waiting for the next tick. */
    cli();
    if (fw_ring_count(&rx_queue) == 0) {
      sleep_enable();
      sei();
      sleep_cpu();
      sleep_disable();
    }
    sei();
  }
}
