/*
 * test_sil.c - libpcw_sil.so through its exported flat API only (as ctypes sees it): two
 * independent instances, lockstep ticks, frames in and out, status snapshot, parameters.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "pcw_can.h"
#include "pcw_e2e.h"
#include "pcw_wire.h"
#include "pcw_sil.h"

typedef struct {
    void *mem;
    pcw_e2e_tx_t hb, cmd, drv[4];
} inst_t;

static void inst_new(inst_t *in)
{
    memset(in, 0, sizeof *in);
    in->mem = aligned_alloc(16, (pcw_sil_sizeof() + 15u) & ~(size_t)15u);
    assert_non_null(in->mem);
    assert_int_equal(pcw_sil_init(in->mem, pcw_sil_sizeof(), 0, 0), 0);
}

static void send_heartbeat(inst_t *in)
{
    uint8_t b[8];
    struct pcw_can_host_heartbeat_t m = {0};
    pcw_can_host_heartbeat_pack(b, &m, 8);
    pcw_e2e_tx_protect(&in->hb, PCW_CAN_HOST_HEARTBEAT_FRAME_ID, b, 2);
    assert_int_equal(pcw_sil_rx(in->mem, PCW_CAN_HOST_HEARTBEAT_FRAME_ID, b, 2), 0);
}

static void send_drives(inst_t *in)
{
    for (uint32_t i = 0; i < 4; i++) {
        uint8_t b[8];
        struct pcw_can_drive1_state_t m = {0};
        pcw_can_drive1_state_pack(b, &m, 8);
        pcw_e2e_tx_protect(&in->drv[i], PCW_CAN_DRIVE1_STATE_FRAME_ID + i, b, 8);
        assert_int_equal(pcw_sil_rx(in->mem, PCW_CAN_DRIVE1_STATE_FRAME_ID + i, b, 8), 0);
    }
}

static void send_command(inst_t *in, uint8_t cmd)
{
    uint8_t b[8];
    struct pcw_can_host_command_t m = {0};
    m.command = cmd;
    m.scheme = 1;
    m.compensation = 1;
    m.torque_limits = 1;
    pcw_can_host_command_pack(b, &m, 8);
    pcw_e2e_tx_protect(&in->cmd, PCW_CAN_HOST_COMMAND_FRAME_ID, b, 3);
    assert_int_equal(pcw_sil_rx(in->mem, PCW_CAN_HOST_COMMAND_FRAME_ID, b, 3), 0);
}

static uint32_t drain(inst_t *in, uint32_t *drive_cmds)
{
    uint32_t id;
    uint32_t len;
    uint8_t d[8];
    uint32_t n = 0;
    while (pcw_sil_tx_pop(in->mem, &id, d, &len) == 0) {
        bool ok = false;
        assert_int_equal(pcw_e2e_verify(id, d, (uint8_t)len, &ok), PCW_OK);
        assert_true(ok);
        if (id == PCW_CAN_DRIVE_CMD12_FRAME_ID || id == PCW_CAN_DRIVE_CMD34_FRAME_ID) {
            (*drive_cmds)++;
        }
        n++;
    }
    return n;
}

static void test_sil_two_instances(void **state)
{
    (void)state;
    assert_int_equal(pcw_sil_api_version(), PCW_SIL_API_VERSION);
    assert_int_equal(pcw_sil_protocol_version(), PCW_PROTOCOL_VERSION);
    assert_int_equal(pcw_sil_status_sizeof(), sizeof(pcw_sil_status_t));
    inst_t a;
    inst_t b;
    inst_new(&a);
    inst_new(&b);
    uint32_t cmds_a = 0;
    uint32_t cmds_b = 0;
    for (int k = 0; k < 10; k++) {
        send_drives(&a);
        send_heartbeat(&a);
        assert_int_equal(pcw_sil_tick(a.mem), 0);
        drain(&a, &cmds_a);
    }
    send_command(&a, 1); /* ENABLE */
    send_drives(&a);
    assert_int_equal(pcw_sil_tick(a.mem), 0);
    drain(&a, &cmds_a);
    pcw_sil_status_t sa;
    pcw_sil_status_t sb;
    assert_int_equal(pcw_sil_get_status(a.mem, &sa), 0);
    assert_int_equal(pcw_sil_get_status(b.mem, &sb), 0);
    assert_int_equal(sa.state, 2); /* ENABLED */
    assert_int_equal(sa.ticks, 11);
    assert_int_equal(cmds_a, 22);
    assert_int_equal(sa.now_us_lo, 11u * 2000u);
    assert_int_equal(sb.state, 0); /* BOOT: never stepped */
    assert_int_equal(sb.ticks, 0);
    /* b ticks on its own; its drives are missing so ENABLE is refused there. */
    assert_int_equal(pcw_sil_tick(b.mem), 0);
    send_heartbeat(&b);
    send_command(&b, 1);
    assert_int_equal(pcw_sil_tick(b.mem), 0);
    drain(&b, &cmds_b);
    assert_int_equal(pcw_sil_get_status(b.mem, &sb), 0);
    assert_int_equal(sb.state, 1);
    assert_int_equal(sb.rejects[6], 1);
    assert_int_equal(cmds_b, 4);
    /* Parameters: SET refused outside IDLE (a), allowed in IDLE (b). */
    uint32_t i_mu = 0;
    while (strcmp(pcw_sil_param_name(i_mu), "mu") != 0) {
        i_mu++;
    }
    assert_int_equal(pcw_sil_param_set(a.mem, i_mu, 0.5f), 3);
    assert_int_equal(pcw_sil_param_set(b.mem, i_mu, 0.5f), 0);
    float v = 0.0f;
    assert_int_equal(pcw_sil_param_get(b.mem, i_mu, &v), 0);
    assert_true(v == 0.5f);
    assert_int_equal(pcw_sil_param_get(a.mem, i_mu, &v), 0);
    assert_true(v == 0.6f);
    /* Bad arguments. */
    assert_int_equal(pcw_sil_rx(a.mem, 0x800, NULL, 0), 1);
    assert_int_equal(pcw_sil_init(a.mem, 16, 0, 0), 1);
    uint32_t id;
    uint32_t len;
    uint8_t d[8];
    assert_int_equal(pcw_sil_tx_pop(b.mem, &id, d, &len), 7);
    free(a.mem);
    free(b.mem);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sil_two_instances),
    };
    return cmocka_run_group_tests_name("sil", tests, NULL, NULL);
}
