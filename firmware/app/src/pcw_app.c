/*
 * pcw_app.c - the glue of the application: queues, one step (RX -> SM -> snapshot -> TX), the
 * counters and the read-only accessors.
 *
 * One step, always in this order:
 *   1. the state machine forgets what the previous step asked TX to send;
 *   2. up to PCW_CFG_APP_RX_BUDGET frames go through the RX gate; each event it makes is applied
 *      by the state machine; every reject (by the gate or by the state machine) is counted here;
 *      in lockstep an accepted SimTick runs the control tick and ends the step;
 *   3. free-running: the control tick when it is due;
 *   4. a snapshot of what is to be sent is made and TX packs it.
 * With CiA 402 drives (cfg.drives) the drive bus goes through the adapter (pcw_cia402.h) in the
 * same order: its frames become drive states for the state machine in step 2, its tick follows
 * the state machine's in step 3 (it needs that tick's torques and state), and its frames are
 * packed after the application's in step 4.
 */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "pcw_app_internal.h"

/* --------------------------------------------------------------------------- init -------- */

pcw_status_t pcw_app_init_with_params(pcw_app_t *app, const pcw_app_cfg_t *cfg,
                                      const pcw_params_t *params)
{
    if (app == NULL || cfg == NULL || params == NULL) {
        return PCW_ERR_ARG;
    }
    pcw_status_t st = pcw_app_validate_all(cfg, params, NULL);
    if (st != PCW_OK) {
        return st;
    }
    memset(app, 0, sizeof *app);
    pcw_app_rx_ring_init(&app->rx_ring);
    pcw_app_tx_queue_init(&app->tx_queue);
    pcw_app_rx_init(&app->rx, (uint8_t)cfg->counter_max_jump);
    pcw_app_sm_init(&app->sm, cfg, params);
    pcw_app_tx_init(&app->tx);
    st = pcw_cia402_init(&app->cia402, cfg->control_period_us);
    if (st != PCW_OK) {
        return st;
    }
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
    return pcw_app_rx_ring_put(&app->rx_ring, frame, now_us) ? PCW_OK : PCW_ERR_BUSY;
}

uint32_t pcw_app_rx_pending(const pcw_app_t *app)
{
    return app == NULL ? 0u : pcw_app_rx_ring_fill(&app->rx_ring);
}

pcw_status_t pcw_app_tx_pop(pcw_app_t *app, pcw_can_frame_t *frame)
{
    if (app == NULL || frame == NULL) {
        return PCW_ERR_ARG;
    }
    return pcw_app_tx_queue_get(&app->tx_queue, frame) ? PCW_OK : PCW_ERR_NOT_READY;
}

pcw_status_t pcw_app_set_bus_status(pcw_app_t *app, uint8_t bus, const pcw_can_status_t *status)
{
    if (app == NULL || status == NULL || bus >= PCW_CAN_BUSES) {
        return PCW_ERR_ARG;
    }
    if (bus == PCW_CAN_BUS_DRIVES) {
        app->cia402.bus = *status;
    } else {
        app->sm.bus = *status;
    }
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
    if (cycle_us > app->sm.cfg.control_period_us) {
        app->cnt.cycle_overruns++;
    }
    return PCW_OK;
}

/* ------------------------------------------------------------------------- step ---------- */

static void count_reject(pcw_app_t *app, pcw_app_reject_t reason)
{
    if (reason < PCW_APP_REJ_COUNT) {
        app->cnt.rejects[reason]++;
        app->cnt.rx_rejects++;
    }
}

static pcw_app_rx_view_t rx_view(const pcw_app_t *app)
{
    const pcw_app_cfg_t *c = &app->sm.cfg;
    pcw_app_rx_view_t v;
    v.now_us = app->now_us;
    v.lockstep = c->lockstep;
    v.host_timeout_us = c->host_timeout_us;
    v.drive_timeout_us = (uint64_t)c->drive_timeout_cycles * c->control_period_us;
    v.counter_max_jump = (uint8_t)c->counter_max_jump;
    return v;
}

static bool cia402_mode(const pcw_app_t *app)
{
    return app->sm.cfg.drives == PCW_APP_DRIVES_CIA402;
}

/* What the CiA 402 drives are to do in the application's state. */
static pcw_cia402_demand_t cia402_demand(pcw_app_state_t s)
{
    switch (s) {
    case PCW_APP_STATE_ENABLED:
    case PCW_APP_STATE_MOVING:
    case PCW_APP_STATE_STOPPING:
        return PCW_CIA402_DEMAND_ENABLED;
    case PCW_APP_STATE_FAULT:
    case PCW_APP_STATE_ESTOP:
        return PCW_CIA402_DEMAND_STOP;
    default:
        return PCW_CIA402_DEMAND_READY;
    }
}

/* A drive-bus frame through the adapter; a complete drive state goes to the state machine as
 * the native protocol's drive event would. A CANopen bus carries traffic for other nodes: not
 * ours is not a reject of the application. */
static void take_drive_frame(pcw_app_t *app, const pcw_app_rx_slot_t *slot)
{
    pcw_cia402_event_t cev;
    if (pcw_cia402_rx_frame(&slot->frame, &cev) != PCW_CIA402_RX_EVENT) {
        if (slot->frame.id <= PCW_CAN_STD_ID_MAX) {
            app->cia402.rx_ignored++;
        }
        return;
    }
    pcw_cia402_drive_state_t ds;
    if (!pcw_cia402_apply(&app->cia402, &cev, app->now_us, &ds)) {
        return;
    }
    pcw_app_event_t ev;
    memset(&ev, 0, sizeof ev);
    ev.kind = PCW_APP_EV_DRIVE;
    ev.t_us = app->now_us;
    ev.u.drive.drive = ds.drive;
    ev.u.drive.phi = ds.phi;
    ev.u.drive.roll_vel = ds.roll_vel;
    ev.u.drive.steer_vel = ds.steer_vel;
    ev.u.drive.status = ds.status;
    if (pcw_app_sm_apply(&app->sm, &ev, app->now_us) == PCW_APP_REJ_NONE) {
        app->cnt.rx_accepted++;
    }
}

/* One frame through the gate and into the state machine. True for an accepted SimTick. */
static bool take_frame(pcw_app_t *app, const pcw_app_rx_slot_t *slot)
{
    if (slot->frame.bus == PCW_CAN_BUS_DRIVES && cia402_mode(app)) {
        take_drive_frame(app, slot);
        return false;
    }
    const pcw_app_rx_view_t v = rx_view(app);
    pcw_app_event_t ev;
    pcw_app_reject_t why = pcw_app_rx_frame(&app->rx, &v, slot, &ev);
    if (ev.jump) {
        app->cnt.counter_jumps++;
    }
    if (why == PCW_APP_REJ_NONE) {
        why = pcw_app_sm_apply(&app->sm, &ev, app->now_us);
    }
    if (why != PCW_APP_REJ_NONE) {
        count_reject(app, why);
        return false;
    }
    app->cnt.rx_accepted++;
    return ev.kind == PCW_APP_EV_SIMTICK;
}

static void snapshot(const pcw_app_t *app, bool tick, pcw_app_snapshot_t *s)
{
    const pcw_app_sm_t *sm = &app->sm;
    memset(s, 0, sizeof *s);
    s->now_us = app->now_us;
    s->tick = tick;
    s->drive_now = sm->drive_now;
    s->drive_cmds = !cia402_mode(app);
    s->state = sm->state;
    s->fault = sm->fault;
    s->mode = sm->mode;
    s->goal_status = sm->goal_status;
    s->goal_counter = sm->goal_counter;
    if (sm->traj.duration > 0.0f) {
        const float f = sm->traj_t / sm->traj.duration;
        s->move_progress = f > 1.0f ? 1.0f : f;
    }
    s->out_valid = sm->out_valid;
    s->limited = sm->out_valid ? sm->out.limited : 0u;
    s->slip_mask = sm->out_valid ? sm->out.slip_mask : 0u;
    s->delivered = sm->out_valid ? sm->out.delivered : 1.0f;
    s->scaled = sm->out_valid && (sm->out.flags & PCW_CTRL_FLAG_SCALED) != 0u;
    for (size_t i = 0; i < 4u; i++) {
        s->slip[i] = sm->out.slip[i];
        s->drive_missed[i] = sm->drive[i].missed;
    }
    s->pose = sm->ctrl.pose;
    s->twist = sm->out.twist;
    memcpy(s->torque, sm->torque, sizeof s->torque);
    s->host_seen = sm->host_seen;
    s->host_age_us = app->now_us >= sm->host_last_us ? app->now_us - sm->host_last_us : 0u;
    s->bus = sm->bus;
    (void)pcw_app_get_counters(app, &s->cnt);
    s->control_period_us = sm->cfg.control_period_us;
    s->lockstep = sm->cfg.lockstep;
    memcpy(s->param_out, sm->param_out, sizeof s->param_out);
    s->n_param_out = sm->n_param_out;
}

static void emit(pcw_app_t *app, bool tick)
{
    pcw_app_snapshot_t s;
    snapshot(app, tick, &s);
    pcw_app_tx_emit(&app->tx, &s, &app->tx_queue);
    if (cia402_mode(app)) {
        app->tx.dropped += pcw_cia402_tx_emit(&app->cia402, &app->tx_queue);
    }
}

static void run_tick(pcw_app_t *app)
{
    app->cnt.ticks++;
    pcw_app_sm_tick(&app->sm, app->now_us);
    if (cia402_mode(app)) {
        pcw_cia402_tick(&app->cia402, app->now_us, cia402_demand(app->sm.state), app->sm.torque);
    }
}

pcw_status_t pcw_app_step(pcw_app_t *app, uint64_t now_us, pcw_app_step_result_t *result)
{
    if (app == NULL || !app->initialised) {
        return PCW_ERR_ARG;
    }
    const pcw_app_cfg_t *cfg = &app->sm.cfg;
    if (!cfg->lockstep && now_us > app->now_us) {
        app->now_us = now_us;
    }
    if (!app->booted) {
        pcw_app_sm_boot(&app->sm);
        app->next_tick_us = app->now_us;
        pcw_app_tx_start(&app->tx, app->now_us, cfg->control_period_us);
        app->booted = true;
    }
    pcw_app_sm_begin_step(&app->sm);
    pcw_cia402_begin_step(&app->cia402);
    bool tick = false;
    pcw_app_rx_slot_t slot;
    for (uint32_t n = 0; n < PCW_CFG_APP_RX_BUDGET && !tick; n++) {
        if (!pcw_app_rx_ring_get(&app->rx_ring, &slot)) {
            break;
        }
        if (take_frame(app, &slot) && cfg->lockstep) {
            /* Lockstep: one tick per SimTick, one SimTick per step (bounded work). */
            app->now_us += cfg->control_period_us;
            run_tick(app);
            tick = true;
        }
    }
    if (cia402_mode(app)) {
        /* the SYNC period follows the control period (0x1006 of running drives rewritten) */
        pcw_cia402_set_period(&app->cia402, cfg->control_period_us);
    }
    if (app->sm.period_changed && !cfg->lockstep) {
        app->next_tick_us = app->now_us + cfg->control_period_us;
    }
    if (!cfg->lockstep && !tick && app->now_us >= app->next_tick_us) {
        run_tick(app);
        tick = true;
        app->next_tick_us += cfg->control_period_us;
        if (app->now_us >= app->next_tick_us) {
            /* More than a period late: skip the missed ticks instead of bursting them. */
            app->cnt.cycle_overruns++;
            app->next_tick_us = app->now_us + cfg->control_period_us;
        }
    }
    emit(app, tick);
    if (result != NULL) {
        result->tick_ran = tick;
        result->period_us = cfg->control_period_us;
        result->next_tick_us = cfg->lockstep ? 0u : app->next_tick_us;
        result->rx_pending = pcw_app_rx_ring_fill(&app->rx_ring);
    }
    return PCW_OK;
}

pcw_status_t pcw_app_shutdown(pcw_app_t *app)
{
    if (app == NULL || !app->initialised) {
        return PCW_ERR_ARG;
    }
    pcw_app_sm_begin_step(&app->sm);
    pcw_cia402_begin_step(&app->cia402);
    pcw_app_sm_shutdown(&app->sm);
    if (cia402_mode(app)) {
        /* zero torque and quick stop to the drives at once (RPDO + SYNC) */
        pcw_cia402_tick(&app->cia402, app->now_us, PCW_CIA402_DEMAND_STOP, NULL);
    }
    const uint32_t before = app->tx.dropped;
    emit(app, false);
    return app->tx.dropped == before ? PCW_OK : PCW_ERR_BUSY;
}

/* ---------------------------------------------------------------------- accessors -------- */

pcw_status_t pcw_app_get_info(const pcw_app_t *app, pcw_app_info_t *info)
{
    if (app == NULL || info == NULL) {
        return PCW_ERR_ARG;
    }
    const pcw_app_sm_t *sm = &app->sm;
    info->state = sm->state;
    info->fault = sm->fault;
    info->goal_status = sm->goal_status;
    info->goal_counter = sm->goal_counter;
    info->plan_outcome = sm->plan_outcome;
    info->plan_fail = sm->plan_fail;
    info->planning = sm->planning;
    info->move_duration = sm->traj.duration;
    if (sm->traj.duration > 0.0f) {
        const float f = sm->traj_t / sm->traj.duration;
        info->move_progress = f > 1.0f ? 1.0f : f;
    } else {
        info->move_progress = 0.0f;
    }
    info->mode = sm->mode;
    info->ref = sm->ref;
    info->pose = sm->ctrl.pose;
    info->twist = sm->out_valid ? sm->out.twist : (pcw_vec3_t){{0.0f, 0.0f, 0.0f}};
    for (size_t j = 0; j < 8u; j++) {
        info->torque[j] = sm->torque[j];
    }
    info->limited = sm->out_valid ? sm->out.limited : 0u;
    info->slip_mask = sm->out_valid ? sm->out.slip_mask : 0u;
    info->delivered = sm->out_valid ? sm->out.delivered : 1.0f;
    info->now_us = app->now_us;
    if (!sm->host_seen) {
        info->host_age_us = UINT32_MAX;
    } else {
        const uint64_t age = app->now_us >= sm->host_last_us ? app->now_us - sm->host_last_us : 0u;
        info->host_age_us = age > UINT32_MAX ? UINT32_MAX : (uint32_t)age;
    }
    return PCW_OK;
}

pcw_status_t pcw_app_get_cia402_info(const pcw_app_t *app, uint32_t drive, pcw_cia402_info_t *info)
{
    if (app == NULL || info == NULL) {
        return PCW_ERR_ARG;
    }
    if (!cia402_mode(app)) {
        return PCW_ERR_NOT_READY;
    }
    return pcw_cia402_get_info(&app->cia402, drive, info);
}

pcw_status_t pcw_app_get_counters(const pcw_app_t *app, pcw_app_counters_t *cnt)
{
    if (app == NULL || cnt == NULL) {
        return PCW_ERR_ARG;
    }
    *cnt = app->cnt;
    cnt->rx_overflows =
        (uint32_t)atomic_load_explicit(&app->rx_ring.overflows, memory_order_relaxed);
    cnt->tx_overflows = app->tx.dropped;
    cnt->torque_clamps = app->sm.torque_clamps;
    return PCW_OK;
}

pcw_status_t pcw_app_get_cfg(const pcw_app_t *app, pcw_app_cfg_t *cfg)
{
    if (app == NULL || cfg == NULL) {
        return PCW_ERR_ARG;
    }
    *cfg = app->sm.cfg;
    return PCW_OK;
}

pcw_status_t pcw_app_get_params(const pcw_app_t *app, pcw_params_t *params)
{
    if (app == NULL || params == NULL) {
        return PCW_ERR_ARG;
    }
    *params = app->sm.params;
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
