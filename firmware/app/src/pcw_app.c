/*
 * pcw_app.c - state machine, control tick and watchdogs of the CAN application.
 *
 * The transitions are the table in firmware/app/README.md; each one is made by exactly one of the
 * pcw_app_enter_* / pcw_app_begin_stop functions below so that the side effects (zero torque,
 * aborting a move, resetting the integral) cannot be forgotten on one path.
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
    }
    if (reason != NULL) {
        *reason = why;
    }
    return why == NULL ? PCW_OK : PCW_ERR_INVALID_PARAMS;
}

/* Rules that tie the application's configuration to the core's parameters. */
static pcw_status_t validate_all(const pcw_app_cfg_t *cfg, const pcw_params_t *p,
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

pcw_status_t pcw_app_validate_all(const pcw_app_cfg_t *cfg, const pcw_params_t *p,
                                  const char **reason)
{
    return validate_all(cfg, p, reason);
}

/* --------------------------------------------------------------------------- init -------- */

static void reset_e2e_rx(pcw_app_t *app)
{
    for (size_t i = 0; i < PCW_APP_RX_STREAMS; i++) {
        (void)pcw_e2e_rx_init(&app->e2e_rx[i], (uint8_t)app->cfg.counter_max_jump, 0u);
        app->stream_seen[i] = false;
        app->stream_rx_us[i] = 0u;
    }
}

void pcw_app_reconfigure_e2e(pcw_app_t *app)
{
    reset_e2e_rx(app);
}

pcw_status_t pcw_app_init_with_params(pcw_app_t *app, const pcw_app_cfg_t *cfg,
                                      const pcw_params_t *params)
{
    if (app == NULL || cfg == NULL || params == NULL) {
        return PCW_ERR_ARG;
    }
    pcw_status_t st = validate_all(cfg, params, NULL);
    if (st != PCW_OK) {
        return st;
    }
    memset(app, 0, sizeof *app);
    app->cfg = *cfg;
    app->params = *params;
    app->state = PCW_APP_STATE_BOOT;
    app->fault = PCW_APP_FAULT_NONE;
    pcw_app_rx_ring_init(&app->rx);
    pcw_app_tx_queue_init(&app->tx);
    reset_e2e_rx(app);
    for (size_t i = 0; i < PCW_APP_TX_STREAMS; i++) {
        (void)pcw_e2e_tx_init(&app->e2e_tx[i]);
    }
    (void)pcw_ctrl_init(&app->ctrl);
    app->mode.scheme = PCW_DIST_SCHEME_MIFDC;
    app->mode.compensation = true;
    app->mode.torque_limits = true;
    app->bus.state = PCW_CAN_STATE_ERROR_ACTIVE;
    app->initialised = true;
    return PCW_OK;
}

pcw_status_t pcw_app_init(pcw_app_t *app, const pcw_app_cfg_t *cfg)
{
    pcw_params_t p;
    pcw_params_default(&p);
    return pcw_app_init_with_params(app, cfg, &p);
}

/* ----------------------------------------------------------------------- queues ---------- */

pcw_status_t pcw_app_rx_push(pcw_app_t *app, const pcw_can_frame_t *frame, uint64_t now_us)
{
    if (app == NULL || frame == NULL) {
        return PCW_ERR_ARG;
    }
    return pcw_app_rx_ring_put(&app->rx, frame, now_us) ? PCW_OK : PCW_ERR_BUSY;
}

uint32_t pcw_app_rx_pending(const pcw_app_t *app)
{
    return app == NULL ? 0u : pcw_app_rx_ring_fill(&app->rx);
}

pcw_status_t pcw_app_tx_pop(pcw_app_t *app, pcw_can_frame_t *frame)
{
    if (app == NULL || frame == NULL) {
        return PCW_ERR_ARG;
    }
    return pcw_app_tx_queue_get(&app->tx, frame) ? PCW_OK : PCW_ERR_NOT_READY;
}

pcw_status_t pcw_app_set_bus_status(pcw_app_t *app, const pcw_can_status_t *status)
{
    if (app == NULL || status == NULL) {
        return PCW_ERR_ARG;
    }
    app->bus = *status;
    return PCW_OK;
}

pcw_status_t pcw_app_report_cycle_time(pcw_app_t *app, uint32_t cycle_us)
{
    if (app == NULL) {
        return PCW_ERR_ARG;
    }
    app->cnt.cycle_time_last_us = cycle_us;
    if (cycle_us > app->cnt.cycle_time_max_us) {
        app->cnt.cycle_time_max_us = cycle_us;
    }
    if (cycle_us > app->cfg.control_period_us) {
        app->cnt.cycle_overruns++;
    }
    return PCW_OK;
}

/* ------------------------------------------------------------------ conditions ---------- */

bool pcw_app_host_fresh(const pcw_app_t *app)
{
    if (!app->host_seen) {
        return false;
    }
    const uint64_t age = app->now_us >= app->host_last_us ? app->now_us - app->host_last_us : 0u;
    return age <= app->cfg.host_timeout_us;
}

static bool drives_alive(const pcw_app_t *app)
{
    for (size_t i = 0; i < 4u; i++) {
        if (!app->drive[i].seen || app->drive[i].age > app->cfg.drive_timeout_cycles) {
            return false;
        }
    }
    return true;
}

bool pcw_app_drives_ready(const pcw_app_t *app)
{
    if (!drives_alive(app)) {
        return false;
    }
    for (size_t i = 0; i < 4u; i++) {
        if (app->drive[i].status != 0u) { /* DriveStatus OK */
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

static void zero_torque(pcw_app_t *app)
{
    for (size_t j = 0; j < 8u; j++) {
        app->torque[j] = 0.0f;
    }
}

void pcw_app_abort_move(pcw_app_t *app)
{
    if (app->planning) {
        pcw_traj_plan_abort(&app->planner);
        app->planning = false;
    }
    const bool active = app->state == PCW_APP_STATE_MOVING ||
                        app->goal_status == PCW_APP_GOAL_ACCEPTED ||
                        app->goal_status == PCW_APP_GOAL_STRETCHED;
    if (active && app->goal_status != PCW_APP_GOAL_NONE && app->goal_status != PCW_APP_GOAL_DONE) {
        app->goal_status = PCW_APP_GOAL_ABORTED;
        app->goal_counter = app->move_counter;
    }
}

void pcw_app_enter_fault(pcw_app_t *app, pcw_app_fault_t fault)
{
    pcw_app_abort_move(app);
    app->state = PCW_APP_STATE_FAULT;
    app->fault = fault;
    zero_torque(app);
}

void pcw_app_enter_estop(pcw_app_t *app)
{
    pcw_app_abort_move(app);
    app->state = PCW_APP_STATE_ESTOP;
    app->fault = PCW_APP_FAULT_ESTOP;
    zero_torque(app);
}

void pcw_app_enter_idle(pcw_app_t *app)
{
    pcw_app_abort_move(app);
    app->state = PCW_APP_STATE_IDLE;
    app->fault = PCW_APP_FAULT_NONE;
    zero_torque(app);
}

void pcw_app_enter_enabled(pcw_app_t *app)
{
    (void)pcw_ctrl_reset_integral(&app->ctrl);
    app->hold = app->ctrl.pose;
    app->ref.x = app->hold;
    app->ref.xd = (pcw_vec3_t){{0.0f, 0.0f, 0.0f}};
    app->ref.xdd = app->ref.xd;
    app->state = PCW_APP_STATE_ENABLED;
    app->fault = PCW_APP_FAULT_NONE;
}

void pcw_app_begin_stop(pcw_app_t *app, bool to_fault, pcw_app_fault_t fault)
{
    pcw_app_abort_move(app);
    pcw_app_stop_t *s = &app->stop;
    s->p0 = app->ref.x;
    s->v0 = app->ref.xd;
    const float speed = sqrtf(s->v0.v[0] * s->v0.v[0] + s->v0.v[1] * s->v0.v[1]);
    const float t_lin = speed / app->cfg.stop_decel;
    const float t_ang = fabsf(s->v0.v[2]) / app->cfg.stop_alpha;
    /* One duration for all axes: the path keeps its direction and no axis exceeds its rate. */
    s->duration = t_lin > t_ang ? t_lin : t_ang;
    s->t = 0.0f;
    s->to_fault = to_fault;
    s->fault = fault;
    app->state = PCW_APP_STATE_STOPPING;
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

/* ------------------------------------------------------------------------ moves ---------- */

void pcw_app_start_goal(pcw_app_t *app, const pcw_vec3_t *goal, float duration, uint8_t counter)
{
    float phi0[4];
    for (size_t i = 0; i < 4u; i++) {
        phi0[i] = app->drive[i].phi;
    }
    /* The goal heading is reached by the shorter rotation from the current one. */
    pcw_vec3_t g = *goal;
    g.v[2] = app->hold.v[2] + pcw_kin_wrap_angle(goal->v[2] - app->hold.v[2]);
    pcw_traj_request_t req = PCW_TRAJ_REQUEST_SHORTEST;
    if (duration > 0.0f) {
        req = app->cfg.goal_stretch ? PCW_TRAJ_REQUEST_STRETCH : PCW_TRAJ_REQUEST_REJECT;
    }
    app->goal_counter = counter;
    app->move_counter = counter;
    app->plan_fail = PCW_TRAJ_FAIL_NONE;
    app->plan_outcome = PCW_TRAJ_OUTCOME_NONE;
    const pcw_status_t st = pcw_traj_plan_begin(&app->planner, &app->params, app->mode.scheme,
                                                &app->hold, &g, phi0, req, duration);
    if (st != PCW_OK) {
        app->goal_status = PCW_APP_GOAL_REJECTED_UNSAFE;
        app->plan_fail = PCW_TRAJ_FAIL_NUMERIC;
        return;
    }
    app->planning = true;
    app->goal_status = PCW_APP_GOAL_ACCEPTED;
}

/* One bounded planner slice per tick while ENABLED; starts the move when the plan is ready. */
static void plan_iterate(pcw_app_t *app)
{
    bool done = false;
    pcw_status_t st = pcw_traj_plan_iterate(&app->planner, &done);
    if (st != PCW_OK) {
        pcw_traj_plan_abort(&app->planner);
        app->planning = false;
        app->goal_counter = app->move_counter;
        app->goal_status = PCW_APP_GOAL_REJECTED_UNSAFE;
        app->plan_fail = PCW_TRAJ_FAIL_NUMERIC;
        return;
    }
    if (!done) {
        return;
    }
    app->planning = false;
    app->goal_counter = app->move_counter;
    pcw_traj_plan_result_t res;
    st = pcw_traj_plan_result(&app->planner, &res);
    app->plan_fail = app->planner.check.fail;
    if (st != PCW_OK) {
        app->goal_status = PCW_APP_GOAL_REJECTED_UNSAFE;
        app->plan_fail = PCW_TRAJ_FAIL_NUMERIC;
        return;
    }
    app->plan_outcome = res.outcome;
    switch (res.outcome) {
    case PCW_TRAJ_OUTCOME_SHORTEST:
    case PCW_TRAJ_OUTCOME_ACCEPTED:
        app->goal_status = PCW_APP_GOAL_ACCEPTED;
        break;
    case PCW_TRAJ_OUTCOME_STRETCHED:
        app->goal_status = PCW_APP_GOAL_STRETCHED;
        break;
    default:
        app->goal_status = PCW_APP_GOAL_REJECTED_UNSAFE;
        return;
    }
    app->traj = res.traj;
    app->traj_t = 0.0f;
    app->state = PCW_APP_STATE_MOVING;
}

/* ------------------------------------------------------------------------- tick ---------- */

static void update_drive_ages(pcw_app_t *app, float dt)
{
    for (size_t i = 0; i < 4u; i++) {
        pcw_app_drive_t *d = &app->drive[i];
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
        app->rho[i] = pcw_kin_wrap_angle(app->rho[i] + d->roll_vel * dt);
    }
}

/* Safety checks of the driving states, in order of precedence; may leave the driving state. */
static void check_driving(pcw_app_t *app)
{
    if (!is_driving(app->state)) {
        return;
    }
    if (app->bus.state == PCW_CAN_STATE_BUS_OFF) {
        pcw_app_enter_fault(app, PCW_APP_FAULT_BUS_OFF);
        return;
    }
    if (!drives_alive(app)) {
        pcw_app_enter_fault(app, PCW_APP_FAULT_DRIVE_TIMEOUT);
        return;
    }
    for (size_t i = 0; i < 4u; i++) {
        if (app->drive[i].status == 1u) {
            pcw_app_enter_fault(app, PCW_APP_FAULT_DRIVE_DISABLED);
            return;
        }
        if (app->drive[i].status >= 2u) {
            pcw_app_enter_fault(app, PCW_APP_FAULT_DRIVE_FAULT);
            return;
        }
    }
    if (!pcw_app_host_fresh(app)) {
        if (app->state == PCW_APP_STATE_MOVING) {
            pcw_app_begin_stop(app, true, PCW_APP_FAULT_HOST_TIMEOUT);
        } else if (app->state == PCW_APP_STATE_ENABLED) {
            pcw_app_enter_fault(app, PCW_APP_FAULT_HOST_TIMEOUT);
        } else if (!app->stop.to_fault) {
            /* A DISABLE stop in progress keeps going, but now ends in FAULT. */
            app->stop.to_fault = true;
            app->stop.fault = PCW_APP_FAULT_HOST_TIMEOUT;
        }
    }
}

static void update_reference(pcw_app_t *app, float dt)
{
    const pcw_vec3_t zero = {{0.0f, 0.0f, 0.0f}};
    switch (app->state) {
    case PCW_APP_STATE_ENABLED:
        app->ref.x = app->hold;
        app->ref.xd = zero;
        app->ref.xdd = zero;
        if (app->planning) {
            plan_iterate(app);
            if (app->state == PCW_APP_STATE_MOVING) {
                (void)pcw_traj_eval(&app->traj, 0.0f, &app->ref.x, &app->ref.xd, &app->ref.xdd);
            }
        }
        break;
    case PCW_APP_STATE_MOVING:
        app->traj_t += dt;
        (void)pcw_traj_eval(&app->traj, app->traj_t, &app->ref.x, &app->ref.xd, &app->ref.xdd);
        if (app->traj_t >= app->traj.duration) {
            app->hold = app->traj.goal;
            app->goal_status = PCW_APP_GOAL_DONE;
            app->goal_counter = app->move_counter;
            app->state = PCW_APP_STATE_ENABLED;
        }
        break;
    case PCW_APP_STATE_STOPPING:
        app->stop.t += dt;
        stop_reference(&app->stop, app->stop.t, &app->ref);
        if (app->stop.t >= app->stop.duration + (float)app->cfg.stop_settle_us / US_PER_S) {
            if (app->stop.to_fault) {
                pcw_app_enter_fault(app, app->stop.fault);
            } else {
                pcw_app_enter_idle(app);
            }
        }
        break;
    default:
        /* Not driving: the reference follows the estimate so the step only does odometry. */
        app->ref.x = app->ctrl.pose;
        app->ref.xd = zero;
        app->ref.xdd = zero;
        break;
    }
}

static void run_control(pcw_app_t *app, float dt)
{
    app->out_valid = false;
    if (!drives_alive(app)) {
        zero_torque(app);
        return;
    }
    pcw_ctrl_joints_t js;
    for (size_t i = 0; i < 4u; i++) {
        js.q[2u * i] = app->rho[i];
        js.q[2u * i + 1u] = app->drive[i].phi;
        js.qd[2u * i] = app->drive[i].roll_vel;
        js.qd[2u * i + 1u] = app->drive[i].steer_vel;
    }
    pcw_ctrl_mode_t mode = app->mode;
    if (app->state == PCW_APP_STATE_STOPPING) {
        mode.torque_limits = true; /* the stop stays within T_lim whatever the host chose */
    }
    const pcw_status_t st =
        pcw_ctrl_step(&app->ctrl, &app->params, &js, &app->ref, &mode, dt, &app->out);
    if (st != PCW_OK) {
        zero_torque(app);
        if (is_driving(app->state)) {
            pcw_app_enter_fault(app, PCW_APP_FAULT_NUMERIC);
        }
        return;
    }
    app->out_valid = true;
    if (!is_driving(app->state)) {
        zero_torque(app);
        return;
    }
    const float ex = app->out.e_p.v[0];
    const float ey = app->out.e_p.v[1];
    if (sqrtf(ex * ex + ey * ey) > app->cfg.track_err_max) {
        pcw_app_enter_fault(app, PCW_APP_FAULT_TRACKING);
        return;
    }
    /* Last guard before the bus: never beyond the actuator limits, whatever the scheme did. */
    for (size_t j = 0; j < 8u; j++) {
        const float lim = (j % 2u == 0u) ? app->params.tau_roll_max : app->params.tau_steer_max;
        float g = app->out.gamma[j];
        if (!isfinite(g)) {
            zero_torque(app);
            pcw_app_enter_fault(app, PCW_APP_FAULT_NUMERIC);
            return;
        }
        if (g > lim) {
            g = lim;
            app->cnt.torque_clamps++;
        } else if (g < -lim) {
            g = -lim;
            app->cnt.torque_clamps++;
        }
        app->torque[j] = g;
    }
}

static void run_tick(pcw_app_t *app)
{
    const float dt = (float)app->cfg.control_period_us / US_PER_S;
    app->cnt.ticks++;
    update_drive_ages(app, dt);
    check_driving(app);
    update_reference(app, dt);
    run_control(app, dt);
    pcw_app_tx_drive_cmds(app);
    pcw_app_tx_telemetry(app);
}

static void boot(pcw_app_t *app)
{
    const char *why = NULL;
    if (validate_all(&app->cfg, &app->params, &why) != PCW_OK) {
        pcw_app_enter_fault(app, PCW_APP_FAULT_PARAMS_INVALID);
    } else {
        app->state = PCW_APP_STATE_IDLE;
    }
    app->next_tick_us = app->now_us;
    /* Stagger the telemetry by one control period per message so the 20 ms group does not
     * leave in one burst (the first of each still goes out within PCW_APP_TLM_COUNT ticks). */
    for (size_t i = 0; i < PCW_APP_TLM_COUNT; i++) {
        app->tlm_due_us[i] = app->now_us + (uint64_t)i * app->cfg.control_period_us;
    }
}

pcw_status_t pcw_app_step(pcw_app_t *app, uint64_t now_us)
{
    if (app == NULL || !app->initialised) {
        return PCW_ERR_ARG;
    }
    if (!app->cfg.lockstep && now_us > app->now_us) {
        app->now_us = now_us;
    }
    if (app->state == PCW_APP_STATE_BOOT) {
        boot(app);
    }
    pcw_app_rx_slot_t slot;
    for (uint32_t n = 0; n < PCW_CFG_APP_RX_BUDGET; n++) {
        if (!pcw_app_rx_ring_get(&app->rx, &slot)) {
            break;
        }
        bool tick = false;
        pcw_app_rx_handle(app, &slot, &tick);
        if (tick) {
            /* Lockstep: one tick per SimTick, one SimTick per step (bounded work). */
            app->now_us += app->cfg.control_period_us;
            run_tick(app);
            return PCW_OK;
        }
    }
    if (!app->cfg.lockstep && app->now_us >= app->next_tick_us) {
        run_tick(app);
        app->next_tick_us += app->cfg.control_period_us;
        if (app->now_us >= app->next_tick_us) {
            /* More than a period late: skip the missed ticks instead of bursting them. */
            app->cnt.cycle_overruns++;
            app->next_tick_us = app->now_us + app->cfg.control_period_us;
        }
    }
    return PCW_OK;
}

pcw_status_t pcw_app_shutdown(pcw_app_t *app)
{
    if (app == NULL || !app->initialised) {
        return PCW_ERR_ARG;
    }
    if (is_driving(app->state) || app->state == PCW_APP_STATE_BOOT) {
        pcw_app_enter_idle(app);
    } else {
        pcw_app_abort_move(app);
        zero_torque(app);
    }
    const uint32_t before = app->cnt.tx_overflows;
    pcw_app_tx_drive_cmds(app);
    return app->cnt.tx_overflows == before ? PCW_OK : PCW_ERR_BUSY;
}

/* ---------------------------------------------------------------------- accessors -------- */

pcw_status_t pcw_app_get_info(const pcw_app_t *app, pcw_app_info_t *info)
{
    if (app == NULL || info == NULL) {
        return PCW_ERR_ARG;
    }
    info->state = app->state;
    info->fault = app->fault;
    info->goal_status = app->goal_status;
    info->goal_counter = app->goal_counter;
    info->plan_outcome = app->plan_outcome;
    info->plan_fail = app->plan_fail;
    info->planning = app->planning;
    info->move_duration = app->traj.duration;
    if (app->traj.duration > 0.0f) {
        const float f = app->traj_t / app->traj.duration;
        info->move_progress = f > 1.0f ? 1.0f : f;
    } else {
        info->move_progress = 0.0f;
    }
    info->mode = app->mode;
    info->ref = app->ref;
    info->pose = app->ctrl.pose;
    info->twist = app->out_valid ? app->out.twist : (pcw_vec3_t){{0.0f, 0.0f, 0.0f}};
    for (size_t j = 0; j < 8u; j++) {
        info->torque[j] = app->torque[j];
    }
    info->limited = app->out_valid ? app->out.limited : 0u;
    info->slip_mask = app->out_valid ? app->out.slip_mask : 0u;
    info->delivered = app->out_valid ? app->out.delivered : 1.0f;
    info->now_us = app->now_us;
    if (!app->host_seen) {
        info->host_age_us = UINT32_MAX;
    } else {
        const uint64_t age = app->now_us >= app->host_last_us ? app->now_us - app->host_last_us : 0u;
        info->host_age_us = age > UINT32_MAX ? UINT32_MAX : (uint32_t)age;
    }
    return PCW_OK;
}

pcw_status_t pcw_app_get_counters(const pcw_app_t *app, pcw_app_counters_t *cnt)
{
    if (app == NULL || cnt == NULL) {
        return PCW_ERR_ARG;
    }
    *cnt = app->cnt;
    cnt->rx_overflows = (uint32_t)atomic_load_explicit(&app->rx.overflows, memory_order_relaxed);
    return PCW_OK;
}

pcw_status_t pcw_app_get_cfg(const pcw_app_t *app, pcw_app_cfg_t *cfg)
{
    if (app == NULL || cfg == NULL) {
        return PCW_ERR_ARG;
    }
    *cfg = app->cfg;
    return PCW_OK;
}

pcw_status_t pcw_app_get_params(const pcw_app_t *app, pcw_params_t *params)
{
    if (app == NULL || params == NULL) {
        return PCW_ERR_ARG;
    }
    *params = app->params;
    return PCW_OK;
}

const char *pcw_app_state_str(pcw_app_state_t state)
{
    static const char *const names[] = {"BOOT",     "IDLE",  "ENABLED", "MOVING",
                                        "STOPPING", "FAULT", "ESTOP"};
    const size_t i = (size_t)state;
    return i < sizeof names / sizeof names[0] ? names[i] : "?";
}

const char *pcw_app_fault_str(pcw_app_fault_t fault)
{
    static const char *const names[] = {
        "NONE",  "HOST_TIMEOUT", "DRIVE_TIMEOUT", "DRIVE_FAULT", "DRIVE_DISABLED", "ESTOP",
        "NUMERIC", "TRACKING",   "OVERRUN",       "BUS_OFF",     "PARAMS_INVALID", "INTERNAL"};
    const size_t i = (size_t)fault;
    return i < sizeof names / sizeof names[0] ? names[i] : "?";
}

const char *pcw_app_reject_str(pcw_app_reject_t reason)
{
    static const char *const names[] = {"BAD_CRC",      "BAD_COUNTER", "BAD_LENGTH",
                                        "UNKNOWN_ID",   "OUT_OF_RANGE", "NONFINITE",
                                        "NOT_ALLOWED"};
    const size_t i = (size_t)reason;
    return i < sizeof names / sizeof names[0] ? names[i] : "?";
}
