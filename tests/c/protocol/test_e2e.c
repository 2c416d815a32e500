/*
 * test_e2e.c - CRC-8/SAE-J1850 and the alive-counter receiver of protocol/c/pcw_e2e.
 *
 * CRC vectors: the catalogue check value ("123456789" -> 0x4B) and the SAE J1850 examples of the
 * AUTOSAR CRC library specification; frame vectors are the worked examples of protocol/README.md.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "pcw_e2e.h"

typedef struct {
    uint8_t data[9];
    size_t len;
    uint8_t crc;
} crc_vector_t;

static void test_e2e_crc8_known_vectors(void **state)
{
    (void)state;
    static const crc_vector_t vectors[] = {
        {{'1', '2', '3', '4', '5', '6', '7', '8', '9'}, 9u, 0x4Bu},
        {{0x00u, 0x00u, 0x00u, 0x00u}, 4u, 0x59u},
        {{0xF2u, 0x01u, 0x83u}, 3u, 0x37u},
        {{0x0Fu, 0xAAu, 0x00u, 0x55u}, 4u, 0x79u},
        {{0x00u, 0xFFu, 0x55u, 0x11u}, 4u, 0xB8u},
        {{0x33u, 0x22u, 0x55u, 0xAAu, 0xBBu, 0xCCu, 0xDDu, 0xEEu, 0xFFu}, 9u, 0xCBu},
        {{0x92u, 0x6Bu, 0x55u}, 3u, 0x8Cu},
        {{0xFFu, 0xFFu, 0xFFu, 0xFFu}, 4u, 0x74u},
        {{0}, 0u, 0x00u},
    };
    for (size_t i = 0; i < sizeof vectors / sizeof vectors[0]; ++i) {
        assert_int_equal(pcw_e2e_crc8(vectors[i].data, vectors[i].len), vectors[i].crc);
    }
    assert_int_equal(pcw_e2e_crc8(NULL, 0u), 0x00u);
}

static void test_e2e_crc8_update_chains(void **state)
{
    (void)state;
    const uint8_t msg[9] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
    uint8_t c = PCW_E2E_CRC_INIT;
    c = pcw_e2e_crc8_update(c, msg, 4u);
    c = pcw_e2e_crc8_update(c, &msg[4], 5u);
    assert_int_equal(c ^ PCW_E2E_CRC_XOROUT, 0x4Bu);
}

/* protocol/README.md's worked example: HostHeartbeat, ID 0x080, Counter 3. */
static void test_e2e_frame_heartbeat_example(void **state)
{
    (void)state;
    uint8_t data[2] = {0u, 0u};
    assert_int_equal(pcw_e2e_protect(0x080u, data, 2u, 3u), PCW_OK);
    assert_int_equal(data[0], 0x30u);
    assert_int_equal(data[1], 0x7Bu);
    bool ok = false;
    assert_int_equal(pcw_e2e_verify(0x080u, data, 2u, &ok), PCW_OK);
    assert_true(ok);
}

/* The CRC covers the ID, so the same payload under another ID must fail. */
static void test_e2e_frame_crc_covers_id_and_every_bit(void **state)
{
    (void)state;
    uint8_t data[8] = {0x11u, 0x22u, 0x33u, 0x44u, 0x55u, 0x66u, 0x07u, 0u};
    assert_int_equal(pcw_e2e_protect(0x100u, data, 8u, 9u), PCW_OK);
    assert_int_equal(data[6], 0x97u); /* low nibble kept, counter in the high nibble */
    const uint8_t id_le[2] = {0x00u, 0x01u};
    uint8_t expect = pcw_e2e_crc8_update(PCW_E2E_CRC_INIT, id_le, 2u);
    expect = (uint8_t)(pcw_e2e_crc8_update(expect, data, 7u) ^ PCW_E2E_CRC_XOROUT);
    assert_int_equal(data[7], expect);

    bool ok = true;
    assert_int_equal(pcw_e2e_verify(0x101u, data, 8u, &ok), PCW_OK);
    assert_false(ok);
    for (unsigned byte = 0; byte < 8u; ++byte) {
        for (unsigned bit = 0; bit < 8u; ++bit) {
            uint8_t bad[8];
            memcpy(bad, data, sizeof bad);
            bad[byte] = (uint8_t)(bad[byte] ^ (1u << bit));
            ok = true;
            assert_int_equal(pcw_e2e_verify(0x100u, bad, 8u, &ok), PCW_OK);
            assert_false(ok);
        }
    }
}

static void test_e2e_bad_arguments(void **state)
{
    (void)state;
    uint8_t data[8] = {0};
    uint8_t crc = 0u;
    uint8_t counter = 0u;
    bool ok = false;
    pcw_e2e_rx_t rx;
    pcw_e2e_tx_t tx;
    pcw_e2e_check_t res = PCW_E2E_CHECK_OK;
    assert_int_equal(pcw_e2e_frame_crc(0x800u, data, 8u, &crc), PCW_ERR_ARG);
    assert_int_equal(pcw_e2e_frame_crc(0x7FFu, data, 1u, &crc), PCW_ERR_ARG);
    assert_int_equal(pcw_e2e_frame_crc(0x7FFu, data, 9u, &crc), PCW_ERR_ARG);
    assert_int_equal(pcw_e2e_frame_crc(0x7FFu, NULL, 8u, &crc), PCW_ERR_ARG);
    assert_int_equal(pcw_e2e_frame_crc(0x7FFu, data, 8u, NULL), PCW_ERR_ARG);
    assert_int_equal(pcw_e2e_frame_crc(0x7FFu, data, 2u, &crc), PCW_OK);
    assert_int_equal(pcw_e2e_frame_counter(data, 1u, &counter), PCW_ERR_ARG);
    assert_int_equal(pcw_e2e_frame_counter(data, 8u, NULL), PCW_ERR_ARG);
    assert_int_equal(pcw_e2e_protect(0x10u, data, 3u, 16u), PCW_ERR_ARG);
    assert_int_equal(pcw_e2e_verify(0x10u, data, 3u, NULL), PCW_ERR_ARG);
    assert_int_equal(pcw_e2e_tx_init(NULL), PCW_ERR_ARG);
    assert_int_equal(pcw_e2e_tx_protect(NULL, 0x10u, data, 3u), PCW_ERR_ARG);
    assert_int_equal(pcw_e2e_tx_init(&tx), PCW_OK);
    assert_int_equal(pcw_e2e_tx_protect(&tx, 0x10u, data, 0u), PCW_ERR_ARG);
    assert_int_equal(tx.counter, 0u); /* a failed protect does not consume a counter */
    assert_int_equal(pcw_e2e_rx_init(NULL, 2u, 0u), PCW_ERR_ARG);
    assert_int_equal(pcw_e2e_rx_init(&rx, 0u, 0u), PCW_ERR_ARG);
    assert_int_equal(pcw_e2e_rx_init(&rx, 16u, 0u), PCW_ERR_ARG);
    assert_int_equal(pcw_e2e_rx_init(&rx, 2u, 16u), PCW_ERR_ARG);
    assert_int_equal(pcw_e2e_rx_init(&rx, 15u, 15u), PCW_OK);
    assert_int_equal(pcw_e2e_rx_counter(&rx, 16u, &res), PCW_ERR_ARG);
    assert_int_equal(pcw_e2e_rx_counter(&rx, 1u, NULL), PCW_ERR_ARG);
    assert_int_equal(pcw_e2e_rx_reset(NULL), PCW_ERR_ARG);
    assert_int_equal(pcw_e2e_rx_frame(&rx, 0x10u, data, 1u, &res), PCW_ERR_ARG);
    (void)ok;
}

static pcw_e2e_check_t rx_feed(pcw_e2e_rx_t *rx, unsigned counter)
{
    pcw_e2e_check_t res = PCW_E2E_CHECK_BAD_CRC;
    assert_int_equal(pcw_e2e_rx_counter(rx, (uint8_t)(counter % 16u), &res), PCW_OK);
    return res;
}

static void test_e2e_rx_sequence_and_wrap(void **state)
{
    (void)state;
    pcw_e2e_rx_t rx;
    assert_int_equal(pcw_e2e_rx_init(&rx, 1u, 0u), PCW_OK);
    assert_int_equal(rx_feed(&rx, 14u), PCW_E2E_CHECK_INITIAL);
    for (unsigned c = 15u; c < 15u + 40u; ++c) { /* wraps 15 -> 0 twice */
        assert_int_equal(rx_feed(&rx, c), PCW_E2E_CHECK_OK);
    }
}

static void test_e2e_rx_repeat_rejected(void **state)
{
    (void)state;
    pcw_e2e_rx_t rx;
    assert_int_equal(pcw_e2e_rx_init(&rx, 3u, 0u), PCW_OK);
    assert_int_equal(rx_feed(&rx, 5u), PCW_E2E_CHECK_INITIAL);
    assert_int_equal(rx_feed(&rx, 5u), PCW_E2E_CHECK_REPEATED);
    assert_int_equal(rx_feed(&rx, 5u), PCW_E2E_CHECK_REPEATED);
    assert_false(pcw_e2e_check_accepted(PCW_E2E_CHECK_REPEATED));
    assert_int_equal(rx_feed(&rx, 6u), PCW_E2E_CHECK_OK);
}

static void test_e2e_rx_jump_within_tolerance_accepted(void **state)
{
    (void)state;
    pcw_e2e_rx_t rx;
    assert_int_equal(pcw_e2e_rx_init(&rx, 3u, 0u), PCW_OK); /* up to 2 lost frames */
    assert_int_equal(rx_feed(&rx, 0u), PCW_E2E_CHECK_INITIAL);
    assert_int_equal(rx_feed(&rx, 2u), PCW_E2E_CHECK_JUMP);  /* one lost */
    assert_int_equal(rx_feed(&rx, 5u), PCW_E2E_CHECK_JUMP);  /* two lost: the limit */
    assert_true(pcw_e2e_check_accepted(PCW_E2E_CHECK_JUMP));
    assert_int_equal(rx_feed(&rx, 6u), PCW_E2E_CHECK_OK);
    /* One past the limit. */
    assert_int_equal(rx_feed(&rx, 10u), PCW_E2E_CHECK_WRONG_SEQUENCE);
}

static void test_e2e_rx_big_jump_rejected_then_resync(void **state)
{
    (void)state;
    pcw_e2e_rx_t rx;
    assert_int_equal(pcw_e2e_rx_init(&rx, 2u, 0u), PCW_OK);
    assert_int_equal(rx_feed(&rx, 0u), PCW_E2E_CHECK_INITIAL);
    assert_int_equal(rx_feed(&rx, 8u), PCW_E2E_CHECK_WRONG_SEQUENCE);
    assert_false(pcw_e2e_check_accepted(PCW_E2E_CHECK_WRONG_SEQUENCE));
    assert_int_equal(rx_feed(&rx, 9u), PCW_E2E_CHECK_OK); /* resynchronised */
}

static void test_e2e_rx_sync_count(void **state)
{
    (void)state;
    pcw_e2e_rx_t rx;
    assert_int_equal(pcw_e2e_rx_init(&rx, 2u, 2u), PCW_OK);
    assert_int_equal(rx_feed(&rx, 0u), PCW_E2E_CHECK_INITIAL);
    assert_int_equal(rx_feed(&rx, 7u), PCW_E2E_CHECK_WRONG_SEQUENCE);
    assert_int_equal(rx_feed(&rx, 8u), PCW_E2E_CHECK_SYNC);
    assert_int_equal(rx_feed(&rx, 10u), PCW_E2E_CHECK_SYNC); /* a jump restarts the sync */
    assert_int_equal(rx_feed(&rx, 11u), PCW_E2E_CHECK_SYNC);
    assert_int_equal(rx_feed(&rx, 12u), PCW_E2E_CHECK_SYNC);
    assert_int_equal(rx_feed(&rx, 13u), PCW_E2E_CHECK_OK);
    assert_false(pcw_e2e_check_accepted(PCW_E2E_CHECK_SYNC));
}

static void test_e2e_rx_reset_makes_next_initial(void **state)
{
    (void)state;
    pcw_e2e_rx_t rx;
    assert_int_equal(pcw_e2e_rx_init(&rx, 1u, 0u), PCW_OK);
    assert_int_equal(rx_feed(&rx, 3u), PCW_E2E_CHECK_INITIAL);
    assert_int_equal(pcw_e2e_rx_reset(&rx), PCW_OK);
    assert_int_equal(rx_feed(&rx, 3u), PCW_E2E_CHECK_INITIAL);
}

static void test_e2e_rx_frame_bad_crc_keeps_state(void **state)
{
    (void)state;
    pcw_e2e_tx_t tx;
    pcw_e2e_rx_t rx;
    pcw_e2e_check_t res = PCW_E2E_CHECK_OK;
    uint8_t data[3] = {0x21u, 0u, 0u};
    assert_int_equal(pcw_e2e_tx_init(&tx), PCW_OK);
    assert_int_equal(pcw_e2e_rx_init(&rx, 2u, 0u), PCW_OK);
    for (unsigned i = 0; i < 20u; ++i) {
        assert_int_equal(pcw_e2e_tx_protect(&tx, 0x010u, data, 3u), PCW_OK);
        assert_int_equal(data[1] >> 4, i % 16u);
        if (i == 7u) {
            uint8_t bad[3] = {data[0], data[1], (uint8_t)(data[2] ^ 0x01u)};
            assert_int_equal(pcw_e2e_rx_frame(&rx, 0x010u, bad, 3u, &res), PCW_OK);
            assert_int_equal(res, PCW_E2E_CHECK_BAD_CRC);
        }
        assert_int_equal(pcw_e2e_rx_frame(&rx, 0x010u, data, 3u, &res), PCW_OK);
        assert_int_equal(res, i == 0u ? PCW_E2E_CHECK_INITIAL : PCW_E2E_CHECK_OK);
        /* The same frame again is a replay. */
        assert_int_equal(pcw_e2e_rx_frame(&rx, 0x010u, data, 3u, &res), PCW_OK);
        assert_int_equal(res, PCW_E2E_CHECK_REPEATED);
    }
}

static void test_e2e_check_str(void **state)
{
    (void)state;
    assert_string_equal(pcw_e2e_check_str(PCW_E2E_CHECK_OK), "OK");
    assert_string_equal(pcw_e2e_check_str(PCW_E2E_CHECK_BAD_CRC), "BAD_CRC");
    assert_string_equal(pcw_e2e_check_str(PCW_E2E_CHECK_WRONG_SEQUENCE), "WRONG_SEQUENCE");
    assert_string_equal(pcw_e2e_check_str((pcw_e2e_check_t)99), "?");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_e2e_crc8_known_vectors),
        cmocka_unit_test(test_e2e_crc8_update_chains),
        cmocka_unit_test(test_e2e_frame_heartbeat_example),
        cmocka_unit_test(test_e2e_frame_crc_covers_id_and_every_bit),
        cmocka_unit_test(test_e2e_bad_arguments),
        cmocka_unit_test(test_e2e_rx_sequence_and_wrap),
        cmocka_unit_test(test_e2e_rx_repeat_rejected),
        cmocka_unit_test(test_e2e_rx_jump_within_tolerance_accepted),
        cmocka_unit_test(test_e2e_rx_big_jump_rejected_then_resync),
        cmocka_unit_test(test_e2e_rx_sync_count),
        cmocka_unit_test(test_e2e_rx_reset_makes_next_initial),
        cmocka_unit_test(test_e2e_rx_frame_bad_crc_keeps_state),
        cmocka_unit_test(test_e2e_check_str),
    };
    return cmocka_run_group_tests_name("pcw_e2e", tests, NULL, NULL);
}
