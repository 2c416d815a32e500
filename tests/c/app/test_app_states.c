/*
 * test_app_states.c - every transition of the state machine (allowed and refused), the host and
 * drive watchdogs at their limits, moves, the controlled stop, lockstep.
 */
#include <math.h>
#include <string.h>

#include "app_test_util.h"

static int setup(void **state)
{
    *state = tu_new(NULL);
    return 0;
}

static int setup_lockstep(void **state)
{
    pcw_app_cfg_t cfg;
    pcw_app_cfg_default(&cfg);
    cfg.lockstep = true;
    *state = tu_new(&cfg);
    return 0;
}

static int teardown(void **state)
{
    tu_free(*state);
    return 0;
}

static void assert_zero_torque(const tu_fx_t *fx)
{
    for (size_t j = 0; j < 8; j++) {
        assert_true(fx->last_torque[j] == 0.0f);
    }
}

static uint32_t rej(const tu_fx_t *fx, pcw_app_reject_t r)
{
    return tu_counters(fx).rejects[r];
}

static void test_app_states_boot_to_idle(void **state)
{
    tu_fx_t *fx = *state;
    assert_int_equal(tu_state(fx), PCW_APP_STATE_BOOT);
    tu_step(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    assert_int_equal(tu_fault(fx), PCW_APP_FAULT_NONE);
    /* The first tick sends zero torque and the first status; the other telemetry follows
     * one message per tick (staggered). */
    assert_int_equal(fx->tx_count[PCW_CAN_DRIVE_CMD12_FRAME_ID], 1);
    assert_int_equal(fx->tx_count[PCW_CAN_DRIVE_CMD34_FRAME_ID], 1);
    assert_true(fx->have_status);
    assert_int_equal(fx->tx_count[PCW_CAN_CTRL_POSE_FRAME_ID], 0);
    tu_cycles(fx, PCW_APP_TLM_COUNT);
    assert_int_equal(fx->tx_count[PCW_CAN_CTRL_INFO_FRAME_ID], 1);
    assert_int_equal(fx->status.state, PCW_APP_STATE_IDLE);
    assert_int_equal(fx->info.protocol_version, PCW_PROTOCOL_VERSION);
    assert_int_equal(fx->info.control_period, 2000);
    assert_int_equal(fx->tx_bad_crc, 0);
    assert_false(fx->nonzero_torque_seen);
}

static void test_app_states_enable_refused_without_heartbeat(void **state)
{
    tu_fx_t *fx = *state;
    fx->plant_on = true;
    tu_cycles(fx, 3);
    tu_command(fx, PCW_APP_CMD_ENABLE, 1, 1, 1);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    assert_int_equal(rej(fx, PCW_APP_REJ_NOT_ALLOWED), 1);
    assert_int_equal(tu_counters(fx).rx_rejects, 1);
}

static void test_app_states_enable_refused_without_drives(void **state)
{
    tu_fx_t *fx = *state;
    fx->hb_on = true;
    fx->plant_on = true;
    fx->drive_mute[2] = true; /* drive 3 never speaks */
    tu_cycles(fx, 3);
    tu_command(fx, PCW_APP_CMD_ENABLE, 1, 1, 1);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    assert_int_equal(rej(fx, PCW_APP_REJ_NOT_ALLOWED), 1);
}

static void test_app_states_enable_refused_with_stale_drives(void **state)
{
    tu_fx_t *fx = *state;
    fx->hb_on = true;
    fx->plant_on = true;
    tu_cycles(fx, 3);
    fx->plant_on = false; /* drives fall silent: stale after drive_timeout_cycles */
    tu_cycles(fx, fx->cfg.drive_timeout_cycles + 1);
    tu_command(fx, PCW_APP_CMD_ENABLE, 1, 1, 1);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    assert_int_equal(rej(fx, PCW_APP_REJ_NOT_ALLOWED), 1);
}

static void test_app_states_enable_refused_with_drive_not_ok(void **state)
{
    tu_fx_t *fx = *state;
    fx->hb_on = true;
    fx->plant_on = true;
    fx->drive_status[1] = 1; /* DISABLED */
    tu_cycles(fx, 3);
    tu_command(fx, PCW_APP_CMD_ENABLE, 1, 1, 1);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    assert_int_equal(rej(fx, PCW_APP_REJ_NOT_ALLOWED), 1);
}

static void test_app_states_enable_refused_when_bus_off(void **state)
{
    tu_fx_t *fx = *state;
    fx->hb_on = true;
    fx->plant_on = true;
    tu_cycles(fx, 3);
    pcw_can_status_t bus = {0};
    bus.state = PCW_CAN_STATE_BUS_OFF;
    pcw_app_set_bus_status(&fx->app, 0u, &bus);
    tu_command(fx, PCW_APP_CMD_ENABLE, 1, 1, 1);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    assert_int_equal(rej(fx, PCW_APP_REJ_NOT_ALLOWED), 1);
}

static void test_app_states_enable_and_mode(void **state)
{
    tu_fx_t *fx = *state;
    fx->plant_on = true;
    fx->hb_on = true;
    tu_cycles(fx, 3);
    tu_command(fx, PCW_APP_CMD_ENABLE, PCW_DIST_SCHEME_MTN, 0, 1);
    tu_cycles(fx, 30);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ENABLED);
    pcw_app_info_t info = tu_info(fx);
    assert_int_equal(info.mode.scheme, PCW_DIST_SCHEME_MTN);
    assert_false(info.mode.compensation);
    assert_true(info.mode.torque_limits);
    assert_int_equal(fx->status.state, PCW_APP_STATE_ENABLED);
    assert_int_equal(fx->status.scheme, PCW_DIST_SCHEME_MTN);
    assert_int_equal(fx->status.compensation, 0);
    assert_int_equal(fx->status.torque_limits, 1);
    assert_int_equal(tu_counters(fx).rx_rejects, 0);
    /* ENABLE again is refused and changes nothing. */
    tu_command(fx, PCW_APP_CMD_ENABLE, PCW_DIST_SCHEME_MIFDC, 1, 0);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ENABLED);
    assert_int_equal(tu_info(fx).mode.scheme, PCW_DIST_SCHEME_MTN);
    assert_int_equal(rej(fx, PCW_APP_REJ_NOT_ALLOWED), 1);
}

static void test_app_states_disable(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    tu_command(fx, PCW_APP_CMD_DISABLE, 0, 0, 0);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    assert_zero_torque(fx);
    /* DISABLE in IDLE is accepted and changes nothing. */
    tu_command(fx, PCW_APP_CMD_DISABLE, 0, 0, 0);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    assert_int_equal(tu_counters(fx).rx_rejects, 0);
}

static void test_app_states_estop_and_clear(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    tu_command(fx, PCW_APP_CMD_ESTOP, 0, 0, 0);
    /* Zero torque goes out in the same step, before the next tick. */
    tu_step(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ESTOP);
    assert_int_equal(tu_fault(fx), PCW_APP_FAULT_ESTOP);
    assert_zero_torque(fx);
    /* Refused in ESTOP: ENABLE, DISABLE, RESET_POSE. */
    tu_command(fx, PCW_APP_CMD_ENABLE, 1, 1, 1);
    tu_command(fx, PCW_APP_CMD_DISABLE, 0, 0, 0);
    tu_command(fx, PCW_APP_CMD_RESET_POSE, 0, 0, 0);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ESTOP);
    assert_int_equal(rej(fx, PCW_APP_REJ_NOT_ALLOWED), 3);
    tu_command(fx, PCW_APP_CMD_CLEAR_FAULT, 0, 0, 0);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    assert_int_equal(tu_fault(fx), PCW_APP_FAULT_NONE);
    /* CLEAR_FAULT in IDLE is refused. */
    tu_command(fx, PCW_APP_CMD_CLEAR_FAULT, 0, 0, 0);
    tu_cycle(fx);
    assert_int_equal(rej(fx, PCW_APP_REJ_NOT_ALLOWED), 4);
    /* ESTOP from IDLE too. */
    tu_command(fx, PCW_APP_CMD_ESTOP, 0, 0, 0);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ESTOP);
}

static void test_app_states_reset_pose(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    tu_command(fx, PCW_APP_CMD_RESET_POSE, 0, 0, 0);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ENABLED);
    assert_int_equal(rej(fx, PCW_APP_REJ_NOT_ALLOWED), 1);
    tu_command(fx, PCW_APP_CMD_DISABLE, 0, 0, 0);
    tu_command(fx, PCW_APP_CMD_RESET_POSE, 0, 0, 0);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    assert_int_equal(rej(fx, PCW_APP_REJ_NOT_ALLOWED), 1);
    pcw_app_info_t info = tu_info(fx);
    assert_true(fabsf(info.pose.v[0]) < 1e-3f && fabsf(info.pose.v[1]) < 1e-3f);
}

static void test_app_states_nop_everywhere(void **state)
{
    tu_fx_t *fx = *state;
    tu_step(fx);
    tu_command(fx, PCW_APP_CMD_NOP, 0, 0, 0);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    assert_int_equal(tu_counters(fx).rx_rejects, 0);
}

static void test_app_states_move_to_goal(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    tu_goal(fx, 0.2f, 0.1f, 0.0f, 0.0f);
    tu_cycle(fx);
    assert_true(tu_info(fx).planning || tu_state(fx) == PCW_APP_STATE_MOVING);
    assert_int_equal(tu_info(fx).goal_status, PCW_APP_GOAL_ACCEPTED);
    /* A second goal while planning or moving is refused. */
    tu_goal(fx, 1.0f, 0.0f, 0.0f, 0.0f);
    tu_cycle(fx);
    assert_int_equal(rej(fx, PCW_APP_REJ_NOT_ALLOWED), 1);
    assert_int_equal(tu_info(fx).goal_status, PCW_APP_GOAL_REJECTED_STATE);
    assert_int_equal(tu_info(fx).goal_counter, 1); /* the second goal frame */
    /* Let the first one run: planning is bounded, the move reaches its goal. */
    assert_true(tu_run_until_state(fx, PCW_APP_STATE_MOVING, 2000));
    const pcw_app_info_t mv = tu_info(fx);
    assert_true(mv.move_duration > 0.0f && mv.move_duration < 30.0f);
    assert_true(tu_run_until_state(fx, PCW_APP_STATE_ENABLED,
                                   (uint32_t)(mv.move_duration / 0.002f) + 10u));
    tu_cycles(fx, 30);
    const pcw_app_info_t done = tu_info(fx);
    assert_int_equal(done.goal_status, PCW_APP_GOAL_DONE);
    assert_int_equal(done.goal_counter, 0); /* DONE refers to the first goal again */
    assert_int_equal(fx->status.goal_counter, 0);
    assert_true(fabsf(done.pose.v[0] - 0.2f) < 0.01f);
    assert_true(fabsf(done.pose.v[1] - 0.1f) < 0.01f);
    assert_int_equal(fx->status.goal_status, PCW_APP_GOAL_DONE);
    for (size_t j = 0; j < 8; j++) {
        assert_true(fx->max_over_limit[j] <= 0.0025f); /* the step's own limits (load transfer) */
    }
}

/* Moves in sequence (the planner is reusable), the second with a requested duration and a turn. */
static void test_app_states_two_moves(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    tu_goal(fx, 0.3f, 0.0f, 0.0f, 0.0f);
    assert_true(tu_run_until_state(fx, PCW_APP_STATE_MOVING, 3000));
    assert_true(tu_run_until_state(fx, PCW_APP_STATE_ENABLED, 10000));
    assert_int_equal(tu_info(fx).goal_status, PCW_APP_GOAL_DONE);
    tu_goal(fx, 0.0f, 0.2f, 0.5f, 6.0f);
    assert_true(tu_run_until_state(fx, PCW_APP_STATE_MOVING, 3000));
    const pcw_app_info_t mv = tu_info(fx);
    assert_int_equal(mv.goal_status, PCW_APP_GOAL_ACCEPTED);
    assert_true(fabsf(mv.move_duration - 6.0f) < 1e-3f); /* safe as requested: used as is */
    assert_true(tu_run_until_state(fx, PCW_APP_STATE_ENABLED, 3100));
    tu_cycles(fx, 50);
    const pcw_app_info_t done = tu_info(fx);
    assert_int_equal(done.goal_status, PCW_APP_GOAL_DONE);
    assert_int_equal(done.goal_counter, 1);
    assert_true(fabsf(done.pose.v[0]) < 0.01f);
    assert_true(fabsf(done.pose.v[1] - 0.2f) < 0.01f);
    assert_true(fabsf(done.pose.v[2] - 0.5f) < 0.01f);
    assert_int_equal(tu_counters(fx).rx_rejects, 0);
}

static void test_app_states_goal_refused_outside_enabled(void **state)
{
    tu_fx_t *fx = *state;
    fx->plant_on = true;
    fx->hb_on = true;
    tu_cycles(fx, 3);
    tu_goal(fx, 0.5f, 0.0f, 0.0f, 0.0f);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    assert_int_equal(rej(fx, PCW_APP_REJ_NOT_ALLOWED), 1);
    assert_int_equal(tu_info(fx).goal_status, PCW_APP_GOAL_REJECTED_STATE);
    assert_false(tu_info(fx).planning);
}

static void test_app_states_goal_too_fast_stretched(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    tu_goal(fx, 2.0f, 1.0f, 0.0f, 0.1f); /* 2.2 m in 0.1 s: far beyond mu g */
    assert_true(tu_run_until_state(fx, PCW_APP_STATE_MOVING, 3000));
    const pcw_app_info_t i = tu_info(fx);
    assert_int_equal(i.goal_status, PCW_APP_GOAL_STRETCHED);
    assert_true(i.move_duration > 0.5f);
}

static void test_app_states_goal_too_fast_rejected_without_stretch(void **state)
{
    tu_fx_t *fx = *state;
    uint32_t idx = 0;
    while (idx < pcw_app_param_count() && strcmp(pcw_app_param_name(idx), "app_goal_stretch") != 0) {
        idx++;
    }
    tu_step(fx);
    assert_int_equal(pcw_app_param_set(&fx->app, idx, 0.0f), PCW_APP_PARAM_OK);
    tu_enable(fx);
    tu_goal(fx, 2.0f, 1.0f, 0.0f, 0.1f);
    for (uint32_t n = 0; n < 3000 && (tu_info(fx).planning || n == 0); n++) {
        tu_cycle(fx);
    }
    assert_false(tu_info(fx).planning);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ENABLED);
    assert_int_equal(tu_info(fx).goal_status, PCW_APP_GOAL_REJECTED_UNSAFE);
    assert_int_equal(tu_info(fx).plan_outcome, PCW_TRAJ_OUTCOME_REJECTED);
    tu_cycles(fx, 30);
    assert_int_equal(fx->status.goal_status, PCW_APP_GOAL_REJECTED_UNSAFE);
}

static void start_move(tu_fx_t *fx, float x, float dur)
{
    tu_enable(fx);
    tu_goal(fx, x, 0.0f, 0.0f, dur);
    assert_true(tu_run_until_state(fx, PCW_APP_STATE_MOVING, 3000));
}

static void test_app_states_disable_while_moving_stops(void **state)
{
    tu_fx_t *fx = *state;
    start_move(fx, 1.0f, 4.0f);
    tu_cycles(fx, 1000); /* mid-move, at speed */
    assert_int_equal(tu_state(fx), PCW_APP_STATE_MOVING);
    assert_true(fabsf(tu_info(fx).ref.xd.v[0]) > 0.2f);
    tu_command(fx, PCW_APP_CMD_DISABLE, 0, 0, 0);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_STOPPING);
    assert_int_equal(tu_info(fx).goal_status, PCW_APP_GOAL_ABORTED);
    assert_true(tu_run_until_state(fx, PCW_APP_STATE_IDLE, 2000));
    assert_int_equal(tu_fault(fx), PCW_APP_FAULT_NONE);
    tu_cycle(fx);
    assert_zero_torque(fx);
}

static void test_app_states_estop_while_moving(void **state)
{
    tu_fx_t *fx = *state;
    start_move(fx, 1.0f, 3.0f);
    tu_cycles(fx, 500);
    assert_true(fx->nonzero_torque_seen);
    tu_command(fx, PCW_APP_CMD_ESTOP, 0, 0, 0);
    tu_step(fx); /* no tick needed: zero torque goes out with the command */
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ESTOP);
    assert_int_equal(tu_info(fx).goal_status, PCW_APP_GOAL_ABORTED);
    assert_zero_torque(fx);
}

/* In STOPPING: DISABLE is accepted (already stopping), ENABLE and goals are refused, ESTOP wins. */
static void test_app_states_stopping_commands(void **state)
{
    tu_fx_t *fx = *state;
    start_move(fx, 1.0f, 3.0f);
    tu_cycles(fx, 500);
    tu_command(fx, PCW_APP_CMD_DISABLE, 0, 0, 0);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_STOPPING);
    const uint32_t na = tu_counters(fx).rejects[PCW_APP_REJ_NOT_ALLOWED];
    tu_command(fx, PCW_APP_CMD_DISABLE, 0, 0, 0);
    tu_cycle(fx);
    assert_int_equal(tu_counters(fx).rejects[PCW_APP_REJ_NOT_ALLOWED], na);
    tu_command(fx, PCW_APP_CMD_ENABLE, 1, 1, 1);
    tu_cycle(fx);
    tu_goal(fx, 0.0f, 0.0f, 0.0f, 0.0f);
    tu_cycle(fx);
    tu_command(fx, PCW_APP_CMD_CLEAR_FAULT, 0, 0, 0);
    tu_cycle(fx);
    assert_int_equal(tu_counters(fx).rejects[PCW_APP_REJ_NOT_ALLOWED], na + 3u);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_STOPPING);
    tu_command(fx, PCW_APP_CMD_ESTOP, 0, 0, 0);
    tu_step(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ESTOP);
    assert_zero_torque(fx);
}

/* In FAULT: only CLEAR_FAULT and ESTOP act; ENABLE, DISABLE, RESET_POSE, goals are refused. */
static void test_app_states_fault_commands(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    fx->drive_status[0] = 2;
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_FAULT);
    fx->drive_status[0] = 0;
    tu_command(fx, PCW_APP_CMD_ENABLE, 1, 1, 1);
    tu_cycle(fx);
    tu_command(fx, PCW_APP_CMD_DISABLE, 0, 0, 0);
    tu_cycle(fx);
    tu_command(fx, PCW_APP_CMD_RESET_POSE, 0, 0, 0);
    tu_cycle(fx);
    tu_goal(fx, 0.1f, 0.0f, 0.0f, 0.0f);
    tu_cycle(fx);
    assert_int_equal(tu_counters(fx).rejects[PCW_APP_REJ_NOT_ALLOWED], 4);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_FAULT);
    assert_int_equal(tu_fault(fx), PCW_APP_FAULT_DRIVE_FAULT);
    tu_command(fx, PCW_APP_CMD_ESTOP, 0, 0, 0);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ESTOP);
    tu_command(fx, PCW_APP_CMD_CLEAR_FAULT, 0, 0, 0);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    tu_command(fx, PCW_APP_CMD_ENABLE, 1, 1, 1);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ENABLED);
}

static void test_app_states_host_timeout_enabled(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    fx->hb_on = false;
    tu_cycles(fx, fx->cfg.host_timeout_us / fx->cfg.control_period_us + 3u);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_FAULT);
    assert_int_equal(tu_fault(fx), PCW_APP_FAULT_HOST_TIMEOUT);
    assert_zero_torque(fx);
    tu_cycles(fx, 30);
    assert_int_equal(fx->status.state, PCW_APP_STATE_FAULT);
    assert_int_equal(fx->status.fault_code, PCW_APP_FAULT_HOST_TIMEOUT);
    /* CLEAR_FAULT needs nothing but is allowed; ENABLE stays refused until the host is back. */
    tu_command(fx, PCW_APP_CMD_CLEAR_FAULT, 0, 0, 0);
    tu_command(fx, PCW_APP_CMD_ENABLE, 1, 1, 1);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    assert_int_equal(rej(fx, PCW_APP_REJ_NOT_ALLOWED), 1);
}

/* The exact boundary, on the step-level API: a tick at age == timeout keeps ENABLED, the
 * first tick past it faults. */
static void test_app_states_host_timeout_boundary(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    fx->hb_on = false;
    const uint32_t period = fx->cfg.control_period_us;
    /* Align a heartbeat to a tick: push it and step at the same time. */
    tu_drive_states(fx);
    tu_heartbeat(fx);
    tu_step(fx);
    const uint64_t hb = fx->now_us;
    fx->now_us += period;
    /* host_timeout_us is a multiple of the period: a tick lands exactly on the limit. */
    assert_int_equal(fx->cfg.host_timeout_us % period, 0);
    while (fx->now_us <= hb + fx->cfg.host_timeout_us) {
        tu_drive_states(fx);
        tu_step(fx);
        assert_int_equal(tu_state(fx), PCW_APP_STATE_ENABLED);
        fx->now_us += period;
    }
    tu_drive_states(fx);
    tu_step(fx); /* age = timeout + one period */
    assert_int_equal(tu_state(fx), PCW_APP_STATE_FAULT);
    assert_int_equal(tu_fault(fx), PCW_APP_FAULT_HOST_TIMEOUT);
}

/* Only valid HostHeartbeat frames feed the watchdog: other valid frames, or heartbeats with a
 * bad CRC or a repeated counter, do not. */
static void test_app_states_only_valid_heartbeats_feed(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    fx->hb_on = false;
    uint8_t b[8];
    const uint8_t n = tu_build_heartbeat(fx, b);
    tu_push_raw(fx, PCW_CAN_HOST_HEARTBEAT_FRAME_ID, b, n);
    fx->hb_last_us = fx->now_us;
    tu_cycle(fx);
    const uint32_t cycles = fx->cfg.host_timeout_us / fx->cfg.control_period_us + 2u;
    for (uint32_t i = 0; i < cycles && tu_state(fx) == PCW_APP_STATE_ENABLED; i++) {
        tu_command(fx, PCW_APP_CMD_NOP, 0, 0, 0);      /* valid, but not a heartbeat */
        tu_push_raw(fx, PCW_CAN_HOST_HEARTBEAT_FRAME_ID, b, n); /* repeated counter */
        uint8_t c[8];
        tu_build_heartbeat(fx, c);
        c[1] ^= 0x01u; /* bad CRC */
        tu_push_raw(fx, PCW_CAN_HOST_HEARTBEAT_FRAME_ID, c, n);
        tu_cycle(fx);
    }
    assert_int_equal(tu_state(fx), PCW_APP_STATE_FAULT);
    assert_int_equal(tu_fault(fx), PCW_APP_FAULT_HOST_TIMEOUT);
    assert_true(rej(fx, PCW_APP_REJ_BAD_CRC) > 0);
    assert_true(rej(fx, PCW_APP_REJ_BAD_COUNTER) > 0);
}

static void test_app_states_drive_timeout(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    fx->drive_mute[3] = true;
    /* drive_timeout_cycles ticks without a state are tolerated... */
    for (uint32_t i = 0; i < fx->cfg.drive_timeout_cycles; i++) {
        tu_cycle(fx);
        assert_int_equal(tu_state(fx), PCW_APP_STATE_ENABLED);
    }
    /* ...the next one faults, with zero torque in that very tick. */
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_FAULT);
    assert_int_equal(tu_fault(fx), PCW_APP_FAULT_DRIVE_TIMEOUT);
    assert_zero_torque(fx);
    tu_cycles(fx, 80);
    assert_true(fx->have_diag[6]);
    assert_true(fx->diag[6].drive_missed4 >= fx->cfg.drive_timeout_cycles + 1);
    assert_int_equal(fx->diag[6].drive_missed1, 0);
}

static void test_app_states_drive_fault_and_disabled(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    fx->drive_status[0] = 3; /* OVERCURRENT */
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_FAULT);
    assert_int_equal(tu_fault(fx), PCW_APP_FAULT_DRIVE_FAULT);
    assert_zero_torque(fx);
    fx->drive_status[0] = 0;
    tu_command(fx, PCW_APP_CMD_CLEAR_FAULT, 0, 0, 0);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    tu_command(fx, PCW_APP_CMD_ENABLE, 1, 1, 1);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ENABLED);
    fx->drive_status[2] = 1; /* DISABLED */
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_FAULT);
    assert_int_equal(tu_fault(fx), PCW_APP_FAULT_DRIVE_DISABLED);
}

static void test_app_states_bus_off_faults(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    pcw_can_status_t bus = {0};
    bus.state = PCW_CAN_STATE_BUS_OFF;
    bus.tx_err_cnt = 255;
    bus.bus_off_count = 1;
    pcw_app_set_bus_status(&fx->app, 0u, &bus);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_FAULT);
    assert_int_equal(tu_fault(fx), PCW_APP_FAULT_BUS_OFF);
    tu_cycles(fx, 80);
    assert_int_equal(fx->diag[4].can_state, PCW_CAN_STATE_BUS_OFF);
    assert_int_equal(fx->diag[4].tx_err_count, 255);
    assert_int_equal(fx->diag[4].bus_off_count, 1);
}

/* Heartbeat lost at speed: a controlled stop (reference deceleration within stop_decel, torques
 * within T_lim, the robot comes to rest), then zero torque and FAULT HOST_TIMEOUT. */
static void test_app_states_host_loss_while_moving_stops_safely(void **state)
{
    tu_fx_t *fx = *state;
    start_move(fx, 2.0f, 5.0f);
    tu_cycles(fx, 1200);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_MOVING);
    const float v_before = tu_info(fx).ref.xd.v[0];
    assert_true(v_before > 0.3f);
    fx->hb_on = false;
    memset(fx->max_abs_torque, 0, sizeof fx->max_abs_torque);
    memset(fx->max_over_limit, 0, sizeof fx->max_over_limit);
    assert_true(tu_run_until_state(fx, PCW_APP_STATE_STOPPING, 200));
    const uint64_t t_stop = fx->now_us;
    float v_prev = tu_info(fx).ref.xd.v[0];
    uint32_t n = 0;
    while (tu_state(fx) == PCW_APP_STATE_STOPPING && n++ < 5000) {
        tu_cycle(fx);
        const pcw_app_info_t i = tu_info(fx);
        if (i.state != PCW_APP_STATE_STOPPING) {
            break;
        }
        const float v = i.ref.xd.v[0];
        const float a = (v_prev - v) / 0.002f;
        assert_true(a <= fx->cfg.stop_decel * 1.01f + 1e-3f); /* decelerates at the safe rate */
        assert_true(v <= v_prev + 1e-6f);                     /* never speeds up */
        assert_true(v >= -1e-6f);                             /* never reverses */
        v_prev = v;
        assert_true(i.mode.torque_limits);
    }
    assert_int_equal(tu_state(fx), PCW_APP_STATE_FAULT);
    assert_int_equal(tu_fault(fx), PCW_APP_FAULT_HOST_TIMEOUT);
    assert_int_equal(tu_info(fx).goal_status, PCW_APP_GOAL_ABORTED);
    for (size_t j = 0; j < 8; j++) {
        assert_true(fx->max_over_limit[j] <= 0.0025f); /* the step's own limits (load transfer) */
    }
    /* The stop took about v / stop_decel plus the settle time. */
    const double t = (double)(fx->now_us - t_stop) * 1e-6;
    const double expect = v_before / fx->cfg.stop_decel + fx->cfg.stop_settle_us * 1e-6;
    assert_true(t < expect + 0.1);
    tu_cycle(fx);
    assert_zero_torque(fx);
}

/* The robot is blocked while the reference moves on: the error and F* grow until the tracking
 * fault; every torque on the bus stays within T_lim (torque limits on) and the fault zeroes them. */
static void test_app_states_torque_never_beyond_t_lim(void **state)
{
    tu_fx_t *fx = *state;
    start_move(fx, 2.0f, 3.0f);
    fx->plant_stuck = true;
    bool saturated = false;
    uint32_t n = 0;
    while (tu_state(fx) == PCW_APP_STATE_MOVING && n++ < 5000) {
        tu_cycle(fx);
        float t_lim[8]; /* the step's own limits: per-wheel loads with load transfer */
        tu_step_limits(fx, t_lim);
        for (size_t j = 0; j < 8; j++) {
            if (!(fabsf(fx->last_torque[j]) <= t_lim[j] + 0.0025f)) {
                fail_msg("joint %zu: %g N m beyond T_lim %g", j, fx->last_torque[j], t_lim[j]);
            }
        }
        saturated = saturated || (tu_info(fx).limited != 0u);
    }
    assert_true(saturated); /* the limits were really exercised */
    assert_int_equal(tu_state(fx), PCW_APP_STATE_FAULT);
    assert_int_equal(tu_fault(fx), PCW_APP_FAULT_TRACKING);
    assert_zero_torque(fx);
}

static void test_app_states_lockstep_ticks_on_simtick(void **state)
{
    tu_fx_t *fx = *state;
    fx->plant_on = true;
    tu_step(fx); /* boot */
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    const uint32_t ticks0 = tu_counters(fx).ticks;
    const uint64_t t0 = tu_info(fx).now_us;
    /* Without SimTick, time passing on the caller's clock does nothing. */
    fx->now_us += 1000000u;
    tu_step(fx);
    assert_int_equal(tu_counters(fx).ticks, ticks0);
    tu_cycles(fx, 10);
    assert_int_equal(tu_counters(fx).ticks, ticks0 + 10);
    assert_true(tu_info(fx).now_us == t0 + 10u * fx->cfg.control_period_us);
    /* Two SimTicks in one step: one tick per step, the second waits in the ring. */
    tu_simtick(fx);
    tu_simtick(fx);
    tu_step(fx);
    assert_int_equal(tu_counters(fx).ticks, ticks0 + 11);
    assert_int_equal(pcw_app_rx_pending(&fx->app), 1);
    tu_step(fx);
    assert_int_equal(tu_counters(fx).ticks, ticks0 + 12);
    assert_int_equal(fx->info.lockstep, 1);
    assert_int_equal(tu_counters(fx).rx_rejects, 0);
}

static void test_app_states_lockstep_enable_and_heartbeat_in_sim_time(void **state)
{
    tu_fx_t *fx = *state;
    tu_enable(fx);
    /* Host silent in sim time: the watchdog counts SimTicks, not the caller's clock. */
    fx->hb_on = false;
    tu_heartbeat(fx);
    /* The heartbeat is taken at sim time T, the k-th tick after it runs at T + k periods. */
    const uint32_t limit = fx->cfg.host_timeout_us / fx->cfg.control_period_us;
    tu_cycles(fx, limit);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ENABLED);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_FAULT);
    assert_int_equal(tu_fault(fx), PCW_APP_FAULT_HOST_TIMEOUT);
}

static void test_app_states_simtick_refused_free_running(void **state)
{
    tu_fx_t *fx = *state;
    tu_step(fx);
    const uint32_t ticks0 = tu_counters(fx).ticks;
    tu_simtick(fx);
    tu_step(fx);
    assert_int_equal(tu_counters(fx).ticks, ticks0);
    assert_int_equal(rej(fx, PCW_APP_REJ_NOT_ALLOWED), 1);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
}

static void test_app_states_shutdown_zero_torque(void **state)
{
    tu_fx_t *fx = *state;
    start_move(fx, 1.0f, 3.0f);
    tu_cycles(fx, 300);
    assert_true(fx->nonzero_torque_seen);
    assert_int_equal(pcw_app_shutdown(&fx->app), PCW_OK);
    pcw_can_frame_t f;
    int n = 0;
    while (pcw_app_tx_pop(&fx->app, &f) == PCW_OK) {
        n++;
        struct pcw_can_drive_cmd12_t m;
        assert_int_equal(pcw_can_drive_cmd12_unpack(&m, f.data, f.len), 0);
        assert_int_equal(m.torque_roll1, 0);
        assert_int_equal(m.torque_steer1, 0);
        assert_int_equal(m.torque_roll2, 0);
        assert_int_equal(m.torque_steer2, 0);
    }
    assert_int_equal(n, 2);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_app_states_boot_to_idle, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_enable_refused_without_heartbeat, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_enable_refused_without_drives, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_enable_refused_with_stale_drives, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_enable_refused_with_drive_not_ok, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_enable_refused_when_bus_off, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_enable_and_mode, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_disable, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_estop_and_clear, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_reset_pose, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_nop_everywhere, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_move_to_goal, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_two_moves, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_goal_refused_outside_enabled, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_goal_too_fast_stretched, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_goal_too_fast_rejected_without_stretch, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_disable_while_moving_stops, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_estop_while_moving, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_stopping_commands, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_fault_commands, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_host_timeout_enabled, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_host_timeout_boundary, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_only_valid_heartbeats_feed, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_drive_timeout, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_drive_fault_and_disabled, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_bus_off_faults, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_host_loss_while_moving_stops_safely, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_torque_never_beyond_t_lim, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_lockstep_ticks_on_simtick, setup_lockstep, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_lockstep_enable_and_heartbeat_in_sim_time, setup_lockstep, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_simtick_refused_free_running, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_states_shutdown_zero_torque, setup, teardown),
    };
    return cmocka_run_group_tests_name("app_states", tests, NULL, NULL);
}
