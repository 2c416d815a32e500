/*
 * pcw_sil.h - the firmware (application + control core) as an in-process shared library for
 * software-in-the-loop simulation: build/host/libpcw_sil.so.
 *
 * Flat, ctypes-friendly C API. Multi-instance: the caller allocates pcw_sil_sizeof() bytes
 * (16-byte aligned; ctypes.create_string_buffer and malloc are) per simulated controller and
 * passes that pointer to every call. No global state: instances are independent and may run in
 * different threads (one thread per instance at a time).
 *
 * Time: always lockstep. The control cycle runs on SimTick frames (ID 0x040 of protocol/pcw.dbc),
 * and the controller's clock advances by one control period per SimTick. Either send SimTick
 * frames yourself with pcw_sil_rx() (with a valid Counter and CRC) and call pcw_sil_step(), or
 * call pcw_sil_tick(), which sends the SimTick itself.
 *
 * One cycle, as a plant would run it:
 *     pcw_sil_rx(sil, 0x030 + i, drive_state_i, 8, ...) for the four drives
 *     pcw_sil_rx(sil, host frames ...)          heartbeat, commands, goals, parameter requests
 *     pcw_sil_tick(sil)                         one control cycle: DriveCmd12/34 + telemetry
 *     while (pcw_sil_tx_pop(sil, &id, data, &len) == 0) ...
 *
 * Return values: 0 (PCW_OK) or a pcw_status_t code from firmware/core/include/pcw/pcw_types.h
 * (1 ARG, 6 BUSY: RX ring full, 7 NOT_READY: TX queue empty / nothing to do).
 */
#ifndef PCW_SIL_H
#define PCW_SIL_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Layout version of pcw_sil_status_t (bumped when fields change). */
#define PCW_SIL_API_VERSION 2

/* Bytes to allocate per instance. */
size_t pcw_sil_sizeof(void);
int pcw_sil_api_version(void);
int pcw_sil_protocol_version(void);

/*
 * Initialise an instance in mem (size bytes). control_period_us / host_timeout_us: 0 selects
 * the firmware default (2000 us / 250 ms). Everything else starts at its default (core
 * parameters: Table I; change them through the parameter service or pcw_sil_param_set()).
 * The instance starts in BOOT and is IDLE after the first step or tick.
 */
int pcw_sil_init(void *mem, size_t size, uint32_t control_period_us, uint32_t host_timeout_us);

/* Queue one received frame (11-bit id, len 0..8). 6 (BUSY) when the RX ring is full. */
int pcw_sil_rx(void *mem, uint32_t id, const uint8_t *data, uint32_t len);
/* The same on CAN controller `bus` (0 the protocol bus, 1 the drive bus). */
int pcw_sil_rx_bus(void *mem, uint32_t bus, uint32_t id, const uint8_t *data, uint32_t len);

/* Select the drives before the first step: 0 the native protocol (default), 1 CiA 402 drives on
 * the drive bus (bus 1). 1 (ARG) after the first step or for an unknown value. */
int pcw_sil_set_drives(void *mem, uint32_t drives);

/* Process queued frames: up to one SimTick (and its control cycle) per call. now_us is ignored
 * (lockstep); it exists so the signature matches the firmware's step. */
int pcw_sil_step(void *mem, uint64_t now_us);

/* Send a SimTick (the SIL's own alive counter and CRC) and step until that control cycle has
 * run (frames queued before it are processed first). 0 when the cycle ran. */
int pcw_sil_tick(void *mem);

/* Take the next frame the controller sends. 7 (NOT_READY) when none is queued. data: 8 bytes. */
int pcw_sil_tx_pop(void *mem, uint32_t *id, uint8_t *data, uint32_t *len);
/* The same with the bus it goes out on. */
int pcw_sil_tx_pop_bus(void *mem, uint32_t *bus, uint32_t *id, uint8_t *data, uint32_t *len);

/* A CiA 402 drive as the controller's adapter sees it (all fields 4 bytes; pcw_cia402.h). */
typedef struct {
    uint32_t node;
    uint32_t phase;          /* pcw_cia402_phase_t: RESET, IDENTIFY, CONFIGURE, START, RUN, FAILED */
    uint32_t fail;           /* pcw_cia402_fail_t */
    uint32_t sdo_abort;      /* abort code of a refused configuration write */
    uint32_t nmt_state;      /* last heartbeat: 0 boot-up, 4 stopped, 5 operational, 127 pre-op */
    uint32_t hb_lost;
    uint32_t hb_losses;
    uint32_t state[2];       /* pcw_cia402_state_t of axis 1 (roll) and 2 (steer) */
    uint32_t statusword[2];
    uint32_t controlword[2];
    uint32_t emcy_active;
    uint32_t emcy_code;      /* last EMCY error code */
    uint32_t emcy_count;
    uint32_t status;         /* DriveStatus the state machine got */
} pcw_sil_drive_t;

/* 7 (NOT_READY) with the native drive protocol, 1 (ARG) for drive > 3. */
int pcw_sil_get_drive(const void *mem, uint32_t drive, pcw_sil_drive_t *out);

/* Read-only snapshot for tests and tools. All fields 4 bytes, in this order (ctypes mirror:
 * check pcw_sil_status_sizeof()). Enum values are those of protocol/pcw.dbc. */
typedef struct {
    uint32_t state;          /* CtrlStatus.State */
    uint32_t fault;          /* CtrlStatus.FaultCode */
    uint32_t goal_status;    /* CtrlStatus.GoalStatus */
    uint32_t planning;       /* 1 while the on-board planner works on a goal */
    uint32_t plan_outcome;   /* pcw_traj_outcome_t of the last plan */
    uint32_t plan_fail;      /* pcw_traj_fail_t: why the last candidate failed */
    uint32_t scheme;         /* 0 MTN, 1 MIFDC, 2 MIFDC_EQ28 */
    uint32_t compensation;
    uint32_t torque_limits;
    uint32_t limited;        /* bit j = joint j limited */
    uint32_t slip_mask;      /* bit i = wheel i slipping */
    uint32_t ticks;          /* control cycles run */
    uint32_t rx_rejects;     /* all rejected frames */
    uint32_t rejects[7];     /* by reason: CRC, COUNTER, LENGTH, UNKNOWN_ID, RANGE, NONFINITE,
                                NOT_ALLOWED */
    uint32_t counter_jumps;
    uint32_t rx_overflows;
    uint32_t tx_overflows;
    uint32_t torque_clamps;
    uint32_t host_age_us;    /* since the last valid heartbeat, 0xFFFFFFFF if none */
    uint32_t now_us_lo;      /* controller time (sim), low and high 32 bits */
    uint32_t now_us_hi;
    float move_progress;     /* 0..1 */
    float move_duration;     /* s */
    float delivered;         /* fraction of the wrench delivered */
    float pose[3];           /* odometry X, Y, theta (world) */
    float twist[3];          /* estimated base twist vx, vy, w */
    float ref_x[3];          /* reference pose of the last cycle (world) */
    float ref_xd[3];         /* reference velocity (world) */
    float ref_xdd[3];        /* reference acceleration (world) */
    float torque[8];         /* torques sent to the drives, qa order */
    /* API 2: the control core's output of the last cycle (pcw_ctrl_out_t), before the
     * application's actuator guard; zero when no valid step ran. */
    float alloc_gamma[8];    /* torques the allocation produced, qa order */
    float f_star[3];         /* requested wrench F*, base frame */
    float achieved[3];       /* J_I^T gamma, base frame */
    uint32_t alloc_flags;    /* PCW_CTRL_FLAG_* */
    uint32_t limit_reason;   /* 2 bits per joint j at bits 2j: 0 none, 1 actuator, 2 non-slip
                                (Eq. 12), 3 friction circle (pcw_dist.h) */
    uint32_t out_valid;      /* 1 when the fields above come from a valid step */
} pcw_sil_status_t;

size_t pcw_sil_status_sizeof(void);
int pcw_sil_get_status(const void *mem, pcw_sil_status_t *out);

/* Parameter service without CAN (same rules: SET only in IDLE, whole set validated).
 * Result codes are CtrlParamResponse.Result (0 OK, 1 BAD_INDEX, 2 BAD_VALUE, 3 REJECTED_STATE,
 * 4 INVALID_SET, 5 BAD_OP). Names: core names, then "app_*"; NULL past the end. */
uint32_t pcw_sil_param_count(void);
const char *pcw_sil_param_name(uint32_t index);
const char *pcw_sil_param_unit(uint32_t index);
int pcw_sil_param_get(const void *mem, uint32_t index, float *value);
int pcw_sil_param_set(void *mem, uint32_t index, float value);

#ifdef __cplusplus
}
#endif

#endif /* PCW_SIL_H */
