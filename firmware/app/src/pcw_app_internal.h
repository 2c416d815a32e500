/*
 * pcw_app_internal.h - the interfaces between the application's three layers. Not installed:
 * the public API is pcw_app.h.
 *
 *   pcw_app_rx.c     frame -> event, or a reject reason. Reads only its own reception state and
 *                    a const view; never touches the state machine, never sends.
 *   pcw_app_sm.c     applies events (or refuses them with a reason) and runs the control tick;
 *   pcw_app_param.c  the parameter service, part of the state machine.
 *   pcw_app_tx.c     packs frames from a const snapshot; never reads anything else.
 *   pcw_app.c        the glue: push, step (RX -> SM -> snapshot -> TX), pop, counters.
 */
#ifndef PCW_APP_INTERNAL_H
#define PCW_APP_INTERNAL_H

#include "pcw/pcw_app.h"

/* ------------------------------------------------------------------------- events ------- */

typedef enum {
    PCW_APP_EV_HEARTBEAT = 0,
    PCW_APP_EV_COMMAND,
    PCW_APP_EV_GOAL,
    PCW_APP_EV_PARAM,
    PCW_APP_EV_SIMTICK,
    PCW_APP_EV_DRIVE
} pcw_app_event_kind_t;

/* A checked frame, in physical units (single precision), ready for the state machine. */
typedef struct {
    pcw_app_event_kind_t kind;
    uint64_t t_us;     /* reception time (application clock) */
    bool jump;         /* accepted after a tolerated counter jump (frames were lost) */
    union {
        struct {
            uint8_t command; /* pcw_app_cmd_t */
            uint8_t scheme;
            bool compensation;
            bool torque_limits;
        } cmd;
        struct {
            pcw_vec3_t goal;
            float duration;
            uint8_t counter;
        } goal;
        struct {
            uint8_t op;
            uint8_t field;
            uint8_t index;
            float value;
        } param;
        struct {
            uint8_t drive; /* 0..3 */
            float phi;
            float roll_vel;
            float steer_vel;
            uint8_t status;
        } drive;
    } u;
} pcw_app_event_t;

/* ------------------------------------------------------------------------------ RX ------- */

/* What the RX gate may know of the rest: the configuration and the clock. */
typedef struct {
    uint64_t now_us;
    bool lockstep;
    uint32_t host_timeout_us;
    uint64_t drive_timeout_us;
    uint8_t counter_max_jump;
} pcw_app_rx_view_t;

void pcw_app_rx_init(pcw_app_rx_t *rx, uint8_t counter_max_jump);
/* PCW_APP_REJ_NONE and *ev filled when the frame passes the gate, else the reject reason. */
pcw_app_reject_t pcw_app_rx_frame(pcw_app_rx_t *rx, const pcw_app_rx_view_t *view,
                                  const pcw_app_rx_slot_t *slot, pcw_app_event_t *ev);

/* ----------------------------------------------------------------------- state machine --- */

void pcw_app_sm_init(pcw_app_sm_t *sm, const pcw_app_cfg_t *cfg, const pcw_params_t *params);
/* BOOT -> IDLE (or FAULT PARAMS_INVALID). */
void pcw_app_sm_boot(pcw_app_sm_t *sm);
/* Clears what the previous step asked TX to send. */
void pcw_app_sm_begin_step(pcw_app_sm_t *sm);
/* Applies one event at time now_us; PCW_APP_REJ_NONE, or the reason it was refused (nothing
 * changed then, except the answer a refused parameter request gets). */
pcw_app_reject_t pcw_app_sm_apply(pcw_app_sm_t *sm, const pcw_app_event_t *ev, uint64_t now_us);
/* One control cycle at time now_us. */
void pcw_app_sm_tick(pcw_app_sm_t *sm, uint64_t now_us);
/* Leave any driving state, zero the torques, ask for DriveCmd now. */
void pcw_app_sm_shutdown(pcw_app_sm_t *sm);
bool pcw_app_sm_host_fresh(const pcw_app_sm_t *sm, uint64_t now_us);

/* Application config and core parameters checked together (cross rules included). */
pcw_status_t pcw_app_validate_all(const pcw_app_cfg_t *cfg, const pcw_params_t *p,
                                  const char **reason);

/* pcw_app_param.c: one request; the answer goes into sm->param_out (or is counted unanswered). */
pcw_app_reject_t pcw_app_param_request(pcw_app_sm_t *sm, uint8_t op, uint8_t field,
                                       uint8_t index, float value);
pcw_app_param_result_t pcw_app_param_get_sm(const pcw_app_sm_t *sm, uint32_t index, float *value);
pcw_app_param_result_t pcw_app_param_set_sm(pcw_app_sm_t *sm, uint32_t index, float value);

/* --------------------------------------------------------------------------- snapshot ---- */

/* Everything TX packs, copied out of the state machine and the counters after the step. */
typedef struct {
    uint64_t now_us;
    bool tick;             /* a control cycle ran in this step: cyclic frames are due */
    bool drive_now;
    bool drive_cmds;       /* the native DriveCmd12/34 (not with CiA 402 drives) */
    pcw_app_state_t state;
    pcw_app_fault_t fault;
    pcw_ctrl_mode_t mode;
    pcw_app_goal_status_t goal_status;
    uint8_t goal_counter;
    float move_progress;   /* 0..1 */
    bool out_valid;
    uint8_t limited;
    uint8_t slip_mask;
    float slip[4];
    float delivered;
    bool scaled;
    pcw_vec3_t pose;
    pcw_vec3_t twist;
    float torque[8];
    uint32_t drive_missed[4];
    bool host_seen;
    uint64_t host_age_us;
    pcw_can_status_t bus;
    pcw_app_counters_t cnt;
    uint32_t control_period_us;
    bool lockstep;
    pcw_app_param_resp_t param_out[PCW_APP_PARAM_OUTBOX];
    uint8_t n_param_out;
} pcw_app_snapshot_t;

/* ------------------------------------------------------------------------------ TX ------- */

void pcw_app_tx_init(pcw_app_tx_t *tx);
/* Telemetry schedule from the first step on (staggered by one control period per message). */
void pcw_app_tx_start(pcw_app_tx_t *tx, uint64_t now_us, uint32_t period_us);
/* Queue what the snapshot asks for: DriveCmd12/34 (at a tick or drive_now), the parameter
 * answers, and the telemetry that is due at a tick. */
void pcw_app_tx_emit(pcw_app_tx_t *tx, const pcw_app_snapshot_t *snap, pcw_app_tx_queue_t *q);

/* Single-precision scaling of a physical value to a raw signal, clamped to [lo, hi]; NaN -> 0. */
int32_t pcw_app_to_raw(float value, float scale, int32_t lo, int32_t hi);

#endif /* PCW_APP_INTERNAL_H */
