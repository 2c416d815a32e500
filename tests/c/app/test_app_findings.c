/*
 * test_app_findings.c - the findings of issue 9, one test each, against the application through
 * the mock bus. Each of these failed on protocol 1 (measured with tests/python/node_findings.py
 * on the SIL before the change; the numbers are in firmware/app/README.md) and passes now:
 *   1. replay after a silence longer than the host timeout (and within a session, and from a
 *      previous session) is rejected;
 *   2. a masquerading drive (one in-sequence DriveNState per cycle before the real one) faults
 *      MASQUERADE within PCW_APP_SUP_MAX_ERR_VALID + 1 cycles;
 *   3. a 65 rad/s roll rate faults IMPLAUSIBLE in the cycle it arrives; so do a steer angle that
 *      disagrees with the integrated steer rate and an acceleration beyond the torque model;
 *   4. 40 parameter SETs in one cycle: one applied, the rest answered BUSY or counted unanswered,
 *      all of it on the bus (CtrlDiag PARAM and RX pages);
 *   5. kv*dt = 2, an actuator limit of 200 N m, zero gains and a 10 s host timeout are refused
 *      with a reason.
 * Plus what the new mechanisms promise: the torque-rate limit, a second heartbeat sender, the
 * sessionless ESTOP, and who may open a session when.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "app_test_util.h"

static int setup(void **state)
{
    tu_fx_t *fx = tu_new(NULL);
    fx->plant_on = true;
    fx->hb_on = true;
    tu_cycles(fx, 5);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    *state = fx;
    return 0;
}

static int teardown(void **state)
{
    tu_free(*state);
    return 0;
}

typedef struct {
    uint8_t data[8];
    uint8_t len;
} rec_t;

/* ------------------------------------------------------------------- 1. replay ---------- */

static void test_finding_replay_after_silence_rejected(void **state)
{
    tu_fx_t *fx = *state;
    /* A recorded session: heartbeats, ENABLE, a goal, DISABLE, a SET. */
    rec_t hb[3];
    rec_t enable;
    rec_t goal;
    rec_t set;
    fx->hb_on = false; /* the recorded heartbeats are the host's, at their period */
    for (int k = 0; k < 3; k++) {
        hb[k].len = tu_build_heartbeat(fx, hb[k].data);
        tu_push_raw(fx, PCW_CAN_HOST_HEARTBEAT_FRAME_ID, hb[k].data, hb[k].len);
        fx->hb_last_us = fx->now_us;
        tu_cycles(fx, 25);
    }
    fx->hb_on = true;
    enable.len = tu_build_command(fx, enable.data, PCW_APP_CMD_ENABLE, 1, 1, 1);
    tu_push_raw(fx, PCW_CAN_HOST_COMMAND_FRAME_ID, enable.data, enable.len);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ENABLED);
    goal.len = tu_build_goal(fx, goal.data, 0.05f, 0.0f, 0.0f, 0.0f);
    tu_push_raw(fx, PCW_CAN_HOST_MOVE_GOAL_FRAME_ID, goal.data, goal.len);
    assert_true(tu_run_until_state(fx, PCW_APP_STATE_MOVING, 2000));
    assert_true(tu_run_until_state(fx, PCW_APP_STATE_ENABLED, 5000));
    tu_command(fx, PCW_APP_CMD_DISABLE, 0, 0, 0);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    const uint32_t i_settle = tu_param_index("app_stop_settle");
    tu_param_gap(fx);
    set.len = tu_build_param(fx, set.data, PCW_APP_PARAM_OP_SET, 0, (uint8_t)i_settle, 300.0f);
    tu_push_raw(fx, PCW_CAN_HOST_PARAM_REQUEST_FRAME_ID, set.data, set.len);
    fx->param_last_us = fx->now_us;
    tu_cycle(fx);
    float v = 0.0f;
    assert_int_equal(pcw_app_param_get(&fx->app, i_settle, &v), PCW_APP_PARAM_OK);
    assert_true(v == 300.0f);
    tu_param_gap(fx);
    tu_param(fx, PCW_APP_PARAM_OP_SET, 0, (uint8_t)i_settle, 200.0f);
    tu_cycle(fx);
    assert_int_equal(pcw_app_param_get(&fx->app, i_settle, &v), PCW_APP_PARAM_OK);
    assert_true(v == 200.0f);
    /* The host goes quiet; an attacker replays the recording after 300..700 ms, five times. */
    fx->hb_on = false;
    uint32_t accepted = 0;
    for (int attempt = 0; attempt < 5; attempt++) {
        tu_cycles(fx, (300u + 100u * (uint32_t)attempt) * 1000u / fx->cfg.control_period_us);
        const pcw_app_counters_t before = tu_counters(fx);
        for (int k = 0; k < 3; k++) {
            tu_push_raw(fx, PCW_CAN_HOST_HEARTBEAT_FRAME_ID, hb[k].data, hb[k].len);
            tu_cycles(fx, 25);
        }
        tu_push_raw(fx, PCW_CAN_HOST_COMMAND_FRAME_ID, enable.data, enable.len);
        tu_cycle(fx);
        tu_push_raw(fx, PCW_CAN_HOST_MOVE_GOAL_FRAME_ID, goal.data, goal.len);
        tu_cycle(fx);
        tu_push_raw(fx, PCW_CAN_HOST_PARAM_REQUEST_FRAME_ID, set.data, set.len);
        tu_cycle(fx);
        const pcw_app_counters_t after = tu_counters(fx);
        assert_int_equal(pcw_app_param_get(&fx->app, i_settle, &v), PCW_APP_PARAM_OK);
        if (tu_state(fx) != PCW_APP_STATE_IDLE || v != 200.0f) {
            accepted++;
        }
        /* every replayed frame rejected, as a frame of no open session */
        assert_int_equal(after.rejects[PCW_APP_REJ_NO_SESSION],
                         before.rejects[PCW_APP_REJ_NO_SESSION] + 6u);
    }
    print_message("replay after 300..700 ms of silence: %u of 5 accepted\n", accepted);
    assert_int_equal(accepted, 0);
    assert_false(tu_info(fx).session.open);
}

/* Within one open session the 4-bit counter wraps every 16 frames; the CRC covers the whole
 * freshness value, so a frame recorded 16 (or 32, ...) frames ago is still refused. */
static void test_finding_replay_within_session_after_wrap_rejected(void **state)
{
    tu_fx_t *fx = *state;
    rec_t enable;
    enable.len = tu_build_command(fx, enable.data, PCW_APP_CMD_ENABLE, 1, 1, 1);
    tu_push_raw(fx, PCW_CAN_HOST_COMMAND_FRAME_ID, enable.data, enable.len);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ENABLED);
    tu_command(fx, PCW_APP_CMD_DISABLE, 0, 0, 0);
    tu_cycle(fx);
    for (int wrap = 1; wrap <= 3; wrap++) {
        /* bring the stream to the same counter nibble, 16 frames later */
        while ((fx->fv_cmd & 0x0Fu) != (uint32_t)(enable.data[enable.len - 2u] >> 4)) {
            tu_command(fx, PCW_APP_CMD_NOP, 0, 0, 0);
            tu_cycle(fx);
        }
        const pcw_app_counters_t before = tu_counters(fx);
        tu_push_raw(fx, PCW_CAN_HOST_COMMAND_FRAME_ID, enable.data, enable.len);
        tu_cycle(fx);
        assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
        assert_int_equal(tu_counters(fx).rejects[PCW_APP_REJ_BAD_CRC],
                         before.rejects[PCW_APP_REJ_BAD_CRC] + 1u);
        tu_command(fx, PCW_APP_CMD_NOP, 0, 0, 0);
        tu_cycle(fx);
    }
}

/* A frame of the previous session (a host that ran before) is stale in the new one. */
static void test_finding_previous_session_frames_stale(void **state)
{
    tu_fx_t *fx = *state;
    rec_t enable;
    enable.len = tu_build_command(fx, enable.data, PCW_APP_CMD_ENABLE, 1, 1, 1);
    /* a new host run takes the session over (IDLE: allowed) */
    fx->now_us += PCW_WIRE_HOST_SESSION_MIN_GAP_US;
    tu_open_session(fx);
    tu_cycles(fx, 30);
    assert_int_equal(tu_info(fx).session.seq, 2);
    const pcw_app_counters_t before = tu_counters(fx);
    tu_push_raw(fx, PCW_CAN_HOST_COMMAND_FRAME_ID, enable.data, enable.len);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    assert_int_equal(tu_counters(fx).rejects[PCW_APP_REJ_NO_SESSION],
                     before.rejects[PCW_APP_REJ_NO_SESSION] + 1u);
}

/* The host went silent, the host timeout closed its session, and the host came back at once: a
 * frame it had in flight for the old session is stale (NO_SESSION), not a failed frame of the
 * new one (BAD_CRC, counted by its supervision). Found on pcw-fw over the HIL rig. */
static void test_finding_closed_then_reopened_session_frames_stale(void **state)
{
    tu_fx_t *fx = *state;
    rec_t nop;
    nop.len = tu_build_command(fx, nop.data, PCW_APP_CMD_NOP, 1, 1, 1);
    fx->hb_on = false;
    const uint16_t seq = tu_info(fx).session.seq;
    for (uint32_t i = 0; i < 400u && tu_info(fx).session.open; i++) {
        tu_cycle(fx);
    }
    assert_false(tu_info(fx).session.open);
    tu_drop_session(fx);
    tu_open_session(fx);
    fx->hb_on = true;
    tu_cycle(fx);
    assert_true(tu_info(fx).session.open);
    assert_int_equal(tu_info(fx).session.seq, seq + 1u);
    const pcw_app_counters_t before = tu_counters(fx);
    tu_push_raw(fx, PCW_CAN_HOST_COMMAND_FRAME_ID, nop.data, nop.len);
    tu_cycle(fx);
    assert_int_equal(tu_counters(fx).rejects[PCW_APP_REJ_NO_SESSION],
                     before.rejects[PCW_APP_REJ_NO_SESSION] + 1u);
    assert_int_equal(tu_counters(fx).rejects[PCW_APP_REJ_BAD_CRC],
                     before.rejects[PCW_APP_REJ_BAD_CRC]);
}

/* Replays while a legitimate host has a session: each replayed frame is one more failed frame of
 * the session; after PCW_APP_SUP_MAX_ERR_VALID + 1 of them within the window the session is
 * closed (its host opens a new one), so a replayer never gets more than that many tries at the
 * CRC-8 (about 1 in 256 each) per session. */
static void test_finding_replays_into_a_live_session_get_three_tries(void **state)
{
    tu_fx_t *fx = *state;
    rec_t old[40];
    for (int k = 0; k < 40; k++) {
        old[k].len = tu_build_command(fx, old[k].data, PCW_APP_CMD_ENABLE, 1, 1, 1);
    }
    /* the host restarts: a new session, heartbeats going */
    fx->now_us += PCW_WIRE_HOST_SESSION_MIN_GAP_US;
    tu_open_session(fx);
    tu_cycles(fx, 100);
    const uint16_t seq = tu_info(fx).session.seq;
    const uint32_t crc0 = tu_counters(fx).rejects[PCW_APP_REJ_BAD_CRC];
    uint32_t sent = 0;
    for (int k = 2; k < 40 && tu_info(fx).session.open && tu_info(fx).session.seq == seq; k++) {
        tu_push_raw(fx, PCW_CAN_HOST_COMMAND_FRAME_ID, old[k].data, old[k].len);
        sent++;
        tu_step(fx); /* all in one burst: the session dies at the failed frame, not later */
        assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    }
    tu_cycles(fx, 30);
    /* the previous session's frames are stale for two heartbeat periods, then each is a try */
    const uint32_t tries = tu_counters(fx).rejects[PCW_APP_REJ_BAD_CRC] - crc0;
    print_message("replays into a live session: %u sent, %u checked against its key, then the "
                  "session closed\n", sent, tries);
    assert_true(tries <= PCW_APP_SUP_MAX_ERR_VALID + 1u);
    assert_false(tu_info(fx).session.open && tu_info(fx).session.seq == seq);
    assert_true(tu_counters(fx).masquerades >= 1u);
    assert_int_equal(tu_info(fx).finding_stream, 1); /* HOST */
}

/* A HostSession for another boot (recorded before a reset) opens nothing. */
static void test_finding_session_open_of_another_boot_rejected(void **state)
{
    tu_fx_t *fx = *state;
    uint8_t b[8];
    struct pcw_can_host_session_t m = {0};
    m.host_nonce = 0x123u;
    m.boot_nonce = (TU_BOOT_NONCE + 1u) & PCW_FRESH_BOOT_NONCE_MAX;
    pcw_can_host_session_pack(b, &m, 8);
    pcw_e2e_tx_protect(&fx->tx_session, PCW_CAN_HOST_SESSION_FRAME_ID, b,
                       PCW_CAN_HOST_SESSION_LENGTH);
    fx->now_us += PCW_WIRE_HOST_SESSION_MIN_GAP_US;
    const pcw_app_info_t before = tu_info(fx);
    const pcw_app_counters_t c0 = tu_counters(fx);
    tu_push_raw(fx, PCW_CAN_HOST_SESSION_FRAME_ID, b, PCW_CAN_HOST_SESSION_LENGTH);
    tu_step(fx);
    assert_int_equal(tu_info(fx).session.seq, before.session.seq);
    assert_int_equal(tu_info(fx).session.host_nonce, TU_HOST_NONCE);
    assert_int_equal(tu_counters(fx).rejects[PCW_APP_REJ_NO_SESSION],
                     c0.rejects[PCW_APP_REJ_NO_SESSION] + 1u);
}

/* --------------------------------------------------------------- 2. masquerade ---------- */

/* Push a forged Drive1State with the counter the real drive is about to use, before it. */
static void forge_drive1(tu_fx_t *fx, float roll_vel)
{
    uint8_t b[8];
    struct pcw_can_drive1_state_t m = {0};
    m.steer_angle = (int16_t)lrintf(pcw_kin_wrap_angle(fx->phi[0]) /
                                    PCW_WIRE_DRIVE1_STATE_STEER_ANGLE_SCALE);
    m.roll_vel = (int16_t)lrintf(roll_vel / PCW_WIRE_DRIVE1_STATE_ROLL_VEL_SCALE);
    pcw_can_drive1_state_pack(b, &m, 8);
    pcw_e2e_protect(PCW_CAN_DRIVE1_STATE_FRAME_ID, b, 8, fx->tx_drive[0].counter);
    tu_push_raw(fx, PCW_CAN_DRIVE1_STATE_FRAME_ID, b, 8);
}

static void test_finding_masquerading_drive_faults(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    tu_cycles(fx, 20);
    uint32_t cycles = 0;
    while (tu_state(fx) == PCW_APP_STATE_ENABLED && cycles < 1500) {
        forge_drive1(fx, 8.0f); /* the real drive's frame comes after, as a repetition */
        tu_cycle(fx);
        cycles++;
    }
    print_message("masquerade (one in-sequence Drive1State per cycle): MASQUERADE after %u "
                  "cycles (%u ms)\n", cycles, cycles * fx->cfg.control_period_us / 1000u);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_FAULT);
    assert_int_equal(tu_fault(fx), PCW_APP_FAULT_MASQUERADE);
    assert_true(cycles <= PCW_APP_SUP_MAX_ERR_VALID + 1u);
    const pcw_app_info_t info = tu_info(fx);
    assert_int_equal(info.finding_stream, 2); /* DRIVE1 */
    assert_true(info.finding_check == PCW_APP_CHECK_REPEATED ||
                info.finding_check == PCW_APP_CHECK_RATE);
    tu_cycle(fx);
    for (size_t j = 0; j < 8; j++) {
        assert_true(fx->last_torque[j] == 0.0f);
    }
    /* on the bus: the SUPERVISION page and the fault code */
    tu_cycles(fx, 250);
    assert_int_equal(fx->status.fault_code, PCW_APP_FAULT_MASQUERADE);
    assert_true(fx->have_diag[PCW_CAN_CTRL_DIAG_PAGE_SUPERVISION_CHOICE]);
    assert_true(fx->diag[PCW_CAN_CTRL_DIAG_PAGE_SUPERVISION_CHOICE].masquerades >= 1u);
    assert_int_equal(fx->diag[PCW_CAN_CTRL_DIAG_PAGE_SUPERVISION_CHOICE].fault_stream, 2);
}

/* A second sender that keeps the drive's own counters interleaved (no repeats): the stream is
 * faster than its period. */
static void test_finding_two_senders_on_one_id_fault(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    tu_cycles(fx, 20);
    pcw_e2e_tx_t other = {.counter = 8u};
    uint32_t cycles = 0;
    while (tu_state(fx) == PCW_APP_STATE_ENABLED && cycles < 100) {
        uint8_t b[8];
        struct pcw_can_drive1_state_t m = {0};
        pcw_can_drive1_state_pack(b, &m, 8);
        pcw_e2e_tx_protect(&other, PCW_CAN_DRIVE1_STATE_FRAME_ID, b, 8);
        tu_push_raw(fx, PCW_CAN_DRIVE1_STATE_FRAME_ID, b, 8);
        tu_cycle(fx);
        cycles++;
    }
    print_message("interleaved second sender: MASQUERADE after %u cycles\n", cycles);
    assert_int_equal(tu_fault(fx), PCW_APP_FAULT_MASQUERADE);
    assert_true(cycles <= PCW_APP_SUP_MAX_ERR_VALID + 1u); /* its counters are out of sequence */
}

/* While IDLE a masquerade is counted and ENABLE is refused until the stream is clean again. */
static void test_finding_masquerade_in_idle_blocks_enable(void **state)
{
    tu_fx_t *fx = *state;
    for (int k = 0; k < 5; k++) {
        forge_drive1(fx, 0.0f);
        tu_cycle(fx);
    }
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    assert_true(tu_counters(fx).masquerades >= 1u);
    tu_command(fx, PCW_APP_CMD_ENABLE, 1, 1, 1);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    tu_cycles(fx, PCW_APP_SUP_WINDOW + 2u); /* clean cycles */
    tu_command(fx, PCW_APP_CMD_ENABLE, 1, 1, 1);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ENABLED);
}

/* A second heartbeat stream (a node that knows the session key) makes the heartbeat stream too
 * fast for its period: the robot stops as for a host loss and faults MASQUERADE. */
static void test_finding_second_heartbeat_sender_faults(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    uint32_t cycles = 0;
    while (tu_state(fx) == PCW_APP_STATE_ENABLED && cycles < 2000) {
        if (cycles % 25u == 12u) { /* twice the heartbeat rate, in sequence */
            uint8_t b[8];
            const uint8_t n = tu_build_heartbeat(fx, b);
            tu_push_raw(fx, PCW_CAN_HOST_HEARTBEAT_FRAME_ID, b, n);
        }
        tu_cycle(fx);
        cycles++;
    }
    print_message("second heartbeat sender: MASQUERADE after %u ms\n",
                  cycles * fx->cfg.control_period_us / 1000u);
    assert_int_equal(tu_fault(fx), PCW_APP_FAULT_MASQUERADE);
    assert_int_equal(tu_info(fx).finding_stream, 1); /* HEARTBEAT */
    assert_int_equal(tu_info(fx).finding_check, PCW_APP_CHECK_RATE);
}

/* ------------------------------------------------------------- 3. plausibility ---------- */

static void test_finding_roll_rate_65_implausible(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    tu_cycles(fx, 20);
    fx->drive_mute[0] = true;
    forge_drive1(fx, 65.0f); /* in place of the real drive's frame: no masquerade */
    fx->tx_drive[0].counter = (uint8_t)((fx->tx_drive[0].counter + 1u) % 16u);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_FAULT);
    assert_int_equal(tu_fault(fx), PCW_APP_FAULT_IMPLAUSIBLE);
    assert_int_equal(tu_info(fx).finding_stream, 2);
    assert_int_equal(tu_info(fx).finding_check, PCW_APP_CHECK_ROLL_RATE);
    print_message("65 rad/s roll rate: IMPLAUSIBLE in the cycle it arrived\n");
}

static void test_finding_steer_angle_inconsistent_implausible(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    tu_cycles(fx, 20);
    fx->phi[2] += 0.2f; /* the reported angle jumps, the reported rate says it did not move */
    tu_cycle(fx);
    assert_int_equal(tu_fault(fx), PCW_APP_FAULT_IMPLAUSIBLE);
    assert_int_equal(tu_info(fx).finding_stream, 4); /* DRIVE3 */
    assert_int_equal(tu_info(fx).finding_check, PCW_APP_CHECK_STEER_ANGLE);
}

static void test_finding_acceleration_beyond_model_implausible(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    tu_cycles(fx, 20);
    /* 45 rad/s more in one 2 ms cycle at about zero torque: beyond what the wheel alone could
     * do with the whole friction force behind it (and within the rate range). */
    fx->drive_mute[0] = true;
    forge_drive1(fx, 45.0f);
    fx->tx_drive[0].counter = (uint8_t)((fx->tx_drive[0].counter + 1u) % 16u);
    tu_cycle(fx);
    assert_int_equal(tu_fault(fx), PCW_APP_FAULT_IMPLAUSIBLE);
    assert_int_equal(tu_info(fx).finding_check, PCW_APP_CHECK_RESPONSE);
}

/* ------------------------------------------------------------------ 4. the flood --------- */

static void test_finding_param_flood_busy_and_counted(void **state)
{
    tu_fx_t *fx = *state;
    const uint32_t i_settle = tu_param_index("app_stop_settle");
    tu_param_gap(fx);
    const uint32_t resp0 = fx->param_resp_count;
    const pcw_app_counters_t c0 = tu_counters(fx);
    for (int k = 0; k < 40; k++) {
        tu_param(fx, PCW_APP_PARAM_OP_SET, 0, (uint8_t)i_settle, 100.0f + (float)k);
    }
    tu_cycle(fx);
    const pcw_app_counters_t c1 = tu_counters(fx);
    const uint32_t answered = fx->param_resp_count - resp0;
    float v = 0.0f;
    pcw_app_param_get(&fx->app, i_settle, &v);
    print_message("40 SETs in one cycle: value %g, %u answered (%u BUSY), %u counted unanswered\n",
                  v, answered, c1.param_busy - c0.param_busy,
                  c1.param_unanswered - c0.param_unanswered);
    assert_true(v == 100.0f);            /* only the first one applied */
    assert_int_equal(answered, PCW_APP_PARAM_OUTBOX);
    assert_int_equal(c1.param_busy - c0.param_busy, 39u);
    assert_int_equal(answered + (c1.param_unanswered - c0.param_unanswered), 40u);
    /* RX ring overflow: visible on the bus too */
    for (int k = 0; k < (int)PCW_CFG_APP_RX_RING_LEN + 10; k++) {
        pcw_can_frame_t f;
        memset(&f, 0, sizeof f);
        f.id = 0x7FF;
        f.len = 8;
        (void)pcw_app_rx_push(&fx->app, &f, fx->now_us);
    }
    tu_step(fx); /* drains the ring */
    tu_cycles(fx, 250);
    assert_true(fx->have_diag[PCW_CAN_CTRL_DIAG_PAGE_PARAM_CHOICE]);
    assert_int_equal(fx->diag[PCW_CAN_CTRL_DIAG_PAGE_PARAM_CHOICE].param_busy, 39u);
    assert_int_equal(fx->diag[PCW_CAN_CTRL_DIAG_PAGE_PARAM_CHOICE].param_unanswered,
                     40u - PCW_APP_PARAM_OUTBOX);
    assert_true(fx->diag[PCW_CAN_CTRL_DIAG_PAGE_RX_CHOICE].rx_overflows >= 10u);
}

/* -------------------------------------------------------------- 5. validation ----------- */

static struct pcw_can_ctrl_param_response_t set(tu_fx_t *fx, const char *name, float value)
{
    tu_param_gap(fx);
    const uint32_t n0 = fx->param_resp_count;
    tu_param(fx, PCW_APP_PARAM_OP_SET, 0, (uint8_t)tu_param_index(name), value);
    tu_cycle(fx);
    assert_int_equal(fx->param_resp_count, n0 + 1u);
    return fx->param_resp;
}

static void test_finding_unsafe_sets_refused_with_a_reason(void **state)
{
    tu_fx_t *fx = *state;
    const struct {
        const char *name;
        float value;
        uint8_t result;
        pcw_app_refusal_t why;
    } cases[] = {
        {"kv_x", 1000.0f, PCW_APP_PARAM_INVALID_SET, PCW_APP_REFUSE_GAINS_UNSTABLE}, /* kv dt = 2 */
        {"tau_roll_max", 200.0f, PCW_APP_PARAM_INVALID_SET, PCW_APP_REFUSE_TORQUE_ABOVE_FRAME},
        {"ki_x", 0.0f, PCW_APP_PARAM_OK, PCW_APP_REFUSE_NONE}, /* no integral: a fine choice */
        {"kp_x", 0.0f, PCW_APP_PARAM_INVALID_SET, PCW_APP_REFUSE_GAIN_ZERO},
        {"app_host_timeout", 10000.0f, PCW_APP_PARAM_BAD_VALUE, PCW_APP_REFUSE_RANGE},
        {"kp_y", 3.0e5f, PCW_APP_PARAM_BAD_VALUE, PCW_APP_REFUSE_RANGE},
        {"ki_y", 1.0e5f, PCW_APP_PARAM_INVALID_SET, PCW_APP_REFUSE_CORE_RULE}, /* ki > kp kv */
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        const struct pcw_can_ctrl_param_response_t r = set(fx, cases[k].name, cases[k].value);
        if (r.result != cases[k].result) {
            fail_msg("%s = %g: result %u, want %u", cases[k].name, cases[k].value, r.result,
                     cases[k].result);
        }
        if (cases[k].result != PCW_APP_PARAM_OK) {
            const pcw_app_info_t info = tu_info(fx);
            assert_int_equal(info.refusal, cases[k].why);
            assert_int_equal(info.refusal_index, tu_param_index(cases[k].name));
            assert_non_null(info.refusal_text);
            print_message("%s = %g refused: %s\n", cases[k].name, cases[k].value,
                          info.refusal_text);
        }
    }
    /* the reason is on the bus */
    tu_cycles(fx, 250);
    assert_int_equal(fx->diag[PCW_CAN_CTRL_DIAG_PAGE_PARAM_CHOICE].param_refusal,
                     PCW_APP_REFUSE_CORE_RULE);
    assert_int_equal(fx->diag[PCW_CAN_CTRL_DIAG_PAGE_PARAM_CHOICE].param_refusal_index,
                     tu_param_index("ki_y"));
}

/* --------------------------------------------------------------- the new limits --------- */

/* A torque command rises by at most app_torque_rate_max * dt per cycle; it falls at once. */
static void test_torque_rate_limited(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    tu_cycles(fx, 20);
    fx->plant_stuck = true; /* the controller winds up its torques against a blocked robot */
    tu_goal(fx, 0.5f, 0.0f, 0.0f, 0.0f);
    float prev[8];
    memcpy(prev, fx->last_torque, sizeof prev);
    const float step = 2000.0f * 0.002f + PCW_WIRE_DRIVE_CMD12_TORQUE_ROLL1_SCALE;
    for (int n = 0; n < 800 && tu_state(fx) != PCW_APP_STATE_FAULT; n++) {
        tu_cycle(fx);
        for (size_t j = 0; j < 8; j++) {
            if (fabsf(fx->last_torque[j]) > fabsf(prev[j])) {
                assert_true(fabsf(fx->last_torque[j]) - fabsf(prev[j]) <= step ||
                            prev[j] * fx->last_torque[j] < 0.0f);
            }
            prev[j] = fx->last_torque[j];
        }
    }
    /* the default never binds a normal move: drive it with a much lower limit to see it act */
    tu_free(fx);
    fx = tu_new(NULL);
    *state = fx;
    fx->plant_on = true;
    fx->hb_on = true;
    tu_cycles(fx, 5);
    tu_step(fx);
    assert_int_equal(pcw_app_param_set(&fx->app, tu_param_index("app_torque_rate_max"), 50.0f),
                     PCW_APP_PARAM_OK);
    tu_enable(fx);
    tu_goal(fx, 0.3f, 0.0f, 0.0f, 0.0f);
    assert_true(tu_run_until_state(fx, PCW_APP_STATE_MOVING, 2000));
    tu_cycles(fx, 100);
    assert_true(tu_counters(fx).torque_rate_limited > 0u);
}

/* ESTOP from a host without a session (plain CRC) always stops the robot. */
static void test_sessionless_estop_stops(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    const bool had = fx->session;
    fx->session = false; /* build it without the session: a second tool's emergency stop */
    uint8_t b[8];
    const uint8_t n = tu_build_command(fx, b, PCW_APP_CMD_ESTOP, 0, 0, 0);
    fx->session = had;
    tu_push_raw(fx, PCW_CAN_HOST_COMMAND_FRAME_ID, b, n);
    tu_step(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ESTOP);
    /* anything else without the session is refused */
    tu_command(fx, PCW_APP_CMD_CLEAR_FAULT, 0, 0, 0);
    tu_step(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    fx->session = false;
    const pcw_app_counters_t before = tu_counters(fx);
    uint8_t c[8];
    const uint8_t m = tu_build_command(fx, c, PCW_APP_CMD_ENABLE, 1, 1, 1);
    tu_push_raw(fx, PCW_CAN_HOST_COMMAND_FRAME_ID, c, m);
    tu_step(fx);
    assert_int_equal(tu_counters(fx).rejects[PCW_APP_REJ_NO_SESSION],
                     before.rejects[PCW_APP_REJ_NO_SESSION] + 1u);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
}

/* While driving, the session stays with its host while it is alive: another OPEN is refused,
 * CLOSE too; once the host has been silent for two heartbeat periods, a new host may take the
 * robot over (test_session_takeover_after_silence). */
static void test_session_kept_while_driving(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    const uint16_t seq = tu_info(fx).session.seq;
    uint8_t b[8];
    struct pcw_can_host_session_t m = {0};
    m.host_nonce = 0x321u;
    m.boot_nonce = TU_BOOT_NONCE;
    pcw_can_host_session_pack(b, &m, 8);
    pcw_e2e_tx_protect(&fx->tx_session, PCW_CAN_HOST_SESSION_FRAME_ID, b,
                       PCW_CAN_HOST_SESSION_LENGTH);
    fx->now_us += PCW_WIRE_HOST_SESSION_MIN_GAP_US;
    tu_push_raw(fx, PCW_CAN_HOST_SESSION_FRAME_ID, b, PCW_CAN_HOST_SESSION_LENGTH);
    tu_cycle(fx);
    assert_int_equal(tu_info(fx).session.seq, seq);
    assert_int_equal(tu_info(fx).session.host_nonce, TU_HOST_NONCE);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ENABLED);
    tu_command(fx, PCW_APP_CMD_CLOSE_SESSION, 0, 0, 0);
    tu_cycle(fx);
    assert_true(tu_info(fx).session.open);
    /* after DISABLE the host may leave */
    tu_command(fx, PCW_APP_CMD_DISABLE, 0, 0, 0);
    tu_cycle(fx);
    tu_command(fx, PCW_APP_CMD_CLOSE_SESSION, 0, 0, 0);
    tu_cycle(fx);
    assert_false(tu_info(fx).session.open);
    assert_int_equal(fx->ctrl_session.session_seq, 0u);
}

static void test_session_takeover_after_silence(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    fx->hb_on = false;           /* the host left */
    tu_cycles(fx, 60);           /* 120 ms: beyond two heartbeat periods, within the timeout */
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ENABLED);
    tu_open_session(fx);         /* a new run of the tool */
    tu_heartbeat(fx);
    fx->hb_on = true;
    tu_cycles(fx, 200);          /* its heartbeat keeps the robot */
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ENABLED);
    assert_int_equal(tu_info(fx).session.seq, 2);
    tu_command(fx, PCW_APP_CMD_DISABLE, 0, 0, 0);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_finding_replay_after_silence_rejected, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_finding_replay_within_session_after_wrap_rejected,
                                        setup, teardown),
        cmocka_unit_test_setup_teardown(test_finding_previous_session_frames_stale, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_finding_session_open_of_another_boot_rejected, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_finding_closed_then_reopened_session_frames_stale,
                                        setup, teardown),
        cmocka_unit_test_setup_teardown(test_finding_replays_into_a_live_session_get_three_tries,
                                        setup, teardown),
        cmocka_unit_test_setup_teardown(test_finding_masquerading_drive_faults, setup, teardown),
        cmocka_unit_test_setup_teardown(test_finding_two_senders_on_one_id_fault, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_finding_masquerade_in_idle_blocks_enable, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_finding_second_heartbeat_sender_faults, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_finding_roll_rate_65_implausible, setup, teardown),
        cmocka_unit_test_setup_teardown(test_finding_steer_angle_inconsistent_implausible, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_finding_acceleration_beyond_model_implausible, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_finding_param_flood_busy_and_counted, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_finding_unsafe_sets_refused_with_a_reason, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_torque_rate_limited, setup, teardown),
        cmocka_unit_test_setup_teardown(test_sessionless_estop_stops, setup, teardown),
        cmocka_unit_test_setup_teardown(test_session_kept_while_driving, setup, teardown),
        cmocka_unit_test_setup_teardown(test_session_takeover_after_silence, setup, teardown),
    };
    return cmocka_run_group_tests_name("app_findings", tests, NULL, NULL);
}
