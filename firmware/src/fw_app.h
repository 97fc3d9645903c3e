/* The firmware's application layer without hardware: bytes in from the UART, frames out into the
 * transmit queue, the protocol's device state machine (src/protocol/device.c) in between. main.c
 * feeds it from the interrupt handlers; the host's unit tests feed it directly. */
#ifndef DUAV_FW_APP_H
#define DUAV_FW_APP_H

#include <stdint.h>

#include "duav/protocol.h"
#include "fw_ring.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  uint32_t tx_frames;         /* frames queued for transmission */
  uint32_t tx_dropped_frames; /* replies that did not fit in the transmit queue, dropped whole */
} fw_app_stats_t;

typedef struct {
  duav_decoder_t decoder;
  duav_device_t device;
  fw_ring_t tx; /* drained by the UART's data-register-empty interrupt */
  fw_app_stats_t stats;
} fw_app_t;

/* The DEVICE_INFO this firmware reports (fw_config.h). */
duav_device_config_t fw_app_device_config(void);

void fw_app_init(fw_app_t* app, uint32_t now_us);

/* One received byte. A byte that completes a host frame runs the state machine and queues its
 * reply; a rejected frame sets RX_ERROR (and is answered only when its CRC was intact). */
void fw_app_receive(fw_app_t* app, uint8_t byte, uint32_t now_us, const duav_sample_t* latest);

/* Advances arming and the command watchdog and queues the idle telemetry when it is due; call
 * at least every millisecond. */
void fw_app_poll(fw_app_t* app, uint32_t now_us, const duav_sample_t* latest);

/* The ESC pulse to generate now, within the hard limits. */
uint16_t fw_app_pwm_us(const fw_app_t* app);

/* Queues one message as a complete frame, or drops it whole (counted) when the queue lacks room:
 * a partial frame would only cost the host a CRC error on top of the loss. Returns 1 if queued. */
uint8_t fw_app_send(fw_app_t* app, const duav_message_t* msg);

#ifdef __cplusplus
}
#endif

#endif /* DUAV_FW_APP_H */
