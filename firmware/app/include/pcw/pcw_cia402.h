/*
 * pcw_cia402.h - the CiA 402 drive adapter: four dual-axis CANopen servo drives on the drive bus.
 *
 * Pure, like the rest of firmware/app: no I/O, no clock, all state in the caller's pcw_cia402_t,
 * and one way (firmware/app/README.md, "CiA 402 drives"):
 *
 *     drive-bus frame --pcw_cia402_rx_frame (rx.c)--> event
 *                     --pcw_cia402_apply (sm.c)--> adapter state (+ a drive state for the app)
 *     control tick    --pcw_cia402_tick (sm.c)--> boot, supervision, controlwords, what to send
 *     const state     --pcw_cia402_tx_emit (tx.c)--> NMT, SDO, RPDO, SYNC, heartbeat frames
 *
 * The drive side of the application (pcw_app.c) calls these in its step when the configuration
 * selects PCW_APP_DRIVES_CIA402; the state machine sees the drives exactly as with the native
 * protocol (a DriveStatus, steer angle and rates per caster), so its torque limits, watchdogs and
 * safe-state rules apply unchanged.
 *
 * Every number of the bus layout (node IDs, COB-IDs, PDO byte offsets, scales, timeouts, the SDO
 * boot writes of the DCF) comes from build/gen/pcw_cia402_cfg.h, generated from
 * protocol/canopen/drives.toml and pcw_drive.eds by protocol/canopen/gen_dcf.py.
 */
#ifndef PCW_CIA402_H
#define PCW_CIA402_H

#include <stdbool.h>
#include <stdint.h>

#include "pcw/pcw_app_queue.h"
#include "pcw/pcw_can_types.h"
#include "pcw/pcw_status.h"
#include "pcw_cia402_cfg.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PCW_CIA402_AXES 2u /* axis 0 = roll (objects 0x6000..), axis 1 = steer (+0x800) */

_Static_assert(PCW_CIA402_DRIVES == 4u, "one dual-axis drive per caster");

/* CiA 402 drive states, decoded from the statusword (0x6041). */
typedef enum {
    PCW_CIA402_NOT_READY_TO_SWITCH_ON = 0,
    PCW_CIA402_SWITCH_ON_DISABLED,
    PCW_CIA402_READY_TO_SWITCH_ON,
    PCW_CIA402_SWITCHED_ON,
    PCW_CIA402_OPERATION_ENABLED,
    PCW_CIA402_QUICK_STOP_ACTIVE,
    PCW_CIA402_FAULT_REACTION_ACTIVE,
    PCW_CIA402_FAULT,
    PCW_CIA402_UNKNOWN
} pcw_cia402_state_t;

/* Controlword (0x6040) commands, CiA 402 (bits 0..3 and 7). */
#define PCW_CIA402_CW_DISABLE_VOLTAGE 0x0000u
#define PCW_CIA402_CW_QUICK_STOP 0x0002u
#define PCW_CIA402_CW_SHUTDOWN 0x0006u
#define PCW_CIA402_CW_SWITCH_ON 0x0007u /* also "disable operation" from OPERATION ENABLED */
#define PCW_CIA402_CW_ENABLE_OPERATION 0x000Fu
#define PCW_CIA402_CW_FAULT_RESET 0x0080u /* acts on the rising edge of bit 7 */

/* NMT commands (CiA 301) and heartbeat states. */
#define PCW_CIA402_NMT_START 0x01u
#define PCW_CIA402_NMT_RESET_COMM 0x82u
#define PCW_CIA402_HB_BOOTUP 0x00u
#define PCW_CIA402_HB_STOPPED 0x04u
#define PCW_CIA402_HB_OPERATIONAL 0x05u
#define PCW_CIA402_HB_PRE_OPERATIONAL 0x7Fu

/* Where a drive is in the controller's boot sequence (CiA 302-style "boot slave"). */
typedef enum {
    PCW_CIA402_PHASE_RESET = 0, /* NMT reset communication sent, waiting for its boot-up */
    PCW_CIA402_PHASE_IDENTIFY,  /* SDO upload of 0x1000 (device type: CiA 402) */
    PCW_CIA402_PHASE_CONFIGURE, /* SDO downloads of the DCF's values, one at a time */
    PCW_CIA402_PHASE_START,     /* NMT start sent, waiting for an OPERATIONAL heartbeat */
    PCW_CIA402_PHASE_RUN,       /* process data: RPDO + SYNC every control period */
    PCW_CIA402_PHASE_FAILED     /* configuration failed (fail, sdo_abort say why) */
} pcw_cia402_phase_t;

typedef enum {
    PCW_CIA402_FAIL_NONE = 0,
    PCW_CIA402_FAIL_NO_BOOTUP,   /* no boot-up within PCW_CIA402_BOOT_TIMEOUT_US (retried) */
    PCW_CIA402_FAIL_DEVICE_TYPE, /* 0x1000 is not a CiA 402 device */
    PCW_CIA402_FAIL_SDO_ABORT,   /* the drive aborted a configuration write (sdo_abort) */
    PCW_CIA402_FAIL_SDO_TIMEOUT, /* no SDO answer after the retries */
    PCW_CIA402_FAIL_NOT_OPERATIONAL /* no OPERATIONAL heartbeat after NMT start (retried) */
} pcw_cia402_fail_t;

/* What the application wants of every axis (from its state, each tick). */
typedef enum {
    PCW_CIA402_DEMAND_READY = 0, /* SWITCHED ON: power stage off, ready (IDLE, BOOT) */
    PCW_CIA402_DEMAND_ENABLED,   /* OPERATION ENABLED, torque applied (ENABLED, MOVING, STOPPING) */
    PCW_CIA402_DEMAND_STOP       /* quick stop, then SWITCH ON DISABLED; faults kept (FAULT, ESTOP) */
} pcw_cia402_demand_t;

typedef struct {
    uint16_t statusword;
    uint16_t controlword; /* what the next RPDO carries */
    pcw_cia402_state_t state;
} pcw_cia402_axis_t;

/* One SDO request in flight (copied out of the boot table so TX packs it without the table). */
typedef struct {
    uint16_t index;
    uint8_t sub;
    uint8_t size;  /* 0: upload, 1..4: expedited download */
    uint32_t value;
} pcw_cia402_sdo_req_t;

typedef struct {
    uint8_t node;
    pcw_cia402_phase_t phase;
    pcw_cia402_fail_t fail;
    uint32_t sdo_abort;     /* abort code of the failed transfer (PCW_CIA402_FAIL_SDO_ABORT) */
    uint64_t phase_us;      /* when the phase began (timeouts) */
    /* SDO client: step 0 identifies, step k writes boot entry k - 1 */
    uint8_t sdo_step;
    bool sdo_busy;
    uint8_t sdo_tries;
    uint64_t sdo_sent_us;
    pcw_cia402_sdo_req_t sdo_req;
    uint32_t device_type;
    /* NMT and heartbeat consumer */
    uint8_t nmt_state;
    bool hb_seen;
    bool hb_lost;
    uint64_t hb_last_us;
    uint32_t hb_losses;
    /* EMCY consumer */
    bool emcy_active;       /* an error code other than 0x0000 was the last EMCY */
    uint16_t emcy_code;     /* last EMCY error code (kept after the reset for diagnostics) */
    uint8_t emcy_register;
    uint32_t emcy_count;
    /* process data */
    pcw_cia402_axis_t axis[PCW_CIA402_AXES];
    int32_t steer_position; /* increments */
    int32_t steer_velocity; /* increments/s */
    int32_t roll_velocity;  /* increments/s */
    bool got_tpdo1;         /* since the last SYNC */
    bool got_tpdo2;
    bool enabling;          /* demand ENABLED, not yet OPERATION ENABLED on both axes */
    uint64_t enabling_since_us;
    uint8_t status;         /* the DriveStatus the application gets */
    uint32_t tpdos;
    bool period_pending;    /* 0x1006 to be written again: the control period changed */
    uint32_t sdo_runtime_failures; /* run-time SDO writes that were aborted or timed out */
} pcw_cia402_drive_t;

/* What this step asks TX to send (cleared by pcw_cia402_begin_step). */
typedef struct {
    uint8_t nmt[PCW_CIA402_DRIVES]; /* NMT command to send to that node, 0 = none */
    bool sdo[PCW_CIA402_DRIVES];    /* drive[i].sdo_req */
    bool process;                   /* RPDOs of the running drives, then SYNC */
    bool heartbeat;                 /* the controller's producer heartbeat */
} pcw_cia402_outbox_t;

typedef struct {
    uint32_t period_us;        /* SYNC period = the application's control period (0x1006) */
    bool started;
    pcw_cia402_demand_t demand;
    pcw_cia402_demand_t prev_demand;
    uint64_t hb_due_us;
    pcw_cia402_drive_t drive[PCW_CIA402_DRIVES];
    float torque[8];           /* joint torques of the next RPDO, qa order, N·m */
    pcw_cia402_outbox_t out;
    pcw_can_status_t bus;      /* the drive bus controller (port) */
    uint32_t rx_frames;
    uint32_t rx_ignored;       /* frames of other nodes or services (a CANopen bus carries them) */
    uint32_t rx_bad;           /* frames of our nodes with a wrong length, or unexpected */
} pcw_cia402_t;

/* A received drive-bus frame, decoded (pcw_cia402_rx.c). */
typedef enum {
    PCW_CIA402_EV_HEARTBEAT = 0,
    PCW_CIA402_EV_EMCY,
    PCW_CIA402_EV_SDO,
    PCW_CIA402_EV_TPDO1,
    PCW_CIA402_EV_TPDO2
} pcw_cia402_event_kind_t;

typedef struct {
    pcw_cia402_event_kind_t kind;
    uint8_t drive; /* 0..3 */
    union {
        uint8_t nmt_state;
        struct {
            uint16_t code;
            uint8_t reg;
        } emcy;
        struct {
            uint8_t cmd;
            uint16_t index;
            uint8_t sub;
            uint32_t data; /* value of an upload, abort code of an abort */
        } sdo;
        struct {
            int32_t position;
            int32_t velocity;
        } tpdo1;
        struct {
            int32_t velocity;
            uint16_t statusword[PCW_CIA402_AXES];
        } tpdo2;
    } u;
} pcw_cia402_event_t;

typedef enum {
    PCW_CIA402_RX_EVENT = 0, /* *ev filled */
    PCW_CIA402_RX_IGNORED,   /* not ours (another node, NMT, SYNC, an RPDO, an SDO request) */
    PCW_CIA402_RX_BAD        /* ours, but malformed (length, remote, extended) */
} pcw_cia402_rx_result_t;

/* A complete drive state for the application (from one SYNC's TPDOs). */
typedef struct {
    uint8_t drive;
    float phi;       /* steer angle wrapped to (-pi, pi], rad */
    float roll_vel;  /* rad/s */
    float steer_vel; /* rad/s */
    uint8_t status;  /* DriveStatus value table of protocol/pcw.dbc */
} pcw_cia402_drive_state_t;

/* Readable summary of one drive, for tools and tests. */
typedef struct {
    uint8_t node;
    pcw_cia402_phase_t phase;
    pcw_cia402_fail_t fail;
    uint32_t sdo_abort;
    uint8_t nmt_state;
    bool hb_lost;
    uint32_t hb_losses;
    pcw_cia402_state_t state[PCW_CIA402_AXES];
    uint16_t statusword[PCW_CIA402_AXES];
    uint16_t controlword[PCW_CIA402_AXES];
    bool emcy_active;
    uint16_t emcy_code;
    uint32_t emcy_count;
    uint8_t status;
} pcw_cia402_info_t;

/* ---- state machine (pcw_cia402_sm.c) ---- */
pcw_status_t pcw_cia402_init(pcw_cia402_t *c, uint32_t period_us);
void pcw_cia402_begin_step(pcw_cia402_t *c);
/* One decoded event at time now_us; true (and *state filled) when the drive's state for the
 * application is complete (both TPDOs of the last SYNC, heartbeat alive). */
bool pcw_cia402_apply(pcw_cia402_t *c, const pcw_cia402_event_t *ev, uint64_t now_us,
                      pcw_cia402_drive_state_t *state);
/* One control tick: boot sequence, timeouts, heartbeat supervision, controlwords from the
 * demand, the torques (qa order, N·m, already within the application's limits) for the RPDOs. */
void pcw_cia402_tick(pcw_cia402_t *c, uint64_t now_us, pcw_cia402_demand_t demand,
                     const float torque[8]);
pcw_cia402_state_t pcw_cia402_state_of(uint16_t statusword);
/* The control period (= SYNC period) changed: running drives get 0x1006 written again over SDO
 * (booting ones take it from their boot writes). No-op when unchanged. */
void pcw_cia402_set_period(pcw_cia402_t *c, uint32_t period_us);
/* Joint torque -> per mille of the motor's rated torque (0x6071), within the drive's limit. */
int16_t pcw_cia402_torque_permille(float torque_nm, float nm_per_permille, int32_t max_permille);
pcw_status_t pcw_cia402_get_info(const pcw_cia402_t *c, uint32_t drive, pcw_cia402_info_t *info);

/* ---- RX (pcw_cia402_rx.c): decode only ---- */
pcw_cia402_rx_result_t pcw_cia402_rx_frame(const pcw_can_frame_t *f, pcw_cia402_event_t *ev);

/* ---- TX (pcw_cia402_tx.c): pack what the const state asks for; returns frames dropped ---- */
uint32_t pcw_cia402_tx_emit(const pcw_cia402_t *c, pcw_app_tx_queue_t *q);

const char *pcw_cia402_state_str(pcw_cia402_state_t s);
const char *pcw_cia402_phase_str(pcw_cia402_phase_t p);

#ifdef __cplusplus
}
#endif

#endif /* PCW_CIA402_H */
