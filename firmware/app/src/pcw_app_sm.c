/*
 * pcw_app_sm.c - the state machine: events in, the control tick, the state TX will pack.
 *
 * The transitions are the table in firmware/app/README.md; each one is made by exactly one of the
 * enter_* / begin_stop functions below so that the side effects (zero torque, aborting a move,
 * resetting the integral) cannot be forgotten on one path. Nothing here decodes or sends a frame:
 * events come checked from the RX gate, and what is to be sent (drive commands now, parameter
 * answers) is left in the state for TX.
 */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "pcw_app_internal.h"

#define US_PER_S 1000000.0f

/* ---------------------------------------------------------------- configuration ---------- */

void pcw_app_cfg_default(pcw_app_cfg_t *cfg)
{
    if (cfg == NULL) {
        return;
    }
    cfg->control_period_us = 2000u;
    cfg->host_timeout_us = 250000u;
    cfg->drive_timeout_cycles = 3u;
    cfg->counter_max_jump = 3u;
    cfg->stop_decel = 1.0f;
    cfg->stop_alpha = 2.0f;
    cfg->stop_settle_us = 200000u;
    cfg->track_err_max = 0.3f;
    cfg->goal_stretch = true;
    cfg->roll_rate_max = 50.0f;
    cfg->steer_rate_max = 50.0f;
    cfg->steer_angle_tol = 0.02f;
    cfg->accel_margin = 2.0f;
    cfg->torque_rate_max = 2000.0f;
    cfg->boot_nonce = 0u;
    cfg->lockstep = false;
    cfg->drives = PCW_APP_DRIVES_NATIVE;
}

static bool in_range_f(float v, float lo, float hi)
{
    return isfinite(v) && v >= lo && v <= hi;
}

/* The heartbeat's period, from the DBC: a host timeout must span at least two of them. */
#define HEARTBEAT_PERIOD_US PCW_WIRE_HOST_HEARTBEAT_PERIOD_US
/* A drive silent for longer than this is never driven on, whatever the cycle count says. */
#define DRIVE_SILENCE_MAX_US 200000u

typedef struct {
    pcw_app_refusal_t code;
    const char *why;
} verdict_t;

static verdict_t cfg_verdict(const pcw_app_cfg_t *cfg)
{
    verdict_t v = {PCW_APP_REFUSE_NONE, NULL};
    if (cfg->control_period_us < 500u || cfg->control_period_us > 50000u) {
        v = (verdict_t){PCW_APP_REFUSE_RANGE, "control_period_us: 500..50000"};
    } else if (cfg->host_timeout_us < 100000u || cfg->host_timeout_us > 1000000u) {
        v = (verdict_t){PCW_APP_REFUSE_RANGE, "host_timeout: 100..1000 ms"};
    } else if (cfg->host_timeout_us < 2u * HEARTBEAT_PERIOD_US) {
        v = (verdict_t){PCW_APP_REFUSE_HOST_TIMEOUT, "host_timeout: at least two heartbeat periods"};
    } else if (cfg->host_timeout_us < 2u * cfg->control_period_us) {
        v = (verdict_t){PCW_APP_REFUSE_HOST_TIMEOUT, "host_timeout: at least two control periods"};
    } else if (cfg->drive_timeout_cycles < 1u || cfg->drive_timeout_cycles > 100u) {
        v = (verdict_t){PCW_APP_REFUSE_RANGE, "drive_timeout_cycles: 1..100"};
    } else if ((uint64_t)cfg->drive_timeout_cycles * cfg->control_period_us > DRIVE_SILENCE_MAX_US) {
        v = (verdict_t){PCW_APP_REFUSE_DRIVE_TIMEOUT,
                        "drive_timeout: at most 200 ms of control periods"};
    } else if (cfg->counter_max_jump < 1u || cfg->counter_max_jump > 15u) {
        v = (verdict_t){PCW_APP_REFUSE_RANGE, "counter_max_jump: 1..15"};
    } else if (!in_range_f(cfg->stop_decel, 0.05f, 5.0f)) {
        v = (verdict_t){PCW_APP_REFUSE_RANGE, "stop_decel: 0.05..5 m/s^2"};
    } else if (!in_range_f(cfg->stop_alpha, 0.05f, 20.0f)) {
        v = (verdict_t){PCW_APP_REFUSE_RANGE, "stop_alpha: 0.05..20 rad/s^2"};
    } else if (cfg->stop_settle_us > 2000000u) {
        v = (verdict_t){PCW_APP_REFUSE_RANGE, "stop_settle: 0..2000 ms"};
    } else if (!in_range_f(cfg->track_err_max, 0.01f, 10.0f)) {
        v = (verdict_t){PCW_APP_REFUSE_RANGE, "track_err_max: 0.01..10 m"};
    } else if (!in_range_f(cfg->roll_rate_max, 1.0f, -PCW_WIRE_DRIVE1_STATE_ROLL_VEL_MIN)) {
        v = (verdict_t){PCW_APP_REFUSE_RANGE, "roll_rate_max: 1 rad/s .. what RollVel carries"};
    } else if (!in_range_f(cfg->steer_rate_max, 1.0f, -PCW_WIRE_DRIVE1_STATE_STEER_VEL_MIN)) {
        v = (verdict_t){PCW_APP_REFUSE_RANGE, "steer_rate_max: 1 rad/s .. what SteerVel carries"};
    } else if (!in_range_f(cfg->steer_angle_tol, PCW_APP_STEER_ANGLE_TOL_MIN, 1.0f)) {
        v = (verdict_t){PCW_APP_REFUSE_RANGE, "steer_angle_tol: 10 SteerAngle LSBs..1 rad"};
    } else if (!in_range_f(cfg->accel_margin, 1.0f, 100.0f)) {
        v = (verdict_t){PCW_APP_REFUSE_RANGE, "accel_margin: 1..100"};
    } else if (!in_range_f(cfg->torque_rate_max, 1.0f, 100000.0f)) {
        v = (verdict_t){PCW_APP_REFUSE_RANGE, "torque_rate_max: 1..100000 N m/s"};
    } else if (cfg->boot_nonce > PCW_FRESH_BOOT_NONCE_MAX) {
        v = (verdict_t){PCW_APP_REFUSE_RANGE, "boot_nonce: 24 bits"};
    } else if (cfg->drives != PCW_APP_DRIVES_NATIVE && cfg->drives != PCW_APP_DRIVES_CIA402) {
        v = (verdict_t){PCW_APP_REFUSE_RANGE, "drives: native or CiA 402"};
    }
    return v;
}

pcw_status_t pcw_app_cfg_validate(const pcw_app_cfg_t *cfg, const char **reason)
{
    if (cfg == NULL) {
        return PCW_ERR_ARG;
    }
    const verdict_t v = cfg_verdict(cfg);
    if (reason != NULL) {
        *reason = v.why;
    }
    return v.why == NULL ? PCW_OK : PCW_ERR_INVALID_PARAMS;
}

/* The sampled operational-space loop of one axis, e'' = -(kp e + kv e' + ki int e) held over each
 * control period dt (zero-order hold on a double integrator, the integral updated before use as
 * pcw_ctrl.c does), is stable iff its characteristic polynomial passes Jury's test. With
 * x = kv dt, y = kp dt^2 / 2, w = ki dt^3 / 2 the conditions reduce to (firmware/app/README.md):
 *   ki > 0:  x < 2;  0 < x - y < 2;  and  (x-y)(2-x-y) + w(2-x+y) < 0  or  2y(x-y) > w(2-x+y)
 *   ki = 0:  kp > 0;  x < 2;  0 < x - y < 2
 * (x < 2 is det(I + A) > 0: kv dt = 2 puts a pole on z = -1.) Products only, no cancellation of
 * large terms, so single precision decides correctly down to the margins that matter. */
static bool loop_stable(float kp, float kv, float ki, float dt)
{
    const float x = kv * dt;
    const float y = 0.5f * kp * dt * dt;
    const float w = 0.5f * ki * dt * dt * dt;
    if (!(x < 2.0f) || !(x - y > 0.0f) || !(x - y < 2.0f)) {
        return false;
    }
    if (!(ki > 0.0f)) {
        return kp > 0.0f;
    }
    const float rhs = (x - y) * (2.0f - x - y) + w * (2.0f - x + y);
    return rhs < 0.0f || 2.0f * y * (x - y) > w * (2.0f - x + y);
}

pcw_status_t pcw_app_validate_all(const pcw_app_cfg_t *cfg, const pcw_params_t *p,
                                  pcw_app_refusal_t *code, const char **reason)
{
    verdict_t v = cfg_verdict(cfg);
    const char *core_why = NULL;
    const float dt = (float)cfg->control_period_us / US_PER_S;
    if (v.why != NULL) {
        /* the application's own ranges and rules come first */
    } else if (pcw_params_validate(p, &core_why) != PCW_OK) {
        v = (verdict_t){PCW_APP_REFUSE_CORE_RULE, core_why};
    } else if (cfg->stop_decel > p->plan_margin * p->mu * p->g) {
        /* The controlled stop must itself respect the friction limit the planner uses. */
        v = (verdict_t){PCW_APP_REFUSE_STOP_DECEL, "stop_decel: at most plan_margin * mu * g"};
    } else if (dt > PCW_CTRL_DT_MAX) {
        v = (verdict_t){PCW_APP_REFUSE_PERIOD, "control_period_us: above PCW_CTRL_DT_MAX"};
    } else if (p->tau_roll_max > PCW_WIRE_DRIVE_CMD12_TORQUE_ROLL1_MAX ||
               p->tau_steer_max > PCW_WIRE_DRIVE_CMD12_TORQUE_STEER1_MAX) {
        v = (verdict_t){PCW_APP_REFUSE_TORQUE_ABOVE_FRAME,
                        "tau_roll_max/tau_steer_max: above what DriveCmd carries"};
    } else {
        for (size_t a = 0; a < 3u && v.why == NULL; a++) {
            if (!(p->kp[a] > 0.0f) || !(p->kv[a] > 0.0f)) {
                v = (verdict_t){PCW_APP_REFUSE_GAIN_ZERO,
                                "kp, kv: every axis needs a position and a velocity gain"};
            } else if (!loop_stable(p->kp[a], p->kv[a], p->ki[a], dt)) {
                v = (verdict_t){PCW_APP_REFUSE_GAINS_UNSTABLE,
                                p->kv[a] * dt >= 2.0f
                                    ? "kv * control period >= 2: the sampled loop is unstable"
                                    : "kp, kv, ki: the sampled loop is unstable at this period"};
            }
        }
    }
    if (code != NULL) {
        *code = v.why == NULL ? PCW_APP_REFUSE_NONE : v.code;
    }
    if (reason != NULL) {
        *reason = v.why;
    }
    return v.why == NULL ? PCW_OK : PCW_ERR_INVALID_PARAMS;
}

/* --------------------------------------------------------------------------- init -------- */

void pcw_app_sm_init(pcw_app_sm_t *sm, const pcw_app_cfg_t *cfg, const pcw_params_t *params)
{
    memset(sm, 0, sizeof *sm);
    sm->cfg = *cfg;
    sm->params = *params;
    sm->state = PCW_APP_STATE_BOOT;
    sm->fault = PCW_APP_FAULT_NONE;
    (void)pcw_ctrl_init(&sm->ctrl);
    (void)pcw_ctrl_configure(&sm->ctrl, &sm->params); /* the set's constants, once (pcw_ctrl.h) */
    sm->mode.scheme = PCW_DIST_SCHEME_MIFDC;
    sm->mode.compensation = true;
    sm->mode.torque_limits = true;
    sm->bus.state = PCW_CAN_STATE_ERROR_ACTIVE;
    for (size_t i = 0; i < PCW_APP_SUP_STREAMS; i++) {
        sm->sup_state[i] = PCW_APP_SUP_NODATA;
    }
    for (size_t i = 0; i < 4u; i++) {
        sm->drive[i].implausible_age = UINT32_MAX;
    }
}

void pcw_app_sm_begin_step(pcw_app_sm_t *sm)
{
    sm->n_param_out = 0u;
    sm->drive_now = false;
    sm->period_changed = false;
    sm->session_now = false;
}

/* ------------------------------------------------------------------ conditions ---------- */

bool pcw_app_sm_host_fresh(const pcw_app_sm_t *sm, uint64_t now_us)
{
    if (!sm->host_seen) {
        return false;
    }
    const uint64_t age = now_us >= sm->host_last_us ? now_us - sm->host_last_us : 0u;
    return age <= sm->cfg.host_timeout_us;
}

static bool drives_alive(const pcw_app_sm_t *sm)
{
    for (size_t i = 0; i < 4u; i++) {
        if (!sm->drive[i].seen || sm->drive[i].age > sm->cfg.drive_timeout_cycles) {
            return false;
        }
    }
    return true;
}

/* Alive, reporting OK, their streams VALID and no implausible state in the last window. */
static bool drives_ready(const pcw_app_sm_t *sm)
{
    if (!drives_alive(sm)) {
        return false;
    }
    /* The E2E supervision is of the native DriveNState streams; CiA 402 drives (no counters in
     * their PDOs) are supervised by the adapter (pcw_cia402.h: the heartbeat consumer, both TPDOs of
     * every SYNC) and by the drive watchdog as native drives are. */
    const bool supervised = sm->cfg.drives == PCW_APP_DRIVES_NATIVE;
    for (size_t i = 0; i < 4u; i++) {
        if (sm->drive[i].status != PCW_CAN_DRIVE1_STATE_DRIVE_STATUS_OK_CHOICE ||
            (supervised && sm->sup_state[PCW_APP_SUP_DRIVE1 + i] != PCW_APP_SUP_VALID) ||
            sm->drive[i].implausible_age <= PCW_APP_SUP_WINDOW) {
            return false;
        }
    }
    return true;
}

static bool is_driving(pcw_app_state_t s)
{
    return s == PCW_APP_STATE_ENABLED || s == PCW_APP_STATE_MOVING ||
           s == PCW_APP_STATE_STOPPING;
}

/* ----------------------------------------------------------------- transitions ---------- */

static void zero_torque(pcw_app_sm_t *sm)
{
    for (size_t j = 0; j < 8u; j++) {
        sm->torque[j] = 0.0f;
    }
}

static void abort_move(pcw_app_sm_t *sm)
{
    if (sm->planning) {
        pcw_traj_plan_abort(&sm->planner);
        sm->planning = false;
    }
    const bool active = sm->state == PCW_APP_STATE_MOVING ||
                        sm->goal_status == PCW_APP_GOAL_ACCEPTED ||
                        sm->goal_status == PCW_APP_GOAL_STRETCHED;
    if (active && sm->goal_status != PCW_APP_GOAL_NONE && sm->goal_status != PCW_APP_GOAL_DONE) {
        sm->goal_status = PCW_APP_GOAL_ABORTED;
        sm->goal_counter = sm->move_counter;
    }
}

static void enter_fault(pcw_app_sm_t *sm, pcw_app_fault_t fault)
{
    abort_move(sm);
    sm->state = PCW_APP_STATE_FAULT;
    sm->fault = fault;
    zero_torque(sm);
}

static void enter_estop(pcw_app_sm_t *sm)
{
    abort_move(sm);
    sm->state = PCW_APP_STATE_ESTOP;
    sm->fault = PCW_APP_FAULT_ESTOP;
    zero_torque(sm);
}

static void enter_idle(pcw_app_sm_t *sm)
{
    abort_move(sm);
    sm->state = PCW_APP_STATE_IDLE;
    sm->fault = PCW_APP_FAULT_NONE;
    zero_torque(sm);
}

static void enter_enabled(pcw_app_sm_t *sm)
{
    (void)pcw_ctrl_reset_integral(&sm->ctrl);
    sm->hold = sm->ctrl.pose;
    sm->ref.x = sm->hold;
    sm->ref.xd = (pcw_vec3_t){{0.0f, 0.0f, 0.0f}};
    sm->ref.xdd = sm->ref.xd;
    sm->state = PCW_APP_STATE_ENABLED;
    sm->fault = PCW_APP_FAULT_NONE;
}

static void begin_stop(pcw_app_sm_t *sm, bool to_fault, pcw_app_fault_t fault)
{
    abort_move(sm);
    pcw_app_stop_t *s = &sm->stop;
    s->p0 = sm->ref.x;
    s->v0 = sm->ref.xd;
    const float speed = sqrtf(s->v0.v[0] * s->v0.v[0] + s->v0.v[1] * s->v0.v[1]);
    const float t_lin = speed / sm->cfg.stop_decel;
    const float t_ang = fabsf(s->v0.v[2]) / sm->cfg.stop_alpha;
    /* One duration for all axes: the path keeps its direction and no axis exceeds its rate. */
    s->duration = t_lin > t_ang ? t_lin : t_ang;
    s->t = 0.0f;
    s->to_fault = to_fault;
    s->fault = fault;
    sm->state = PCW_APP_STATE_STOPPING;
}

/* Reference of the controlled stop at time t since it began. */
static void stop_reference(const pcw_app_stop_t *s, float t, pcw_ctrl_ref_t *ref)
{
    const float T = s->duration;
    for (size_t a = 0; a < 3u; a++) {
        if (T > 0.0f && t < T) {
            ref->x.v[a] = s->p0.v[a] + s->v0.v[a] * (t - 0.5f * t * t / T);
            ref->xd.v[a] = s->v0.v[a] * (1.0f - t / T);
            ref->xdd.v[a] = -s->v0.v[a] / T;
        } else {
            ref->x.v[a] = s->p0.v[a] + 0.5f * s->v0.v[a] * T;
            ref->xd.v[a] = 0.0f;
            ref->xdd.v[a] = 0.0f;
        }
    }
}

void pcw_app_sm_boot(pcw_app_sm_t *sm)
{
    if (pcw_app_validate_all(&sm->cfg, &sm->params, NULL, NULL) != PCW_OK) {
        enter_fault(sm, PCW_APP_FAULT_PARAMS_INVALID);
    } else {
        sm->state = PCW_APP_STATE_IDLE;
    }
}

void pcw_app_sm_shutdown(pcw_app_sm_t *sm)
{
    if (is_driving(sm->state) || sm->state == PCW_APP_STATE_BOOT) {
        enter_idle(sm);
    } else {
        abort_move(sm);
        zero_torque(sm);
    }
    sm->drive_now = true;
}

/* ------------------------------------------------------------------------ moves ---------- */

static void start_goal(pcw_app_sm_t *sm, const pcw_vec3_t *goal, float duration, uint8_t counter)
{
    float phi0[4];
    for (size_t i = 0; i < 4u; i++) {
        phi0[i] = sm->drive[i].phi;
    }
    /* The goal heading is reached by the shorter rotation from the current one. */
    pcw_vec3_t g = *goal;
    g.v[2] = sm->hold.v[2] + pcw_kin_wrap_angle(goal->v[2] - sm->hold.v[2]);
    pcw_traj_request_t req = PCW_TRAJ_REQUEST_SHORTEST;
    if (duration > 0.0f) {
        req = sm->cfg.goal_stretch ? PCW_TRAJ_REQUEST_STRETCH : PCW_TRAJ_REQUEST_REJECT;
    }
    sm->goal_counter = counter;
    sm->move_counter = counter;
    sm->plan_fail = PCW_TRAJ_FAIL_NONE;
    sm->plan_outcome = PCW_TRAJ_OUTCOME_NONE;
    const pcw_status_t st = pcw_traj_plan_begin(&sm->planner, &sm->params, sm->mode.scheme,
                                                &sm->hold, &g, phi0, req, duration);
    if (st != PCW_OK) {
        sm->goal_status = PCW_APP_GOAL_REJECTED_UNSAFE;
        sm->plan_fail = PCW_TRAJ_FAIL_NUMERIC;
        return;
    }
    sm->planning = true;
    sm->goal_status = PCW_APP_GOAL_ACCEPTED;
}

/* One bounded planner slice per tick while ENABLED; starts the move when the plan is ready. */
static void plan_iterate(pcw_app_sm_t *sm)
{
    bool done = false;
    pcw_status_t st = pcw_traj_plan_iterate(&sm->planner, &done);
    if (st != PCW_OK) {
        pcw_traj_plan_abort(&sm->planner);
        sm->planning = false;
        sm->goal_counter = sm->move_counter;
        sm->goal_status = PCW_APP_GOAL_REJECTED_UNSAFE;
        sm->plan_fail = PCW_TRAJ_FAIL_NUMERIC;
        return;
    }
    if (!done) {
        return;
    }
    sm->planning = false;
    sm->goal_counter = sm->move_counter;
    pcw_traj_plan_result_t res;
    st = pcw_traj_plan_result(&sm->planner, &res);
    sm->plan_fail = sm->planner.check.fail;
    if (st != PCW_OK) {
        sm->goal_status = PCW_APP_GOAL_REJECTED_UNSAFE;
        sm->plan_fail = PCW_TRAJ_FAIL_NUMERIC;
        return;
    }
    sm->plan_outcome = res.outcome;
    switch (res.outcome) {
    case PCW_TRAJ_OUTCOME_SHORTEST:
    case PCW_TRAJ_OUTCOME_ACCEPTED:
        sm->goal_status = PCW_APP_GOAL_ACCEPTED;
        break;
    case PCW_TRAJ_OUTCOME_STRETCHED:
        sm->goal_status = PCW_APP_GOAL_STRETCHED;
        break;
    default:
        sm->goal_status = PCW_APP_GOAL_REJECTED_UNSAFE;
        return;
    }
    sm->traj = res.traj;
    sm->traj_t = 0.0f;
    sm->state = PCW_APP_STATE_MOVING;
}

/* ----------------------------------------------------------------------- events ---------- */

/* ------------------------------------------------------------------ host session -------- */

static void close_session(pcw_app_sm_t *sm)
{
    if (sm->session.open) {
        sm->session.open = false;
        sm->session.host_nonce = 0u;
        sm->host_seen = false;
        sm->heartbeat_in_session = false;
        sm->session_now = true;
    }
}

/* Silence of a session's host after which another host may take a driving robot over: two
 * heartbeat periods (its host has left, e.g. `pcwtool enable` ended; the new host's heartbeat
 * keeps the robot, or its host timeout stops it). */
#define TAKEOVER_SILENCE_US (2u * PCW_WIRE_HOST_HEARTBEAT_PERIOD_US)

/* A host asks for a session. Refused while driving under a session whose host is alive (the
 * robot keeps its host), and once the per-boot sequence is used up (it never wraps: a new key
 * per session). */
static pcw_app_reject_t open_session(pcw_app_sm_t *sm, const pcw_app_event_t *ev)
{
    const bool host_alive = sm->host_seen && ev->t_us >= sm->host_last_us &&
                            ev->t_us - sm->host_last_us <= TAKEOVER_SILENCE_US;
    if ((sm->session.open && is_driving(sm->state) && host_alive) ||
        sm->session.seq == PCW_FRESH_SEQ_MAX) {
        return PCW_APP_REJ_NOT_ALLOWED;
    }
    sm->session.seq++;
    sm->session.host_nonce = ev->u.session.host_nonce;
    sm->session.open = true;
    /* The request is the new host's first sign of life: its heartbeat has host_timeout to come. */
    sm->host_seen = true;
    sm->host_last_us = ev->t_us;
    sm->heartbeat_in_session = false;
    sm->session_now = true;
    return PCW_APP_REJ_NONE;
}

static pcw_app_reject_t apply_command(pcw_app_sm_t *sm, const pcw_app_event_t *ev,
                                      uint64_t now_us)
{
    const pcw_app_state_t s = sm->state;
    if (ev->sessionless && ev->u.cmd.command != PCW_APP_CMD_ESTOP) {
        return PCW_APP_REJ_NO_SESSION; /* the RX gate lets only an ESTOP through without one */
    }
    bool ok = false;
    switch ((pcw_app_cmd_t)ev->u.cmd.command) {
    case PCW_APP_CMD_NOP:
        ok = true;
        break;
    case PCW_APP_CMD_ENABLE:
        /* ENABLE only with a fresh heartbeat of this session and a heartbeat stream that is not
         * INVALID, four drives ready, and a working bus. */
        if (s == PCW_APP_STATE_IDLE && pcw_app_sm_host_fresh(sm, now_us) &&
            sm->heartbeat_in_session && sm->sup_state[PCW_APP_SUP_HOST] != PCW_APP_SUP_INVALID &&
            drives_ready(sm) && sm->bus.state != PCW_CAN_STATE_BUS_OFF) {
            sm->mode.scheme = (pcw_dist_scheme_t)ev->u.cmd.scheme;
            sm->mode.compensation = ev->u.cmd.compensation;
            sm->mode.torque_limits = ev->u.cmd.torque_limits;
            enter_enabled(sm);
            ok = true;
        }
        break;
    case PCW_APP_CMD_DISABLE:
        if (s == PCW_APP_STATE_IDLE || s == PCW_APP_STATE_STOPPING) {
            ok = true; /* already there or on the way */
        } else if (s == PCW_APP_STATE_ENABLED) {
            enter_idle(sm);
            sm->drive_now = true; /* zero torque now, not at the next tick */
            ok = true;
        } else if (s == PCW_APP_STATE_MOVING) {
            begin_stop(sm, false, PCW_APP_FAULT_NONE);
            ok = true;
        }
        break;
    case PCW_APP_CMD_ESTOP:
        enter_estop(sm);
        sm->drive_now = true;
        ok = true;
        break;
    case PCW_APP_CMD_CLEAR_FAULT:
        if (s == PCW_APP_STATE_FAULT || s == PCW_APP_STATE_ESTOP) {
            enter_idle(sm);
            ok = true;
        }
        break;
    case PCW_APP_CMD_RESET_POSE:
        if (s == PCW_APP_STATE_IDLE) {
            (void)pcw_ctrl_reset_odometry(&sm->ctrl);
            ok = true;
        }
        break;
    case PCW_APP_CMD_CLOSE_SESSION:
        /* The host leaves. Not while driving: the session that drives keeps the robot until it
         * disables or times out. */
        if (!is_driving(s)) {
            close_session(sm);
            ok = true;
        }
        break;
    default:
        break;
    }
    return ok ? PCW_APP_REJ_NONE : PCW_APP_REJ_NOT_ALLOWED;
}

static pcw_app_reject_t apply_goal(pcw_app_sm_t *sm, const pcw_app_event_t *ev)
{
    if (sm->state != PCW_APP_STATE_ENABLED || sm->planning) {
        sm->goal_status = PCW_APP_GOAL_REJECTED_STATE;
        sm->goal_counter = ev->u.goal.counter;
        return PCW_APP_REJ_NOT_ALLOWED;
    }
    start_goal(sm, &ev->u.goal.goal, ev->u.goal.duration, ev->u.goal.counter);
    return PCW_APP_REJ_NONE;
}

static void apply_drive(pcw_app_sm_t *sm, const pcw_app_event_t *ev)
{
    pcw_app_drive_t *d = &sm->drive[ev->u.drive.drive];
    d->phi = ev->u.drive.phi;
    d->roll_vel = ev->u.drive.roll_vel;
    d->steer_vel = ev->u.drive.steer_vel;
    d->status = ev->u.drive.status;
    d->seen = true;
    d->fresh = true;
}

pcw_app_reject_t pcw_app_sm_apply(pcw_app_sm_t *sm, const pcw_app_event_t *ev, uint64_t now_us)
{
    switch (ev->kind) {
    case PCW_APP_EV_HEARTBEAT:
        sm->host_seen = true;
        sm->host_last_us = ev->t_us;
        sm->heartbeat_in_session = true;
        return PCW_APP_REJ_NONE;
    case PCW_APP_EV_COMMAND:
        return apply_command(sm, ev, now_us);
    case PCW_APP_EV_GOAL:
        return apply_goal(sm, ev);
    case PCW_APP_EV_PARAM:
        return pcw_app_param_request(sm, ev->u.param.op, ev->u.param.field, ev->u.param.index,
                                     ev->u.param.value, ev->u.param.too_soon);
    case PCW_APP_EV_SIMTICK:
        /* The glue runs the tick; a SimTick outside lockstep is refused. */
        return sm->cfg.lockstep ? PCW_APP_REJ_NONE : PCW_APP_REJ_NOT_ALLOWED;
    case PCW_APP_EV_DRIVE:
        apply_drive(sm, ev);
        return PCW_APP_REJ_NONE;
    case PCW_APP_EV_SESSION_OPEN:
        return open_session(sm, ev);
    default:
        return PCW_APP_REJ_NOT_ALLOWED;
    }
}

/* ------------------------------------------------------------------------- tick ---------- */
/* ------------------------------------------------------------------ plausibility --------- */

/* The smallest inertia each joint can show (the wheel alone: MATH.md §3's disc and rod) and the
 * largest torque the ground can put on it (friction at the contact: mu Q r on the roll axle,
 * mu Q (b + p) about the steer axis). A measured acceleration above
 * margin * (|commanded torque| + that ground torque) / inertia has no physical cause. */
static void joint_bounds(const pcw_params_t *p, float inertia[2], float ground[2])
{
    const float q = pcw_params_wheel_load(p);
    inertia[0] = 0.5f * p->m_wheel * p->r * p->r;
    inertia[1] = p->m_fork * p->b * p->b / 3.0f +
                 p->m_wheel * (0.25f * p->r * p->r + p->b * p->b);
    ground[0] = p->mu * q * p->r;
    ground[1] = p->mu * q * (p->b + pcw_params_patch_radius(p));
}

static void implausible(pcw_app_sm_t *sm, size_t i, pcw_app_check_t check)
{
    sm->implausible++;
    sm->drive[i].implausible_age = 0u;
    sm->finding_stream = (uint8_t)(PCW_APP_SUP_DRIVE1 + i);
    sm->finding_check = check;
    sm->have_finding = true;
    if (is_driving(sm->state)) {
        enter_fault(sm, PCW_APP_FAULT_IMPLAUSIBLE);
    }
}

/* Checks of one fresh drive state against the last one: rates within the drive's range, the
 * steer angle consistent with the integrated steer rate, accelerations within the model bound
 * of the torque commanded over the period. The first state after a gap is checked for its range
 * only. */
static void check_plausible(pcw_app_sm_t *sm, size_t i, float dt, const float torque_prev[8])
{
    pcw_app_drive_t *d = &sm->drive[i];
    if (d->implausible_age < UINT32_MAX) {
        d->implausible_age++;
    }
    if (fabsf(d->roll_vel) > sm->cfg.roll_rate_max) {
        implausible(sm, i, PCW_APP_CHECK_ROLL_RATE);
    } else if (fabsf(d->steer_vel) > sm->cfg.steer_rate_max) {
        implausible(sm, i, PCW_APP_CHECK_STEER_RATE);
    } else if (d->have_prev) {
        const float span = dt * (float)(d->prev_age + 1u);
        const float moved = pcw_kin_wrap_angle(d->phi - d->prev_phi);
        const float integrated = 0.5f * (d->steer_vel + d->prev_steer_vel) * span;
        float inertia[2];
        float ground[2];
        joint_bounds(&sm->params, inertia, ground);
        const float acc_roll = fabsf(d->roll_vel - d->prev_roll_vel) / span;
        const float acc_steer = fabsf(d->steer_vel - d->prev_steer_vel) / span;
        const float bound_roll = sm->cfg.accel_margin *
                                 (fabsf(torque_prev[2u * i]) + ground[0]) / inertia[0];
        const float bound_steer = sm->cfg.accel_margin *
                                  (fabsf(torque_prev[2u * i + 1u]) + ground[1]) / inertia[1];
        if (fabsf(moved - integrated) > sm->cfg.steer_angle_tol) {
            implausible(sm, i, PCW_APP_CHECK_STEER_ANGLE);
        } else if (acc_roll > bound_roll || acc_steer > bound_steer) {
            implausible(sm, i, PCW_APP_CHECK_RESPONSE);
        }
    }
    d->prev_phi = d->phi;
    d->prev_roll_vel = d->roll_vel;
    d->prev_steer_vel = d->steer_vel;
    d->have_prev = true;
}

/* A supervised stream turned INVALID (masquerade: a second sender, a replay, a babbling node).
 * While driving: a drive stream faults at once; the host session stops the robot as a host loss
 * would, then faults. A host session that turned INVALID is closed in every state: its host
 * opens a new one (frames replayed into it get no more tries). */
static void apply_supervision(pcw_app_sm_t *sm, const pcw_app_sup_report_t *sup)
{
    for (size_t i = 0; i < PCW_APP_SUP_STREAMS; i++) {
        sm->sup_state[i] = sup->state[i];
        if (!sup->went_invalid[i]) {
            continue;
        }
        sm->masquerades++;
        sm->finding_stream = (uint8_t)i;
        sm->finding_check = sup->cause[i];
        sm->have_finding = true;
        if (i == PCW_APP_SUP_HOST) {
            close_session(sm);
        }
        if (!is_driving(sm->state)) {
            continue;
        }
        if (i != PCW_APP_SUP_HOST) {
            enter_fault(sm, PCW_APP_FAULT_MASQUERADE);
        } else if (sm->state == PCW_APP_STATE_MOVING) {
            begin_stop(sm, true, PCW_APP_FAULT_MASQUERADE);
        } else if (sm->state == PCW_APP_STATE_ENABLED) {
            enter_fault(sm, PCW_APP_FAULT_MASQUERADE);
        } else {
            sm->stop.to_fault = true;
            sm->stop.fault = PCW_APP_FAULT_MASQUERADE;
        }
    }
}

static void update_drive_ages(pcw_app_sm_t *sm, float dt)
{
    for (size_t i = 0; i < 4u; i++) {
        pcw_app_drive_t *d = &sm->drive[i];
        if (d->fresh) {
            d->prev_age = d->age; /* ticks the state before this one is old */
            d->age = 0u;
        } else {
            if (d->age < UINT32_MAX) {
                d->age++;
            }
            if (d->seen) {
                d->missed++;
            }
        }
        sm->rho[i] = pcw_kin_wrap_angle(sm->rho[i] + d->roll_vel * dt);
    }
}

/* Safety checks of the driving states, in order of precedence; may leave the driving state. */
static void check_driving(pcw_app_sm_t *sm, uint64_t now_us)
{
    if (!is_driving(sm->state)) {
        return;
    }
    if (sm->bus.state == PCW_CAN_STATE_BUS_OFF) {
        enter_fault(sm, PCW_APP_FAULT_BUS_OFF);
        return;
    }
    if (!drives_alive(sm)) {
        enter_fault(sm, PCW_APP_FAULT_DRIVE_TIMEOUT);
        return;
    }
    for (size_t i = 0; i < 4u; i++) {
        if (sm->drive[i].status == PCW_CAN_DRIVE1_STATE_DRIVE_STATUS_DISABLED_CHOICE) {
            enter_fault(sm, PCW_APP_FAULT_DRIVE_DISABLED);
            return;
        }
        if (sm->drive[i].status != PCW_CAN_DRIVE1_STATE_DRIVE_STATUS_OK_CHOICE) {
            enter_fault(sm, PCW_APP_FAULT_DRIVE_FAULT);
            return;
        }
    }
    if (!pcw_app_sm_host_fresh(sm, now_us)) {
        if (sm->state == PCW_APP_STATE_MOVING) {
            begin_stop(sm, true, PCW_APP_FAULT_HOST_TIMEOUT);
        } else if (sm->state == PCW_APP_STATE_ENABLED) {
            enter_fault(sm, PCW_APP_FAULT_HOST_TIMEOUT);
        } else if (!sm->stop.to_fault) {
            /* A DISABLE stop in progress keeps going, but now ends in FAULT. */
            sm->stop.to_fault = true;
            sm->stop.fault = PCW_APP_FAULT_HOST_TIMEOUT;
        }
    }
}

static void update_reference(pcw_app_sm_t *sm, float dt)
{
    const pcw_vec3_t zero = {{0.0f, 0.0f, 0.0f}};
    switch (sm->state) {
    case PCW_APP_STATE_ENABLED:
        sm->ref.x = sm->hold;
        sm->ref.xd = zero;
        sm->ref.xdd = zero;
        if (sm->planning) {
            plan_iterate(sm);
            if (sm->state == PCW_APP_STATE_MOVING) {
                (void)pcw_traj_eval(&sm->traj, 0.0f, &sm->ref.x, &sm->ref.xd, &sm->ref.xdd);
            }
        }
        break;
    case PCW_APP_STATE_MOVING:
        sm->traj_t += dt;
        (void)pcw_traj_eval(&sm->traj, sm->traj_t, &sm->ref.x, &sm->ref.xd, &sm->ref.xdd);
        if (sm->traj_t >= sm->traj.duration) {
            sm->hold = sm->traj.goal;
            sm->goal_status = PCW_APP_GOAL_DONE;
            sm->goal_counter = sm->move_counter;
            sm->state = PCW_APP_STATE_ENABLED;
        }
        break;
    case PCW_APP_STATE_STOPPING:
        sm->stop.t += dt;
        stop_reference(&sm->stop, sm->stop.t, &sm->ref);
        if (sm->stop.t >= sm->stop.duration + (float)sm->cfg.stop_settle_us / US_PER_S) {
            if (sm->stop.to_fault) {
                enter_fault(sm, sm->stop.fault);
            } else {
                enter_idle(sm);
            }
        }
        break;
    default:
        /* Not driving: the reference follows the estimate so the step only does odometry. */
        sm->ref.x = sm->ctrl.pose;
        sm->ref.xd = zero;
        sm->ref.xdd = zero;
        break;
    }
}

/* panda's torque-rate limit: a command may rise by at most torque_rate_max * dt per cycle from
 * the last one (from zero when it changes sign); falling towards zero is never limited. */
static float rate_limit(pcw_app_sm_t *sm, float g, float prev, float dt)
{
    const float step = sm->cfg.torque_rate_max * dt;
    const float base = g * prev > 0.0f ? fabsf(prev) : 0.0f;
    if (fabsf(g) > base + step) {
        sm->torque_rate_limited++;
        return g > 0.0f ? base + step : -(base + step);
    }
    return g;
}

static void run_control(pcw_app_sm_t *sm, float dt, const float torque_prev[8])
{
    sm->out_valid = false;
    if (!drives_alive(sm)) {
        zero_torque(sm);
        return;
    }
    pcw_ctrl_joints_t js;
    for (size_t i = 0; i < 4u; i++) {
        js.q[2u * i] = sm->rho[i];
        js.q[2u * i + 1u] = sm->drive[i].phi;
        js.qd[2u * i] = sm->drive[i].roll_vel;
        js.qd[2u * i + 1u] = sm->drive[i].steer_vel;
    }
    pcw_ctrl_mode_t mode = sm->mode;
    if (sm->state == PCW_APP_STATE_STOPPING) {
        mode.torque_limits = true; /* the stop stays within T_lim whatever the host chose */
    }
    const pcw_status_t st =
        pcw_ctrl_step(&sm->ctrl, &sm->params, &js, &sm->ref, &mode, dt, &sm->out);
    if (st != PCW_OK) {
        zero_torque(sm);
        if (is_driving(sm->state)) {
            enter_fault(sm, PCW_APP_FAULT_NUMERIC);
        }
        return;
    }
    sm->out_valid = true;
    if (!is_driving(sm->state)) {
        zero_torque(sm);
        return;
    }
    const float ex = sm->out.e_p.v[0];
    const float ey = sm->out.e_p.v[1];
    if (sqrtf(ex * ex + ey * ey) > sm->cfg.track_err_max) {
        enter_fault(sm, PCW_APP_FAULT_TRACKING);
        return;
    }
    /* Last guard before the bus: never beyond the actuator limits, whatever the scheme did. */
    for (size_t j = 0; j < 8u; j++) {
        const float lim = (j % 2u == 0u) ? sm->params.tau_roll_max : sm->params.tau_steer_max;
        float g = sm->out.gamma[j];
        if (!isfinite(g)) {
            zero_torque(sm);
            enter_fault(sm, PCW_APP_FAULT_NUMERIC);
            return;
        }
        if (g > lim) {
            g = lim;
            sm->torque_clamps++;
        } else if (g < -lim) {
            g = -lim;
            sm->torque_clamps++;
        }
        sm->torque[j] = rate_limit(sm, g, torque_prev[j], dt);
    }
}

void pcw_app_sm_tick(pcw_app_sm_t *sm, uint64_t now_us, const pcw_app_sup_report_t *sup)
{
    const float dt = (float)sm->cfg.control_period_us / US_PER_S;
    float torque_prev[8]; /* what the drives applied over the period that just ended */
    memcpy(torque_prev, sm->torque, sizeof torque_prev);
    update_drive_ages(sm, dt);
    apply_supervision(sm, sup);
    for (size_t i = 0; i < 4u; i++) {
        if (sm->drive[i].fresh) {
            check_plausible(sm, i, dt, torque_prev);
            sm->drive[i].fresh = false;
        } else if (sm->drive[i].age > sm->cfg.drive_timeout_cycles) {
            sm->drive[i].have_prev = false; /* after a gap, start the comparisons afresh */
        }
    }
    check_driving(sm, now_us);
    if (sm->session.open && !pcw_app_sm_host_fresh(sm, now_us)) {
        close_session(sm); /* the host is gone: its session's frames are stale from now on */
    }
    update_reference(sm, dt);
    run_control(sm, dt, torque_prev);
}
