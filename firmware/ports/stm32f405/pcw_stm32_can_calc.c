/*
 * pcw_stm32_can_calc.c - bxCAN bit timing and identifier-list filters (pure, host-testable).
 *
 * References: RM0090 §32.7.7 (bit timing: SYNC_SEG = 1 tq, BS1 = 1..16 tq, BS2 = 1..8 tq,
 *   tq = (BRP + 1) x tPCLK), §32.9.2 CAN_BTR layout (BRP[9:0], TS1[19:16], TS2[22:20],
 *   SJW[25:24], each holding value - 1), §32.7.4 (filter banks, 16-bit identifier list:
 *   STID[10:0] in bits 15:5, RTR bit 4, IDE bit 3, EXID[17:15] bits 2:0).
 */
#include "pcw_stm32_can_calc.h"

#define TQ_MIN 8u
#define TQ_MAX 25u

static uint32_t absdiff(uint32_t a, uint32_t b)
{
    return a > b ? a - b : b - a;
}

pcw_status_t pcw_stm32_can_timing(uint32_t pclk_hz, uint32_t bitrate, uint16_t sample_permille,
                                  pcw_stm32_can_timing_t *out)
{
    if (out == NULL || bitrate == 0u || pclk_hz == 0u || sample_permille == 0u ||
        sample_permille >= 1000u) {
        return PCW_ERR_ARG;
    }
    uint32_t best_err = UINT32_MAX;
    pcw_stm32_can_timing_t best = {0};
    for (uint32_t ntq = TQ_MAX; ntq >= TQ_MIN; --ntq) {
        const uint64_t per_bit = (uint64_t)bitrate * ntq;
        if (pclk_hz % per_bit != 0u) {
            continue;
        }
        const uint64_t brp = pclk_hz / per_bit;
        if (brp < 1u || brp > PCW_STM32_CAN_BRP_MAX) {
            continue;
        }
        for (uint32_t ts2 = 1u; ts2 <= PCW_STM32_CAN_TS2_MAX; ++ts2) {
            const uint32_t ts1 = ntq - 1u - ts2;
            if (ts1 < 1u || ts1 > PCW_STM32_CAN_TS1_MAX) {
                continue;
            }
            const uint32_t sp = (1000u * (1u + ts1) + ntq / 2u) / ntq;
            const uint32_t err = absdiff(sp, sample_permille);
            /* Strictly better only: ntq runs downwards, so ties keep the finer quantum. */
            if (err < best_err) {
                best_err = err;
                best.brp = (uint16_t)brp;
                best.ts1 = (uint8_t)ts1;
                best.ts2 = (uint8_t)ts2;
                best.sjw = (uint8_t)(ts2 < PCW_STM32_CAN_SJW_MAX ? ts2 : PCW_STM32_CAN_SJW_MAX);
                best.tq_per_bit = (uint8_t)ntq;
                best.sample_permille = (uint16_t)sp;
            }
        }
    }
    if (best_err == UINT32_MAX) {
        return PCW_ERR_INFEASIBLE;
    }
    best.btr = ((uint32_t)(best.brp - 1u)) | ((uint32_t)(best.ts1 - 1u) << 16) |
               ((uint32_t)(best.ts2 - 1u) << 20) | ((uint32_t)(best.sjw - 1u) << 24);
    *out = best;
    return PCW_OK;
}

/* 16-bit list entry for a standard data frame: RTR = 0, IDE = 0, EXID = 0. */
static uint32_t entry16(uint16_t id)
{
    return (uint32_t)id << 5;
}

pcw_status_t pcw_stm32_can_filters(const uint16_t *ids, const uint8_t *fifo, size_t n,
                                   pcw_stm32_can_filters_t *out)
{
    if (out == NULL || (n > 0u && (ids == NULL || fifo == NULL))) {
        return PCW_ERR_ARG;
    }
    size_t count[2] = {0u, 0u};
    for (size_t k = 0u; k < n; ++k) {
        if (ids[k] > 0x7FFu || fifo[k] > 1u) {
            return PCW_ERR_ARG;
        }
        ++count[fifo[k]];
    }
    const size_t banks = (count[0] + 3u) / 4u + (count[1] + 3u) / 4u;
    if (banks > PCW_STM32_CAN_BANKS) {
        return PCW_ERR_RANGE;
    }
    pcw_stm32_can_filters_t f = {0};
    for (uint8_t q = 0u; q < 2u; ++q) {
        uint16_t slot[PCW_STM32_CAN_IDS_PER_BANK];
        size_t used = 0u;
        for (size_t k = 0u; k <= n; ++k) {
            const int last = (k == n);
            if (!last && fifo[k] != q) {
                continue;
            }
            if (!last) {
                slot[used++] = ids[k];
            }
            if (used == PCW_STM32_CAN_IDS_PER_BANK || (last && used > 0u)) {
                for (size_t j = used; j < PCW_STM32_CAN_IDS_PER_BANK; ++j) {
                    slot[j] = slot[used - 1u];
                }
                pcw_stm32_can_bank_t *b = &f.bank[f.n_banks++];
                b->fr1 = entry16(slot[0]) | (entry16(slot[1]) << 16);
                b->fr2 = entry16(slot[2]) | (entry16(slot[3]) << 16);
                b->fifo = q;
                used = 0u;
            }
        }
    }
    *out = f;
    return PCW_OK;
}

pcw_status_t pcw_stm32_can_filters_match(const pcw_stm32_can_filters_t *f, uint16_t id,
                                         uint8_t *fifo)
{
    if (f == NULL || fifo == NULL || id > 0x7FFu || f->n_banks > PCW_STM32_CAN_BANKS) {
        return PCW_ERR_ARG;
    }
    /* Received frame as the 16-bit filter sees it: STID in 15:5, RTR, IDE and EXID zero. */
    const uint32_t rx = (uint32_t)id << 5;
    /* The hardware gives list filters priority by bank number (lowest first, §32.7.4). */
    for (uint8_t b = 0u; b < f->n_banks; ++b) {
        const uint32_t e[4] = {f->bank[b].fr1 & 0xFFFFu, f->bank[b].fr1 >> 16,
                               f->bank[b].fr2 & 0xFFFFu, f->bank[b].fr2 >> 16};
        for (unsigned j = 0u; j < 4u; ++j) {
            if (e[j] == rx) {
                *fifo = f->bank[b].fifo;
                return PCW_OK;
            }
        }
    }
    return PCW_ERR_RANGE;
}
