/*
 * pcw_app_rx.c - the RX gate: a received frame becomes an event, or a reject reason.
 *
 * Every frame passes the same checks, in this order, before it may become an event:
 *   1. standard data frame with a known ID on the protocol bus (else UNKNOWN_ID; extended,
 *      remote and error frames and frames of another bus too),
 *   2. exact DBC length (BAD_LENGTH),
 *   3. E2E, by the kind of stream:
 *      - the host's session-bound streams (HostCommand, HostHeartbeat, HostMoveGoal,
 *        HostParamRequest: PcwFreshness in the DBC): the CRC over the session key and the
 *        stream's freshness value (pcw_fresh.h). A frame of the previous session (within its
 *        grace period), a frame with a plain CRC (no session) or any frame while no session is
 *        open is NO_SESSION, except a plain-CRC ESTOP, which is always accepted (a stop is never
 *        refused); a repeated frame BAD_COUNTER; anything else (corrupt, replayed, forged)
 *        BAD_CRC. The failures of all four streams are the host session's supervision errors:
 *        past PCW_APP_SUP_MAX_ERR_VALID of them the session is dead at once (NO_SESSION);
 *      - HostSession: the plain CRC, and its BootNonce must be this boot's (else NO_SESSION);
 *      - drive states and SimTick: the plain CRC and the alive counter (pcw_e2e.h; BAD_CRC,
 *        BAD_COUNTER); a tolerated jump is accepted and flagged. A drive stream silent for
 *        longer than its timeout forgets its counter (a restarted drive is accepted again);
 *   4. every signal within its DBC range (OUT_OF_RANGE),
 *   5. the minimum gap (GenMsgDelayTime) where the controller enforces it: a HostSession sooner
 *      than its gap is TOO_FAST (a flood cannot use up the session numbers); a HostParamRequest
 *      sooner becomes an event marked too soon, which the parameter service answers BUSY.
 *      Commands and goals are not held to their gap (a stop must never wait; a goal while one is
 *      planned is refused by the state machine anyway); it is the sender's budget.
 * Whether the current state allows the event is the state machine's decision (NOT_ALLOWED).
 * Signals are unpacked to raw integers by the generated code and scaled here in single precision
 * with the DBC's scales (build/gen/pcw_wire.h); the generated _decode helpers are not used.
 *
 * The gate owns only reception state: the E2E and freshness receivers, the minimum-gap
 * references and the E2E supervision of the cyclic streams (pcw_app_sup.c), which
 * pcw_app_rx_tick() closes cycle by cycle. It reads the configuration, the session and the clock
 * from a const view.
 */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "pcw_app_internal.h"

typedef struct {
    uint32_t id;
    uint8_t len;
    pcw_app_rx_stream_t stream;
    uint32_t min_gap_us; /* the DBC's GenMsgDelayTime, where the controller enforces it */
} rx_entry_t;

/* What the controller listens to (panda's RX check table; presence is the state machine's
 * watchdogs' business, integrity and rate the supervisors'). */
static const rx_entry_t rx_table[] = {
    {PCW_CAN_HOST_COMMAND_FRAME_ID, PCW_CAN_HOST_COMMAND_LENGTH, PCW_APP_RXS_COMMAND, 0u},
    {PCW_CAN_HOST_HEARTBEAT_FRAME_ID, PCW_CAN_HOST_HEARTBEAT_LENGTH, PCW_APP_RXS_HEARTBEAT, 0u},
    {PCW_CAN_HOST_MOVE_GOAL_FRAME_ID, PCW_CAN_HOST_MOVE_GOAL_LENGTH, PCW_APP_RXS_GOAL, 0u},
    {PCW_CAN_HOST_PARAM_REQUEST_FRAME_ID, PCW_CAN_HOST_PARAM_REQUEST_LENGTH, PCW_APP_RXS_PARAM,
     PCW_WIRE_HOST_PARAM_REQUEST_MIN_GAP_US},
    {PCW_CAN_HOST_SESSION_FRAME_ID, PCW_CAN_HOST_SESSION_LENGTH, PCW_APP_RXS_SESSION,
     PCW_WIRE_HOST_SESSION_MIN_GAP_US},
    {PCW_CAN_SIM_TICK_FRAME_ID, PCW_CAN_SIM_TICK_LENGTH, PCW_APP_RXS_SIMTICK, 0u},
    {PCW_CAN_DRIVE1_STATE_FRAME_ID, PCW_CAN_DRIVE1_STATE_LENGTH, PCW_APP_RXS_DRIVE1, 0u},
    {PCW_CAN_DRIVE2_STATE_FRAME_ID, PCW_CAN_DRIVE2_STATE_LENGTH,
     (pcw_app_rx_stream_t)(PCW_APP_RXS_DRIVE1 + 1), 0u},
    {PCW_CAN_DRIVE3_STATE_FRAME_ID, PCW_CAN_DRIVE3_STATE_LENGTH,
     (pcw_app_rx_stream_t)(PCW_APP_RXS_DRIVE1 + 2), 0u},
    {PCW_CAN_DRIVE4_STATE_FRAME_ID, PCW_CAN_DRIVE4_STATE_LENGTH,
     (pcw_app_rx_stream_t)(PCW_APP_RXS_DRIVE1 + 3), 0u},
};

/* The session-bound streams are the first PCW_APP_FRESH_STREAMS of pcw_app_rx_stream_t. */
_Static_assert(PCW_APP_RXS_COMMAND == 0 && PCW_APP_RXS_HEARTBEAT == 1 && PCW_APP_RXS_GOAL == 2 &&
                   PCW_APP_RXS_PARAM == 3 && PCW_APP_FRESH_STREAMS == 4,
               "session-bound streams first");
_Static_assert(PCW_WIRE_HOST_COMMAND_FRESHNESS == 1u && PCW_WIRE_HOST_HEARTBEAT_FRESHNESS == 1u &&
                   PCW_WIRE_HOST_MOVE_GOAL_FRESHNESS == 1u &&
                   PCW_WIRE_HOST_PARAM_REQUEST_FRESHNESS == 1u &&
                   PCW_WIRE_HOST_SESSION_FRESHNESS == 0u,
               "the DBC's PcwFreshness attribute and the RX table disagree");

#define PI_F 3.14159265358979f
/* SteerAngle is wrapped to (-pi, pi] by the drive: the raw range is pi / scale, plus one step of
 * rounding (the DBC's range, +-3.2767 rad, is what the bits can carry). */
#define STEER_RAW_MAX ((int32_t)(PI_F / PCW_WIRE_DRIVE1_STATE_STEER_ANGLE_SCALE) + 1)

static void reset_fresh(pcw_app_rx_t *rx)
{
    for (size_t i = 0; i < PCW_APP_FRESH_STREAMS; i++) {
        (void)pcw_fresh_rx_init(&rx->fresh[i]);
    }
}

void pcw_app_rx_init(pcw_app_rx_t *rx, uint8_t counter_max_jump)
{
    memset(rx, 0, sizeof *rx);
    for (size_t i = 0; i < PCW_APP_RX_STREAMS; i++) {
        (void)pcw_e2e_rx_init(&rx->e2e[i], counter_max_jump, 0u);
    }
    reset_fresh(rx);
    for (size_t i = 0; i < PCW_APP_SUP_STREAMS; i++) {
        pcw_app_sup_init(&rx->sup[i]);
    }
    rx->max_jump = counter_max_jump;
}

static bool same_key(const pcw_fresh_key_t *a, const pcw_fresh_key_t *b)
{
    return a->boot_nonce == b->boot_nonce && a->seq == b->seq && a->host_nonce == b->host_nonce;
}

/* How long after a session change the previous session's frames are told apart (stale, not
 * counted): two heartbeat periods, for the frames its host had in flight. After that they are
 * failed frames like any other (counted by the new session's supervision). */
#define PREV_SESSION_GRACE_US (2u * PCW_WIRE_HOST_HEARTBEAT_PERIOD_US)

/* Follow the state machine's session: a new one starts every host stream at FV 0 and its own
 * supervision; the previous one is kept for a grace period to tell its late frames (stale) from
 * garbage. A session that ended without a successor keeps that grace when the next one opens
 * (closed by the host timeout, then reopened at once by the same host). */
static void sync_session(pcw_app_rx_t *rx, const pcw_app_rx_view_t *v)
{
    if (rx->session_open == v->session_open && (!v->session_open || same_key(&rx->key, &v->key))) {
        return;
    }
    if (rx->session_open) {
        rx->have_prev = true;
        rx->prev_key = rx->key;
        memcpy(rx->prev_fresh, rx->fresh, sizeof rx->prev_fresh);
        rx->prev_until_us = v->now_us + PREV_SESSION_GRACE_US;
    }
    rx->session_open = v->session_open;
    rx->key = v->key;
    reset_fresh(rx);
    pcw_app_sup_init(&rx->sup[PCW_APP_SUP_HOST]);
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
    ev->u.param.too_soon = false;
    return PCW_APP_REJ_NONE;
}

static pcw_app_reject_t decode_session(const pcw_can_frame_t *f, const pcw_app_rx_view_t *v,
                                       pcw_app_event_t *ev)
{
    struct pcw_can_host_session_t m;
    (void)pcw_can_host_session_unpack(&m, f->data, f->len);
    if (m.host_nonce < PCW_WIRE_HOST_SESSION_HOST_NONCE_RAW_MIN) {
        return PCW_APP_REJ_OUT_OF_RANGE;
    }
    if (m.boot_nonce != v->boot_nonce) {
        return PCW_APP_REJ_NO_SESSION; /* an OPEN for another boot: stale */
    }
    ev->kind = PCW_APP_EV_SESSION_OPEN;
    ev->u.session.host_nonce = m.host_nonce;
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

/* ---------------------------------------------------------------------- E2E checks ------- */

/* A session-bound frame: PCW_APP_REJ_NONE when it belongs to the open session (*jump set), or
 * when it is a sessionless ESTOP (*sessionless set). The previous session's frames are checked
 * first during its grace period, so none of them can pass for this session's by a CRC-8
 * collision (a frame of this session is taken for a stale one with the same odds, about 1 in
 * 256, in those first two heartbeat periods only; the host node sends no command then). */
static pcw_app_reject_t check_fresh(pcw_app_rx_t *rx, pcw_app_rx_stream_t s, uint64_t t,
                                    const pcw_can_frame_t *f, bool *jump, bool *sessionless)
{
    pcw_e2e_check_t chk = PCW_E2E_CHECK_BAD_CRC;
    uint8_t lost = 0u;
    if (rx->have_prev && t >= rx->prev_until_us) {
        rx->have_prev = false;
    }
    if (rx->have_prev) {
        pcw_e2e_check_t prev = PCW_E2E_CHECK_BAD_CRC;
        (void)pcw_fresh_rx_check(&rx->prev_fresh[s], f->id, &rx->prev_key, f->data, f->len,
                                 &prev, &lost);
        if (prev != PCW_E2E_CHECK_BAD_CRC) {
            return PCW_APP_REJ_NO_SESSION;
        }
    }
    /* A session whose supervision found too many failed frames is dead from that frame on (the
     * state machine closes it at the next tick): no more tries at its key. */
    const bool usable = rx->session_open && rx->sup[PCW_APP_SUP_HOST].state != PCW_APP_SUP_INVALID;
    if (usable) {
        (void)pcw_fresh_rx_check(&rx->fresh[s], f->id, &rx->key, f->data, f->len, &chk, &lost);
        if (chk == PCW_E2E_CHECK_OK || chk == PCW_E2E_CHECK_JUMP) {
            *jump = chk == PCW_E2E_CHECK_JUMP;
            return PCW_APP_REJ_NONE;
        }
        if (chk == PCW_E2E_CHECK_REPEATED) {
            return PCW_APP_REJ_BAD_COUNTER;
        }
    }
    bool plain = false;
    (void)pcw_e2e_verify(f->id, f->data, f->len, &plain);
    if (plain) {
        /* A frame of a host without a session: only an emergency stop is taken from it. */
        struct pcw_can_host_command_t m;
        if (s == PCW_APP_RXS_COMMAND &&
            pcw_can_host_command_unpack(&m, f->data, f->len) == 0 &&
            m.command == PCW_CAN_HOST_COMMAND_COMMAND_ESTOP_CHOICE) {
            *sessionless = true;
            return PCW_APP_REJ_NONE;
        }
        return PCW_APP_REJ_NO_SESSION;
    }
    return usable ? PCW_APP_REJ_BAD_CRC : PCW_APP_REJ_NO_SESSION;
}

/* A drive state or a SimTick: plain CRC and alive counter. */
static pcw_app_reject_t check_plain(pcw_app_rx_t *rx, const pcw_app_rx_view_t *v,
                                    pcw_app_rx_stream_t s, const pcw_can_frame_t *f, uint64_t t,
                                    bool *jump)
{
    const uint64_t timeout = s >= PCW_APP_RXS_DRIVE1 ? v->drive_timeout_us : v->host_timeout_us;
    if (rx->seen[s] && t > rx->last_us[s] && t - rx->last_us[s] > timeout) {
        (void)pcw_e2e_rx_reset(&rx->e2e[s]);
    }
    pcw_e2e_check_t chk = PCW_E2E_CHECK_BAD_CRC;
    if (pcw_e2e_rx_frame(&rx->e2e[s], f->id, f->data, f->len, &chk) != PCW_OK) {
        return PCW_APP_REJ_BAD_LENGTH;
    }
    if (s >= PCW_APP_RXS_DRIVE1) {
        pcw_app_sup_frame(&rx->sup[PCW_APP_SUP_DRIVE1 + (s - PCW_APP_RXS_DRIVE1)], chk);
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
    *jump = chk == PCW_E2E_CHECK_JUMP;
    return PCW_APP_REJ_NONE;
}

/* -------------------------------------------------------------------------- the gate ----- */

pcw_app_reject_t pcw_app_rx_frame(pcw_app_rx_t *rx, const pcw_app_rx_view_t *v,
                                  const pcw_app_rx_slot_t *slot, pcw_app_event_t *ev)
{
    const pcw_can_frame_t *f = &slot->frame;
    ev->jump = false;
    ev->sessionless = false;
    if (v->counter_max_jump != rx->max_jump) {
        /* the parameter changed: new receivers for the plain streams */
        for (size_t i = 0; i < PCW_APP_RX_STREAMS; i++) {
            (void)pcw_e2e_rx_init(&rx->e2e[i], v->counter_max_jump, 0u);
            rx->seen[i] = false;
        }
        rx->max_jump = v->counter_max_jump;
    }
    sync_session(rx, v);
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
    ev->t_us = t;
    const pcw_app_rx_stream_t s = e->stream;
    pcw_app_reject_t why = PCW_APP_REJ_NONE;
    if (s < PCW_APP_FRESH_STREAMS) {
        why = check_fresh(rx, s, t, f, &ev->jump, &ev->sessionless);
        if (rx->session_open && !ev->sessionless && why != PCW_APP_REJ_NO_SESSION &&
            rx->sup[PCW_APP_SUP_HOST].state != PCW_APP_SUP_INVALID) {
            /* The open session's supervision (a stale frame tells nothing about it): the
             * heartbeat's frames for its rate, every stream's failures as errors. */
            if (s == PCW_APP_RXS_HEARTBEAT) {
                pcw_app_sup_frame(&rx->sup[PCW_APP_SUP_HOST],
                                  why == PCW_APP_REJ_NONE        ? PCW_E2E_CHECK_OK
                                  : why == PCW_APP_REJ_BAD_COUNTER ? PCW_E2E_CHECK_REPEATED
                                                                   : PCW_E2E_CHECK_BAD_CRC);
            } else if (why != PCW_APP_REJ_NONE) {
                pcw_app_sup_error(&rx->sup[PCW_APP_SUP_HOST],
                                  why == PCW_APP_REJ_BAD_COUNTER ? PCW_APP_CHECK_REPEATED
                                                                 : PCW_APP_CHECK_CRC);
            }
        }
    } else if (s == PCW_APP_RXS_SESSION) {
        bool plain = false;
        (void)pcw_e2e_verify(f->id, f->data, f->len, &plain);
        why = plain ? PCW_APP_REJ_NONE : PCW_APP_REJ_BAD_CRC;
    } else {
        why = check_plain(rx, v, s, f, t, &ev->jump);
    }
    if (why != PCW_APP_REJ_NONE) {
        return why;
    }
    switch (s) {
    case PCW_APP_RXS_COMMAND:
        why = decode_command(f, ev);
        break;
    case PCW_APP_RXS_HEARTBEAT:
        ev->kind = PCW_APP_EV_HEARTBEAT;
        break;
    case PCW_APP_RXS_GOAL:
        why = decode_goal(f, ev);
        break;
    case PCW_APP_RXS_PARAM:
        why = decode_param(f, ev);
        break;
    case PCW_APP_RXS_SESSION:
        why = decode_session(f, v, ev);
        break;
    case PCW_APP_RXS_SIMTICK:
        ev->kind = PCW_APP_EV_SIMTICK;
        break;
    default:
        why = decode_drive((size_t)(s - PCW_APP_RXS_DRIVE1), f, ev);
        break;
    }
    if (why != PCW_APP_REJ_NONE || e->min_gap_us == 0u) {
        return why;
    }
    /* The minimum gap, from the last frame that respected it. */
    const bool soon = rx->gap_seen[s] && t >= rx->gap_last_us[s] &&
                      t - rx->gap_last_us[s] < e->min_gap_us;
    if (soon) {
        if (s == PCW_APP_RXS_PARAM) {
            ev->u.param.too_soon = true; /* answered BUSY */
            return PCW_APP_REJ_NONE;
        }
        return PCW_APP_REJ_TOO_FAST;
    }
    rx->gap_seen[s] = true;
    rx->gap_last_us[s] = t;
    return PCW_APP_REJ_NONE;
}

void pcw_app_rx_tick(pcw_app_rx_t *rx, const pcw_app_rx_view_t *v, pcw_app_sup_report_t *rep)
{
    sync_session(rx, v);
    memset(rep, 0, sizeof *rep);
    /* drive states: one per control period, a cycle per tick, the rate judged in every mode */
    for (size_t i = 0; i < 4u; i++) {
        rep->went_invalid[PCW_APP_SUP_DRIVE1 + i] =
            pcw_app_sup_cycle(&rx->sup[PCW_APP_SUP_DRIVE1 + i], true);
    }
    /* the heartbeat: a cycle per its DBC period of application time. Its rate is not judged in
     * lockstep, where a wall-clock host's heartbeats arrive faster in simulated time. */
    pcw_app_sup_t *hb = &rx->sup[PCW_APP_SUP_HOST];
    if (!rx->hb_started) {
        rx->hb_cycle_end_us = v->now_us + PCW_WIRE_HOST_HEARTBEAT_PERIOD_US;
        rx->hb_started = true;
    }
    for (uint32_t n = 0; n < PCW_APP_SUP_WINDOW && v->now_us >= rx->hb_cycle_end_us; n++) {
        if (pcw_app_sup_cycle(hb, !v->lockstep) && rx->session_open) {
            rep->went_invalid[PCW_APP_SUP_HOST] = true;
        }
        rx->hb_cycle_end_us += PCW_WIRE_HOST_HEARTBEAT_PERIOD_US;
    }
    if (v->now_us >= rx->hb_cycle_end_us) {
        rx->hb_cycle_end_us = v->now_us + PCW_WIRE_HOST_HEARTBEAT_PERIOD_US; /* long gap */
    }
    if (hb->invalid_pending) {
        /* turned INVALID at a failed frame: the state machine closes the session now, not at
         * the end of the heartbeat cycle */
        hb->invalid_pending = false;
        rep->went_invalid[PCW_APP_SUP_HOST] = rx->session_open;
    }
    for (size_t i = 0; i < PCW_APP_SUP_STREAMS; i++) {
        rep->state[i] = rx->sup[i].state;
        rep->cause[i] = rx->sup[i].cause;
    }
}
