/* The duav serial protocol between the host (duav_run --hw) and the rig's Arduino Mega 2560.
 * docs/protocol.md is the specification; this header is its one implementation, shared by the
 * host, the emulator and the AVR firmware. Plain C11, no dynamic allocation, no floating point,
 * no 64-bit arithmetic, every length fits in a uint8_t: it compiles unchanged with avr-gcc 5.4.
 *
 * Wire format (docs/protocol.md, "Frames"):
 *   0x00 | COBS( version u8 | type u8 | seq u16 | body ... | crc u16 ) | 0x00
 * Multi-byte fields are little-endian. The CRC is CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF,
 * no reflection, no final XOR; check value 0x29B1 for "123456789") over version..body. The leading
 * delimiter terminates whatever a truncated earlier frame left in the receiver, so the frame that
 * follows a truncation is not lost with it.
 *
 * Every host frame gets exactly one reply: HELLO -> DEVICE_INFO; ARM, DISARM, SET_PWM, HEARTBEAT
 * -> TELEMETRY (or ERROR when the command is refused). The device also sends unsolicited
 * TELEMETRY every DUAV_IDLE_TELEMETRY_MS while no command arrives, so a host always sees failsafe.
 */
#ifndef DUAV_PROTOCOL_H
#define DUAV_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Bumped on any change of a message layout or of the device's state machine. The position of the
 * version byte and the CRC are the same in every version, so a receiver can always tell a frame
 * of another version from line noise. */
#define DUAV_PROTOCOL_VERSION 2u

/* ---------------------------------------------------------------------------------------------
 * Message types. Host -> device below 0x80, device -> host from 0x80. */
typedef enum {
  DUAV_MSG_HELLO = 0x01,     /* host asks for DEVICE_INFO; carries a nonce the reply echoes */
  DUAV_MSG_ARM = 0x02,       /* start arming: ESC at minimum for arming_ms, then ARMED */
  DUAV_MSG_DISARM = 0x03,    /* ESC to minimum at once, DISARMED */
  DUAV_MSG_SET_PWM = 0x04,   /* ESC pulse width; feeds the watchdog */
  DUAV_MSG_HEARTBEAT = 0x05, /* feeds the watchdog without changing the PWM */
  DUAV_MSG_DEVICE_INFO = 0x81,
  DUAV_MSG_TELEMETRY = 0x82,
  DUAV_MSG_ERROR = 0x83
} duav_msg_type_t;

/* TELEMETRY flags. */
#define DUAV_FLAG_ARMED 0x01u       /* the ESC follows SET_PWM */
#define DUAV_FLAG_ARMING 0x02u      /* armed, ESC held at minimum until the arming time passed */
#define DUAV_FLAG_FAILSAFE 0x04u    /* latched until the next accepted ARM: ESC at minimum */
#define DUAV_FLAG_WATCHDOG 0x08u    /* the failsafe was caused by the command watchdog */
#define DUAV_FLAG_PWM_CLAMPED 0x10u /* the last SET_PWM was outside the armed range and clipped */
#define DUAV_FLAG_RX_ERROR 0x20u    /* the device rejected a frame since its previous TELEMETRY */

/* ERROR codes (duav_error_t.code). */
typedef enum {
  DUAV_ERR_CODE_BAD_FRAME = 1,    /* a frame failed COBS, length or CRC; detail = duav_status_t */
  DUAV_ERR_CODE_BAD_VERSION = 2,  /* detail = the version byte received */
  DUAV_ERR_CODE_UNKNOWN_TYPE = 3, /* detail = the type byte received */
  DUAV_ERR_CODE_BAD_ARGUMENT = 4, /* ARM parameters outside the device's limits */
  DUAV_ERR_CODE_BAD_STATE = 5     /* ARM or HELLO while armed or arming; detail = the state */
} duav_error_code_t;

/* Device limits that no host command can widen. */
#define DUAV_PWM_HARD_MIN_US 1000u
#define DUAV_PWM_HARD_MAX_US 2000u
#define DUAV_WATCHDOG_MIN_MS 10u
#define DUAV_WATCHDOG_MAX_MS 2000u
#define DUAV_ARMING_MAX_MS 10000u
#define DUAV_IDLE_TELEMETRY_MS 100u

/* ---------------------------------------------------------------------------------------------
 * Message bodies. The structs are the decoded form; the wire layout is written field by field in
 * the order declared (no struct packing is relied upon). */
typedef struct {
  uint32_t nonce; /* echoed in DEVICE_INFO, so a stale reply cannot be mistaken for this one */
} duav_hello_t;

typedef struct {
  uint16_t watchdog_ms; /* no valid frame for this long while armed -> failsafe */
  uint16_t arming_ms;   /* ESC held at pwm_min_us this long before SET_PWM is followed */
  uint16_t pwm_min_us;  /* the armed range; must lie within the hard limits, min < max */
  uint16_t pwm_max_us;
} duav_arm_t;

typedef struct {
  uint16_t pwm_us; /* clipped by the device to the armed range */
} duav_set_pwm_t;

typedef struct {
  uint32_t nonce; /* from the HELLO this answers */
  uint8_t firmware_major;
  uint8_t firmware_minor;
  uint8_t adc_bits;          /* 10 on the ATmega2560 */
  uint16_t adc_reference_mv; /* the ADC's full scale, e.g. 5000 for AVcc */
  uint16_t sample_period_us; /* the device samples its ADC channels at this fixed period */
  uint16_t pwm_hard_min_us;  /* the device's own limits */
  uint16_t pwm_hard_max_us;
} duav_device_info_t;

typedef struct {
  uint16_t ack_seq;        /* seq of the last valid host frame the device processed */
  uint32_t device_time_us; /* device clock at the ADC sample, wraps after 2^32 us (71.6 min) */
  uint16_t laser_adc;      /* raw ADC counts of the laser channel (A0) */
  uint16_t load_adc;       /* raw ADC counts of the load-cell channel (A1) */
  uint16_t pwm_us;         /* pulse width the device is generating now */
  uint8_t flags;           /* DUAV_FLAG_* */
} duav_telemetry_t;

typedef struct {
  uint8_t code;     /* duav_error_code_t */
  uint8_t detail;   /* per code, see duav_error_code_t */
  uint16_t ref_seq; /* seq of the offending frame, where known (else the last valid one) */
} duav_error_t;

typedef struct {
  uint8_t version; /* DUAV_PROTOCOL_VERSION when encoding; as received when decoding */
  uint8_t type;    /* duav_msg_type_t */
  uint16_t seq;    /* per-sender frame counter, wraps; gaps reveal lost frames */
  union {
    duav_hello_t hello;
    duav_arm_t arm;
    duav_set_pwm_t set_pwm;
    duav_device_info_t device_info;
    duav_telemetry_t telemetry;
    duav_error_t error;
  } body;
} duav_message_t;

/* ---------------------------------------------------------------------------------------------
 * Sizes. */
#define DUAV_HEADER_SIZE 4u
#define DUAV_CRC_SIZE 2u
#define DUAV_MAX_BODY_SIZE 15u /* DEVICE_INFO */
#define DUAV_MAX_PAYLOAD_SIZE (DUAV_HEADER_SIZE + DUAV_MAX_BODY_SIZE + DUAV_CRC_SIZE)
/* COBS adds one code byte per 254 payload bytes (one here); a frame adds the two delimiters. */
#define DUAV_MAX_ENCODED_SIZE (DUAV_MAX_PAYLOAD_SIZE + 1u)
#define DUAV_MAX_FRAME_SIZE (DUAV_MAX_ENCODED_SIZE + 2u)

/* Outcome of encoding and decoding. Negative values are errors. */
typedef enum {
  DUAV_OK = 0,
  DUAV_NEED_MORE = 1,         /* streaming decoder: no complete frame yet */
  DUAV_ERR_COBS = -1,         /* a COBS code byte points past the end of the frame */
  DUAV_ERR_TOO_SHORT = -2,    /* fewer bytes than header + CRC */
  DUAV_ERR_CRC = -3,          /* the CRC does not match */
  DUAV_ERR_VERSION = -4,      /* intact frame of another protocol version */
  DUAV_ERR_UNKNOWN_TYPE = -5, /* intact frame of this version with an unknown type */
  DUAV_ERR_LENGTH = -6,       /* intact frame whose body length does not fit its type */
  DUAV_ERR_OVERFLOW = -7,     /* more than DUAV_MAX_ENCODED_SIZE bytes before a delimiter */
  DUAV_ERR_BUFFER = -8,       /* encoding: the output buffer is too small */
  DUAV_ERR_ARGUMENT = -9      /* encoding: a message of unknown type, or a NULL pointer */
} duav_status_t;

const char* duav_status_name(duav_status_t status);
const char* duav_msg_type_name(uint8_t type);

/* ---------------------------------------------------------------------------------------------
 * CRC-16/CCITT-FALSE. */
#define DUAV_CRC16_INIT 0xFFFFu
uint16_t duav_crc16_update(uint16_t crc, uint8_t byte);
uint16_t duav_crc16(const uint8_t* data, uint8_t length);

/* ---------------------------------------------------------------------------------------------
 * COBS (Cheshire and Baker, 1999) for inputs of at most 253 bytes, so that every encoding fits in
 * 254 bytes. Both return the number of bytes written, or -1 when the output does not fit, or
 * (decode) the input is not valid COBS: a 0x00 inside it, or a code byte pointing past its end.
 * The encoder's output never contains 0x00. */
int duav_cobs_encode(const uint8_t* input, uint8_t length, uint8_t* output, uint8_t capacity);
int duav_cobs_decode(const uint8_t* input, uint8_t length, uint8_t* output, uint8_t capacity);

/* ---------------------------------------------------------------------------------------------
 * Messages. */

/* Body length on the wire for a type, or -1 for an unknown type. */
int duav_body_size(uint8_t type);

/* Payload = header | body | crc (not COBS-encoded). *length receives the payload size. The
 * version byte is always DUAV_PROTOCOL_VERSION; msg->version is ignored. */
duav_status_t duav_encode_payload(const duav_message_t* msg, uint8_t* out, uint8_t capacity,
                                  uint8_t* length);

/* Checks length, CRC, version, type and body length, in that order, then fills *msg. On
 * DUAV_ERR_VERSION and DUAV_ERR_UNKNOWN_TYPE, msg->version, msg->type and msg->seq hold what was
 * received (the CRC was good), so the caller can report it. */
duav_status_t duav_decode_payload(const uint8_t* payload, uint8_t length, duav_message_t* msg);

/* A complete wire frame: 0x00 | COBS(payload) | 0x00. Returns the frame size, or 0 on error. */
uint8_t duav_encode_frame(const duav_message_t* msg, uint8_t* out, uint8_t capacity);

/* ---------------------------------------------------------------------------------------------
 * Streaming decoder: feed received bytes one at a time (from a UART ISR or a read() buffer). It
 * needs no timer: a 0x00 always ends a frame, so after garbage, a truncated frame or an overflow
 * it is back in step at the next delimiter. Empty frames (0x00 0x00) are ignored silently. */
typedef struct {
  uint32_t frames_ok;
  uint32_t cobs_errors;
  uint32_t short_errors;
  uint32_t crc_errors;
  uint32_t version_errors;
  uint32_t type_errors;
  uint32_t length_errors;
  uint32_t overflow_errors;
  uint32_t bytes_discarded; /* bytes of rejected frames and of overflows */
} duav_decoder_stats_t;

typedef struct {
  uint8_t buffer[DUAV_MAX_ENCODED_SIZE];
  uint8_t length;
  uint8_t overflowed; /* discarding bytes until the next delimiter */
  duav_decoder_stats_t stats;
} duav_decoder_t;

void duav_decoder_init(duav_decoder_t* decoder);

/* Returns DUAV_NEED_MORE, DUAV_OK (*msg holds a valid message) or the error that rejected the
 * frame this byte completed (DUAV_ERR_OVERFLOW once, at the byte that overflowed). */
duav_status_t duav_decoder_push(duav_decoder_t* decoder, uint8_t byte, duav_message_t* msg);

/* ---------------------------------------------------------------------------------------------
 * The device's state machine (docs/protocol.md, "Device"), independent of any hardware: the
 * firmware and the emulator feed it decoded frames, decoder errors and the time, and apply
 * duav_device_pwm_us() to the ESC.
 *
 *   DISARMED --ARM--> ARMING --arming_ms--> ARMED
 *   ARMING/ARMED --no valid frame for watchdog_ms--> FAILSAFE (ESC at minimum, flags latched)
 *   any --DISARM--> DISARMED;  DISARMED/FAILSAFE --ARM--> ARMING (clears the latched flags)
 *   ARMING/ARMED: HELLO -> ERROR BAD_STATE (a second session), no state change, no watchdog feed
 */
typedef enum {
  DUAV_DEVICE_DISARMED = 0,
  DUAV_DEVICE_ARMING = 1,
  DUAV_DEVICE_ARMED = 2,
  DUAV_DEVICE_FAILSAFE = 3
} duav_device_state_t;

typedef struct {
  uint8_t firmware_major;
  uint8_t firmware_minor;
  uint8_t adc_bits;
  uint16_t adc_reference_mv;
  uint16_t sample_period_us;
} duav_device_config_t;

/* The latest ADC sample, taken by the caller at the fixed sample period. */
typedef struct {
  uint32_t time_us;
  uint16_t laser_adc;
  uint16_t load_adc;
} duav_sample_t;

typedef struct {
  duav_device_config_t config;
  uint8_t state;          /* duav_device_state_t */
  uint8_t latched_flags;  /* DUAV_FLAG_FAILSAFE | DUAV_FLAG_WATCHDOG until the next ARM */
  uint8_t event_flags;    /* PWM_CLAMPED and RX_ERROR, reported in the next TELEMETRY */
  uint8_t clamped_last;   /* the last SET_PWM was clipped */
  uint16_t pwm_us;        /* what the ESC gets now */
  duav_arm_t armed;       /* parameters of the accepted ARM */
  uint32_t last_valid_us; /* time of the last valid host frame (watchdog) */
  uint32_t arming_start_us;
  uint32_t last_tx_us; /* time of the last frame sent (idle telemetry) */
  uint16_t ack_seq;
  uint16_t tx_seq;
  uint32_t watchdog_trips;
} duav_device_t;

void duav_device_init(duav_device_t* device, const duav_device_config_t* config, uint32_t now_us);

/* Handles one valid host frame. Writes the reply into *reply (every host frame has one) and
 * returns 1, or returns 0 for a frame that is not a host command (a device-to-host type). */
int duav_device_handle(duav_device_t* device, const duav_message_t* msg, uint32_t now_us,
                       const duav_sample_t* latest, duav_message_t* reply);

/* Reports a frame the decoder rejected. For a frame with an intact CRC (bad version, unknown
 * type, bad length) writes an ERROR reply and returns 1; line noise only sets RX_ERROR, returns 0,
 * since answering noise with more traffic would turn one error into an error storm. */
int duav_device_rx_error(duav_device_t* device, duav_status_t status, const duav_message_t* seen,
                         duav_message_t* reply);

/* Advances the timers (arming, watchdog); call at least every millisecond. Returns 1 and writes
 * an unsolicited TELEMETRY into *reply when no frame was sent for DUAV_IDLE_TELEMETRY_MS. */
int duav_device_poll(duav_device_t* device, uint32_t now_us, const duav_sample_t* latest,
                     duav_message_t* reply);

/* The pulse width to generate now, in us. */
uint16_t duav_device_pwm_us(const duav_device_t* device);
uint8_t duav_device_flags(const duav_device_t* device);

#ifdef __cplusplus
}
#endif

#endif /* DUAV_PROTOCOL_H */
