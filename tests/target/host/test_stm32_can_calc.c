/*
 * test_stm32_can_calc.c - host tests of the bxCAN driver's pure parts (cmocka): bit timing from
 * the 42 MHz APB1 clock, and the identifier-list filters built from the DBC's receive list,
 * swept over every 11-bit identifier.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "pcw_rx_ids.h"
#include "pcw_cia402_cfg.h"
#include "pcw_stm32_can_calc.h"

#define APB1_HZ 42000000u

static void check_exact(uint32_t pclk, uint32_t rate, const pcw_stm32_can_timing_t *t)
{
    assert_int_equal(t->tq_per_bit, 1u + t->ts1 + t->ts2);
    assert_int_equal((uint64_t)t->brp * t->tq_per_bit * rate, pclk);
    assert_in_range(t->brp, 1, PCW_STM32_CAN_BRP_MAX);
    assert_in_range(t->ts1, 1, PCW_STM32_CAN_TS1_MAX);
    assert_in_range(t->ts2, 1, PCW_STM32_CAN_TS2_MAX);
    assert_in_range(t->sjw, 1, t->ts2 < 4u ? t->ts2 : 4u);
    /* The register fields decode back to the same numbers (RM0090 CAN_BTR). */
    assert_int_equal((t->btr & 0x3FFu) + 1u, t->brp);
    assert_int_equal(((t->btr >> 16) & 0xFu) + 1u, t->ts1);
    assert_int_equal(((t->btr >> 20) & 0x7u) + 1u, t->ts2);
    assert_int_equal(((t->btr >> 24) & 0x3u) + 1u, t->sjw);
    assert_int_equal(t->btr & 0xC0C0FC00u, 0u); /* reserved bits, LBKM, SILM clear */
}

static void test_can_calc_timing_1m(void **state)
{
    (void)state;
    pcw_stm32_can_timing_t t;
    assert_int_equal(pcw_stm32_can_timing(APB1_HZ, 1000000u, 875u, &t), PCW_OK);
    check_exact(APB1_HZ, 1000000u, &t);
    /* 14 quanta of 71.4 ns, sample after 12: 85.7 %, the closest exact point to 87.5 %. */
    assert_int_equal(t.brp, 3);
    assert_int_equal(t.ts1, 11);
    assert_int_equal(t.ts2, 2);
    assert_int_equal(t.sjw, 2);
    assert_int_equal(t.sample_permille, 857);
    assert_int_equal(t.btr, 0x011A0002u);
}

static void test_can_calc_timing_500k(void **state)
{
    (void)state;
    pcw_stm32_can_timing_t t;
    assert_int_equal(pcw_stm32_can_timing(APB1_HZ, 500000u, 875u, &t), PCW_OK);
    check_exact(APB1_HZ, 500000u, &t);
    assert_int_equal(t.brp, 6);
    assert_int_equal(t.tq_per_bit, 14);
    assert_int_equal(t.sample_permille, 857);
    assert_int_equal(t.btr, 0x011A0005u);
}

/* Every timing found is exact and no other exact timing has a closer sample point. */
static void test_can_calc_timing_is_best(void **state)
{
    (void)state;
    static const uint32_t rates[] = {1000000u, 800000u, 500000u, 250000u, 125000u, 100000u,
                                     50000u, 20000u, 10000u};
    for (size_t r = 0; r < sizeof rates / sizeof rates[0]; ++r) {
        pcw_stm32_can_timing_t t;
        const pcw_status_t rc = pcw_stm32_can_timing(APB1_HZ, rates[r], 875u, &t);
        if (rc == PCW_ERR_INFEASIBLE) {
            /* Then truly no quantum count 8..25 divides the clock. */
            for (uint32_t n = 8u; n <= 25u; ++n) {
                assert_true(APB1_HZ % (rates[r] * n) != 0u || APB1_HZ / (rates[r] * n) > 1024u);
            }
            continue;
        }
        assert_int_equal(rc, PCW_OK);
        check_exact(APB1_HZ, rates[r], &t);
        const int err = t.sample_permille > 875 ? t.sample_permille - 875 : 875 - t.sample_permille;
        for (uint32_t n = 8u; n <= 25u; ++n) {
            if (APB1_HZ % (rates[r] * n) != 0u || APB1_HZ / (rates[r] * n) > 1024u) {
                continue;
            }
            for (uint32_t ts2 = 1u; ts2 <= 8u; ++ts2) {
                const uint32_t ts1 = n - 1u - ts2;
                if (ts1 < 1u || ts1 > 16u) {
                    continue;
                }
                const int sp = (int)((1000u * (1u + ts1) + n / 2u) / n);
                const int e2 = sp > 875 ? sp - 875 : 875 - sp;
                assert_true(e2 >= err);
            }
        }
    }
}

static void test_can_calc_timing_rejects(void **state)
{
    (void)state;
    pcw_stm32_can_timing_t t;
    assert_int_equal(pcw_stm32_can_timing(APB1_HZ, 0u, 875u, &t), PCW_ERR_ARG);
    assert_int_equal(pcw_stm32_can_timing(APB1_HZ, 1000000u, 875u, NULL), PCW_ERR_ARG);
    assert_int_equal(pcw_stm32_can_timing(APB1_HZ, 1000000u, 1000u, &t), PCW_ERR_ARG);
    /* 42 MHz is not a multiple of 8..25 quanta at 999 999 bit/s. */
    assert_int_equal(pcw_stm32_can_timing(APB1_HZ, 999999u, 875u, &t), PCW_ERR_INFEASIBLE);
    /* 6 MHz cannot make 8 quanta per bit at 1 Mbit/s. */
    assert_int_equal(pcw_stm32_can_timing(6000000u, 1000000u, 875u, &t), PCW_ERR_INFEASIBLE);
}

static const uint16_t k_ids[PCW_RX_ID_COUNT] = PCW_RX_IDS;
static const uint8_t k_fifos[PCW_RX_ID_COUNT] = PCW_RX_FIFOS;

/* CAN2, the drive bus of CiA 402 drives (build/gen/pcw_cia402_cfg.h from drives.toml) */
static const uint16_t k_drv_ids[PCW_CIA402_RX_ID_COUNT] = PCW_CIA402_RX_IDS;
static const uint8_t k_drv_fifos[PCW_CIA402_RX_ID_COUNT] = PCW_CIA402_RX_FIFOS;

/* 0 when the filters accept exactly ids[0..n-1] with the right FIFO, else the first bad ID + 1. */
static uint32_t sweep_list(const pcw_stm32_can_filters_t *f, const uint16_t *ids,
                           const uint8_t *fifos, size_t n)
{
    for (uint32_t id = 0u; id <= 0x7FFu; ++id) {
        int want = -1;
        for (size_t k = 0; k < n; ++k) {
            if (ids[k] == id) {
                want = fifos[k];
            }
        }
        uint8_t fifo = 0xFFu;
        const pcw_status_t rc = pcw_stm32_can_filters_match(f, (uint16_t)id, &fifo);
        if (want < 0 ? rc != PCW_ERR_RANGE : (rc != PCW_OK || fifo != (uint8_t)want)) {
            return id + 1u;
        }
    }
    return 0u;
}

static uint32_t sweep(const pcw_stm32_can_filters_t *f)
{
    return sweep_list(f, k_ids, k_fifos, PCW_RX_ID_COUNT);
}

/* CAN2's banks (14..27 on the chip, 0..13 of its plan) take the drive bus's IDs: the TPDOs into
 * FIFO 0, heartbeats, EMCY and SDO answers into FIFO 1, nothing else (SYNC, RPDOs, host IDs). */
static void test_can_calc_filters_drive_bus_sweep(void **state)
{
    (void)state;
    pcw_stm32_can_filters_t f;
    assert_int_equal(pcw_stm32_can_filters(k_drv_ids, k_drv_fifos, PCW_CIA402_RX_ID_COUNT, &f),
                     PCW_OK);
    assert_true(f.n_banks <= PCW_STM32_CAN_BANKS);
    assert_int_equal(sweep_list(&f, k_drv_ids, k_drv_fifos, PCW_CIA402_RX_ID_COUNT), 0u);
    uint8_t fifo = 0xFFu;
    assert_int_equal(pcw_stm32_can_filters_match(&f, 0x080u, &fifo), PCW_ERR_RANGE); /* SYNC */
    assert_int_equal(pcw_stm32_can_filters_match(&f, PCW_CIA402_TPDO1_COB + 1u, &fifo), PCW_OK);
    assert_int_equal(fifo, 0u);
    assert_int_equal(pcw_stm32_can_filters_match(&f, PCW_CIA402_COB_HEARTBEAT + 1u, &fifo), PCW_OK);
    assert_int_equal(fifo, 1u);
}

static void test_can_calc_filters_dbc_sweep(void **state)
{
    (void)state;
    pcw_stm32_can_filters_t f;
    assert_int_equal(pcw_stm32_can_filters(k_ids, k_fifos, PCW_RX_ID_COUNT, &f), PCW_OK);
    size_t n0 = 0u, n1 = 0u;
    for (size_t k = 0; k < PCW_RX_ID_COUNT; ++k) {
        n0 += k_fifos[k] == 0u;
        n1 += k_fifos[k] == 1u;
    }
    assert_int_equal(f.n_banks, (n0 + 3u) / 4u + (n1 + 3u) / 4u);
    assert_int_equal(sweep(&f), 0u);
}

/* The sweep is able to fail: a corrupted entry or a wrong FIFO is caught. */
static void test_can_calc_filters_sweep_catches_faults(void **state)
{
    (void)state;
    pcw_stm32_can_filters_t f;
    assert_int_equal(pcw_stm32_can_filters(k_ids, k_fifos, PCW_RX_ID_COUNT, &f), PCW_OK);
    pcw_stm32_can_filters_t bad = f;
    bad.bank[0].fr1 ^= 1u << 5; /* one ID bit of the first entry */
    assert_int_not_equal(sweep(&bad), 0u);
    bad = f;
    bad.bank[0].fifo ^= 1u;
    assert_int_not_equal(sweep(&bad), 0u);
    bad = f;
    bad.n_banks = (uint8_t)(f.n_banks - 1u);
    assert_int_not_equal(sweep(&bad), 0u);
}

static void test_can_calc_filters_rejects(void **state)
{
    (void)state;
    pcw_stm32_can_filters_t f;
    uint16_t ids[57];
    uint8_t fifos[57] = {0};
    for (uint16_t k = 0; k < 57u; ++k) {
        ids[k] = (uint16_t)(0x100u + k);
    }
    /* 56 IDs fill the 14 banks of CAN1; 57 do not fit. */
    assert_int_equal(pcw_stm32_can_filters(ids, fifos, 56u, &f), PCW_OK);
    assert_int_equal(f.n_banks, 14);
    assert_int_equal(pcw_stm32_can_filters(ids, fifos, 57u, &f), PCW_ERR_RANGE);
    ids[3] = 0x800u;
    assert_int_equal(pcw_stm32_can_filters(ids, fifos, 4u, &f), PCW_ERR_ARG);
    ids[3] = 0x7FFu;
    fifos[2] = 2u;
    assert_int_equal(pcw_stm32_can_filters(ids, fifos, 4u, &f), PCW_ERR_ARG);
    assert_int_equal(pcw_stm32_can_filters(NULL, fifos, 4u, &f), PCW_ERR_ARG);
    assert_int_equal(pcw_stm32_can_filters(ids, fifos, 4u, NULL), PCW_ERR_ARG);
    /* An empty list is valid and accepts nothing. */
    assert_int_equal(pcw_stm32_can_filters(NULL, NULL, 0u, &f), PCW_OK);
    uint8_t q;
    assert_int_equal(pcw_stm32_can_filters_match(&f, 0x010u, &q), PCW_ERR_RANGE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_can_calc_timing_1m),
        cmocka_unit_test(test_can_calc_timing_500k),
        cmocka_unit_test(test_can_calc_timing_is_best),
        cmocka_unit_test(test_can_calc_timing_rejects),
        cmocka_unit_test(test_can_calc_filters_dbc_sweep),
        cmocka_unit_test(test_can_calc_filters_drive_bus_sweep),
        cmocka_unit_test(test_can_calc_filters_sweep_catches_faults),
        cmocka_unit_test(test_can_calc_filters_rejects),
    };
    return cmocka_run_group_tests_name("stm32_can_calc", tests, NULL, NULL);
}
