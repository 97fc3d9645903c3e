/* duav_crc16 on the ATmega2560: the check value and the cycles one frame's CRC takes, for
 * test_firmware_sim (docs/firmware.md, "The CRC on the chip"). Built twice from the firmware's
 * own protocol.c: with avr-libc's byte step (the firmware's) and with the portable one
 * (DUAV_CRC16_PORTABLE).
 *
 * It reports through the general-purpose I/O registers, which have no function on the chip and
 * which the simulator can watch at cycle resolution: GPIOR0 takes a marker (enum below), and
 * GPIOR2:GPIOR1 the 16-bit value a VALUE marker announces. Interrupts stay off, so nothing but
 * the CRC runs between a START and a STOP. */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <stdint.h>

#include "duav/protocol.h"

enum { PROBE_START = 1, PROBE_STOP = 2, PROBE_VALUE = 3, PROBE_DONE = 4 };

/* The CRC's input in every frame: header and body. */
static uint8_t payload[DUAV_HEADER_SIZE + DUAV_MAX_BODY_SIZE];
static const uint8_t check[9] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};

static void report(uint16_t value) {
  GPIOR1 = (uint8_t)(value & 0xFFu);
  GPIOR2 = (uint8_t)(value >> 8);
  GPIOR0 = PROBE_VALUE;
}

static uint16_t timed_crc(const uint8_t* data, uint8_t length) {
  uint16_t crc;
  GPIOR0 = PROBE_START;
  crc = duav_crc16(data, length);
  GPIOR0 = PROBE_STOP;
  return crc;
}

static uint8_t covered(uint8_t type) {
  return (uint8_t)(DUAV_HEADER_SIZE + (uint8_t)duav_body_size(type));
}

int main(void) {
  uint8_t i;
  cli();
  /* The same pattern the test computes on the host: byte i = 37 i + 11 (mod 256). */
  for (i = 0; i < sizeof payload; ++i) payload[i] = (uint8_t)(37u * i + 11u);
  /* The markers' own cost, for the harness to subtract. */
  GPIOR0 = PROBE_START;
  GPIOR0 = PROBE_STOP;
  report(timed_crc(check, sizeof check));
  /* Every control tick: a SET_PWM received, a TELEMETRY sent; DEVICE_INFO is the longest. */
  report(timed_crc(payload, covered(DUAV_MSG_SET_PWM)));
  report(timed_crc(payload, covered(DUAV_MSG_TELEMETRY)));
  report(timed_crc(payload, covered(DUAV_MSG_DEVICE_INFO)));
  GPIOR0 = PROBE_DONE;
  for (;;) {
  }
}
