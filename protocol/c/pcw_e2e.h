/*
 * pcw_e2e.h - end-to-end protection of the pcw CAN protocol (protocol/pcw.dbc): CRC and counter.
 *
 * The rule, the same for every frame of the protocol (see protocol/README.md):
 * - the CRC is the last payload byte, data[len - 1];
 * - the Counter is a 4-bit alive counter in the 4 bits just before it, i.e. the high nibble of
 *   data[len - 2] (DBC start bit 8 * len - 12, Intel order);
 * - CRC = CRC-8/SAE-J1850 (poly 0x1D, init 0xFF, final XOR 0xFF, not reflected) over the 11-bit
 *   identifier as two bytes little-endian (id & 0xFF, id >> 8), then data[0] .. data[len - 2].
 *   Check value: the CRC of the ASCII bytes "123456789" is 0x4B.
 *
 * The receiver follows AUTOSAR E2E profile 1/2's counter check: a delta of 1 is OK, a delta of 0
 * a repetition (rejected), a delta of 2 .. max_delta a tolerated loss of frames (accepted and
 * reported so it can be counted), a larger delta a wrong sequence (rejected; the receiver adopts the
 * new counter, so the sender is not locked out, and optionally rejects sync_count more frames in
 * sequence before it trusts the stream again).
 *
 * Pure portable C11: no I/O, no heap, no globals, single precision nowhere needed. Used by
 * firmware/app and by the simulated drives; pcwproto (Python) implements the same rule and the
 * tests check that both agree.
 */
#ifndef PCW_E2E_H
#define PCW_E2E_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "pcw/pcw_status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PCW_E2E_CRC_POLY 0x1Du
#define PCW_E2E_CRC_INIT 0xFFu
#define PCW_E2E_CRC_XOROUT 0xFFu
#define PCW_E2E_COUNTER_MOD 16u
/* Shortest protected frame: one byte holding the Counter nibble, one CRC byte. */
#define PCW_E2E_MIN_LEN 2u
#define PCW_E2E_MAX_LEN 8u
#define PCW_E2E_MAX_ID 0x7FFu

/* Result of a receive check. Only OK, INITIAL and JUMP accept the frame. */
typedef enum {
    PCW_E2E_CHECK_OK = 0,             /* counter advanced by exactly 1 */
    PCW_E2E_CHECK_INITIAL = 1,        /* first frame after init/reset: accepted, reference set */
    PCW_E2E_CHECK_JUMP = 2,           /* advanced by 2..max_delta: frames lost, accepted */
    PCW_E2E_CHECK_REPEATED = 3,       /* same counter again: stale or duplicated, rejected */
    PCW_E2E_CHECK_WRONG_SEQUENCE = 4, /* advanced by more than max_delta: rejected, resync */
    PCW_E2E_CHECK_SYNC = 5,           /* in sequence, but still resynchronising: rejected */
    PCW_E2E_CHECK_BAD_CRC = 6         /* CRC mismatch: rejected, counter state unchanged */
} pcw_e2e_check_t;

/* Receiver state of one message stream. Caller-owned; initialise with pcw_e2e_rx_init(). */
typedef struct {
    uint8_t max_delta;  /* largest accepted counter delta, 1..15 (1 = no loss tolerated) */
    uint8_t sync_count; /* in-sequence frames rejected after a wrong sequence, 0..15 */
    uint8_t last;       /* counter of the last frame taken as reference */
    uint8_t sync_left;  /* frames still to reject while resynchronising */
    bool have_last;     /* false until the first frame after init/reset */
} pcw_e2e_rx_t;

/* Sender state of one message stream: the counter the next frame gets. */
typedef struct {
    uint8_t counter;
} pcw_e2e_tx_t;

/* CRC-8/SAE-J1850 of len bytes (init and final XOR applied). data may be NULL only if len is 0. */
uint8_t pcw_e2e_crc8(const uint8_t *data, size_t len);

/* CRC-8/SAE-J1850 without init/final XOR, to chain over pieces: start with PCW_E2E_CRC_INIT and
 * XOR the end result with PCW_E2E_CRC_XOROUT. data may be NULL only if len is 0. */
uint8_t pcw_e2e_crc8_update(uint8_t crc, const uint8_t *data, size_t len);

/* The protocol CRC of a frame (ID, then data[0..len-2]); data[len-1] is ignored.
 * PCW_ERR_ARG: NULL pointer, id > 0x7FF, len outside 2..8. */
pcw_status_t pcw_e2e_frame_crc(uint32_t id, const uint8_t *data, uint8_t len, uint8_t *crc);

/* The Counter nibble of a frame. PCW_ERR_ARG as pcw_e2e_frame_crc. */
pcw_status_t pcw_e2e_frame_counter(const uint8_t *data, uint8_t len, uint8_t *counter);

/* Write counter (0..15) into the Counter nibble, then the CRC into the last byte. The other bits
 * of data are left as they are. PCW_ERR_ARG also for counter > 15. */
pcw_status_t pcw_e2e_protect(uint32_t id, uint8_t *data, uint8_t len, uint8_t counter);

/* *crc_ok = whether data[len-1] holds the frame's CRC. PCW_ERR_ARG as pcw_e2e_frame_crc. */
pcw_status_t pcw_e2e_verify(uint32_t id, const uint8_t *data, uint8_t len, bool *crc_ok);

/* Sender: start at counter 0. PCW_ERR_ARG for NULL. */
pcw_status_t pcw_e2e_tx_init(pcw_e2e_tx_t *tx);

/* Sender: protect the frame with the stream's counter, then advance it (mod 16). */
pcw_status_t pcw_e2e_tx_protect(pcw_e2e_tx_t *tx, uint32_t id, uint8_t *data, uint8_t len);

/* Receiver: configure and reset. PCW_ERR_ARG for NULL, max_delta outside 1..15 or
 * sync_count > 15. */
pcw_status_t pcw_e2e_rx_init(pcw_e2e_rx_t *rx, uint8_t max_delta, uint8_t sync_count);

/* Receiver: forget the reference (e.g. after the stream timed out); the next frame is INITIAL. */
pcw_status_t pcw_e2e_rx_reset(pcw_e2e_rx_t *rx);

/* Receiver: judge a counter (the CRC already checked). PCW_ERR_ARG for NULL or counter > 15. */
pcw_status_t pcw_e2e_rx_counter(pcw_e2e_rx_t *rx, uint8_t counter, pcw_e2e_check_t *result);

/* Receiver: check CRC then counter of a whole frame. A bad CRC leaves the state unchanged.
 * PCW_ERR_ARG as pcw_e2e_frame_crc. */
pcw_status_t pcw_e2e_rx_frame(pcw_e2e_rx_t *rx, uint32_t id, const uint8_t *data, uint8_t len,
                              pcw_e2e_check_t *result);

/* Whether a check result accepts the frame (OK, INITIAL, JUMP). */
bool pcw_e2e_check_accepted(pcw_e2e_check_t result);

/* Short constant name of a check result ("OK", "BAD_CRC", ...); "?" if unknown. */
const char *pcw_e2e_check_str(pcw_e2e_check_t result);

#ifdef __cplusplus
}
#endif

#endif /* PCW_E2E_H */
