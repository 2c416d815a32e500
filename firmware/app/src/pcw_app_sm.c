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
    cfg->lockstep = false;
    cfg->drives = PCW_APP_DRIVES_NATIVE;
}

static bool in_range_f(float v, float lo, float hi)
{
    return isfinite(v) && v >= lo && v <= hi;
}

pcw_status_t pcw_app_cfg_validate(const pcw_app_cfg_t *cfg, const char **reason)
{
    const char *why = NULL;
    if (cfg == NULL) {
        return PCW_ERR_ARG;
    }
    if (cfg->control_period_us < 500u || cfg->control_period_us > 50000u) {
        why = "control_period_us: 500..50000";
    } else if (cfg->host_timeout_us < 10000u || cfg->host_timeout_us > 10000000u) {
        why = "host_timeout: 10..10000 ms";
    } else if (cfg->host_timeout_us < 2u * cfg->control_period_us) {
        why = "host_timeout: at least two control periods";
    } else if (cfg->drive_timeout_cycles < 1u || cfg->drive_timeout_cycles > 100u) {
        why = "drive_timeout_cycles: 1..100";
    } else if (cfg->counter_max_jump < 1u || cfg->counter_max_jump > 15u) {
        why = "counter_max_jump: 1..15";
    } else if (!in_range_f(cfg->stop_decel, 0.05f, 5.0f)) {
        why = "stop_decel: 0.05..5 m/s^2";
    } else if (!in_range_f(cfg->stop_alpha, 0.05f, 20.0f)) {
        why = "stop_alpha: 0.05..20 rad/s^2";
    } else if (cfg->stop_settle_us > 2000000u) {
        why = "stop_settle: 0..2000 ms";
    } else if (!in_range_f(cfg->track_err_max, 0.01f, 10.0f)) {
        why = "track_err_max: 0.01..10 m";
    } else if (cfg->drives != PCW_APP_DRIVES_NATIVE && cfg->drives != PCW_APP_DRIVES_CIA402) {
        why = "drives: native or CiA 402";
    }
    if (reason != NULL) {
        *reason = why;
    }
    return why == NULL ? PCW_OK : PCW_ERR_INVALID_PARAMS;
}

pcw_status_t pcw_app_validate_all(const pcw_app_cfg_t *cfg, const pcw_params_t *p,
                                  const char **reason)
{
    pcw_status_t st = pcw_app_cfg_validate(cfg, reason);
    if (st != PCW_OK) {
        return st;
    }
    st = pcw_params_validate(p, reason);
    if (st != PCW_OK) {
        return st;
    }
    /* The controlled stop must itself respect the friction limit the planner uses. */
    if (cfg->stop_decel > p->plan_margin * p->mu * p->g) {
        if (reason != NULL) {
            *reason = "stop_decel: at most plan_margin * mu * g";
        }
        return PCW_ERR_INVALID_PARAMS;
    }
    if ((float)cfg->control_period_us / US_PER_S > PCW_CTRL_DT_MAX) {
        if (reason != NULL) {
            *reason = "control_period_us: above PCW_CTRL_DT_MAX";
        }
        return PCW_ERR_INVALID_PARAMS;
    }
    return PCW_OK;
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
}

void pcw_app_sm_begin_step(pcw_app_sm_t *sm)
{
    sm->n_param_out = 0u;
    sm->drive_now = false;
    sm->period_changed = false;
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

static bool drives_ready(const pcw_app_sm_t *sm)
{
    if (!drives_alive(sm)) {
        return false;
    }
    for (size_t i = 0; i < 4u; i++) {
        if (sm->drive[i].status != PCW_CAN_DRIVE1_STATE_DRIVE_STATUS_OK_CHOICE) {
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
    const char *why = NULL;
    if (pcw_app_validate_all(&sm->cfg, &sm->params, &why) != PCW_OK) {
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

static pcw_app_reject_t apply_command(pcw_app_sm_t *sm, const pcw_app_event_t *ev,
                                      uint64_t now_us)
{
    const pcw_app_state_t s = sm->state;
    bool ok = false;
    switch ((pcw_app_cmd_t)ev->u.cmd.command) {
    case PCW_APP_CMD_NOP:
        ok = true;
        break;
    case PCW_APP_CMD_ENABLE:
        /* ENABLE only with a fresh heartbeat, four fresh drives reporting OK, and a working bus. */
        if (s == PCW_APP_STATE_IDLE && pcw_app_sm_host_fresh(sm, now_us) && drives_ready(sm) &&
            sm->bus.state != PCW_CAN_STATE_BUS_OFF) {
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
        return PCW_APP_REJ_NONE;
    case PCW_APP_EV_COMMAND:
        return apply_command(sm, ev, now_us);
    case PCW_APP_EV_GOAL:
        return apply_goal(sm, ev);
    case PCW_APP_EV_PARAM: {
        const pcw_app_reject_t rej = pcw_app_param_request(sm, ev->u.param.op, ev->u.param.field,
                                                           ev->u.param.index, ev->u.param.value);
        if (ev->u.param.op == (uint8_t)PCW_APP_PARAM_OP_SET && rej == PCW_APP_REJ_NONE) {
            /* the new set's constants now, not in the next control step (pcw_ctrl.h) */
            (void)pcw_ctrl_configure(&sm->ctrl, &sm->params);
        }
        return rej;
    }
    case PCW_APP_EV_SIMTICK:
        /* The glue runs the tick; a SimTick outside lockstep is refused. */
        return sm->cfg.lockstep ? PCW_APP_REJ_NONE : PCW_APP_REJ_NOT_ALLOWED;
    case PCW_APP_EV_DRIVE:
        apply_drive(sm, ev);
        return PCW_APP_REJ_NONE;
    default:
        return PCW_APP_REJ_NOT_ALLOWED;
    }
}

/* ------------------------------------------------------------------------- tick ---------- */

static void update_drive_ages(pcw_app_sm_t *sm, float dt)
{
    for (size_t i = 0; i < 4u; i++) {
        pcw_app_drive_t *d = &sm->drive[i];
        if (d->fresh) {
            d->age = 0u;
            d->fresh = false;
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

static void run_control(pcw_app_sm_t *sm, float dt)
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
        sm->torque[j] = g;
    }
}

void pcw_app_sm_tick(pcw_app_sm_t *sm, uint64_t now_us)
{
    const float dt = (float)sm->cfg.control_period_us / US_PER_S;
    update_drive_ages(sm, dt);
    check_driving(sm, now_us);
    update_reference(sm, dt);
    run_control(sm, dt);
}
