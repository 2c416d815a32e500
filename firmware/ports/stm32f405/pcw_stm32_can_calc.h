/*
 * pcw_stm32_can_calc.h - pure computations of the bxCAN driver: bit timing and acceptance
 * filters. No register access, so they are unit-tested on the host (tests/target/host).
 */
#ifndef PCW_STM32_CAN_CALC_H
#define PCW_STM32_CAN_CALC_H

#include <stddef.h>
#include <stdint.h>

#include "pcw/pcw_types.h"

/* bxCAN limits, RM0090 §32.7.7 and CAN_BTR §32.9.2. */
#define PCW_STM32_CAN_BRP_MAX 1024u
#define PCW_STM32_CAN_TS1_MAX 16u
#define PCW_STM32_CAN_TS2_MAX 8u
#define PCW_STM32_CAN_SJW_MAX 4u
/* CAN1 owns filter banks 0..13 with the reset value of CAN2SB (14). */
#define PCW_STM32_CAN_BANKS 14u
/* In 16-bit identifier-list mode a bank holds four standard IDs. */
#define PCW_STM32_CAN_IDS_PER_BANK 4u

typedef struct {
    uint16_t brp;          /* baud-rate prescaler, 1..1024 (register holds brp - 1) */
    uint8_t ts1;           /* time quanta in segment 1 (prop + phase 1), 1..16 */
    uint8_t ts2;           /* time quanta in phase segment 2, 1..8 */
    uint8_t sjw;           /* resynchronisation jump width, 1..4 */
    uint8_t tq_per_bit;    /* 1 + ts1 + ts2 */
    uint16_t sample_permille; /* sample point, per mille of the bit */
    uint32_t btr;          /* CAN_BTR value (normal mode: LBKM = SILM = 0) */
} pcw_stm32_can_timing_t;

/*
 * Exact bit timing for `bitrate` from the CAN kernel clock `pclk_hz`: the bit must be an integer
 * number of quanta (8..25) of an integer prescaler; among those, the sample point closest to
 * `sample_permille` wins, ties going to more quanta per bit (finer resynchronisation).
 * SJW = min(ts2, 4). PCW_ERR_ARG for a zero rate or NULL; PCW_ERR_INFEASIBLE if no exact timing
 * exists.
 */
pcw_status_t pcw_stm32_can_timing(uint32_t pclk_hz, uint32_t bitrate, uint16_t sample_permille,
                                  pcw_stm32_can_timing_t *out);

typedef struct {
    uint32_t fr1;  /* CAN_FiR1: two 16-bit list entries */
    uint32_t fr2;  /* CAN_FiR2: two more */
    uint8_t fifo;  /* 0 or 1 */
} pcw_stm32_can_bank_t;

typedef struct {
    uint8_t n_banks;
    pcw_stm32_can_bank_t bank[PCW_STM32_CAN_BANKS];
} pcw_stm32_can_filters_t;

/*
 * Identifier-list filters (16-bit scale, data frames with standard IDs only) that accept exactly
 * ids[0..n-1], id k into FIFO fifo[k]. Banks are filled per FIFO, unused slots of a bank repeat
 * the bank's last ID. PCW_ERR_ARG for NULL, an ID above 0x7FF or a FIFO other than 0/1;
 * PCW_ERR_RANGE if more than 14 banks would be needed.
 */
pcw_status_t pcw_stm32_can_filters(const uint16_t *ids, const uint8_t *fifo, size_t n,
                                   pcw_stm32_can_filters_t *out);

/*
 * What the hardware does with a received standard data frame `id` under `f` (RM0090 §32.7.4):
 * PCW_OK with *fifo set if a list entry matches, PCW_ERR_RANGE if the frame is dropped.
 * Used by the tests to sweep every identifier.
 */
pcw_status_t pcw_stm32_can_filters_match(const pcw_stm32_can_filters_t *f, uint16_t id,
                                         uint8_t *fifo);

#endif /* PCW_STM32_CAN_CALC_H */
