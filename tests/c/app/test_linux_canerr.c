/*
 * test_linux_canerr.c - SocketCAN error frames -> pcw_can_status_t, without a socket (the host
 * kernel here has no CAN). Frames are built as the kernel's drivers build them
 * (include/uapi/linux/can/error.h).
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>

#include <cmocka.h>
#include <linux/can.h>
#include <linux/can/error.h>

#include "pcw_linux_canerr.h"

static pcw_can_status_t fresh(void)
{
    pcw_can_status_t st;
    assert_int_equal(pcw_linux_canerr_reset(&st), PCW_OK);
    return st;
}

static void test_linux_canerr_rejects_data_frames(void **state)
{
    (void)state;
    pcw_can_status_t st = fresh();
    const uint8_t d[8] = {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};
    assert_int_equal(pcw_linux_canerr_apply(&st, 0x123u | CAN_ERR_BUSOFF, d), PCW_ERR_ARG);
    assert_int_equal(st.state, PCW_CAN_STATE_ERROR_ACTIVE);
    assert_int_equal(st.bus_off_count, 0);
    assert_int_equal(pcw_linux_canerr_apply(NULL, CAN_ERR_FLAG, d), PCW_ERR_ARG);
    assert_int_equal(pcw_linux_canerr_apply(&st, CAN_ERR_FLAG, NULL), PCW_ERR_ARG);
}

static void test_linux_canerr_controller_states(void **state)
{
    (void)state;
    pcw_can_status_t st = fresh();
    uint8_t d[8] = {0};
    d[1] = CAN_ERR_CRTL_TX_WARNING;
    assert_int_equal(pcw_linux_canerr_apply(&st, CAN_ERR_FLAG | CAN_ERR_CRTL, d), PCW_OK);
    assert_int_equal(st.state, PCW_CAN_STATE_ERROR_WARNING);
    d[1] = CAN_ERR_CRTL_RX_PASSIVE;
    assert_int_equal(pcw_linux_canerr_apply(&st, CAN_ERR_FLAG | CAN_ERR_CRTL, d), PCW_OK);
    assert_int_equal(st.state, PCW_CAN_STATE_ERROR_PASSIVE);
    d[1] = CAN_ERR_CRTL_ACTIVE;
    assert_int_equal(pcw_linux_canerr_apply(&st, CAN_ERR_FLAG | CAN_ERR_CRTL, d), PCW_OK);
    assert_int_equal(st.state, PCW_CAN_STATE_ERROR_ACTIVE);
    d[1] = CAN_ERR_CRTL_RX_OVERFLOW | CAN_ERR_CRTL_TX_OVERFLOW;
    assert_int_equal(pcw_linux_canerr_apply(&st, CAN_ERR_FLAG | CAN_ERR_CRTL, d), PCW_OK);
    assert_int_equal(st.rx_overruns, 1);
    assert_int_equal(st.tx_overruns, 1);
    assert_int_equal(st.state, PCW_CAN_STATE_ERROR_ACTIVE);
}

static void test_linux_canerr_bus_off_and_restart(void **state)
{
    (void)state;
    pcw_can_status_t st = fresh();
    uint8_t d[8] = {0};
    assert_int_equal(pcw_linux_canerr_apply(&st, CAN_ERR_FLAG | CAN_ERR_BUSOFF, d), PCW_OK);
    assert_int_equal(st.state, PCW_CAN_STATE_BUS_OFF);
    assert_int_equal(st.bus_off_count, 1);
    /* Repeated bus-off notifications while off count once. */
    assert_int_equal(pcw_linux_canerr_apply(&st, CAN_ERR_FLAG | CAN_ERR_BUSOFF, d), PCW_OK);
    assert_int_equal(st.bus_off_count, 1);
    /* Counters do not lift bus-off; only a restart does. */
    d[6] = 10;
    d[7] = 0;
    assert_int_equal(pcw_linux_canerr_apply(&st, CAN_ERR_FLAG | CAN_ERR_CNT, d), PCW_OK);
    assert_int_equal(st.state, PCW_CAN_STATE_BUS_OFF);
    assert_int_equal(pcw_linux_canerr_apply(&st, CAN_ERR_FLAG | CAN_ERR_RESTARTED, d), PCW_OK);
    assert_int_equal(st.state, PCW_CAN_STATE_ERROR_ACTIVE);
    assert_int_equal(st.tx_err_cnt, 0);
    assert_int_equal(pcw_linux_canerr_apply(&st, CAN_ERR_FLAG | CAN_ERR_BUSOFF, d), PCW_OK);
    assert_int_equal(st.bus_off_count, 2);
}

static void test_linux_canerr_counters_set_state(void **state)
{
    (void)state;
    pcw_can_status_t st = fresh();
    uint8_t d[8] = {0};
    const struct {
        uint8_t tec, rec;
        pcw_can_state_t want;
    } cases[] = {
        {0, 0, PCW_CAN_STATE_ERROR_ACTIVE},    {95, 0, PCW_CAN_STATE_ERROR_ACTIVE},
        {96, 0, PCW_CAN_STATE_ERROR_WARNING},  {0, 96, PCW_CAN_STATE_ERROR_WARNING},
        {127, 0, PCW_CAN_STATE_ERROR_WARNING}, {128, 0, PCW_CAN_STATE_ERROR_PASSIVE},
        {0, 200, PCW_CAN_STATE_ERROR_PASSIVE}, {12, 3, PCW_CAN_STATE_ERROR_ACTIVE},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        d[6] = cases[i].tec;
        d[7] = cases[i].rec;
        assert_int_equal(pcw_linux_canerr_apply(&st, CAN_ERR_FLAG | CAN_ERR_CNT, d), PCW_OK);
        assert_int_equal(st.tx_err_cnt, cases[i].tec);
        assert_int_equal(st.rx_err_cnt, cases[i].rec);
        assert_int_equal(st.state, cases[i].want);
    }
}

static void test_linux_canerr_protocol_and_ack(void **state)
{
    (void)state;
    pcw_can_status_t st = fresh();
    uint8_t d[8] = {0};
    d[2] = CAN_ERR_PROT_BIT0 | CAN_ERR_PROT_STUFF;
    d[3] = CAN_ERR_PROT_LOC_CRC_SEQ;
    assert_int_equal(pcw_linux_canerr_apply(&st, CAN_ERR_FLAG | CAN_ERR_PROT, d), PCW_OK);
    d[2] = CAN_ERR_PROT_FORM;
    d[3] = CAN_ERR_PROT_LOC_EOF;
    assert_int_equal(
        pcw_linux_canerr_apply(&st, CAN_ERR_FLAG | CAN_ERR_PROT | CAN_ERR_ACK, d), PCW_OK);
    assert_int_equal(st.bit_errors, 1);
    assert_int_equal(st.stuff_errors, 1);
    assert_int_equal(st.crc_errors, 1);
    assert_int_equal(st.form_errors, 1);
    assert_int_equal(st.ack_errors, 1);
    assert_int_equal(st.state, PCW_CAN_STATE_ERROR_ACTIVE);
    assert_string_equal(pcw_linux_canerr_state_name(PCW_CAN_STATE_BUS_OFF), "bus-off");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_linux_canerr_rejects_data_frames),
        cmocka_unit_test(test_linux_canerr_controller_states),
        cmocka_unit_test(test_linux_canerr_bus_off_and_restart),
        cmocka_unit_test(test_linux_canerr_counters_set_state),
        cmocka_unit_test(test_linux_canerr_protocol_and_ack),
    };
    return cmocka_run_group_tests_name("linux_canerr", tests, NULL, NULL);
}
