/*
 * pcw_app_rx.c - validation and dispatch of received frames.
 *
 * Every frame passes the same gate, in this order, before it may change anything:
 *   1. standard data frame with a known ID (else UNKNOWN_ID; extended/remote/error frames too),
 *   2. exact DBC length (BAD_LENGTH),
 *   3. E2E: CRC (BAD_CRC), alive counter (BAD_COUNTER: repeated, wrong sequence) - a tolerated
 *      jump is accepted and counted, and the receiver resynchronises (pcw_e2e.h),
 *   4. every signal within its DBC range and finite (OUT_OF_RANGE, NONFINITE),
 *   5. allowed in the current state/mode (NOT_ALLOWED).
 * Signals are unpacked to raw integers by the generated code and scaled here in single precision
 * (the generated _decode helpers are not used on the control path).
 *
 * A stream that was silent for longer than its timeout (host streams: the host timeout; drive
 * streams: drive_timeout_cycles control periods) forgets its counter reference, so a restarted
 * sender whose counter starts again at 0 is not taken for a repeated frame.
 */
#include <math.h>
#include <stddef.h>

#include "pcw_app_internal.h"
#include "pcw_can.h"

typedef struct {
    uint32_t id;
    uint8_t len;
    pcw_app_rx_stream_t stream;
} rx_entry_t;

/* The RX table: what the controller listens to (panda's RX check table, without its timing:
 * the timeouts are the watchdogs of pcw_app.c). */
static const rx_entry_t rx_table[] = {
    {PCW_CAN_HOST_COMMAND_FRAME_ID, PCW_CAN_HOST_COMMAND_LENGTH, PCW_APP_RXS_COMMAND},
    {PCW_CAN_HOST_HEARTBEAT_FRAME_ID, PCW_CAN_HOST_HEARTBEAT_LENGTH, PCW_APP_RXS_HEARTBEAT},
    {PCW_CAN_HOST_MOVE_GOAL_FRAME_ID, PCW_CAN_HOST_MOVE_GOAL_LENGTH, PCW_APP_RXS_GOAL},
    {PCW_CAN_HOST_PARAM_REQUEST_FRAME_ID, PCW_CAN_HOST_PARAM_REQUEST_LENGTH, PCW_APP_RXS_PARAM},
    {PCW_CAN_SIM_TICK_FRAME_ID, PCW_CAN_SIM_TICK_LENGTH, PCW_APP_RXS_SIMTICK},
    {PCW_CAN_DRIVE1_STATE_FRAME_ID, PCW_CAN_DRIVE1_STATE_LENGTH, PCW_APP_RXS_DRIVE1},
    {PCW_CAN_DRIVE2_STATE_FRAME_ID, PCW_CAN_DRIVE2_STATE_LENGTH,
     (pcw_app_rx_stream_t)(PCW_APP_RXS_DRIVE1 + 1)},
    {PCW_CAN_DRIVE3_STATE_FRAME_ID, PCW_CAN_DRIVE3_STATE_LENGTH,
     (pcw_app_rx_stream_t)(PCW_APP_RXS_DRIVE1 + 2)},
    {PCW_CAN_DRIVE4_STATE_FRAME_ID, PCW_CAN_DRIVE4_STATE_LENGTH,
     (pcw_app_rx_stream_t)(PCW_APP_RXS_DRIVE1 + 3)},
};

/* Largest DBC values of the enumerated signals. */
#define CMD_MAX 5u
#define SCHEME_MAX 2u
#define DRIVE_STATUS_MAX 6u
#define PARAM_OP_MAX 3u
#define PARAM_FIELD_MAX 3u
/* SteerAngle is wrapped to (-pi, pi] by the drive; allow one raw step of rounding. */
#define STEER_ANGLE_SCALE 0.0001f
#define STEER_RAW_MAX 31417
#define ROLL_VEL_SCALE 0.002f
#define STEER_VEL_SCALE 0.002f
#define GOAL_XY_SCALE 0.001f
#define GOAL_THETA_SCALE 0.001f
#define GOAL_DURATION_SCALE 0.1f

void pcw_app_reject(pcw_app_t *app, pcw_app_reject_t reason)
{
    app->cnt.rejects[reason]++;
    app->cnt.rx_rejects++;
}

static const rx_entry_t *find_entry(uint32_t id)
{
    for (size_t i = 0; i < sizeof rx_table / sizeof rx_table[0]; i++) {
        if (rx_table[i].id == id) {
            return &rx_table[i];
        }
    }
    return NULL;
}

static uint64_t stream_timeout_us(const pcw_app_t *app, pcw_app_rx_stream_t s)
{
    if (s >= PCW_APP_RXS_DRIVE1) {
        return (uint64_t)app->cfg.drive_timeout_cycles * app->cfg.control_period_us;
    }
    return app->cfg.host_timeout_us;
}

/* ---------------------------------------------------------------------- handlers -------- */

static void handle_command(pcw_app_t *app, const pcw_can_frame_t *f)
{
    struct pcw_can_host_command_t m;
    (void)pcw_can_host_command_unpack(&m, f->data, f->len);
    if (m.command > CMD_MAX || m.scheme > SCHEME_MAX) {
        pcw_app_reject(app, PCW_APP_REJ_OUT_OF_RANGE);
        return;
    }
    const pcw_app_state_t s = app->state;
    bool ok = false;
    switch ((pcw_app_cmd_t)m.command) {
    case PCW_APP_CMD_NOP:
        ok = true;
        break;
    case PCW_APP_CMD_ENABLE:
        /* ENABLE only with a fresh heartbeat, four fresh drives reporting OK, and a working bus. */
        if (s == PCW_APP_STATE_IDLE && pcw_app_host_fresh(app) && pcw_app_drives_ready(app) &&
            app->bus.state != PCW_CAN_STATE_BUS_OFF) {
            app->mode.scheme = (pcw_dist_scheme_t)m.scheme;
            app->mode.compensation = m.compensation != 0u;
            app->mode.torque_limits = m.torque_limits != 0u;
            pcw_app_enter_enabled(app);
            ok = true;
        }
        break;
    case PCW_APP_CMD_DISABLE:
        if (s == PCW_APP_STATE_IDLE || s == PCW_APP_STATE_STOPPING) {
            ok = true; /* already there or on the way */
        } else if (s == PCW_APP_STATE_ENABLED) {
            pcw_app_enter_idle(app);
            pcw_app_tx_drive_cmds(app);
            ok = true;
        } else if (s == PCW_APP_STATE_MOVING) {
            pcw_app_begin_stop(app, false, PCW_APP_FAULT_NONE);
            ok = true;
        }
        break;
    case PCW_APP_CMD_ESTOP:
        pcw_app_enter_estop(app);
        pcw_app_tx_drive_cmds(app); /* zero torque now, not at the next tick */
        ok = true;
        break;
    case PCW_APP_CMD_CLEAR_FAULT:
        if (s == PCW_APP_STATE_FAULT || s == PCW_APP_STATE_ESTOP) {
            pcw_app_enter_idle(app);
            ok = true;
        }
        break;
    case PCW_APP_CMD_RESET_POSE:
        if (s == PCW_APP_STATE_IDLE) {
            (void)pcw_ctrl_reset_odometry(&app->ctrl);
            ok = true;
        }
        break;
    default:
        break;
    }
    if (!ok) {
        pcw_app_reject(app, PCW_APP_REJ_NOT_ALLOWED);
    }
}

static void handle_goal(pcw_app_t *app, const pcw_can_frame_t *f)
{
    struct pcw_can_host_move_goal_t m;
    (void)pcw_can_host_move_goal_unpack(&m, f->data, f->len);
    /* Every raw value of X, Y, Theta and Duration is inside the DBC range (full-width signals). */
    if (app->state != PCW_APP_STATE_ENABLED || app->planning) {
        app->goal_status = PCW_APP_GOAL_REJECTED_STATE;
        app->goal_counter = m.counter;
        pcw_app_reject(app, PCW_APP_REJ_NOT_ALLOWED);
        return;
    }
    const pcw_vec3_t goal = {{(float)m.x * GOAL_XY_SCALE, (float)m.y * GOAL_XY_SCALE,
                              (float)m.theta * GOAL_THETA_SCALE}};
    pcw_app_start_goal(app, &goal, (float)m.duration * GOAL_DURATION_SCALE, m.counter);
}

static void handle_param(pcw_app_t *app, const pcw_can_frame_t *f)
{
    struct pcw_can_host_param_request_t m;
    (void)pcw_can_host_param_request_unpack(&m, f->data, f->len);
    if (m.op > PARAM_OP_MAX || m.field > PARAM_FIELD_MAX) {
        pcw_app_reject(app, PCW_APP_REJ_OUT_OF_RANGE);
        return;
    }
    pcw_app_param_handle(app, m.op, m.field, m.index, m.value);
}

static void handle_drive(pcw_app_t *app, size_t i, const pcw_can_frame_t *f)
{
    /* The four DriveNState messages share one layout; unpack with drive 1's code. */
    struct pcw_can_drive1_state_t m;
    (void)pcw_can_drive1_state_unpack(&m, f->data, f->len);
    if (m.drive_status > DRIVE_STATUS_MAX || m.steer_angle > STEER_RAW_MAX ||
        m.steer_angle < -STEER_RAW_MAX) {
        pcw_app_reject(app, PCW_APP_REJ_OUT_OF_RANGE);
        return;
    }
    pcw_app_drive_t *d = &app->drive[i];
    d->phi = (float)m.steer_angle * STEER_ANGLE_SCALE;
    d->roll_vel = (float)m.roll_vel * ROLL_VEL_SCALE;
    d->steer_vel = (float)m.steer_vel * STEER_VEL_SCALE;
    d->status = m.drive_status;
    d->seen = true;
    d->fresh = true;
}

void pcw_app_rx_handle(pcw_app_t *app, const pcw_app_rx_slot_t *slot, bool *tick)
{
    const pcw_can_frame_t *f = &slot->frame;
    *tick = false;
    if ((f->flags & (PCW_CAN_FLAG_EXT | PCW_CAN_FLAG_RTR | PCW_CAN_FLAG_ERR)) != 0u) {
        pcw_app_reject(app, PCW_APP_REJ_UNKNOWN_ID);
        return;
    }
    const rx_entry_t *e = find_entry(f->id);
    if (e == NULL) {
        pcw_app_reject(app, PCW_APP_REJ_UNKNOWN_ID);
        return;
    }
    if (f->len != e->len) {
        pcw_app_reject(app, PCW_APP_REJ_BAD_LENGTH);
        return;
    }
    /* Reception time: the simulated time in lockstep, else the push time (never in the future). */
    uint64_t t = app->now_us;
    if (!app->cfg.lockstep && slot->rx_us < app->now_us) {
        t = slot->rx_us;
    }
    const pcw_app_rx_stream_t s = e->stream;
    if (app->stream_seen[s] && t > app->stream_rx_us[s] &&
        t - app->stream_rx_us[s] > stream_timeout_us(app, s)) {
        (void)pcw_e2e_rx_reset(&app->e2e_rx[s]);
    }
    pcw_e2e_check_t chk = PCW_E2E_CHECK_BAD_CRC;
    if (pcw_e2e_rx_frame(&app->e2e_rx[s], f->id, f->data, f->len, &chk) != PCW_OK) {
        pcw_app_reject(app, PCW_APP_REJ_BAD_LENGTH);
        return;
    }
    if (chk == PCW_E2E_CHECK_BAD_CRC) {
        pcw_app_reject(app, PCW_APP_REJ_BAD_CRC);
        return;
    }
    if (!pcw_e2e_check_accepted(chk)) {
        /* The reference still moved to this counter (resync): count the time as well. */
        app->stream_seen[s] = true;
        app->stream_rx_us[s] = t;
        pcw_app_reject(app, PCW_APP_REJ_BAD_COUNTER);
        return;
    }
    if (chk == PCW_E2E_CHECK_JUMP) {
        app->cnt.counter_jumps++;
    }
    app->stream_seen[s] = true;
    app->stream_rx_us[s] = t;

    const uint32_t rejects_before = app->cnt.rx_rejects;
    switch (s) {
    case PCW_APP_RXS_COMMAND:
        handle_command(app, f);
        break;
    case PCW_APP_RXS_HEARTBEAT:
        app->host_seen = true;
        app->host_last_us = t;
        break;
    case PCW_APP_RXS_GOAL:
        handle_goal(app, f);
        break;
    case PCW_APP_RXS_PARAM:
        handle_param(app, f);
        break;
    case PCW_APP_RXS_SIMTICK:
        if (!app->cfg.lockstep) {
            pcw_app_reject(app, PCW_APP_REJ_NOT_ALLOWED);
        } else {
            *tick = true;
        }
        break;
    default:
        handle_drive(app, (size_t)(s - PCW_APP_RXS_DRIVE1), f);
        break;
    }
    if (app->cnt.rx_rejects == rejects_before) {
        app->cnt.rx_accepted++;
    }
}
