/*
 * pcw_can_types.h - the CAN frame and controller status shared by the application and the ports.
 *
 * The application (firmware/app) sees CAN only through these two types: frames come in through
 * pcw_app_rx_push(), go out through pcw_app_tx_pop(), and the port reports the controller's health
 * with pcw_app_set_bus_status(). The shape of the status follows Zephyr's CAN API
 * (include/zephyr/drivers/can.h): a controller state, the two error counters of ISO 11898-1, and
 * statistics counters.
 */
#ifndef PCW_CAN_TYPES_H
#define PCW_CAN_TYPES_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Classic CAN payload size. */
#define PCW_CAN_MAX_DLEN 8u

/* pcw_can_frame_t.flags */
#define PCW_CAN_FLAG_EXT 0x01u /* 29-bit identifier (the protocol only uses 11-bit IDs) */
#define PCW_CAN_FLAG_RTR 0x02u /* remote frame */
#define PCW_CAN_FLAG_ERR 0x04u /* error frame reported by the controller (never queued for TX) */

/* Largest 11-bit identifier. */
#define PCW_CAN_STD_ID_MAX 0x7FFu

/* CAN controllers the application uses; frames carry theirs. 0 is the protocol bus (host,
 * simulator, and the native drives); 1 the drive bus of CiA 402 (CANopen) drives, whose
 * identifiers (SYNC 0x080, EMCY 0x081.., TIME 0x100) collide with the protocol's. */
#define PCW_CAN_BUS_PROTOCOL 0u
#define PCW_CAN_BUS_DRIVES 1u
#define PCW_CAN_BUSES 2u

typedef struct {
    uint32_t id;                     /* 11-bit (or 29-bit with PCW_CAN_FLAG_EXT) identifier */
    uint8_t len;                     /* payload length, 0..8 */
    uint8_t flags;                   /* PCW_CAN_FLAG_* */
    uint8_t bus;                     /* which controller it came in on / goes out on, 0.. */
    uint8_t data[PCW_CAN_MAX_DLEN];  /* payload; bytes at and past len are don't-care */
} pcw_can_frame_t;

/* Controller state (ISO 11898-1 fault confinement), plus "stopped" (controller not started). */
typedef enum {
    PCW_CAN_STATE_ERROR_ACTIVE = 0, /* TEC and REC < 96: normal */
    PCW_CAN_STATE_ERROR_WARNING = 1, /* TEC or REC >= 96 */
    PCW_CAN_STATE_ERROR_PASSIVE = 2, /* TEC or REC >= 128: sends passive error flags only */
    PCW_CAN_STATE_BUS_OFF = 3,       /* TEC > 255: no longer on the bus until recovery */
    PCW_CAN_STATE_STOPPED = 4        /* controller stopped or not initialised */
} pcw_can_state_t;

typedef struct {
    pcw_can_state_t state;
    uint8_t tx_err_cnt;     /* transmit error counter (saturated at 255) */
    uint8_t rx_err_cnt;     /* receive error counter (saturated at 255) */
    /* Statistics since start; all wrap modulo 2^32. */
    uint32_t bit_errors;    /* bit errors (dominant/recessive mismatch) */
    uint32_t stuff_errors;  /* bit-stuffing violations */
    uint32_t form_errors;   /* fixed-form field violations */
    uint32_t ack_errors;    /* no acknowledgement (e.g. alone on the bus) */
    uint32_t crc_errors;    /* CAN-level CRC mismatches (not the protocol's E2E CRC) */
    uint32_t rx_overruns;   /* frames lost by the controller or the driver on receive */
    uint32_t tx_overruns;   /* frames the port could not queue for transmission */
    uint32_t bus_off_count; /* times the controller entered bus-off */
} pcw_can_status_t;

#ifdef __cplusplus
}
#endif

#endif /* PCW_CAN_TYPES_H */
