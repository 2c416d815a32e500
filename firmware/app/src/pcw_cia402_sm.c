/*
 * pcw_cia402_sm.c - the CiA 402 adapter's state machine: boot, supervision, the drive profile.
 *
 * Per drive, the boot sequence of a CANopen master (CiA 302 "boot slave", reduced to what pcw
 * needs): NMT reset communication -> boot-up -> SDO upload 0x1000 (a CiA 402 device) -> SDO
 * downloads of the DCF's values (build/gen/pcw_cia402_cfg.h, in order, one at a time, with retries)
 * -> NMT start -> OPERATIONAL heartbeat -> RUN. In RUN every control tick sends the RPDO (target
 * torque and controlword per axis) and then SYNC; the drives apply it at SYNC and answer with the
 * two TPDOs sampled at that SYNC, which become one drive state for the application.
 *
 * Supervision: a heartbeat older than PCW_CIA402_HEARTBEAT_TIMEOUT_US stops the drive states (the
 * application then faults DRIVE_TIMEOUT by its own watchdog); EMCY with an error code, or an axis in
 * FAULT, reports a fault status (class of the error code: OVERCURRENT, UNDERVOLTAGE, OVERTEMP,
 * ENCODER, else FAULT) and the application faults DRIVE_FAULT; an axis that does not reach
 * OPERATION ENABLED within PCW_CIA402_ENABLE_TIMEOUT_US of the demand, or leaves it, reports
 * DISABLED (DRIVE_DISABLED); a boot-up while running (the drive reset) reconfigures it.
 *
 * The CiA 402 state machine per axis is driven through the controlword only (CiA 402 Fig. 13):
 * READY -> SWITCHED ON (shutdown, switch on); ENABLED -> OPERATION ENABLED (enable operation);
 * STOP -> quick stop from OPERATION ENABLED (0x605A = 2: ramp, then SWITCH ON DISABLED), disable
 * voltage otherwise; a FAULT is reset (rising edge of bit 7) only when the demand is not STOP,
 * i.e. after the host cleared the application's fault.
 */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "pcw/pcw_cia402.h"
#include "pcw_can.h"

#define PI_F 3.14159265358979f
#define DEVICE_PROFILE_402 402u
#define SDO_STEP_RUNTIME 0xFFu /* a write while running (0x1006), not a boot step */
#define STATUS_OK PCW_CAN_DRIVE1_STATE_DRIVE_STATUS_OK_CHOICE
#define STATUS_DISABLED PCW_CAN_DRIVE1_STATE_DRIVE_STATUS_DISABLED_CHOICE

typedef struct {
    uint16_t index;
    uint8_t sub;
    uint8_t size;
    uint8_t kind; /* 0 value, 1 value + node ID, 2 control period */
    uint32_t value;
} boot_entry_t;

static const boot_entry_t boot_table[PCW_CIA402_BOOT_SDO_LEN] = PCW_CIA402_BOOT_SDO_INIT;
static const uint8_t node_ids[PCW_CIA402_DRIVES] = PCW_CIA402_NODE_IDS;

static const char *const state_names[] = {
    "NOT_READY_TO_SWITCH_ON", "SWITCH_ON_DISABLED", "READY_TO_SWITCH_ON", "SWITCHED_ON",
    "OPERATION_ENABLED", "QUICK_STOP_ACTIVE", "FAULT_REACTION_ACTIVE", "FAULT", "UNKNOWN"};
static const char *const phase_names[] = {"RESET", "IDENTIFY", "CONFIGURE", "START", "RUN",
                                          "FAILED"};

const char *pcw_cia402_state_str(pcw_cia402_state_t s)
{
    const size_t i = (size_t)s;
    return i < sizeof state_names / sizeof state_names[0] ? state_names[i] : "?";
}

const char *pcw_cia402_phase_str(pcw_cia402_phase_t p)
{
    const size_t i = (size_t)p;
    return i < sizeof phase_names / sizeof phase_names[0] ? phase_names[i] : "?";
}

pcw_cia402_state_t pcw_cia402_state_of(uint16_t sw)
{
    /* CiA 402 statusword bits 0..3, 5, 6 (first match of the profile's table) */
    if ((sw & 0x4Fu) == 0x00u) {
        return PCW_CIA402_NOT_READY_TO_SWITCH_ON;
    }
    if ((sw & 0x4Fu) == 0x40u) {
        return PCW_CIA402_SWITCH_ON_DISABLED;
    }
    if ((sw & 0x6Fu) == 0x21u) {
        return PCW_CIA402_READY_TO_SWITCH_ON;
    }
    if ((sw & 0x6Fu) == 0x23u) {
        return PCW_CIA402_SWITCHED_ON;
    }
    if ((sw & 0x6Fu) == 0x27u) {
        return PCW_CIA402_OPERATION_ENABLED;
    }
    if ((sw & 0x6Fu) == 0x07u) {
        return PCW_CIA402_QUICK_STOP_ACTIVE;
    }
    if ((sw & 0x4Fu) == 0x0Fu) {
        return PCW_CIA402_FAULT_REACTION_ACTIVE;
    }
    if ((sw & 0x4Fu) == 0x08u) {
        return PCW_CIA402_FAULT;
    }
    return PCW_CIA402_UNKNOWN;
}

int16_t pcw_cia402_torque_permille(float torque_nm, float nm_per_permille, int32_t max_permille)
{
    if (!isfinite(torque_nm) || !(nm_per_permille > 0.0f)) {
        return 0; /* never a torque from a bad number */
    }
    const float lim = (float)max_permille;
    float pm = torque_nm / nm_per_permille;
    if (pm > lim) {
        pm = lim;
    } else if (pm < -lim) {
        pm = -lim;
    }
    return (int16_t)(pm >= 0.0f ? pm + 0.5f : pm - 0.5f);
}

pcw_status_t pcw_cia402_init(pcw_cia402_t *c, uint32_t period_us)
{
    if (c == NULL || period_us == 0u) {
        return PCW_ERR_ARG;
    }
    memset(c, 0, sizeof *c);
    c->period_us = period_us;
    c->demand = PCW_CIA402_DEMAND_READY;
    c->prev_demand = PCW_CIA402_DEMAND_READY;
    c->bus.state = PCW_CAN_STATE_ERROR_ACTIVE;
    for (size_t i = 0; i < PCW_CIA402_DRIVES; i++) {
        c->drive[i].node = node_ids[i];
        c->drive[i].status = PCW_CAN_DRIVE1_STATE_DRIVE_STATUS_DISABLED_CHOICE;
        for (size_t a = 0; a < PCW_CIA402_AXES; a++) {
            c->drive[i].axis[a].state = PCW_CIA402_UNKNOWN;
        }
    }
    return PCW_OK;
}

void pcw_cia402_set_period(pcw_cia402_t *c, uint32_t period_us)
{
    if (c == NULL || period_us == 0u || period_us == c->period_us) {
        return;
    }
    c->period_us = period_us;
    for (size_t i = 0; i < PCW_CIA402_DRIVES; i++) {
        c->drive[i].period_pending = c->drive[i].phase == PCW_CIA402_PHASE_RUN;
    }
}

void pcw_cia402_begin_step(pcw_cia402_t *c)
{
    memset(&c->out, 0, sizeof c->out);
}

/* ------------------------------------------------------------------- boot sequence ------ */

static void enter_phase(pcw_cia402_drive_t *d, pcw_cia402_phase_t p, uint64_t now_us)
{
    d->phase = p;
    d->phase_us = now_us;
    d->sdo_busy = false;
    d->sdo_tries = 0u;
}

static void reset_node(pcw_cia402_t *c, size_t i, uint64_t now_us)
{
    pcw_cia402_drive_t *d = &c->drive[i];
    enter_phase(d, PCW_CIA402_PHASE_RESET, now_us);
    d->sdo_step = 0u;
    c->out.nmt[i] = PCW_CIA402_NMT_RESET_COMM;
}

/* The request of the current SDO step, into d->sdo_req (TX packs it from there). */
static void issue_sdo(pcw_cia402_t *c, size_t i, uint64_t now_us)
{
    pcw_cia402_drive_t *d = &c->drive[i];
    pcw_cia402_sdo_req_t *r = &d->sdo_req;
    if (d->sdo_step == 0u) {
        r->index = 0x1000u;
        r->sub = 0u;
        r->size = 0u; /* upload: device type */
        r->value = 0u;
    } else {
        const boot_entry_t *e = &boot_table[d->sdo_step - 1u];
        r->index = e->index;
        r->sub = e->sub;
        r->size = e->size;
        r->value = e->kind == 2u ? c->period_us : (e->kind == 1u ? e->value + d->node : e->value);
    }
    d->sdo_busy = true;
    d->sdo_sent_us = now_us;
    c->out.sdo[i] = true;
}

static void fail(pcw_cia402_drive_t *d, pcw_cia402_fail_t why, uint64_t now_us)
{
    enter_phase(d, PCW_CIA402_PHASE_FAILED, now_us);
    d->fail = why;
}

static void on_sdo(pcw_cia402_t *c, size_t i, const pcw_cia402_event_t *ev, uint64_t now_us)
{
    pcw_cia402_drive_t *d = &c->drive[i];
    const uint8_t cmd = ev->u.sdo.cmd;
    if (!d->sdo_busy || ev->u.sdo.index != d->sdo_req.index || ev->u.sdo.sub != d->sdo_req.sub) {
        c->rx_bad++; /* an answer to nothing we asked */
        return;
    }
    if (d->sdo_step == SDO_STEP_RUNTIME) {
        /* a write while running: done either way; a refusal is counted, the drive keeps running */
        if (cmd == 0x80u) {
            d->sdo_abort = ev->u.sdo.data;
            d->sdo_runtime_failures++;
        } else if (cmd != 0x60u) {
            c->rx_bad++;
            return;
        }
        d->sdo_busy = false;
        d->period_pending = false;
        return;
    }
    if (cmd == 0x80u) { /* abort transfer */
        d->sdo_abort = ev->u.sdo.data;
        fail(d, PCW_CIA402_FAIL_SDO_ABORT, now_us);
        return;
    }
    if (d->sdo_step == 0u) {
        /* expedited upload response: ccs 2, e = 1 */
        if ((cmd & 0xE2u) != 0x42u) {
            c->rx_bad++;
            return;
        }
        d->device_type = ev->u.sdo.data;
        if ((d->device_type & 0xFFFFu) != DEVICE_PROFILE_402) {
            fail(d, PCW_CIA402_FAIL_DEVICE_TYPE, now_us);
            return;
        }
        enter_phase(d, PCW_CIA402_PHASE_CONFIGURE, now_us);
    } else if (cmd != 0x60u) { /* download response */
        c->rx_bad++;
        return;
    }
    d->sdo_busy = false;
    d->sdo_tries = 0u;
    d->sdo_step++;
    if (d->sdo_step > PCW_CIA402_BOOT_SDO_LEN) {
        enter_phase(d, PCW_CIA402_PHASE_START, now_us);
        c->out.nmt[i] = PCW_CIA402_NMT_START;
    } else {
        issue_sdo(c, i, now_us);
    }
}

static void on_heartbeat(pcw_cia402_t *c, size_t i, uint8_t st, uint64_t now_us)
{
    pcw_cia402_drive_t *d = &c->drive[i];
    d->hb_seen = true;
    d->hb_last_us = now_us;
    d->hb_lost = false;
    d->nmt_state = st;
    if (st == PCW_CIA402_HB_BOOTUP || (d->phase == PCW_CIA402_PHASE_RESET &&
                                       st == PCW_CIA402_HB_PRE_OPERATIONAL)) {
        /* A boot-up (also after a reset of the drive while running): configure it from scratch.
         * A pre-operational drive that missed our reset is as good. */
        enter_phase(d, PCW_CIA402_PHASE_IDENTIFY, now_us);
        d->fail = PCW_CIA402_FAIL_NONE;
        d->sdo_step = 0u;
        d->period_pending = false; /* the boot writes carry the current period */
        for (size_t a = 0; a < PCW_CIA402_AXES; a++) {
            d->axis[a].state = PCW_CIA402_UNKNOWN;
            d->axis[a].statusword = 0u;
        }
        issue_sdo(c, i, now_us);
    } else if (d->phase == PCW_CIA402_PHASE_START && st == PCW_CIA402_HB_OPERATIONAL) {
        enter_phase(d, PCW_CIA402_PHASE_RUN, now_us);
        d->fail = PCW_CIA402_FAIL_NONE;
    } else if (d->phase == PCW_CIA402_PHASE_RUN && st != PCW_CIA402_HB_OPERATIONAL) {
        /* someone stopped it or sent it to pre-operational: start it again */
        enter_phase(d, PCW_CIA402_PHASE_START, now_us);
        c->out.nmt[i] = PCW_CIA402_NMT_START;
    }
}

/* ------------------------------------------------------------------ drive status -------- */

static uint8_t fault_status(uint16_t code)
{
    /* CiA 301 Table 21 error code classes */
    switch (code & 0xF000u) {
    case 0x2000u:
        return PCW_CAN_DRIVE1_STATE_DRIVE_STATUS_OVERCURRENT_CHOICE;
    case 0x3000u:
        return PCW_CAN_DRIVE1_STATE_DRIVE_STATUS_UNDERVOLTAGE_CHOICE;
    case 0x4000u:
        return PCW_CAN_DRIVE1_STATE_DRIVE_STATUS_OVERTEMP_CHOICE;
    default:
        break;
    }
    if ((code & 0xFF00u) == 0x7300u) { /* sensor */
        return PCW_CAN_DRIVE1_STATE_DRIVE_STATUS_ENCODER_CHOICE;
    }
    return PCW_CAN_DRIVE1_STATE_DRIVE_STATUS_FAULT_CHOICE;
}

static uint8_t drive_status(const pcw_cia402_t *c, const pcw_cia402_drive_t *d, uint64_t now_us)
{
    if (d->phase == PCW_CIA402_PHASE_FAILED) {
        return PCW_CAN_DRIVE1_STATE_DRIVE_STATUS_FAULT_CHOICE;
    }
    if (d->phase != PCW_CIA402_PHASE_RUN) {
        return PCW_CAN_DRIVE1_STATE_DRIVE_STATUS_DISABLED_CHOICE;
    }
    bool faulted = d->emcy_active;
    bool enabled = true;
    bool ready = true;
    for (size_t a = 0; a < PCW_CIA402_AXES; a++) {
        const pcw_cia402_state_t s = d->axis[a].state;
        faulted = faulted || s == PCW_CIA402_FAULT || s == PCW_CIA402_FAULT_REACTION_ACTIVE;
        enabled = enabled && s == PCW_CIA402_OPERATION_ENABLED;
        ready = ready && (s == PCW_CIA402_SWITCHED_ON || s == PCW_CIA402_OPERATION_ENABLED);
    }
    if (faulted) {
        return d->emcy_active ? fault_status(d->emcy_code)
                              : PCW_CAN_DRIVE1_STATE_DRIVE_STATUS_FAULT_CHOICE;
    }
    if (c->demand == PCW_CIA402_DEMAND_ENABLED) {
        /* On the way to OPERATION ENABLED: OK for the grace time, DISABLED after it. */
        const bool grace = d->enabling && now_us - d->enabling_since_us <= PCW_CIA402_ENABLE_TIMEOUT_US;
        return (uint8_t)((enabled || (grace && ready)) ? STATUS_OK : STATUS_DISABLED);
    }
    return (uint8_t)(ready ? STATUS_OK : STATUS_DISABLED);
}

static float wrap_pi(float a)
{
    float w = fmodf(a + PI_F, 2.0f * PI_F);
    if (w < 0.0f) {
        w += 2.0f * PI_F;
    }
    w -= PI_F;
    return w <= -PI_F ? w + 2.0f * PI_F : w;
}

/* ------------------------------------------------------------------------ events -------- */

bool pcw_cia402_apply(pcw_cia402_t *c, const pcw_cia402_event_t *ev, uint64_t now_us,
                      pcw_cia402_drive_state_t *state)
{
    if (c == NULL || ev == NULL || ev->drive >= PCW_CIA402_DRIVES) {
        return false;
    }
    const size_t i = ev->drive;
    pcw_cia402_drive_t *d = &c->drive[i];
    c->rx_frames++;
    switch (ev->kind) {
    case PCW_CIA402_EV_HEARTBEAT:
        on_heartbeat(c, i, ev->u.nmt_state, now_us);
        return false;
    case PCW_CIA402_EV_EMCY:
        d->emcy_count++;
        d->emcy_register = ev->u.emcy.reg;
        if (ev->u.emcy.code != 0u) {
            d->emcy_active = true;
            d->emcy_code = ev->u.emcy.code;
        } else {
            d->emcy_active = false; /* "error reset or no error" */
        }
        return false;
    case PCW_CIA402_EV_SDO:
        on_sdo(c, i, ev, now_us);
        return false;
    case PCW_CIA402_EV_TPDO1:
    case PCW_CIA402_EV_TPDO2:
        if (d->phase != PCW_CIA402_PHASE_RUN) {
            c->rx_bad++; /* process data from a drive that is not started */
            return false;
        }
        d->tpdos++;
        if (ev->kind == PCW_CIA402_EV_TPDO1) {
            d->steer_position = ev->u.tpdo1.position;
            d->steer_velocity = ev->u.tpdo1.velocity;
            d->got_tpdo1 = true;
        } else {
            d->roll_velocity = ev->u.tpdo2.velocity;
            for (size_t a = 0; a < PCW_CIA402_AXES; a++) {
                d->axis[a].statusword = ev->u.tpdo2.statusword[a];
                d->axis[a].state = pcw_cia402_state_of(ev->u.tpdo2.statusword[a]);
            }
            d->got_tpdo2 = true;
        }
        if (!d->got_tpdo1 || !d->got_tpdo2 || d->hb_lost || state == NULL) {
            return false;
        }
        d->got_tpdo1 = false;
        d->got_tpdo2 = false;
        d->status = drive_status(c, d, now_us);
        state->drive = (uint8_t)i;
        state->phi = wrap_pi((float)d->steer_position * PCW_CIA402_STEER_RAD_PER_INC);
        state->steer_vel = (float)d->steer_velocity * PCW_CIA402_STEER_RAD_PER_INC;
        state->roll_vel = (float)d->roll_velocity * PCW_CIA402_ROLL_RAD_PER_INC;
        state->status = d->status;
        return true;
    default:
        return false;
    }
}

/* ------------------------------------------------------------------------- tick --------- */

static uint16_t controlword(const pcw_cia402_axis_t *ax, pcw_cia402_demand_t demand)
{
    const bool stop = demand == PCW_CIA402_DEMAND_STOP;
    switch (ax->state) {
    case PCW_CIA402_SWITCH_ON_DISABLED:
        return stop ? PCW_CIA402_CW_DISABLE_VOLTAGE : PCW_CIA402_CW_SHUTDOWN;
    case PCW_CIA402_READY_TO_SWITCH_ON:
        return stop ? PCW_CIA402_CW_DISABLE_VOLTAGE : PCW_CIA402_CW_SWITCH_ON;
    case PCW_CIA402_SWITCHED_ON:
        if (stop) {
            return PCW_CIA402_CW_DISABLE_VOLTAGE;
        }
        return demand == PCW_CIA402_DEMAND_ENABLED ? PCW_CIA402_CW_ENABLE_OPERATION
                                                   : PCW_CIA402_CW_SWITCH_ON;
    case PCW_CIA402_OPERATION_ENABLED:
        if (stop) {
            return PCW_CIA402_CW_QUICK_STOP;
        }
        return demand == PCW_CIA402_DEMAND_ENABLED ? PCW_CIA402_CW_ENABLE_OPERATION
                                                   : PCW_CIA402_CW_SWITCH_ON;
    case PCW_CIA402_QUICK_STOP_ACTIVE:
        /* let the stop finish (the drive goes to SWITCH ON DISABLED itself); leaving it early
         * only when the demand is back */
        return stop ? PCW_CIA402_CW_QUICK_STOP : PCW_CIA402_CW_DISABLE_VOLTAGE;
    case PCW_CIA402_FAULT:
        /* a rising edge of bit 7 resets; only once the application's fault is cleared */
        if (stop) {
            return PCW_CIA402_CW_DISABLE_VOLTAGE;
        }
        return (ax->controlword & PCW_CIA402_CW_FAULT_RESET) != 0u ? PCW_CIA402_CW_DISABLE_VOLTAGE
                                                                   : PCW_CIA402_CW_FAULT_RESET;
    default: /* NOT READY, FAULT REACTION, unknown: wait */
        return PCW_CIA402_CW_DISABLE_VOLTAGE;
    }
}

static void tick_drive(pcw_cia402_t *c, size_t i, uint64_t now_us)
{
    pcw_cia402_drive_t *d = &c->drive[i];
    const uint64_t age = now_us - d->phase_us;
    switch (d->phase) {
    case PCW_CIA402_PHASE_RESET:
        if (age > PCW_CIA402_BOOT_TIMEOUT_US) {
            d->fail = PCW_CIA402_FAIL_NO_BOOTUP; /* absent: keep asking */
            reset_node(c, i, now_us);
        }
        break;
    case PCW_CIA402_PHASE_IDENTIFY:
    case PCW_CIA402_PHASE_CONFIGURE:
        if (!d->sdo_busy) {
            issue_sdo(c, i, now_us);
        } else if (now_us - d->sdo_sent_us > PCW_CIA402_SDO_TIMEOUT_US) {
            if (d->sdo_tries < PCW_CIA402_SDO_RETRIES) {
                d->sdo_tries++;
                issue_sdo(c, i, now_us);
            } else {
                fail(d, PCW_CIA402_FAIL_SDO_TIMEOUT, now_us);
            }
        }
        break;
    case PCW_CIA402_PHASE_START:
        if (age > PCW_CIA402_BOOT_TIMEOUT_US) {
            d->fail = PCW_CIA402_FAIL_NOT_OPERATIONAL;
            d->phase_us = now_us;
            c->out.nmt[i] = PCW_CIA402_NMT_START;
        }
        break;
    case PCW_CIA402_PHASE_RUN:
        if (d->sdo_busy && now_us - d->sdo_sent_us > PCW_CIA402_SDO_TIMEOUT_US) {
            if (d->sdo_tries < PCW_CIA402_SDO_RETRIES) {
                d->sdo_tries++;
                d->sdo_sent_us = now_us;
                c->out.sdo[i] = true;
            } else {
                d->sdo_busy = false;
                d->period_pending = false;
                d->sdo_runtime_failures++;
            }
        } else if (d->period_pending && !d->sdo_busy) {
            d->sdo_step = SDO_STEP_RUNTIME;
            d->sdo_req = (pcw_cia402_sdo_req_t){0x1006u, 0u, 4u, c->period_us};
            d->sdo_busy = true;
            d->sdo_tries = 0u;
            d->sdo_sent_us = now_us;
            c->out.sdo[i] = true;
        }
        break;
    case PCW_CIA402_PHASE_FAILED:
        /* retried after the host cleared the application's fault */
        if (c->prev_demand == PCW_CIA402_DEMAND_STOP && c->demand == PCW_CIA402_DEMAND_READY) {
            reset_node(c, i, now_us);
        }
        break;
    default:
        break;
    }
    if (d->phase == PCW_CIA402_PHASE_RUN && d->hb_seen &&
        now_us - d->hb_last_us > PCW_CIA402_HEARTBEAT_TIMEOUT_US && !d->hb_lost) {
        d->hb_lost = true; /* no more drive states: the application's drive watchdog fires */
        d->hb_losses++;
    }
    bool all_enabled = true;
    for (size_t a = 0; a < PCW_CIA402_AXES; a++) {
        pcw_cia402_axis_t *ax = &d->axis[a];
        ax->controlword = controlword(ax, c->demand);
        all_enabled = all_enabled && ax->state == PCW_CIA402_OPERATION_ENABLED;
    }
    if (c->demand == PCW_CIA402_DEMAND_ENABLED && !all_enabled) {
        if (!d->enabling) {
            d->enabling = true;
            d->enabling_since_us = now_us;
        }
    } else {
        d->enabling = false;
    }
    /* TPDOs of the SYNC sent now are a new pair */
    d->got_tpdo1 = false;
    d->got_tpdo2 = false;
}

void pcw_cia402_tick(pcw_cia402_t *c, uint64_t now_us, pcw_cia402_demand_t demand,
                     const float torque[8])
{
    if (c == NULL) {
        return;
    }
    c->prev_demand = c->demand;
    c->demand = demand;
    for (size_t j = 0; j < 8u; j++) {
        c->torque[j] = (torque != NULL && demand == PCW_CIA402_DEMAND_ENABLED) ? torque[j] : 0.0f;
    }
    if (!c->started) {
        c->started = true;
        c->hb_due_us = now_us;
        for (size_t i = 0; i < PCW_CIA402_DRIVES; i++) {
            reset_node(c, i, now_us);
        }
    }
    for (size_t i = 0; i < PCW_CIA402_DRIVES; i++) {
        tick_drive(c, i, now_us);
    }
    c->out.process = true;
    if (now_us >= c->hb_due_us) {
        c->out.heartbeat = true;
        c->hb_due_us += PCW_CIA402_CONTROLLER_HEARTBEAT_US;
        if (now_us >= c->hb_due_us) {
            c->hb_due_us = now_us + PCW_CIA402_CONTROLLER_HEARTBEAT_US;
        }
    }
}

pcw_status_t pcw_cia402_get_info(const pcw_cia402_t *c, uint32_t drive, pcw_cia402_info_t *info)
{
    if (c == NULL || info == NULL || drive >= PCW_CIA402_DRIVES) {
        return PCW_ERR_ARG;
    }
    const pcw_cia402_drive_t *d = &c->drive[drive];
    memset(info, 0, sizeof *info);
    info->node = d->node;
    info->phase = d->phase;
    info->fail = d->fail;
    info->sdo_abort = d->sdo_abort;
    info->nmt_state = d->nmt_state;
    info->hb_lost = d->hb_lost;
    info->hb_losses = d->hb_losses;
    for (size_t a = 0; a < PCW_CIA402_AXES; a++) {
        info->state[a] = d->axis[a].state;
        info->statusword[a] = d->axis[a].statusword;
        info->controlword[a] = d->axis[a].controlword;
    }
    info->emcy_active = d->emcy_active;
    info->emcy_code = d->emcy_code;
    info->emcy_count = d->emcy_count;
    info->status = d->status;
    return PCW_OK;
}
