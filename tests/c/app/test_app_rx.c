/*
 * test_app_rx.c - every reject reason, with RxRejects, the by-reason counters (also as reported
 * in CtrlDiag) and the state checked; counter-jump tolerance and resync; a sweep of every unknown
 * ID; corrupted CRCs never moving the robot; queue overflows; telemetry rates.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "app_test_util.h"

static int setup(void **state)
{
    tu_fx_t *fx = tu_new(NULL);
    fx->plant_on = true;
    fx->hb_on = true;
    tu_cycles(fx, 3);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    *state = fx;
    return 0;
}

static int teardown(void **state)
{
    tu_free(*state);
    return 0;
}

static uint32_t rej(const tu_fx_t *fx, pcw_app_reject_t r)
{
    return tu_counters(fx).rejects[r];
}

/* Exactly one reject, of the given reason, and nothing else changed. */
static void assert_one_reject(const tu_fx_t *fx, const pcw_app_counters_t *before,
                              pcw_app_reject_t reason)
{
    const pcw_app_counters_t now = tu_counters(fx);
    for (int r = 0; r < PCW_APP_REJ_COUNT; r++) {
        const uint32_t want = before->rejects[r] + (r == (int)reason ? 1u : 0u);
        if (now.rejects[r] != want) {
            fail_msg("reason %s: %u, want %u", pcw_app_reject_str((pcw_app_reject_t)r),
                     now.rejects[r], want);
        }
    }
    assert_int_equal(now.rx_rejects, before->rx_rejects + 1u);
}

typedef uint8_t (*builder_t)(tu_fx_t *fx, uint8_t *buf);

static uint8_t build_enable(tu_fx_t *fx, uint8_t *b)
{
    return tu_build_command(fx, b, PCW_APP_CMD_ENABLE, 1, 1, 1);
}
static uint8_t build_goal(tu_fx_t *fx, uint8_t *b)
{
    return tu_build_goal(fx, b, 1.0f, 0.0f, 0.0f, 0.0f);
}
static uint8_t build_param(tu_fx_t *fx, uint8_t *b)
{
    return tu_build_param(fx, b, PCW_APP_PARAM_OP_COUNT, 0, 0, 0.0f);
}
static uint8_t build_drive2(tu_fx_t *fx, uint8_t *b)
{
    return tu_build_drive(fx, 1, b);
}

static const struct {
    uint32_t id;
    builder_t build;
} streams[] = {
    {PCW_CAN_HOST_COMMAND_FRAME_ID, build_enable},
    {PCW_CAN_HOST_HEARTBEAT_FRAME_ID, tu_build_heartbeat},
    {PCW_CAN_HOST_MOVE_GOAL_FRAME_ID, build_goal},
    {PCW_CAN_HOST_PARAM_REQUEST_FRAME_ID, build_param},
    {PCW_CAN_SIM_TICK_FRAME_ID, tu_build_simtick},
    {PCW_CAN_DRIVE2_STATE_FRAME_ID, build_drive2},
};

/* Flip every single bit of every protected frame type: always BAD_CRC (a CRC-8 detects all
 * single-bit errors), never an effect. */
static void test_app_rx_bad_crc_every_bit(void **state)
{
    tu_fx_t *fx = *state;
    fx->plant_on = false;
    for (size_t s = 0; s < sizeof streams / sizeof streams[0]; s++) {
        uint8_t good[8];
        const uint8_t n = streams[s].build(fx, good);
        for (uint8_t bit = 0; bit < 8u * n; bit++) {
            uint8_t b[8];
            memcpy(b, good, n);
            b[bit / 8u] ^= (uint8_t)(1u << (bit % 8u));
            const pcw_app_counters_t before = tu_counters(fx);
            tu_push_raw(fx, streams[s].id, b, n);
            tu_step(fx);
            assert_one_reject(fx, &before, PCW_APP_REJ_BAD_CRC);
            assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
        }
    }
    tu_cycles(fx, 80);
    assert_int_equal(fx->diag[0].rej_bad_crc, tu_counters(fx).rejects[PCW_APP_REJ_BAD_CRC]);
    assert_int_equal(fx->diag[3].rej_total, tu_counters(fx).rx_rejects & 0xFFFFu);
    assert_int_equal(fx->status.rx_rejects, tu_counters(fx).rx_rejects & 0xFFu);
}

static void test_app_rx_repeated_counter(void **state)
{
    tu_fx_t *fx = *state;
    for (size_t s = 0; s < sizeof streams / sizeof streams[0]; s++) {
        uint8_t b[8];
        const uint8_t n = streams[s].build(fx, b);
        tu_push_raw(fx, streams[s].id, b, n);
        tu_step(fx);
        const pcw_app_state_t st = tu_state(fx);
        const pcw_app_counters_t before = tu_counters(fx);
        tu_push_raw(fx, streams[s].id, b, n); /* the same frame again: stale/duplicated */
        tu_step(fx);
        assert_one_reject(fx, &before, PCW_APP_REJ_BAD_COUNTER);
        assert_int_equal(tu_state(fx), st);
    }
}

/* A duplicated ENABLE is refused by its counter, not executed twice; after a DISABLE the state
 * does not come back by replaying the old frame. */
static void test_app_rx_replayed_enable(void **state)
{
    tu_fx_t *fx = *state;
    uint8_t en[8];
    const uint8_t n = tu_build_command(fx, en, PCW_APP_CMD_ENABLE, 1, 1, 1);
    tu_push_raw(fx, PCW_CAN_HOST_COMMAND_FRAME_ID, en, n);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ENABLED);
    tu_command(fx, PCW_APP_CMD_DISABLE, 0, 0, 0);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    const pcw_app_counters_t before = tu_counters(fx);
    tu_push_raw(fx, PCW_CAN_HOST_COMMAND_FRAME_ID, en, n); /* an old counter */
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    assert_one_reject(fx, &before, PCW_APP_REJ_BAD_COUNTER);
}

/* Jumps up to counter_max_jump are accepted (and counted); a larger one is rejected and the
 * receiver resynchronises on it, so the next frame in sequence is accepted. */
static void test_app_rx_counter_jump_and_resync(void **state)
{
    tu_fx_t *fx = *state;
    fx->hb_on = false;
    const uint32_t max_jump = fx->cfg.counter_max_jump;
    uint8_t b[8];
    tu_heartbeat(fx);
    tu_step(fx);
    for (uint32_t jump = 2; jump <= max_jump; jump++) {
        for (uint32_t k = 0; k + 1 < jump; k++) {
            tu_build_heartbeat(fx, b); /* lost frames */
        }
        const pcw_app_counters_t before = tu_counters(fx);
        tu_heartbeat(fx);
        tu_step(fx);
        const pcw_app_counters_t now = tu_counters(fx);
        assert_int_equal(now.rx_rejects, before.rx_rejects);
        assert_int_equal(now.counter_jumps, before.counter_jumps + 1u);
        assert_true(tu_info(fx).host_age_us == 0u);
    }
    /* One beyond the tolerance. */
    for (uint32_t k = 0; k < max_jump; k++) {
        tu_build_heartbeat(fx, b);
    }
    const uint64_t last_ok = fx->now_us;
    fx->now_us += 1000u;
    pcw_app_counters_t before = tu_counters(fx);
    tu_heartbeat(fx);
    tu_step(fx);
    assert_one_reject(fx, &before, PCW_APP_REJ_BAD_COUNTER);
    assert_true(tu_info(fx).host_age_us == (uint32_t)(fx->now_us - last_ok)); /* not fed */
    /* Resynchronised: the next frame in sequence is accepted. */
    before = tu_counters(fx);
    tu_heartbeat(fx);
    tu_step(fx);
    assert_int_equal(tu_counters(fx).rx_rejects, before.rx_rejects);
    assert_true(tu_info(fx).host_age_us == 0u);
    tu_cycles(fx, 80);
    assert_int_equal(fx->diag[3].counter_jumps, tu_counters(fx).counter_jumps);
}

/* A sender that restarts (counter back to 0) after a silence longer than the stream timeout is
 * accepted; within the timeout the repeat is rejected. */
static void test_app_rx_restarted_sender(void **state)
{
    tu_fx_t *fx = *state;
    fx->hb_on = false;
    uint8_t b[8];
    pcw_e2e_tx_init(&fx->tx_cmd);
    tu_build_command(fx, b, PCW_APP_CMD_NOP, 0, 0, 0);
    tu_push_raw(fx, PCW_CAN_HOST_COMMAND_FRAME_ID, b, PCW_CAN_HOST_COMMAND_LENGTH);
    tu_step(fx);
    pcw_app_counters_t before = tu_counters(fx);
    fx->now_us += 1000u;
    tu_push_raw(fx, PCW_CAN_HOST_COMMAND_FRAME_ID, b, PCW_CAN_HOST_COMMAND_LENGTH);
    tu_step(fx);
    assert_one_reject(fx, &before, PCW_APP_REJ_BAD_COUNTER);
    fx->now_us += fx->cfg.host_timeout_us + 1000u;
    before = tu_counters(fx);
    tu_push_raw(fx, PCW_CAN_HOST_COMMAND_FRAME_ID, b, PCW_CAN_HOST_COMMAND_LENGTH);
    tu_step(fx);
    assert_int_equal(tu_counters(fx).rx_rejects, before.rx_rejects);
}

static void test_app_rx_wrong_length(void **state)
{
    tu_fx_t *fx = *state;
    for (size_t s = 0; s < sizeof streams / sizeof streams[0]; s++) {
        uint8_t b[8] = {0};
        const uint8_t n = streams[s].build(fx, b);
        for (uint8_t len = 0; len <= 8u; len++) {
            if (len == n) {
                continue;
            }
            /* Re-protect at the wrong length so only the length is wrong. */
            uint8_t c[8];
            memcpy(c, b, 8);
            if (len >= 2u) {
                pcw_e2e_protect(streams[s].id, c, len, 7u);
            }
            const pcw_app_counters_t before = tu_counters(fx);
            tu_push_raw(fx, streams[s].id, c, len);
            tu_step(fx);
            assert_one_reject(fx, &before, PCW_APP_REJ_BAD_LENGTH);
            assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
        }
    }
    tu_cycles(fx, 80);
    assert_int_equal(fx->diag[1].rej_bad_length, tu_counters(fx).rejects[PCW_APP_REJ_BAD_LENGTH]);
}

static bool is_rx_id(uint32_t id)
{
    return id == PCW_CAN_HOST_COMMAND_FRAME_ID || id == PCW_CAN_HOST_HEARTBEAT_FRAME_ID ||
           id == PCW_CAN_HOST_MOVE_GOAL_FRAME_ID || id == PCW_CAN_HOST_PARAM_REQUEST_FRAME_ID ||
           id == PCW_CAN_SIM_TICK_FRAME_ID ||
           (id >= PCW_CAN_DRIVE1_STATE_FRAME_ID && id <= PCW_CAN_DRIVE4_STATE_FRAME_ID);
}

/* Every 11-bit ID the controller does not listen to (its own TX IDs included). */
static void test_app_rx_unknown_id_sweep(void **state)
{
    tu_fx_t *fx = *state;
    fx->plant_on = false;
    uint32_t expected = 0;
    for (uint32_t id = 0; id <= PCW_CAN_STD_ID_MAX; id++) {
        if (is_rx_id(id)) {
            continue;
        }
        uint8_t b[8] = {0};
        pcw_e2e_protect(id, b, 8, 1);
        tu_push_raw(fx, id, b, 8);
        expected++;
        if (pcw_app_rx_pending(&fx->app) >= 32u) {
            tu_step(fx);
        }
    }
    tu_step(fx);
    assert_int_equal(rej(fx, PCW_APP_REJ_UNKNOWN_ID), expected);
    assert_int_equal(tu_counters(fx).rx_rejects, expected);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    /* Extended, remote and error frames on a known ID are not ours either. */
    const uint8_t flags[] = {PCW_CAN_FLAG_EXT, PCW_CAN_FLAG_RTR, PCW_CAN_FLAG_ERR};
    for (size_t i = 0; i < 3; i++) {
        uint8_t b[8];
        pcw_can_frame_t f;
        memset(&f, 0, sizeof f);
        f.id = PCW_CAN_HOST_COMMAND_FRAME_ID;
        f.len = tu_build_command(fx, b, PCW_APP_CMD_ENABLE, 1, 1, 1);
        memcpy(f.data, b, f.len);
        f.flags = flags[i];
        assert_int_equal(pcw_app_rx_push(&fx->app, &f, fx->now_us), PCW_OK);
        tu_step(fx);
    }
    assert_int_equal(rej(fx, PCW_APP_REJ_UNKNOWN_ID), expected + 3u);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
}

static void test_app_rx_out_of_range(void **state)
{
    tu_fx_t *fx = *state;
    /* Command 6..15 and Scheme 3 are outside the value tables. */
    for (uint8_t cmd = 6; cmd <= 15; cmd++) {
        const pcw_app_counters_t before = tu_counters(fx);
        tu_command(fx, cmd, 1, 1, 1);
        tu_step(fx);
        assert_one_reject(fx, &before, PCW_APP_REJ_OUT_OF_RANGE);
    }
    pcw_app_counters_t before = tu_counters(fx);
    tu_command(fx, PCW_APP_CMD_ENABLE, 3, 1, 1);
    tu_step(fx);
    assert_one_reject(fx, &before, PCW_APP_REJ_OUT_OF_RANGE);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    /* Drive status 7..15, steer angle beyond pi. */
    fx->plant_on = false;
    before = tu_counters(fx);
    fx->drive_status[0] = 7;
    uint8_t b[8];
    uint8_t n = tu_build_drive(fx, 0, b);
    tu_push_raw(fx, PCW_CAN_DRIVE1_STATE_FRAME_ID, b, n);
    tu_step(fx);
    assert_one_reject(fx, &before, PCW_APP_REJ_OUT_OF_RANGE);
    fx->drive_status[0] = 0;
    struct pcw_can_drive1_state_t m = {0};
    m.steer_angle = 32000; /* 3.2 rad > pi */
    pcw_can_drive1_state_pack(b, &m, 8);
    pcw_e2e_tx_protect(&fx->tx_drive[0], PCW_CAN_DRIVE1_STATE_FRAME_ID, b, 8);
    before = tu_counters(fx);
    tu_push_raw(fx, PCW_CAN_DRIVE1_STATE_FRAME_ID, b, 8);
    tu_step(fx);
    assert_one_reject(fx, &before, PCW_APP_REJ_OUT_OF_RANGE);
    /* Parameter request: index past the end. */
    before = tu_counters(fx);
    tu_param(fx, PCW_APP_PARAM_OP_GET, 0, 255, 0.0f);
    tu_step(fx);
    assert_one_reject(fx, &before, PCW_APP_REJ_OUT_OF_RANGE);
    assert_int_equal(fx->param_resp.result, PCW_APP_PARAM_BAD_INDEX);
    tu_cycles(fx, 80);
    assert_int_equal(fx->diag[2].rej_out_of_range,
                     tu_counters(fx).rejects[PCW_APP_REJ_OUT_OF_RANGE]);
}

static void test_app_rx_nonfinite(void **state)
{
    tu_fx_t *fx = *state;
    const float bad[] = {NAN, INFINITY, -INFINITY};
    float before_v;
    assert_int_equal(pcw_app_param_get(&fx->app, 0, &before_v), PCW_APP_PARAM_OK);
    for (size_t i = 0; i < 3; i++) {
        const pcw_app_counters_t before = tu_counters(fx);
        tu_param(fx, PCW_APP_PARAM_OP_SET, 0, 0, bad[i]);
        tu_step(fx);
        assert_one_reject(fx, &before, PCW_APP_REJ_NONFINITE);
        assert_int_equal(fx->param_resp.result, PCW_APP_PARAM_BAD_VALUE);
        float v;
        assert_int_equal(pcw_app_param_get(&fx->app, 0, &v), PCW_APP_PARAM_OK);
        assert_true(v == before_v);
    }
    tu_cycles(fx, 80);
    /* CtrlDiag has one counter for both. */
    assert_int_equal(fx->diag[2].rej_out_of_range, 3);
}

static void test_app_rx_not_allowed_counted(void **state)
{
    tu_fx_t *fx = *state;
    const pcw_app_counters_t before = tu_counters(fx);
    tu_command(fx, PCW_APP_CMD_CLEAR_FAULT, 0, 0, 0); /* not in IDLE */
    tu_step(fx);
    assert_one_reject(fx, &before, PCW_APP_REJ_NOT_ALLOWED);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    tu_cycles(fx, 80);
    assert_int_equal(fx->diag[2].rej_not_allowed, 1);
}

/* Fuzz: random corruptions of ENABLE and goal frames (and random garbage on every RX ID) with
 * fresh drives and heartbeat: the robot never leaves IDLE and never gets a nonzero torque. */
static void test_app_rx_corrupted_crc_never_moves(void **state)
{
    tu_fx_t *fx = *state;
    srand(12345);
    uint32_t pushed = 0;
    for (int i = 0; i < 4000; i++) {
        uint8_t b[8];
        uint32_t id;
        uint8_t n;
        switch (i % 3) {
        case 0:
            id = PCW_CAN_HOST_COMMAND_FRAME_ID;
            n = tu_build_command(fx, b, PCW_APP_CMD_ENABLE, (uint8_t)(rand() % 3), 1, 1);
            break;
        case 1:
            id = PCW_CAN_HOST_MOVE_GOAL_FRAME_ID;
            n = tu_build_goal(fx, b, 1.0f, 1.0f, 0.5f, 0.0f);
            break;
        default:
            id = PCW_CAN_HOST_COMMAND_FRAME_ID;
            n = PCW_CAN_HOST_COMMAND_LENGTH;
            for (int k = 0; k < 8; k++) {
                b[k] = (uint8_t)rand();
            }
            break;
        }
        /* Corrupt 1..3 random bits, then make sure the CRC really is wrong. */
        const int flips = 1 + rand() % 3;
        for (int k = 0; k < flips; k++) {
            const int bit = rand() % (8 * n);
            b[bit / 8] ^= (uint8_t)(1u << (bit % 8));
        }
        bool ok = false;
        pcw_e2e_verify(id, b, n, &ok);
        if (ok) {
            continue;
        }
        tu_push_raw(fx, id, b, n);
        pushed++;
        if (i % 8 == 0) {
            tu_cycle(fx);
            assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
        }
    }
    tu_cycles(fx, 10);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    assert_false(fx->nonzero_torque_seen);
    assert_int_equal(rej(fx, PCW_APP_REJ_BAD_CRC), pushed);
    assert_true(pushed > 3500);
}

/* The guardrail test proves itself: the same flow with valid frames does enable and move. */
static void test_app_rx_valid_frames_do_move(void **state)
{
    tu_fx_t *fx = *state;
    tu_command(fx, PCW_APP_CMD_ENABLE, 1, 1, 1);
    tu_cycle(fx);
    tu_goal(fx, 0.3f, 0.0f, 0.0f, 0.0f);
    assert_true(tu_run_until_state(fx, PCW_APP_STATE_MOVING, 3000));
    tu_cycles(fx, 200);
    assert_true(fx->nonzero_torque_seen);
}

static void test_app_rx_ring_overflow_counted(void **state)
{
    tu_fx_t *fx = *state;
    pcw_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = 0x7FF;
    f.len = 8;
    for (uint32_t i = 0; i < PCW_CFG_APP_RX_RING_LEN; i++) {
        assert_int_equal(pcw_app_rx_push(&fx->app, &f, fx->now_us), PCW_OK);
    }
    assert_int_equal(pcw_app_rx_push(&fx->app, &f, fx->now_us), PCW_ERR_BUSY);
    assert_int_equal(pcw_app_rx_push(&fx->app, &f, fx->now_us), PCW_ERR_BUSY);
    assert_int_equal(tu_counters(fx).rx_overflows, 2);
    tu_step(fx); /* bounded: at most PCW_CFG_APP_RX_BUDGET frames per step */
    assert_int_equal(pcw_app_rx_pending(&fx->app), PCW_CFG_APP_RX_RING_LEN - PCW_CFG_APP_RX_BUDGET);
}

static void test_app_rx_tx_overflow_counted(void **state)
{
    tu_fx_t *fx = *state;
    /* Nobody pops: drive commands and telemetry pile up until the queue is full. */
    for (int i = 0; i < 40; i++) {
        tu_drive_states(fx);
        assert_int_equal(pcw_app_step(&fx->app, fx->now_us, NULL), PCW_OK);
        fx->now_us += fx->cfg.control_period_us;
    }
    assert_true(tu_counters(fx).tx_overflows > 0);
    /* Telemetry never takes the last slots: the queue holds drive commands at its end. */
    pcw_can_frame_t f;
    uint32_t n = 0;
    uint32_t last_id = 0;
    while (pcw_app_tx_pop(&fx->app, &f) == PCW_OK) {
        n++;
        last_id = f.id;
    }
    assert_int_equal(n, PCW_CFG_APP_TX_QUEUE_LEN);
    assert_true(last_id == PCW_CAN_DRIVE_CMD12_FRAME_ID || last_id == PCW_CAN_DRIVE_CMD34_FRAME_ID);
}

static void test_app_rx_telemetry_rates(void **state)
{
    tu_fx_t *fx = *state;
    memset(fx->tx_count, 0, sizeof fx->tx_count);
    tu_cycles(fx, 1000); /* 2 s */
    assert_int_equal(fx->tx_count[PCW_CAN_DRIVE_CMD12_FRAME_ID], 1000);
    assert_int_equal(fx->tx_count[PCW_CAN_DRIVE_CMD34_FRAME_ID], 1000);
    assert_int_equal(fx->tx_count[PCW_CAN_CTRL_STATUS_FRAME_ID], 40);
    assert_int_equal(fx->tx_count[PCW_CAN_CTRL_POSE_FRAME_ID], 100);
    assert_int_equal(fx->tx_count[PCW_CAN_CTRL_TWIST_FRAME_ID], 100);
    assert_int_equal(fx->tx_count[PCW_CAN_CTRL_TORQUE12_FRAME_ID], 100);
    assert_int_equal(fx->tx_count[PCW_CAN_CTRL_TORQUE34_FRAME_ID], 100);
    assert_int_equal(fx->tx_count[PCW_CAN_CTRL_SLIP_FRAME_ID], 100);
    assert_int_equal(fx->tx_count[PCW_CAN_CTRL_DIAG_FRAME_ID], 100);
    assert_int_equal(fx->tx_count[PCW_CAN_CTRL_INFO_FRAME_ID], 2);
    assert_int_equal(fx->tx_bad_crc, 0);
    for (int p = 0; p < 7; p++) {
        assert_true(fx->have_diag[p]);
    }
    assert_int_equal(fx->info.protocol_version, PCW_PROTOCOL_VERSION);
    assert_int_equal(fx->info.fw_major, PCW_APP_FW_MAJOR);
    assert_int_equal(fx->info.fw_minor, PCW_APP_FW_MINOR);
    assert_int_equal(fx->info.lockstep, 0);
    assert_true(fx->diag[6].host_heartbeat_age <= 50);
}

/* Free-running: a step more than a period late runs one tick (no burst) and counts an overrun;
 * the port's measured step time is reported and counted when above the period. */
static void test_app_rx_timing_overruns(void **state)
{
    tu_fx_t *fx = *state;
    const pcw_app_counters_t c0 = tu_counters(fx);
    fx->now_us += 10u * fx->cfg.control_period_us; /* a 20 ms stall */
    tu_drive_states(fx);
    tu_step(fx);
    pcw_app_counters_t c = tu_counters(fx);
    assert_int_equal(c.ticks, c0.ticks + 1u);
    assert_int_equal(c.cycle_overruns, c0.cycle_overruns + 1u);
    /* The schedule restarts from now: the next tick is one period later, not immediately. */
    tu_step(fx);
    assert_int_equal(tu_counters(fx).ticks, c0.ticks + 1u);
    assert_int_equal(pcw_app_report_cycle_time(&fx->app, 150u), PCW_OK);
    assert_int_equal(pcw_app_report_cycle_time(&fx->app, 2500u), PCW_OK);
    assert_int_equal(pcw_app_report_cycle_time(&fx->app, 300u), PCW_OK);
    c = tu_counters(fx);
    assert_int_equal(c.cycle_overruns, c0.cycle_overruns + 2u);
    assert_int_equal(c.cycle_time_last_us, 300u);
    assert_int_equal(c.cycle_time_max_us, 2500u);
    fx->now_us += fx->cfg.control_period_us;
    tu_cycles(fx, 80);
    assert_int_equal(fx->diag[5].cycle_overruns, c.cycle_overruns);
    assert_int_equal(fx->diag[5].cycle_time_max, 2500u);
    assert_int_equal(fx->diag[5].cycle_time_last, 300u);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_app_rx_bad_crc_every_bit, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_rx_repeated_counter, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_rx_replayed_enable, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_rx_counter_jump_and_resync, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_rx_restarted_sender, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_rx_wrong_length, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_rx_unknown_id_sweep, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_rx_out_of_range, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_rx_nonfinite, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_rx_not_allowed_counted, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_rx_corrupted_crc_never_moves, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_rx_valid_frames_do_move, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_rx_ring_overflow_counted, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_rx_tx_overflow_counted, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_rx_telemetry_rates, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_rx_timing_overruns, setup, teardown),
    };
    return cmocka_run_group_tests_name("app_rx", tests, NULL, NULL);
}
