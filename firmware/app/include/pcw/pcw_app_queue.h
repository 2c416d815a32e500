/*
 * pcw_app_queue.h - fixed-size single-producer/single-consumer frame queues.
 *
 * The RX ring is written by the CAN receive path (an ISR on the board, the socket reader on Linux)
 * and read by pcw_app_step(); the TX queue is written by pcw_app_step() and read by the port's send
 * path. Each index is written by one side only and published with release/acquire ordering, so no
 * critical section is needed (the TinyUSB/FreeRTOS stream-buffer pattern). Capacities are powers of
 * two; one slot is never left empty: indices run freely modulo 2^32 and the fill level is
 * head - tail.
 */
#ifndef PCW_APP_QUEUE_H
#define PCW_APP_QUEUE_H

#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>

#include "pcw/pcw_can_types.h"

#ifndef PCW_CFG_APP_RX_RING_LEN
#define PCW_CFG_APP_RX_RING_LEN 64u
#endif
#ifndef PCW_CFG_APP_TX_QUEUE_LEN
#define PCW_CFG_APP_TX_QUEUE_LEN 32u
#endif

_Static_assert((PCW_CFG_APP_RX_RING_LEN & (PCW_CFG_APP_RX_RING_LEN - 1u)) == 0u &&
                   PCW_CFG_APP_RX_RING_LEN >= 8u,
               "PCW_CFG_APP_RX_RING_LEN must be a power of two >= 8");
_Static_assert((PCW_CFG_APP_TX_QUEUE_LEN & (PCW_CFG_APP_TX_QUEUE_LEN - 1u)) == 0u &&
                   PCW_CFG_APP_TX_QUEUE_LEN >= 8u,
               "PCW_CFG_APP_TX_QUEUE_LEN must be a power of two >= 8");

/* One received frame with the time it was received. */
typedef struct {
    pcw_can_frame_t frame;
    uint64_t rx_us;
} pcw_app_rx_slot_t;

typedef struct {
    pcw_app_rx_slot_t slot[PCW_CFG_APP_RX_RING_LEN];
    atomic_uint_least32_t head;      /* written by the producer only */
    atomic_uint_least32_t tail;      /* written by the consumer only */
    atomic_uint_least32_t overflows; /* frames dropped because the ring was full (producer) */
} pcw_app_rx_ring_t;

typedef struct {
    pcw_can_frame_t slot[PCW_CFG_APP_TX_QUEUE_LEN];
    atomic_uint_least32_t head;
    atomic_uint_least32_t tail;
    uint32_t overflows; /* frames not queued because the queue was full (producer side only) */
} pcw_app_tx_queue_t;

void pcw_app_rx_ring_init(pcw_app_rx_ring_t *ring);
/* Producer: false (and overflows + 1) when full. */
bool pcw_app_rx_ring_put(pcw_app_rx_ring_t *ring, const pcw_can_frame_t *frame, uint64_t rx_us);
/* Consumer: false when empty. */
bool pcw_app_rx_ring_get(pcw_app_rx_ring_t *ring, pcw_app_rx_slot_t *out);
uint32_t pcw_app_rx_ring_fill(const pcw_app_rx_ring_t *ring);

void pcw_app_tx_queue_init(pcw_app_tx_queue_t *q);
bool pcw_app_tx_queue_put(pcw_app_tx_queue_t *q, const pcw_can_frame_t *frame);
bool pcw_app_tx_queue_get(pcw_app_tx_queue_t *q, pcw_can_frame_t *out);
uint32_t pcw_app_tx_queue_free(const pcw_app_tx_queue_t *q);

#endif /* PCW_APP_QUEUE_H */
