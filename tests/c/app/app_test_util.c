/*
 * app_test_util.c - mock CAN side and kinematic plant for the application tests.
 */
#include "app_test_util.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

tu_fx_t *tu_new(const pcw_app_cfg_t *cfg)
{
    tu_fx_t *fx = calloc(1, sizeof *fx);
    assert_non_null(fx);
    if (cfg != NULL) {
        fx->cfg = *cfg;
    } else {
        pcw_app_cfg_default(&fx->cfg);
    }
    assert_int_equal(pcw_app_init(&fx->app, &fx->cfg), PCW_OK);
    pcw_e2e_tx_init(&fx->tx_cmd);
    pcw_e2e_tx_init(&fx->tx_hb);
    pcw_e2e_tx_init(&fx->tx_goal);
    pcw_e2e_tx_init(&fx->tx_param);
    pcw_e2e_tx_init(&fx->tx_tick);
    for (size_t i = 0; i < 4; i++) {
        pcw_e2e_tx_init(&fx->tx_drive[i]);
    }
    fx->hb_period_us = 50000u;
    fx->now_us = 1000000u; /* not zero: age arithmetic must not rely on a zero origin */
    return fx;
}

void tu_free(tu_fx_t *fx)
{
    free(fx);
}

void tu_push_raw(tu_fx_t *fx, uint32_t id, const uint8_t *data, uint8_t len)
{
    pcw_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = id;
    f.len = len;
    if (len > 0) {
        memcpy(f.data, data, len);
    }
    assert_int_equal(pcw_app_rx_push(&fx->app, &f, fx->now_us), PCW_OK);
}

static int16_t raw_s(float v, float scale)
{
    return (int16_t)lrintf(v / scale);
}

uint8_t tu_build_heartbeat(tu_fx_t *fx, uint8_t *buf)
{
    struct pcw_can_host_heartbeat_t m = {0};
    assert_int_equal(pcw_can_host_heartbeat_pack(buf, &m, 8), PCW_CAN_HOST_HEARTBEAT_LENGTH);
    pcw_e2e_tx_protect(&fx->tx_hb, PCW_CAN_HOST_HEARTBEAT_FRAME_ID, buf,
                       PCW_CAN_HOST_HEARTBEAT_LENGTH);
    return PCW_CAN_HOST_HEARTBEAT_LENGTH;
}

uint8_t tu_build_command(tu_fx_t *fx, uint8_t *buf, uint8_t cmd, uint8_t scheme, uint8_t comp,
                         uint8_t limits)
{
    struct pcw_can_host_command_t m = {0};
    m.command = cmd;
    m.scheme = scheme;
    m.compensation = comp;
    m.torque_limits = limits;
    assert_int_equal(pcw_can_host_command_pack(buf, &m, 8), PCW_CAN_HOST_COMMAND_LENGTH);
    pcw_e2e_tx_protect(&fx->tx_cmd, PCW_CAN_HOST_COMMAND_FRAME_ID, buf,
                       PCW_CAN_HOST_COMMAND_LENGTH);
    return PCW_CAN_HOST_COMMAND_LENGTH;
}

uint8_t tu_build_goal(tu_fx_t *fx, uint8_t *buf, float x, float y, float theta, float dur)
{
    struct pcw_can_host_move_goal_t m = {0};
    m.x = raw_s(x, PCW_WIRE_HOST_MOVE_GOAL_X_SCALE);
    m.y = raw_s(y, PCW_WIRE_HOST_MOVE_GOAL_Y_SCALE);
    m.theta = raw_s(theta, PCW_WIRE_HOST_MOVE_GOAL_THETA_SCALE);
    m.duration = (uint16_t)lrintf(dur / PCW_WIRE_HOST_MOVE_GOAL_DURATION_SCALE);
    assert_int_equal(pcw_can_host_move_goal_pack(buf, &m, 8), PCW_CAN_HOST_MOVE_GOAL_LENGTH);
    pcw_e2e_tx_protect(&fx->tx_goal, PCW_CAN_HOST_MOVE_GOAL_FRAME_ID, buf,
                       PCW_CAN_HOST_MOVE_GOAL_LENGTH);
    return PCW_CAN_HOST_MOVE_GOAL_LENGTH;
}

uint8_t tu_build_param(tu_fx_t *fx, uint8_t *buf, uint8_t op, uint8_t field, uint8_t index,
                       float value)
{
    struct pcw_can_host_param_request_t m = {0};
    m.op = op;
    m.field = field;
    m.index = index;
    m.value = value;
    assert_int_equal(pcw_can_host_param_request_pack(buf, &m, 8),
                     PCW_CAN_HOST_PARAM_REQUEST_LENGTH);
    pcw_e2e_tx_protect(&fx->tx_param, PCW_CAN_HOST_PARAM_REQUEST_FRAME_ID, buf,
                       PCW_CAN_HOST_PARAM_REQUEST_LENGTH);
    return PCW_CAN_HOST_PARAM_REQUEST_LENGTH;
}

uint8_t tu_build_drive(tu_fx_t *fx, size_t i, uint8_t *buf)
{
    struct pcw_can_drive1_state_t m = {0};
    m.steer_angle =
        raw_s(pcw_kin_wrap_angle(fx->phi[i]), PCW_WIRE_DRIVE1_STATE_STEER_ANGLE_SCALE);
    m.roll_vel = raw_s(fx->qd[2 * i], PCW_WIRE_DRIVE1_STATE_ROLL_VEL_SCALE);
    m.steer_vel = raw_s(fx->qd[2 * i + 1], PCW_WIRE_DRIVE1_STATE_STEER_VEL_SCALE);
    m.drive_status = fx->drive_status[i];
    assert_int_equal(pcw_can_drive1_state_pack(buf, &m, 8), PCW_CAN_DRIVE1_STATE_LENGTH);
    const uint32_t id = PCW_CAN_DRIVE1_STATE_FRAME_ID + (uint32_t)i;
    pcw_e2e_tx_protect(&fx->tx_drive[i], id, buf, PCW_CAN_DRIVE1_STATE_LENGTH);
    return PCW_CAN_DRIVE1_STATE_LENGTH;
}

uint8_t tu_build_simtick(tu_fx_t *fx, uint8_t *buf)
{
    struct pcw_can_sim_tick_t m = {0};
    m.sim_time = (uint32_t)fx->now_us;
    assert_int_equal(pcw_can_sim_tick_pack(buf, &m, 8), PCW_CAN_SIM_TICK_LENGTH);
    pcw_e2e_tx_protect(&fx->tx_tick, PCW_CAN_SIM_TICK_FRAME_ID, buf, PCW_CAN_SIM_TICK_LENGTH);
    return PCW_CAN_SIM_TICK_LENGTH;
}

void tu_heartbeat(tu_fx_t *fx)
{
    uint8_t b[8];
    const uint8_t n = tu_build_heartbeat(fx, b);
    tu_push_raw(fx, PCW_CAN_HOST_HEARTBEAT_FRAME_ID, b, n);
    fx->hb_last_us = fx->now_us;
}

void tu_command(tu_fx_t *fx, uint8_t cmd, uint8_t scheme, uint8_t comp, uint8_t limits)
{
    uint8_t b[8];
    const uint8_t n = tu_build_command(fx, b, cmd, scheme, comp, limits);
    tu_push_raw(fx, PCW_CAN_HOST_COMMAND_FRAME_ID, b, n);
}

void tu_goal(tu_fx_t *fx, float x, float y, float theta, float dur)
{
    uint8_t b[8];
    const uint8_t n = tu_build_goal(fx, b, x, y, theta, dur);
    tu_push_raw(fx, PCW_CAN_HOST_MOVE_GOAL_FRAME_ID, b, n);
}

void tu_param(tu_fx_t *fx, uint8_t op, uint8_t field, uint8_t index, float value)
{
    uint8_t b[8];
    const uint8_t n = tu_build_param(fx, b, op, field, index, value);
    tu_push_raw(fx, PCW_CAN_HOST_PARAM_REQUEST_FRAME_ID, b, n);
}

void tu_drive_states(tu_fx_t *fx)
{
    for (size_t i = 0; i < 4; i++) {
        if (fx->drive_mute[i]) {
            continue;
        }
        uint8_t b[8];
        const uint8_t n = tu_build_drive(fx, i, b);
        tu_push_raw(fx, PCW_CAN_DRIVE1_STATE_FRAME_ID + (uint32_t)i, b, n);
    }
}

void tu_simtick(tu_fx_t *fx)
{
    uint8_t b[8];
    const uint8_t n = tu_build_simtick(fx, b);
    tu_push_raw(fx, PCW_CAN_SIM_TICK_FRAME_ID, b, n);
}

static void decode(tu_fx_t *fx, const pcw_can_frame_t *f)
{
    assert_true(f->id < 0x800u);
    assert_true(f->len <= 8u);
    fx->tx_count[f->id]++;
    bool ok = false;
    assert_int_equal(pcw_e2e_verify(f->id, f->data, f->len, &ok), PCW_OK);
    if (!ok) {
        fx->tx_bad_crc++;
    }
    switch (f->id) {
    case PCW_CAN_DRIVE_CMD12_FRAME_ID:
    case PCW_CAN_DRIVE_CMD34_FRAME_ID: {
        struct pcw_can_drive_cmd12_t m;
        assert_int_equal(pcw_can_drive_cmd12_unpack(&m, f->data, f->len), 0);
        const size_t o = f->id == PCW_CAN_DRIVE_CMD12_FRAME_ID ? 0u : 4u;
        const int16_t raw[4] = {m.torque_roll1, m.torque_steer1, m.torque_roll2, m.torque_steer2};
        for (size_t j = 0; j < 4; j++) {
            const float t = (float)raw[j] * PCW_WIRE_DRIVE_CMD12_TORQUE_ROLL1_SCALE;
            fx->last_torque[o + j] = t;
            if (fabsf(t) > fx->max_abs_torque[o + j]) {
                fx->max_abs_torque[o + j] = fabsf(t);
            }
            float step_lim[8];
            tu_step_limits(fx, step_lim);
            if (fabsf(t) - step_lim[o + j] > fx->max_over_limit[o + j]) {
                fx->max_over_limit[o + j] = fabsf(t) - step_lim[o + j];
            }
            if (raw[j] != 0) {
                fx->nonzero_torque_seen = true;
            }
        }
        break;
    }
    case PCW_CAN_CTRL_STATUS_FRAME_ID:
        assert_int_equal(pcw_can_ctrl_status_unpack(&fx->status, f->data, f->len), 0);
        fx->have_status = true;
        break;
    case PCW_CAN_CTRL_PARAM_RESPONSE_FRAME_ID:
        assert_int_equal(pcw_can_ctrl_param_response_unpack(&fx->param_resp, f->data, f->len), 0);
        fx->param_resp_count++;
        break;
    case PCW_CAN_CTRL_INFO_FRAME_ID:
        assert_int_equal(pcw_can_ctrl_info_unpack(&fx->info, f->data, f->len), 0);
        break;
    case PCW_CAN_CTRL_DIAG_FRAME_ID: {
        struct pcw_can_ctrl_diag_t d;
        assert_int_equal(pcw_can_ctrl_diag_unpack(&d, f->data, f->len), 0);
        assert_true(d.page < 7u);
        fx->diag[d.page] = d;
        fx->have_diag[d.page] = true;
        break;
    }
    default:
        break;
    }
}

void tu_step(tu_fx_t *fx)
{
    assert_int_equal(pcw_app_step(&fx->app, fx->now_us, NULL), PCW_OK);
    pcw_can_frame_t f;
    while (pcw_app_tx_pop(&fx->app, &f) == PCW_OK) {
        decode(fx, &f);
    }
}

/* Perfect tracking: the plant moves with the reference twist (world -> base frame). */
static void plant_integrate(tu_fx_t *fx, float dt)
{
    pcw_app_info_t info = tu_info(fx);
    const float c = cosf(fx->pose.v[2]);
    const float s = sinf(fx->pose.v[2]);
    const bool driving = info.state == PCW_APP_STATE_ENABLED ||
                         info.state == PCW_APP_STATE_MOVING ||
                         info.state == PCW_APP_STATE_STOPPING;
    pcw_vec3_t xb = {{0.0f, 0.0f, 0.0f}};
    if (driving && !fx->plant_stuck) {
        xb.v[0] = c * info.ref.xd.v[0] + s * info.ref.xd.v[1];
        xb.v[1] = -s * info.ref.xd.v[0] + c * info.ref.xd.v[1];
        xb.v[2] = info.ref.xd.v[2];
    }
    pcw_params_t p;
    pcw_app_get_params(&fx->app, &p);
    pcw_kin_t k;
    assert_int_equal(pcw_kin_update(&k, &p, fx->phi), PCW_OK);
    assert_int_equal(pcw_kin_joint_rates(&k, &xb, fx->qd, NULL), PCW_OK);
    for (size_t i = 0; i < 4; i++) {
        fx->phi[i] = pcw_kin_wrap_angle(fx->phi[i] + fx->qd[2 * i + 1] * dt);
    }
    assert_int_equal(pcw_kin_odom_step(&fx->pose, &xb, dt), PCW_OK);
}

void tu_cycle(tu_fx_t *fx)
{
    const uint32_t period = fx->app.sm.cfg.control_period_us;
    if (fx->plant_on) {
        tu_drive_states(fx);
    }
    if (fx->hb_on && fx->now_us - fx->hb_last_us >= fx->hb_period_us) {
        tu_heartbeat(fx);
    }
    if (fx->app.sm.cfg.lockstep) {
        tu_simtick(fx);
        fx->now_us += period;
        tu_step(fx);
    } else {
        tu_step(fx);
        fx->now_us += period;
    }
    plant_integrate(fx, (float)period * 1e-6f);
}

void tu_cycles(tu_fx_t *fx, uint32_t n)
{
    for (uint32_t i = 0; i < n; i++) {
        tu_cycle(fx);
    }
}

bool tu_run_until_state(tu_fx_t *fx, pcw_app_state_t s, uint32_t max_cycles)
{
    for (uint32_t i = 0; i < max_cycles; i++) {
        if (tu_state(fx) == s) {
            return true;
        }
        tu_cycle(fx);
    }
    return tu_state(fx) == s;
}

void tu_enable(tu_fx_t *fx)
{
    fx->plant_on = true;
    fx->hb_on = true;
    tu_cycles(fx, 3);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_IDLE);
    tu_command(fx, PCW_APP_CMD_ENABLE, PCW_DIST_SCHEME_MIFDC, 1, 1);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ENABLED);
}

pcw_app_state_t tu_state(const tu_fx_t *fx)
{
    return tu_info(fx).state;
}

pcw_app_fault_t tu_fault(const tu_fx_t *fx)
{
    return tu_info(fx).fault;
}

pcw_app_counters_t tu_counters(const tu_fx_t *fx)
{
    pcw_app_counters_t c;
    assert_int_equal(pcw_app_get_counters(&fx->app, &c), PCW_OK);
    return c;
}

pcw_app_info_t tu_info(const tu_fx_t *fx)
{
    pcw_app_info_t i;
    assert_int_equal(pcw_app_get_info(&fx->app, &i), PCW_OK);
    return i;
}

void tu_step_limits(const tu_fx_t *fx, float t_lim[8])
{
    if (fx->app.sm.out_valid) {
        memcpy(t_lim, fx->app.sm.out.t_lim, 8 * sizeof(float));
        return;
    }
    tu_torque_limits(fx, t_lim);
}

void tu_torque_limits(const tu_fx_t *fx, float t_lim[8])
{
    pcw_params_t p;
    pcw_app_get_params(&fx->app, &p);
    pcw_params_torque_limits(&p, t_lim);
}
