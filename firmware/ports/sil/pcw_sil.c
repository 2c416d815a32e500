/*
 * pcw_sil.c - the SIL port: the application driven in lockstep from a caller-owned buffer.
 *
 * Like the board and pcw-fw, the SIL implements pcw_port.h and runs the application through the
 * one port runner (firmware/port/pcw_runner.c); its pcw_port_t lives inside each instance, so
 * instances stay independent. Its "CAN controller" is a frame FIFO that pcw_sil_tx_pop() empties;
 * its clock is the application's lockstep time. The application and core code are the very
 * objects the firmware links (same flags), only the driver differs.
 */
#include "pcw_sil.h"

#include <stdalign.h>
#include <string.h>

#include "pcw/pcw_app.h"
#include "pcw_can.h"
#include "pcw_e2e.h"
#include "pcw_port.h"
#include "pcw_runner.h"

#define SIL_MAGIC 0x5053494Cu /* "PSIL" */
/* The per-joint limit reason of the core's output (pcw_ctrl_out_t.limit_reason). */
#define PCW_SIL_LIMIT_REASON(o) ((uint32_t)(o)->limit_reason)
#define SIL_OUT_LEN 64u        /* frames the "controller" holds until pcw_sil_tx_pop() */

/* The SIL's port: a transmit FIFO in place of a CAN controller. */
struct pcw_port {
    pcw_can_frame_t out[SIL_OUT_LEN];
    uint32_t head;
    uint32_t tail;
    uint64_t now_us;
    uint32_t kicks;
    pcw_can_status_t status;
};

typedef struct {
    uint32_t magic;
    pcw_e2e_tx_t tick_tx;
    pcw_port_t port;
    pcw_runner_t runner;
    pcw_app_t app;
} sil_t;

/* ---------------------------------------------------------------- pcw_port.h ------------- */

uint64_t pcw_port_time_us(pcw_port_t *port)
{
    return port->now_us; /* lockstep: the application ignores it */
}

pcw_status_t pcw_port_can_send(pcw_port_t *port, const pcw_can_frame_t *frame)
{
    if (frame == NULL || frame->len > PCW_CAN_MAX_DLEN || frame->bus >= PCW_CAN_BUSES) {
        return PCW_ERR_ARG;
    }
    if (port->head - port->tail >= SIL_OUT_LEN) {
        return PCW_ERR_BUSY;
    }
    port->out[port->head % SIL_OUT_LEN] = *frame;
    port->head++;
    return PCW_OK;
}

pcw_status_t pcw_port_can_status(pcw_port_t *port, uint8_t bus, pcw_can_status_t *status)
{
    if (status == NULL || bus >= PCW_CAN_BUSES) {
        return PCW_ERR_ARG;
    }
    *status = port->status; /* both simulated controllers are error-active */
    return PCW_OK;
}

void pcw_port_critical_enter(pcw_port_t *port)
{
    (void)port; /* one thread per instance */
}

void pcw_port_critical_exit(pcw_port_t *port)
{
    (void)port;
}

void pcw_port_watchdog_kick(pcw_port_t *port)
{
    port->kicks++;
}

/* ------------------------------------------------------------------------ SIL API -------- */

_Static_assert(alignof(sil_t) <= 16, "instances must fit malloc/ctypes alignment");
_Static_assert(sizeof(pcw_sil_status_t) == 4u * (11u + 1u + 1u + 7u + 7u + 3u + 15u + 8u + 8u + 6u + 3u),
               "pcw_sil_status_t must stay a flat array of 4-byte fields");

static sil_t *as_sil(void *mem)
{
    sil_t *s = mem;
    return (s != NULL && s->magic == SIL_MAGIC) ? s : NULL;
}

static const sil_t *as_sil_c(const void *mem)
{
    const sil_t *s = mem;
    return (s != NULL && s->magic == SIL_MAGIC) ? s : NULL;
}

size_t pcw_sil_sizeof(void)
{
    return sizeof(sil_t);
}

int pcw_sil_api_version(void)
{
    return PCW_SIL_API_VERSION;
}

int pcw_sil_protocol_version(void)
{
    return (int)PCW_PROTOCOL_VERSION;
}

int pcw_sil_init(void *mem, size_t size, uint32_t control_period_us, uint32_t host_timeout_us)
{
    if (mem == NULL || size < sizeof(sil_t) || ((uintptr_t)mem % alignof(sil_t)) != 0u) {
        return PCW_ERR_ARG;
    }
    sil_t *s = mem;
    memset(s, 0, sizeof *s);
    pcw_app_cfg_t cfg;
    pcw_app_cfg_default(&cfg);
    cfg.lockstep = true;
    if (control_period_us != 0u) {
        cfg.control_period_us = control_period_us;
    }
    if (host_timeout_us != 0u) {
        cfg.host_timeout_us = host_timeout_us;
    }
    const pcw_status_t st = pcw_app_init(&s->app, &cfg);
    if (st != PCW_OK) {
        return (int)st;
    }
    (void)pcw_e2e_tx_init(&s->tick_tx);
    s->port.status.state = PCW_CAN_STATE_ERROR_ACTIVE;
    pcw_runner_init(&s->runner, 0u);
    s->magic = SIL_MAGIC;
    return PCW_OK;
}

int pcw_sil_set_drives(void *mem, uint32_t drives)
{
    sil_t *s = as_sil(mem);
    if (s == NULL || s->app.booted) {
        return PCW_ERR_ARG;
    }
    pcw_app_cfg_t cfg;
    (void)pcw_app_get_cfg(&s->app, &cfg);
    cfg.drives = (pcw_app_drives_t)drives;
    return (int)pcw_app_init(&s->app, &cfg);
}

int pcw_sil_rx(void *mem, uint32_t id, const uint8_t *data, uint32_t len)
{
    return pcw_sil_rx_bus(mem, PCW_CAN_BUS_PROTOCOL, id, data, len);
}

int pcw_sil_rx_bus(void *mem, uint32_t bus, uint32_t id, const uint8_t *data, uint32_t len)
{
    sil_t *s = as_sil(mem);
    if (s == NULL || id > PCW_CAN_STD_ID_MAX || len > PCW_CAN_MAX_DLEN ||
        (data == NULL && len > 0u) || bus >= PCW_CAN_BUSES) {
        return PCW_ERR_ARG;
    }
    pcw_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.bus = (uint8_t)bus;
    f.id = id;
    f.len = (uint8_t)len;
    if (len > 0u) {
        memcpy(f.data, data, len);
    }
    return (int)pcw_app_rx_push(&s->app, &f, s->port.now_us);
}

int pcw_sil_step(void *mem, uint64_t now_us)
{
    sil_t *s = as_sil(mem);
    if (s == NULL) {
        return PCW_ERR_ARG;
    }
    (void)now_us; /* lockstep */
    return (int)pcw_runner_cycle(&s->runner, &s->port, &s->app, NULL);
}

int pcw_sil_tick(void *mem)
{
    sil_t *s = as_sil(mem);
    if (s == NULL) {
        return PCW_ERR_ARG;
    }
    pcw_app_info_t info;
    pcw_app_cfg_t cfg;
    (void)pcw_app_get_info(&s->app, &info);
    (void)pcw_app_get_cfg(&s->app, &cfg);
    uint8_t buf[8];
    struct pcw_can_sim_tick_t m = {0};
    m.sim_time = (uint32_t)(info.now_us + cfg.control_period_us);
    if (pcw_can_sim_tick_pack(buf, &m, sizeof buf) != (int)PCW_CAN_SIM_TICK_LENGTH ||
        pcw_e2e_tx_protect(&s->tick_tx, PCW_CAN_SIM_TICK_FRAME_ID, buf,
                           PCW_CAN_SIM_TICK_LENGTH) != PCW_OK) {
        return PCW_ERR_ARG;
    }
    const int st = pcw_sil_rx(mem, PCW_CAN_SIM_TICK_FRAME_ID, buf, PCW_CAN_SIM_TICK_LENGTH);
    if (st != PCW_OK) {
        return st;
    }
    /* The runner steps until the ring is empty: frames queued before the SimTick first, then
     * its cycle (the SimTick itself may be rejected, e.g. if the caller sent one with the same
     * counter). */
    pcw_runner_report_t rep;
    const pcw_status_t rc = pcw_runner_cycle(&s->runner, &s->port, &s->app, &rep);
    if (rc != PCW_OK) {
        return (int)rc;
    }
    return rep.ticks > 0u ? PCW_OK : PCW_ERR_NOT_READY;
}

int pcw_sil_tx_pop(void *mem, uint32_t *id, uint8_t *data, uint32_t *len)
{
    uint32_t bus = 0u;
    return pcw_sil_tx_pop_bus(mem, &bus, id, data, len);
}

int pcw_sil_tx_pop_bus(void *mem, uint32_t *bus, uint32_t *id, uint8_t *data, uint32_t *len)
{
    sil_t *s = as_sil(mem);
    if (s == NULL || bus == NULL || id == NULL || data == NULL || len == NULL) {
        return PCW_ERR_ARG;
    }
    pcw_port_t *p = &s->port;
    if (p->head == p->tail) {
        pcw_runner_flush(&s->runner, p, &s->app); /* what did not fit before */
        if (p->head == p->tail) {
            return PCW_ERR_NOT_READY;
        }
    }
    const pcw_can_frame_t f = p->out[p->tail % SIL_OUT_LEN];
    p->tail++;
    *bus = f.bus;
    *id = f.id;
    *len = f.len;
    memcpy(data, f.data, PCW_CAN_MAX_DLEN);
    return PCW_OK;
}

size_t pcw_sil_status_sizeof(void)
{
    return sizeof(pcw_sil_status_t);
}

int pcw_sil_get_status(const void *mem, pcw_sil_status_t *out)
{
    const sil_t *s = as_sil_c(mem);
    if (s == NULL || out == NULL) {
        return PCW_ERR_ARG;
    }
    pcw_app_info_t i;
    pcw_app_counters_t c;
    (void)pcw_app_get_info(&s->app, &i);
    (void)pcw_app_get_counters(&s->app, &c);
    memset(out, 0, sizeof *out);
    out->state = (uint32_t)i.state;
    out->fault = (uint32_t)i.fault;
    out->goal_status = (uint32_t)i.goal_status;
    out->planning = i.planning ? 1u : 0u;
    out->plan_outcome = (uint32_t)i.plan_outcome;
    out->plan_fail = (uint32_t)i.plan_fail;
    out->scheme = (uint32_t)i.mode.scheme;
    out->compensation = i.mode.compensation ? 1u : 0u;
    out->torque_limits = i.mode.torque_limits ? 1u : 0u;
    out->limited = i.limited;
    out->slip_mask = i.slip_mask;
    out->ticks = c.ticks;
    out->rx_rejects = c.rx_rejects;
    for (size_t k = 0; k < PCW_APP_REJ_COUNT; k++) {
        out->rejects[k] = c.rejects[k];
    }
    out->counter_jumps = c.counter_jumps;
    out->rx_overflows = c.rx_overflows;
    out->tx_overflows = c.tx_overflows;
    out->torque_clamps = c.torque_clamps;
    out->host_age_us = i.host_age_us;
    out->now_us_lo = (uint32_t)(i.now_us & 0xFFFFFFFFu);
    out->now_us_hi = (uint32_t)(i.now_us >> 32);
    out->move_progress = i.move_progress;
    out->move_duration = i.move_duration;
    out->delivered = i.delivered;
    for (size_t a = 0; a < 3u; a++) {
        out->pose[a] = i.pose.v[a];
        out->twist[a] = i.twist.v[a];
        out->ref_x[a] = i.ref.x.v[a];
        out->ref_xd[a] = i.ref.xd.v[a];
        out->ref_xdd[a] = i.ref.xdd.v[a];
    }
    for (size_t j = 0; j < 8u; j++) {
        out->torque[j] = i.torque[j];
    }
    /* the core's own output (pcw_app_t is caller-visible): what the allocation asked for */
    /* (a simulator's view into the state machine, which the app's accessors do not export) */
    const pcw_ctrl_out_t *o = &s->app.sm.out;
    out->out_valid = s->app.sm.out_valid ? 1u : 0u;
    if (s->app.sm.out_valid) {
        for (size_t j = 0; j < 8u; j++) {
            out->alloc_gamma[j] = o->gamma[j];
        }
        for (size_t a = 0; a < 3u; a++) {
            out->f_star[a] = o->f_star.v[a];
            out->achieved[a] = o->achieved.v[a];
        }
        out->alloc_flags = o->flags;
        out->limit_reason = PCW_SIL_LIMIT_REASON(o);
    }
    return PCW_OK;
}

uint32_t pcw_sil_param_count(void)
{
    return pcw_app_param_count();
}

const char *pcw_sil_param_name(uint32_t index)
{
    return pcw_app_param_name(index);
}

const char *pcw_sil_param_unit(uint32_t index)
{
    return pcw_app_param_unit(index);
}

int pcw_sil_param_get(const void *mem, uint32_t index, float *value)
{
    const sil_t *s = as_sil_c(mem);
    if (s == NULL || value == NULL) {
        return PCW_APP_PARAM_BAD_OP;
    }
    return (int)pcw_app_param_get(&s->app, index, value);
}

int pcw_sil_param_set(void *mem, uint32_t index, float value)
{
    sil_t *s = as_sil(mem);
    if (s == NULL) {
        return PCW_APP_PARAM_BAD_OP;
    }
    return (int)pcw_app_param_set(&s->app, index, value);
}

int pcw_sil_get_drive(const void *mem, uint32_t drive, pcw_sil_drive_t *out)
{
    const sil_t *s = as_sil_c(mem);
    if (s == NULL || out == NULL) {
        return PCW_ERR_ARG;
    }
    pcw_cia402_info_t i;
    const pcw_status_t st = pcw_app_get_cia402_info(&s->app, drive, &i);
    if (st != PCW_OK) {
        return (int)st;
    }
    out->node = i.node;
    out->phase = (uint32_t)i.phase;
    out->fail = (uint32_t)i.fail;
    out->sdo_abort = i.sdo_abort;
    out->nmt_state = i.nmt_state;
    out->hb_lost = i.hb_lost ? 1u : 0u;
    out->hb_losses = i.hb_losses;
    for (size_t a = 0; a < PCW_CIA402_AXES; a++) {
        out->state[a] = (uint32_t)i.state[a];
        out->statusword[a] = i.statusword[a];
        out->controlword[a] = i.controlword[a];
    }
    out->emcy_active = i.emcy_active ? 1u : 0u;
    out->emcy_code = i.emcy_code;
    out->emcy_count = i.emcy_count;
    out->status = i.status;
    return PCW_OK;
}
