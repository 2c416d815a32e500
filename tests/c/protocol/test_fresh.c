/*
 * test_fresh.c - the freshness-bound CRC of protocol/c/pcw_fresh: protect/check round trips, lost
 * frames within the window, duplicates, replays of older frames (also a whole counter cycle
 * later), frames of another session, and argument checks. The agreement with the Python side
 * (pcwproto.fresh) is in tests/python/test_protocol_roundtrip.py.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "pcw_fresh.h"

#define ID 0x010u

static const pcw_fresh_key_t KEY = {0xA5C3E1u, 7u, 0x5A5u};

static void frame(uint32_t fv, const pcw_fresh_key_t *key, uint8_t out[3])
{
    out[0] = 0xD1u;
    out[1] = 0x00u;
    out[2] = 0x00u;
    assert_int_equal(pcw_fresh_protect(ID, key, fv, out, 3), PCW_OK);
}

static pcw_e2e_check_t check(pcw_fresh_rx_t *rx, const pcw_fresh_key_t *key, const uint8_t f[3])
{
    pcw_e2e_check_t c = PCW_E2E_CHECK_OK;
    assert_int_equal(pcw_fresh_rx_check(rx, ID, key, f, 3, &c, NULL), PCW_OK);
    return c;
}

static void test_fresh_in_sequence_and_lost_frames(void **state)
{
    (void)state;
    pcw_fresh_rx_t rx;
    pcw_fresh_rx_init(&rx);
    uint8_t f[3];
    for (uint32_t fv = 0; fv < 100u; fv++) {
        frame(fv, &KEY, f);
        assert_int_equal(check(&rx, &KEY, f), PCW_E2E_CHECK_OK);
    }
    for (uint8_t lost = 1; lost <= PCW_FRESH_MAX_AHEAD; lost++) {
        frame(rx.next_fv + lost, &KEY, f);
        uint8_t n = 0;
        pcw_e2e_check_t c;
        assert_int_equal(pcw_fresh_rx_check(&rx, ID, &KEY, f, 3, &c, &n), PCW_OK);
        assert_int_equal(c, PCW_E2E_CHECK_JUMP);
        assert_int_equal(n, lost);
    }
}

static void test_fresh_duplicate_and_replays(void **state)
{
    (void)state;
    pcw_fresh_rx_t rx;
    pcw_fresh_rx_init(&rx);
    uint8_t old[3];
    uint8_t f[3];
    frame(0, &KEY, old);
    assert_int_equal(check(&rx, &KEY, old), PCW_E2E_CHECK_OK);
    assert_int_equal(check(&rx, &KEY, old), PCW_E2E_CHECK_REPEATED);
    /* every later moment the old frame could be replayed at: never accepted */
    uint32_t refused = 0;
    for (uint32_t fv = 1; fv < 4096u; fv++) {
        pcw_fresh_rx_t probe = rx;
        if (check(&probe, &KEY, old) == PCW_E2E_CHECK_BAD_CRC) {
            refused++;
        }
        frame(fv, &KEY, f);
        assert_int_equal(check(&rx, &KEY, f), PCW_E2E_CHECK_OK);
    }
    /* CRC-8: a replay passes only where the CRC over its claimed freshness value collides, about
     * 1 in 256 of the positions where it gets checked; measured here: 1 of 4095. The receiver's
     * user (the application) closes the session after a few such failures, which bounds the tries
     * (protocol/README.md, threat model). */
    print_message("replayed FV 0 at 4095 later positions: %u refused\n", refused);
    assert_true(refused >= 4095u - 4095u / 256u);
}

static void test_fresh_other_session_fails(void **state)
{
    (void)state;
    const pcw_fresh_key_t other[] = {
        {KEY.boot_nonce ^ 1u, KEY.seq, KEY.host_nonce},
        {KEY.boot_nonce, (uint16_t)(KEY.seq + 1u), KEY.host_nonce},
        {KEY.boot_nonce, KEY.seq, (uint16_t)(KEY.host_nonce ^ 0x800u)},
    };
    for (size_t k = 0; k < 3; k++) {
        pcw_fresh_rx_t rx;
        pcw_fresh_rx_init(&rx);
        uint8_t f[3];
        frame(0, &other[k], f);
        assert_int_equal(check(&rx, &KEY, f), PCW_E2E_CHECK_BAD_CRC);
        assert_int_equal(rx.next_fv, 0u); /* a refused frame moves nothing */
    }
}

static void test_fresh_arguments(void **state)
{
    (void)state;
    uint8_t f[8] = {0};
    uint8_t crc = 0;
    const pcw_fresh_key_t bad = {0x1000000u, 0u, 0u};
    assert_int_equal(pcw_fresh_crc(ID, &bad, 0, f, 3, &crc), PCW_ERR_ARG);
    assert_int_equal(pcw_fresh_crc(0x800u, &KEY, 0, f, 3, &crc), PCW_ERR_ARG);
    assert_int_equal(pcw_fresh_crc(ID, &KEY, 0, f, 1, &crc), PCW_ERR_ARG);
    assert_int_equal(pcw_fresh_crc(ID, NULL, 0, f, 3, &crc), PCW_ERR_ARG);
    assert_int_equal(pcw_fresh_protect(ID, &KEY, 0, NULL, 3), PCW_ERR_ARG);
    assert_int_equal(pcw_fresh_rx_init(NULL), PCW_ERR_ARG);
    pcw_fresh_rx_t rx;
    pcw_fresh_rx_init(&rx);
    assert_int_equal(pcw_fresh_rx_check(&rx, ID, &KEY, f, 3, NULL, NULL), PCW_ERR_ARG);
}

/* protocol/README.md's worked example (also a vector of the Python tests). */
static void test_fresh_readme_worked_example(void **state)
{
    (void)state;
    const pcw_fresh_key_t key = {0x51A51Au, 1u, 0x123u};
    uint8_t hb[2] = {0u, 0u};
    assert_int_equal(pcw_fresh_protect(0x080u, &key, 0u, hb, 2), PCW_OK);
    assert_int_equal(hb[0], 0x00u);
    assert_int_equal(hb[1], 0x30u);
    assert_int_equal(pcw_fresh_protect(0x080u, &key, 17u, hb, 2), PCW_OK);
    assert_int_equal(hb[0], 0x10u);
    assert_int_equal(hb[1], 0x79u);
    uint8_t cmd[3] = {0xD1u, 0x00u, 0x00u};
    assert_int_equal(pcw_fresh_protect(0x010u, &key, 0u, cmd, 3), PCW_OK);
    assert_int_equal(cmd[2], 0xF1u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fresh_in_sequence_and_lost_frames),
        cmocka_unit_test(test_fresh_duplicate_and_replays),
        cmocka_unit_test(test_fresh_other_session_fails),
        cmocka_unit_test(test_fresh_arguments),
        cmocka_unit_test(test_fresh_readme_worked_example),
    };
    return cmocka_run_group_tests_name("fresh", tests, NULL, NULL);
}
