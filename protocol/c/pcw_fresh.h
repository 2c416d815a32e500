/*
 * pcw_fresh.h - freshness of the host's frames: the session key and the freshness-bound CRC.
 *
 * The rule (protocol/README.md, "Host session and freshness"; pcwproto/fresh.py is the Python
 * side and the tests check that both agree):
 * - key = BootNonce (24 bits) | SessionSeq (16 bits) << 24 | HostNonce (12 bits) << 40, 7 bytes LE;
 * - every frame of a PcwFreshness message carries FV mod 16 in its Counter (FV: a 32-bit count of
 *   the stream's frames in the session, from 0), and its CRC (CRC-8/SAE-J1850, as pcw_e2e.h) covers
 *   the ID (2 bytes LE), the key, the FV (4 bytes LE) and the payload bytes but the CRC;
 * - a receiver expects FV `next` and checks a frame whose counter is d = 0..14 ahead against
 *   FV = next + d (accepted, d frames lost), a counter of next - 1 against FV = next - 1 (a
 *   duplicate), and rejects everything else. It never resynchronises by itself.
 * A frame of another session or an older frame of this one fails the CRC: neither the key nor
 * the FV's high bits are on the wire (AUTOSAR E2E's implicit Data ID, SecOC's truncated freshness
 * value). Without a shared key this protects against replayed and stale frames, not against a
 * node that computes the CRC itself (the threat model is in protocol/README.md).
 *
 * Pure portable C11: no I/O, no heap, no globals.
 */
#ifndef PCW_FRESH_H
#define PCW_FRESH_H

#include <stdbool.h>
#include <stdint.h>

#include "pcw/pcw_status.h"
#include "pcw_e2e.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PCW_FRESH_KEY_LEN 7u
#define PCW_FRESH_BOOT_NONCE_MAX 0xFFFFFFu
#define PCW_FRESH_SEQ_MAX 0xFFFFu
#define PCW_FRESH_HOST_NONCE_MAX 0xFFFu
/* Counter deltas 0..PCW_FRESH_MAX_AHEAD are ahead; 15 is the last accepted frame again. */
#define PCW_FRESH_MAX_AHEAD 14u

typedef struct {
    uint32_t boot_nonce; /* 24 bits */
    uint16_t seq;        /* 16 bits, 0 = no session */
    uint16_t host_nonce; /* 12 bits, 0 = no session */
} pcw_fresh_key_t;

/* The receiving side of one stream in a session. */
typedef struct {
    uint32_t next_fv;
} pcw_fresh_rx_t;

/* The freshness-bound CRC of a frame (data[len-1] is not covered). PCW_ERR_ARG: NULL, id above
 * 0x7FF, len outside 2..8, a key field out of its bits. */
pcw_status_t pcw_fresh_crc(uint32_t id, const pcw_fresh_key_t *key, uint32_t fv,
                           const uint8_t *data, uint8_t len, uint8_t *crc);

/* Write FV mod 16 into the Counter nibble and the bound CRC into the last byte. */
pcw_status_t pcw_fresh_protect(uint32_t id, const pcw_fresh_key_t *key, uint32_t fv,
                               uint8_t *data, uint8_t len);

/* Receiver: a new session (the next frame expected has FV 0). */
pcw_status_t pcw_fresh_rx_init(pcw_fresh_rx_t *rx);

/* Receiver: judge a frame. *result is PCW_E2E_CHECK_OK (in sequence), _JUMP (accepted, *lost
 * frames were skipped), _REPEATED (the last accepted frame again) or _BAD_CRC (anything else:
 * corrupt, of another session, or older than the last accepted frame). Only OK and JUMP move the
 * receiver. *lost (may be NULL) is the number of frames skipped. */
pcw_status_t pcw_fresh_rx_check(pcw_fresh_rx_t *rx, uint32_t id, const pcw_fresh_key_t *key,
                                const uint8_t *data, uint8_t len, pcw_e2e_check_t *result,
                                uint8_t *lost);

#ifdef __cplusplus
}
#endif

#endif /* PCW_FRESH_H */
