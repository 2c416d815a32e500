/*
 * pcw_app_rx.c - the RX gate: a received frame becomes an event, or a reject reason.
 *
 * Every frame passes the same checks, in this order, before it may become an event:
 *   1. standard data frame with a known ID on the protocol bus (else UNKNOWN_ID; extended,
 *      remote and error frames and frames of another bus too),
 *   2. exact DBC length (BAD_LENGTH),
 *   3. E2E: CRC (BAD_CRC), alive counter (BAD_COUNTER: repeated, wrong sequence) - a tolerated
 *      jump is accepted and flagged, and the receiver resynchronises (pcw_e2e.h),
 *   4. every signal within its DBC range and finite (OUT_OF_RANGE).
 * Whether the current state allows the event is the state machine's decision (NOT_ALLOWED).
 * Signals are unpacked to raw integers by the generated code and scaled here in single precision
 * with the DBC's scales (build/gen/pcw_wire.h); the generated _decode helpers are not used.
 *
 * The gate owns only reception state (the E2E receivers and when each stream was last heard);
 * it reads the configuration and the clock from a const view.
 */
#include <math.h>
#include <stddef.h>

#include "pcw_app_internal.h"

typedef struct {
    uint32_t id;
    uint8_t len;
    pcw_app_rx_stream_t stream;
} rx_entry_t;

/* What the controller listens to (panda's RX check table; the timeouts are the state machine's
 * watchdogs). */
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

#define PI_F 3.14159265358979f
/* SteerAngle is wrapped to (-pi, pi] by the drive: the raw range is pi / scale, plus one step of
 * rounding (the DBC's range, +-3.2767 rad, is what the bits can carry). */
#define STEER_RAW_MAX ((int32_t)(PI_F / PCW_WIRE_DRIVE1_STATE_STEER_ANGLE_SCALE) + 1)

void pcw_app_rx_init(pcw_app_rx_t *rx, uint8_t counter_max_jump)
{
    for (size_t i = 0; i < PCW_APP_RX_STREAMS; i++) {
        (void)pcw_e2e_rx_init(&rx->e2e[i], counter_max_jump, 0u);
        rx->seen[i] = false;
        rx->last_us[i] = 0u;
    }
    rx->max_jump = counter_max_jump;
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

static uint64_t stream_timeout_us(const pcw_app_rx_view_t *v, pcw_app_rx_stream_t s)
{
    return s >= PCW_APP_RXS_DRIVE1 ? v->drive_timeout_us : v->host_timeout_us;
}

/* ------------------------------------------------------------------------- decoders ------ */

static pcw_app_reject_t decode_command(const pcw_can_frame_t *f, pcw_app_event_t *ev)
{
    struct pcw_can_host_command_t m;
    (void)pcw_can_host_command_unpack(&m, f->data, f->len);
    if (m.command > PCW_WIRE_HOST_COMMAND_COMMAND_MAX ||
        m.scheme > PCW_WIRE_HOST_COMMAND_SCHEME_MAX) {
        return PCW_APP_REJ_OUT_OF_RANGE;
    }
    ev->kind = PCW_APP_EV_COMMAND;
    ev->u.cmd.command = m.command;
    ev->u.cmd.scheme = m.scheme;
    ev->u.cmd.compensation = m.compensation != 0u;
    ev->u.cmd.torque_limits = m.torque_limits != 0u;
    return PCW_APP_REJ_NONE;
}

static pcw_app_reject_t decode_goal(const pcw_can_frame_t *f, pcw_app_event_t *ev)
{
    struct pcw_can_host_move_goal_t m;
    (void)pcw_can_host_move_goal_unpack(&m, f->data, f->len);
    /* Every raw value of X, Y, Theta and Duration is inside the DBC range (full-width signals). */
    ev->kind = PCW_APP_EV_GOAL;
    ev->u.goal.goal = (pcw_vec3_t){{(float)m.x * PCW_WIRE_HOST_MOVE_GOAL_X_SCALE,
                                    (float)m.y * PCW_WIRE_HOST_MOVE_GOAL_Y_SCALE,
                                    (float)m.theta * PCW_WIRE_HOST_MOVE_GOAL_THETA_SCALE}};
    ev->u.goal.duration = (float)m.duration * PCW_WIRE_HOST_MOVE_GOAL_DURATION_SCALE;
    ev->u.goal.counter = m.counter;
    return PCW_APP_REJ_NONE;
}

static pcw_app_reject_t decode_param(const pcw_can_frame_t *f, pcw_app_event_t *ev)
{
    struct pcw_can_host_param_request_t m;
    (void)pcw_can_host_param_request_unpack(&m, f->data, f->len);
    if (m.op > PCW_WIRE_HOST_PARAM_REQUEST_OP_MAX ||
        m.field > PCW_WIRE_HOST_PARAM_REQUEST_FIELD_MAX) {
        return PCW_APP_REJ_OUT_OF_RANGE;
    }
    ev->kind = PCW_APP_EV_PARAM;
    ev->u.param.op = m.op;
    ev->u.param.field = m.field;
    ev->u.param.index = m.index;
    ev->u.param.value = m.value; /* non-finite values are the parameter service's to refuse */
    return PCW_APP_REJ_NONE;
}

static pcw_app_reject_t decode_drive(size_t i, const pcw_can_frame_t *f, pcw_app_event_t *ev)
{
    /* The four DriveNState messages share one layout (checked by protocol/gen_wire.py). */
    struct pcw_can_drive1_state_t m;
    (void)pcw_can_drive1_state_unpack(&m, f->data, f->len);
    if (m.drive_status > PCW_WIRE_DRIVE1_STATE_DRIVE_STATUS_MAX || m.steer_angle > STEER_RAW_MAX ||
        m.steer_angle < -STEER_RAW_MAX) {
        return PCW_APP_REJ_OUT_OF_RANGE;
    }
    ev->kind = PCW_APP_EV_DRIVE;
    ev->u.drive.drive = (uint8_t)i;
    ev->u.drive.phi = (float)m.steer_angle * PCW_WIRE_DRIVE1_STATE_STEER_ANGLE_SCALE;
    ev->u.drive.roll_vel = (float)m.roll_vel * PCW_WIRE_DRIVE1_STATE_ROLL_VEL_SCALE;
    ev->u.drive.steer_vel = (float)m.steer_vel * PCW_WIRE_DRIVE1_STATE_STEER_VEL_SCALE;
    ev->u.drive.status = m.drive_status;
    return PCW_APP_REJ_NONE;
}

/* -------------------------------------------------------------------------- the gate ----- */

pcw_app_reject_t pcw_app_rx_frame(pcw_app_rx_t *rx, const pcw_app_rx_view_t *v,
                                  const pcw_app_rx_slot_t *slot, pcw_app_event_t *ev)
{
    const pcw_can_frame_t *f = &slot->frame;
    ev->jump = false;
    if (v->counter_max_jump != rx->max_jump) {
        pcw_app_rx_init(rx, v->counter_max_jump); /* the parameter changed: new receivers */
    }
    if ((f->flags & (PCW_CAN_FLAG_EXT | PCW_CAN_FLAG_RTR | PCW_CAN_FLAG_ERR)) != 0u ||
        f->bus != 0u) {
        return PCW_APP_REJ_UNKNOWN_ID;
    }
    const rx_entry_t *e = find_entry(f->id);
    if (e == NULL) {
        return PCW_APP_REJ_UNKNOWN_ID;
    }
    if (f->len != e->len) {
        return PCW_APP_REJ_BAD_LENGTH;
    }
    /* Reception time: the simulated time in lockstep, else the push time (never in the future). */
    uint64_t t = v->now_us;
    if (!v->lockstep && slot->rx_us < v->now_us) {
        t = slot->rx_us;
    }
    const pcw_app_rx_stream_t s = e->stream;
    /* A stream silent for longer than its timeout forgets its counter reference, so a restarted
     * sender starting again at 0 is not taken for a repeated frame. */
    if (rx->seen[s] && t > rx->last_us[s] && t - rx->last_us[s] > stream_timeout_us(v, s)) {
        (void)pcw_e2e_rx_reset(&rx->e2e[s]);
    }
    pcw_e2e_check_t chk = PCW_E2E_CHECK_BAD_CRC;
    if (pcw_e2e_rx_frame(&rx->e2e[s], f->id, f->data, f->len, &chk) != PCW_OK) {
        return PCW_APP_REJ_BAD_LENGTH;
    }
    if (chk == PCW_E2E_CHECK_BAD_CRC) {
        return PCW_APP_REJ_BAD_CRC;
    }
    /* The reference moved to this counter (also on a resync): note the time. */
    rx->seen[s] = true;
    rx->last_us[s] = t;
    if (!pcw_e2e_check_accepted(chk)) {
        return PCW_APP_REJ_BAD_COUNTER;
    }
    ev->t_us = t;
    ev->jump = chk == PCW_E2E_CHECK_JUMP;
    switch (s) {
    case PCW_APP_RXS_COMMAND:
        return decode_command(f, ev);
    case PCW_APP_RXS_HEARTBEAT:
        ev->kind = PCW_APP_EV_HEARTBEAT;
        return PCW_APP_REJ_NONE;
    case PCW_APP_RXS_GOAL:
        return decode_goal(f, ev);
    case PCW_APP_RXS_PARAM:
        return decode_param(f, ev);
    case PCW_APP_RXS_SIMTICK:
        ev->kind = PCW_APP_EV_SIMTICK;
        return PCW_APP_REJ_NONE;
    default:
        return decode_drive((size_t)(s - PCW_APP_RXS_DRIVE1), f, ev);
    }
}
