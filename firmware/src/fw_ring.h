/* A single-producer, single-consumer byte queue between an interrupt handler and the main loop
 * (UART receive: ISR -> loop; transmit: loop -> ISR). Lock-free on the AVR because each index is
 * one byte, written by one side only, and a byte store is atomic. The indices wrap at 256 with
 * the storage, so head - tail (mod 256) is the fill level; one slot stays free to tell a full
 * queue from an empty one. */
#ifndef DUAV_FW_RING_H
#define DUAV_FW_RING_H

#include <stdint.h>

/* 255 bytes absorb a burst of 23 SET_PWM frames at the wire rate: what a host writes in one go
 * after it was held off the CPU for ~0.2 s at 100 Hz, while the loop needs ~0.25 ms a frame. */
#define FW_RING_CAPACITY 255u

/* Keeps the compiler from moving the data access past the index update that publishes it: the
 * data array is not volatile, so without it the store could follow the head increment. */
#define FW_RING_BARRIER() __asm__ __volatile__("" ::: "memory")

typedef struct {
  uint8_t data[256];
  volatile uint8_t head; /* written by the producer only */
  volatile uint8_t tail; /* written by the consumer only */
} fw_ring_t;

static inline void fw_ring_init(fw_ring_t* ring) {
  ring->head = 0;
  ring->tail = 0;
}

static inline uint8_t fw_ring_count(const fw_ring_t* ring) {
  return (uint8_t)(ring->head - ring->tail);
}

static inline uint8_t fw_ring_space(const fw_ring_t* ring) {
  return (uint8_t)(FW_RING_CAPACITY - fw_ring_count(ring));
}

/* Returns 0 (and drops the byte) when the queue is full. */
static inline uint8_t fw_ring_push(fw_ring_t* ring, uint8_t byte) {
  const uint8_t head = ring->head;
  if ((uint8_t)(head - ring->tail) >= FW_RING_CAPACITY) return 0;
  ring->data[head] = byte;
  FW_RING_BARRIER();
  ring->head = (uint8_t)(head + 1u);
  return 1;
}

/* Returns 0 when the queue is empty. */
static inline uint8_t fw_ring_pop(fw_ring_t* ring, uint8_t* byte) {
  const uint8_t tail = ring->tail;
  if (ring->head == tail) return 0;
  *byte = ring->data[tail];
  FW_RING_BARRIER();
  ring->tail = (uint8_t)(tail + 1u);
  return 1;
}

#endif /* DUAV_FW_RING_H */
