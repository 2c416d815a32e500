/*
 * pcw_app.h - the controller board's CAN application: a pure CAN node.
 *
 * No I/O, no clock, no heap, no globals: every byte of state is in the caller-owned pcw_app_t and
 * time is passed in. Data flows one way through three layers (firmware/app/README.md):
 *
 *     frame --RX gate (pcw_app_rx.c)--> event --state machine (pcw_app_sm.c)--> snapshot
 *           --TX (pcw_app_tx.c)--> frames
 *
 * The RX gate only decodes and checks (it never changes the state machine or sends); the state
 * machine applies events and the control tick; TX packs frames from a const snapshot and never
 * reads anything else. A port drives it through the one port runner (firmware/port/pcw_runner.h):
 *
 *     pcw_app_init(&app, &cfg);
 *     rx path (ISR-safe):  pcw_app_rx_push(&app, &frame, now_us);
 *     main loop:           pcw_runner_cycle(&runner, port, &app);
 *
 * The state machine, fault codes, reject reasons, timing and the parameter service are documented
 * in firmware/app/README.md; protocol/pcw.dbc defines every frame, and every wire number used
 * here comes from it (build/gen/pcw_can.h from cantools, build/gen/pcw_wire.h from
 * protocol/gen_wire.py). The numeric values of the state, fault, goal-status, command and
 * parameter enums are the DBC's value tables (the cantools _CHOICE macros).
 */
#ifndef PCW_APP_H
#define PCW_APP_H

#include <stdbool.h>
#include <stdint.h>

#include "pcw/pcw_app_queue.h"
#include "pcw/pcw_can_types.h"
#include "pcw/pcw_cia402.h"
#include "pcw/pcw_ctrl.h"
#include "pcw/pcw_params.h"
#include "pcw/pcw_traj.h"
#include "pcw/pcw_types.h"
#include "pcw_can.h"
#include "pcw_e2e.h"
#include "pcw_wire.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PCW_APP_FW_MAJOR 0u
#define PCW_APP_FW_MINOR 2u
#define PCW_APP_FW_PATCH 0u

/* Frames taken from the RX ring per pcw_app_step() call (bounded work). */
#ifndef PCW_CFG_APP_RX_BUDGET
#define PCW_CFG_APP_RX_BUDGET PCW_CFG_APP_RX_RING_LEN
#endif

/* TX slots kept free for the two DriveCmd frames: telemetry never starves the drives. */
#define PCW_APP_TX_RESERVE 2u

/* Parameter responses one step can produce (more requests in one step are counted unanswered). */
#define PCW_APP_PARAM_OUTBOX 4u

/* CtrlStatus.State */
typedef enum {
    PCW_APP_STATE_BOOT = PCW_CAN_CTRL_STATUS_STATE_BOOT_CHOICE,
    PCW_APP_STATE_IDLE = PCW_CAN_CTRL_STATUS_STATE_IDLE_CHOICE,
    PCW_APP_STATE_ENABLED = PCW_CAN_CTRL_STATUS_STATE_ENABLED_CHOICE,
    PCW_APP_STATE_MOVING = PCW_CAN_CTRL_STATUS_STATE_MOVING_CHOICE,
    PCW_APP_STATE_STOPPING = PCW_CAN_CTRL_STATUS_STATE_STOPPING_CHOICE,
    PCW_APP_STATE_FAULT = PCW_CAN_CTRL_STATUS_STATE_FAULT_CHOICE,
    PCW_APP_STATE_ESTOP = PCW_CAN_CTRL_STATUS_STATE_ESTOP_CHOICE
} pcw_app_state_t;

/* CtrlStatus.FaultCode (one table: firmware/app/README.md) */
typedef enum {
    PCW_APP_FAULT_NONE = PCW_CAN_CTRL_STATUS_FAULT_CODE_NONE_CHOICE,
    PCW_APP_FAULT_HOST_TIMEOUT = PCW_CAN_CTRL_STATUS_FAULT_CODE_HOST_TIMEOUT_CHOICE,
    PCW_APP_FAULT_DRIVE_TIMEOUT = PCW_CAN_CTRL_STATUS_FAULT_CODE_DRIVE_TIMEOUT_CHOICE,
    PCW_APP_FAULT_DRIVE_FAULT = PCW_CAN_CTRL_STATUS_FAULT_CODE_DRIVE_FAULT_CHOICE,
    PCW_APP_FAULT_DRIVE_DISABLED = PCW_CAN_CTRL_STATUS_FAULT_CODE_DRIVE_DISABLED_CHOICE,
    PCW_APP_FAULT_ESTOP = PCW_CAN_CTRL_STATUS_FAULT_CODE_ESTOP_CHOICE,
    PCW_APP_FAULT_NUMERIC = PCW_CAN_CTRL_STATUS_FAULT_CODE_NUMERIC_CHOICE,
    PCW_APP_FAULT_TRACKING = PCW_CAN_CTRL_STATUS_FAULT_CODE_TRACKING_CHOICE,
    PCW_APP_FAULT_OVERRUN = PCW_CAN_CTRL_STATUS_FAULT_CODE_OVERRUN_CHOICE,
    PCW_APP_FAULT_BUS_OFF = PCW_CAN_CTRL_STATUS_FAULT_CODE_BUS_OFF_CHOICE,
    PCW_APP_FAULT_PARAMS_INVALID = PCW_CAN_CTRL_STATUS_FAULT_CODE_PARAMS_INVALID_CHOICE,
    PCW_APP_FAULT_INTERNAL = PCW_CAN_CTRL_STATUS_FAULT_CODE_INTERNAL_CHOICE
} pcw_app_fault_t;

/* Why a received frame was rejected. The CtrlDiag pages carry NONFINITE inside RejOutOfRange. */
typedef enum {
    PCW_APP_REJ_BAD_CRC = 0,
    PCW_APP_REJ_BAD_COUNTER = 1, /* repeated (stale/duplicated), wrong sequence, resync */
    PCW_APP_REJ_BAD_LENGTH = 2,
    PCW_APP_REJ_UNKNOWN_ID = 3,  /* also extended, remote and error frames */
    PCW_APP_REJ_OUT_OF_RANGE = 4,
    PCW_APP_REJ_NONFINITE = 5,
    PCW_APP_REJ_NOT_ALLOWED = 6, /* valid frame, but not allowed in the current state/mode */
    PCW_APP_REJ_COUNT = 7,
    PCW_APP_REJ_NONE = PCW_APP_REJ_COUNT /* not a reason: the frame was accepted */
} pcw_app_reject_t;

/* CtrlStatus.GoalStatus */
typedef enum {
    PCW_APP_GOAL_NONE = PCW_CAN_CTRL_STATUS_GOAL_STATUS_NONE_CHOICE,
    PCW_APP_GOAL_ACCEPTED = PCW_CAN_CTRL_STATUS_GOAL_STATUS_ACCEPTED_CHOICE,
    PCW_APP_GOAL_STRETCHED = PCW_CAN_CTRL_STATUS_GOAL_STATUS_STRETCHED_CHOICE,
    PCW_APP_GOAL_DONE = PCW_CAN_CTRL_STATUS_GOAL_STATUS_DONE_CHOICE,
    PCW_APP_GOAL_REJECTED_UNSAFE = PCW_CAN_CTRL_STATUS_GOAL_STATUS_REJECTED_UNSAFE_CHOICE,
    PCW_APP_GOAL_REJECTED_STATE = PCW_CAN_CTRL_STATUS_GOAL_STATUS_REJECTED_STATE_CHOICE,
    PCW_APP_GOAL_ABORTED = PCW_CAN_CTRL_STATUS_GOAL_STATUS_ABORTED_CHOICE
} pcw_app_goal_status_t;

/* HostCommand.Command */
typedef enum {
    PCW_APP_CMD_NOP = PCW_CAN_HOST_COMMAND_COMMAND_NOP_CHOICE,
    PCW_APP_CMD_ENABLE = PCW_CAN_HOST_COMMAND_COMMAND_ENABLE_CHOICE,
    PCW_APP_CMD_DISABLE = PCW_CAN_HOST_COMMAND_COMMAND_DISABLE_CHOICE,
    PCW_APP_CMD_ESTOP = PCW_CAN_HOST_COMMAND_COMMAND_ESTOP_CHOICE,
    PCW_APP_CMD_CLEAR_FAULT = PCW_CAN_HOST_COMMAND_COMMAND_CLEAR_FAULT_CHOICE,
    PCW_APP_CMD_RESET_POSE = PCW_CAN_HOST_COMMAND_COMMAND_RESET_POSE_CHOICE
} pcw_app_cmd_t;

/* HostParamRequest.Op, .Field and CtrlParamResponse.Result */
typedef enum {
    PCW_APP_PARAM_OP_GET = PCW_CAN_HOST_PARAM_REQUEST_OP_GET_CHOICE,
    PCW_APP_PARAM_OP_SET = PCW_CAN_HOST_PARAM_REQUEST_OP_SET_CHOICE,
    PCW_APP_PARAM_OP_DESCRIBE = PCW_CAN_HOST_PARAM_REQUEST_OP_DESCRIBE_CHOICE,
    PCW_APP_PARAM_OP_COUNT = PCW_CAN_HOST_PARAM_REQUEST_OP_COUNT_CHOICE
} pcw_app_param_op_t;

typedef enum {
    PCW_APP_PARAM_FIELD_VALUE = PCW_CAN_HOST_PARAM_REQUEST_FIELD_VALUE_CHOICE,
    PCW_APP_PARAM_FIELD_MIN = PCW_CAN_HOST_PARAM_REQUEST_FIELD_MIN_CHOICE,
    PCW_APP_PARAM_FIELD_MAX = PCW_CAN_HOST_PARAM_REQUEST_FIELD_MAX_CHOICE,
    PCW_APP_PARAM_FIELD_DEFAULT = PCW_CAN_HOST_PARAM_REQUEST_FIELD_DEFAULT_CHOICE
} pcw_app_param_field_t;

typedef enum {
    PCW_APP_PARAM_OK = PCW_CAN_CTRL_PARAM_RESPONSE_RESULT_OK_CHOICE,
    PCW_APP_PARAM_BAD_INDEX = PCW_CAN_CTRL_PARAM_RESPONSE_RESULT_BAD_INDEX_CHOICE,
    /* non-finite, outside the descriptor range, not integral */
    PCW_APP_PARAM_BAD_VALUE = PCW_CAN_CTRL_PARAM_RESPONSE_RESULT_BAD_VALUE_CHOICE,
    /* SET outside IDLE */
    PCW_APP_PARAM_REJECTED_STATE = PCW_CAN_CTRL_PARAM_RESPONSE_RESULT_REJECTED_STATE_CHOICE,
    /* the value is fine alone, the whole set is not */
    PCW_APP_PARAM_INVALID_SET = PCW_CAN_CTRL_PARAM_RESPONSE_RESULT_INVALID_SET_CHOICE,
    PCW_APP_PARAM_BAD_OP = PCW_CAN_CTRL_PARAM_RESPONSE_RESULT_BAD_OP_CHOICE,
    PCW_APP_PARAM_BUSY = PCW_CAN_CTRL_PARAM_RESPONSE_RESULT_BUSY_CHOICE
} pcw_app_param_result_t;

/* Which drives the application talks to (fixed at init). */
typedef enum {
    PCW_APP_DRIVES_NATIVE = 0, /* pcw's DriveCmd12/34 and Drive1..4State on the protocol bus */
    PCW_APP_DRIVES_CIA402 = 1  /* CiA 402 drives on the drive bus (pcw_cia402.h) */
} pcw_app_drives_t;

/*
 * The application's own configuration. The fields marked (param) are also in the parameter
 * service, after the core's parameters (see README.md); lockstep is fixed at init.
 */
typedef struct {
    uint32_t control_period_us;    /* (param) control cycle, 500..50000 us, default 2000 */
    uint32_t host_timeout_us;      /* (param) host watchdog, default 250 ms (5 heartbeats) */
    uint32_t drive_timeout_cycles; /* (param) cycles without a drive state before FAULT, 3 */
    uint32_t counter_max_jump;     /* (param) largest tolerated E2E counter delta, 1..15, 3 */
    float stop_decel;              /* (param) controlled stop: deceleration, m/s^2, 1.0 */
    float stop_alpha;              /* (param) controlled stop: angular deceleration, rad/s^2, 2 */
    uint32_t stop_settle_us;       /* (param) hold after the stop ramp before zero torque, 200 ms */
    float track_err_max;           /* (param) position error that faults (TRACKING), m, 0.3 */
    bool goal_stretch;             /* (param) unsafe requested duration: 1 stretch, 0 reject */
    bool lockstep;                 /* ticks come from SimTick frames, not from now_us */
    pcw_app_drives_t drives;       /* native protocol (default) or CiA 402 on the drive bus */
} pcw_app_cfg_t;

/* What the application knows about one drive. */
typedef struct {
    float phi;        /* steering angle, rad */
    float roll_vel;   /* rad/s */
    float steer_vel;  /* rad/s */
    uint8_t status;   /* DriveStatus value table */
    bool seen;        /* at least one valid state since init */
    bool fresh;       /* a valid state arrived since the last control tick */
    uint32_t age;     /* control ticks since the last valid state */
    uint32_t missed;  /* ticks that passed without a state (wrapping) */
} pcw_app_drive_t;

/* Controlled stop: the reference decelerates linearly from (p0, v0) to rest in duration T. */
typedef struct {
    pcw_vec3_t p0;
    pcw_vec3_t v0;
    float duration; /* s */
    float t;        /* time since the stop began, s */
    bool to_fault;  /* end in FAULT (fault below) rather than IDLE */
    pcw_app_fault_t fault;
} pcw_app_stop_t;

/* Telemetry messages with a cycle time, in the order of pcw_app_tlm_t. */
typedef enum {
    PCW_APP_TLM_STATUS = 0,
    PCW_APP_TLM_POSE,
    PCW_APP_TLM_TWIST,
    PCW_APP_TLM_TORQUE12,
    PCW_APP_TLM_TORQUE34,
    PCW_APP_TLM_SLIP,
    PCW_APP_TLM_DIAG,
    PCW_APP_TLM_INFO,
    PCW_APP_TLM_COUNT
} pcw_app_tlm_t;

/* Streams the application sends, each with its own E2E counter. */
typedef enum {
    PCW_APP_TXS_DRIVE12 = 0,
    PCW_APP_TXS_DRIVE34,
    PCW_APP_TXS_PARAM,
    PCW_APP_TXS_TLM0 /* + pcw_app_tlm_t */
} pcw_app_tx_stream_t;
#define PCW_APP_TX_STREAMS (PCW_APP_TXS_TLM0 + PCW_APP_TLM_COUNT)

/* Received streams, each with its own E2E receiver. */
typedef enum {
    PCW_APP_RXS_COMMAND = 0,
    PCW_APP_RXS_HEARTBEAT,
    PCW_APP_RXS_GOAL,
    PCW_APP_RXS_PARAM,
    PCW_APP_RXS_SIMTICK,
    PCW_APP_RXS_DRIVE1, /* .. DRIVE4 */
    PCW_APP_RX_STREAMS = PCW_APP_RXS_DRIVE1 + 4
} pcw_app_rx_stream_t;

/* Counters for diagnostics and tests (read with pcw_app_get_counters). All wrap modulo 2^32. */
typedef struct {
    uint32_t rejects[PCW_APP_REJ_COUNT];
    uint32_t rx_rejects;     /* sum over reasons (CtrlStatus.RxRejects is its low byte) */
    uint32_t rx_accepted;
    uint32_t counter_jumps;  /* frames accepted after a tolerated counter jump */
    uint32_t rx_overflows;   /* frames dropped because the RX ring was full */
    uint32_t tx_overflows;   /* frames dropped because the TX queue was full */
    uint32_t ticks;          /* control ticks run */
    uint32_t cycle_overruns; /* ticks skipped (late by a period) or steps longer than a period */
    uint32_t cycle_time_last_us;
    uint32_t cycle_time_max_us;
    uint32_t torque_clamps;  /* joint torques clamped to the actuator limit before sending */
} pcw_app_counters_t;

/* ---- the three layers' state (treat as opaque; firmware/app/src/pcw_app_internal.h) ---- */

/* RX gate: per-stream reception state only (it knows nothing of the state machine). */
typedef struct {
    pcw_e2e_rx_t e2e[PCW_APP_RX_STREAMS];
    uint64_t last_us[PCW_APP_RX_STREAMS]; /* last frame of each stream that moved its counter */
    bool seen[PCW_APP_RX_STREAMS];
    uint8_t max_jump;                     /* the counter_max_jump the receivers are set up with */
} pcw_app_rx_t;

/* One parameter-service answer, queued by the state machine for TX. */
typedef struct {
    uint8_t op;
    uint8_t field;
    uint8_t index;
    uint8_t result;
    float value;
} pcw_app_param_resp_t;

/* State machine, control and parameter service. */
typedef struct {
    pcw_app_cfg_t cfg;
    pcw_params_t params;
    pcw_app_state_t state;
    pcw_app_fault_t fault;

    /* inputs, as the applied events left them */
    bool host_seen;
    uint64_t host_last_us; /* last valid HostHeartbeat */
    pcw_app_drive_t drive[4];
    float rho[4];          /* roll angles integrated from RollVel (the core needs only phi) */
    pcw_can_status_t bus;

    /* control */
    pcw_ctrl_state_t ctrl;
    pcw_ctrl_mode_t mode;
    pcw_ctrl_out_t out;
    bool out_valid;      /* out holds the last successful step */
    pcw_ctrl_ref_t ref;
    pcw_vec3_t hold;     /* reference pose while ENABLED */
    float torque[8];     /* torques for the drives, qa order */

    /* moves */
    pcw_traj_planner_t planner;
    bool planning;
    pcw_traj_t traj;
    float traj_t;
    pcw_traj_outcome_t plan_outcome;
    pcw_traj_fail_t plan_fail;
    pcw_app_goal_status_t goal_status;
    uint8_t goal_counter;  /* the goal GoalStatus refers to */
    uint8_t move_counter;  /* the goal being planned or run */
    pcw_app_stop_t stop;

    uint32_t torque_clamps;
    uint32_t param_unanswered; /* requests whose answer did not fit the outbox */

    /* what this step asks TX to send besides the cyclic frames (cleared by each step) */
    pcw_app_param_resp_t param_out[PCW_APP_PARAM_OUTBOX];
    uint8_t n_param_out;
    bool drive_now;        /* DriveCmd12/34 now, not only at the next tick (ESTOP, DISABLE) */
    bool period_changed;   /* the control period was set through the parameter service */
} pcw_app_sm_t;

/* TX: E2E senders and the telemetry schedule. */
typedef struct {
    pcw_e2e_tx_t e2e[PCW_APP_TX_STREAMS];
    uint64_t tlm_due_us[PCW_APP_TLM_COUNT];
    uint8_t diag_page;
    uint32_t dropped; /* frames not queued (TX queue full) */
} pcw_app_tx_t;

/* All state of the application. Treat as opaque; read it through the accessors below. */
typedef struct {
    bool initialised;
    bool booted;
    uint64_t now_us;       /* application time: last step's now_us, or SimTick time */
    uint64_t next_tick_us; /* free-running mode: when the next tick is due */

    pcw_app_rx_ring_t rx_ring;
    pcw_app_tx_queue_t tx_queue;

    pcw_app_rx_t rx;
    pcw_app_sm_t sm;
    pcw_app_tx_t tx;

    pcw_app_counters_t cnt; /* the glue's counters (rejects, accepted, timing) */

    pcw_cia402_t cia402;    /* the drive bus, with cfg.drives = PCW_APP_DRIVES_CIA402 */
} pcw_app_t;

/* What one pcw_app_step() did, for the port runner (no need to diff counters). */
typedef struct {
    bool tick_ran;         /* a control cycle ran in this step */
    uint32_t period_us;    /* the control period now in force */
    uint64_t next_tick_us; /* free-running: when the next control cycle is due (0 in lockstep) */
    uint32_t rx_pending;   /* frames left in the RX ring (lockstep: after a SimTick) */
} pcw_app_step_result_t;

/* Read-only snapshot of the state for tools and tests. */
typedef struct {
    pcw_app_state_t state;
    pcw_app_fault_t fault;
    pcw_app_goal_status_t goal_status;
    uint8_t goal_counter;
    pcw_traj_outcome_t plan_outcome;
    pcw_traj_fail_t plan_fail;
    bool planning;
    float move_progress;     /* 0..1 of the running/last move */
    float move_duration;     /* T of the running/last move, s */
    pcw_ctrl_mode_t mode;
    pcw_ctrl_ref_t ref;      /* reference of the last tick */
    pcw_vec3_t pose;         /* odometry pose */
    pcw_vec3_t twist;        /* estimated base twist */
    float torque[8];         /* last torques queued to the drives */
    uint8_t limited;
    uint8_t slip_mask;
    float delivered;
    uint64_t now_us;
    uint32_t host_age_us;    /* since the last valid heartbeat (UINT32_MAX if none) */
} pcw_app_info_t;

/* Defaults (the values in the comments of pcw_app_cfg_t; lockstep off). */
void pcw_app_cfg_default(pcw_app_cfg_t *cfg);

/* Whole-config check; *reason (if not NULL) names the failing rule. PCW_ERR_INVALID_PARAMS. */
pcw_status_t pcw_app_cfg_validate(const pcw_app_cfg_t *cfg, const char **reason);

/* Resets everything: core parameters to their defaults, state BOOT. The first pcw_app_step()
 * moves to IDLE. PCW_ERR_ARG for NULL, PCW_ERR_INVALID_PARAMS for an invalid cfg. */
pcw_status_t pcw_app_init(pcw_app_t *app, const pcw_app_cfg_t *cfg);

/* Same, with a given core parameter set (validated as a whole). */
pcw_status_t pcw_app_init_with_params(pcw_app_t *app, const pcw_app_cfg_t *cfg,
                                      const pcw_params_t *params);

/* Enqueue one received frame (safe from one interrupt/reader context concurrently with step).
 * PCW_ERR_BUSY when the ring is full (counted), PCW_ERR_ARG for NULL. Validation happens in
 * pcw_app_step(). */
pcw_status_t pcw_app_rx_push(pcw_app_t *app, const pcw_can_frame_t *frame, uint64_t now_us);

/* Frames waiting in the RX ring. */
uint32_t pcw_app_rx_pending(const pcw_app_t *app);

/* Drain up to PCW_CFG_APP_RX_BUDGET frames through the RX gate into the state machine, run the
 * control tick when due (free-running: when now_us reaches the next tick; lockstep: on a SimTick,
 * at most one per call, the remaining frames stay queued), then let TX queue the drive commands,
 * the answers and the telemetry that is due. now_us must not go backwards (a smaller value is
 * treated as the previous one). *result (may be NULL) says whether a tick ran. */
pcw_status_t pcw_app_step(pcw_app_t *app, uint64_t now_us, pcw_app_step_result_t *result);

/* Take the next frame to send. PCW_ERR_NOT_READY when the queue is empty. */
pcw_status_t pcw_app_tx_pop(pcw_app_t *app, pcw_can_frame_t *frame);

/* The port's view of CAN controller `bus` (0: the protocol bus; reported in CtrlDiag; bus-off
 * while driving faults). PCW_ERR_ARG for NULL or a bus the application does not have. */
pcw_status_t pcw_app_set_bus_status(pcw_app_t *app, uint8_t bus, const pcw_can_status_t *status);

/* The CiA 402 adapter's view of drive i (0..3): boot phase, NMT and CiA 402 states, EMCY.
 * PCW_ERR_NOT_READY when the application runs the native drive protocol. */
pcw_status_t pcw_app_get_cia402_info(const pcw_app_t *app, uint32_t drive, pcw_cia402_info_t *info);

/* The port's measurement of one step's execution time (CtrlDiag timing page). */
pcw_status_t pcw_app_report_cycle_time(pcw_app_t *app, uint32_t cycle_us);

/* Shut down: leave any driving state for IDLE (FAULT and ESTOP stay), abort moves, zero the
 * torques and queue zero-torque DriveCmd12/34 at once (PCW_ERR_BUSY if the TX queue had no room:
 * pop and send what is queued, then call again). For a port's exit path (SIGINT/SIGTERM) and
 * the board's brown-out handler. */
pcw_status_t pcw_app_shutdown(pcw_app_t *app);

/* Accessors (read-only). */
pcw_status_t pcw_app_get_info(const pcw_app_t *app, pcw_app_info_t *info);
pcw_status_t pcw_app_get_counters(const pcw_app_t *app, pcw_app_counters_t *cnt);
pcw_status_t pcw_app_get_cfg(const pcw_app_t *app, pcw_app_cfg_t *cfg);
pcw_status_t pcw_app_get_params(const pcw_app_t *app, pcw_params_t *params);

/* Parameter service, also usable without CAN (pcw_app_param_* follow the CAN semantics). */
uint32_t pcw_app_param_count(void);
pcw_app_param_result_t pcw_app_param_get(const pcw_app_t *app, uint32_t index, float *value);
pcw_app_param_result_t pcw_app_param_describe(uint32_t index, pcw_app_param_field_t field,
                                              float *value);
/* Name and unit of an index (NULL if out of range): core names, then "app_*". */
const char *pcw_app_param_name(uint32_t index);
const char *pcw_app_param_unit(uint32_t index);
/* SET: only in IDLE; one value into a copy of the whole set, validated, committed if valid. */
pcw_app_param_result_t pcw_app_param_set(pcw_app_t *app, uint32_t index, float value);

/* Constant names for logs: "IDLE", "HOST_TIMEOUT", "BAD_CRC", ... ("?" if unknown). */
const char *pcw_app_state_str(pcw_app_state_t state);
const char *pcw_app_fault_str(pcw_app_fault_t fault);
const char *pcw_app_reject_str(pcw_app_reject_t reason);

#ifdef __cplusplus
}
#endif

#endif /* PCW_APP_H */
