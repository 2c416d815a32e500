/*
 * pcw_app_queue.c - lock-free SPSC queues (see pcw_app_queue.h).
 *
 * Ordering: the producer writes the slot, then publishes head with release; the consumer reads
 * head with acquire before reading the slot, and publishes tail with release after copying it out,
 * so the producer never overwrites a slot still being read. On a single-core Cortex-M the atomics
 * compile to plain loads/stores plus barriers; 32-bit atomics are lock-free on every target we use.
 */
#include "pcw/pcw_app_queue.h"

#include <stddef.h>

#define RX_MASK (PCW_CFG_APP_RX_RING_LEN - 1u)
#define TX_MASK (PCW_CFG_APP_TX_QUEUE_LEN - 1u)

void pcw_app_rx_ring_init(pcw_app_rx_ring_t *ring)
{
    atomic_init(&ring->head, 0u);
    atomic_init(&ring->tail, 0u);
    atomic_init(&ring->overflows, 0u);
}

bool pcw_app_rx_ring_put(pcw_app_rx_ring_t *ring, const pcw_can_frame_t *frame, uint64_t rx_us)
{
    const uint32_t head = (uint32_t)atomic_load_explicit(&ring->head, memory_order_relaxed);
    const uint32_t tail = (uint32_t)atomic_load_explicit(&ring->tail, memory_order_acquire);
    if ((uint32_t)(head - tail) >= PCW_CFG_APP_RX_RING_LEN) {
        atomic_fetch_add_explicit(&ring->overflows, 1u, memory_order_relaxed);
        return false;
    }
    pcw_app_rx_slot_t *s = &ring->slot[head & RX_MASK];
    s->frame = *frame;
    s->rx_us = rx_us;
    atomic_store_explicit(&ring->head, head + 1u, memory_order_release);
    return true;
}

bool pcw_app_rx_ring_get(pcw_app_rx_ring_t *ring, pcw_app_rx_slot_t *out)
{
    const uint32_t tail = (uint32_t)atomic_load_explicit(&ring->tail, memory_order_relaxed);
    const uint32_t head = (uint32_t)atomic_load_explicit(&ring->head, memory_order_acquire);
    if (head == tail) {
        return false;
    }
    *out = ring->slot[tail & RX_MASK];
    atomic_store_explicit(&ring->tail, tail + 1u, memory_order_release);
    return true;
}

uint32_t pcw_app_rx_ring_fill(const pcw_app_rx_ring_t *ring)
{
    const uint32_t head = (uint32_t)atomic_load_explicit(&ring->head, memory_order_acquire);
    const uint32_t tail = (uint32_t)atomic_load_explicit(&ring->tail, memory_order_acquire);
    return head - tail;
}

void pcw_app_tx_queue_init(pcw_app_tx_queue_t *q)
{
    atomic_init(&q->head, 0u);
    atomic_init(&q->tail, 0u);
    q->overflows = 0u;
}

bool pcw_app_tx_queue_put(pcw_app_tx_queue_t *q, const pcw_can_frame_t *frame)
{
    const uint32_t head = (uint32_t)atomic_load_explicit(&q->head, memory_order_relaxed);
    const uint32_t tail = (uint32_t)atomic_load_explicit(&q->tail, memory_order_acquire);
    if ((uint32_t)(head - tail) >= PCW_CFG_APP_TX_QUEUE_LEN) {
        q->overflows++;
        return false;
    }
    q->slot[head & TX_MASK] = *frame;
    atomic_store_explicit(&q->head, head + 1u, memory_order_release);
    return true;
}

bool pcw_app_tx_queue_get(pcw_app_tx_queue_t *q, pcw_can_frame_t *out)
{
    const uint32_t tail = (uint32_t)atomic_load_explicit(&q->tail, memory_order_relaxed);
    const uint32_t head = (uint32_t)atomic_load_explicit(&q->head, memory_order_acquire);
    if (head == tail) {
        return false;
    }
    *out = q->slot[tail & TX_MASK];
    atomic_store_explicit(&q->tail, tail + 1u, memory_order_release);
    return true;
}

uint32_t pcw_app_tx_queue_free(const pcw_app_tx_queue_t *q)
{
    const uint32_t head = (uint32_t)atomic_load_explicit(&q->head, memory_order_acquire);
    const uint32_t tail = (uint32_t)atomic_load_explicit(&q->tail, memory_order_acquire);
    return PCW_CFG_APP_TX_QUEUE_LEN - (head - tail);
}
