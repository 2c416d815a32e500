/*
 * pcw_sil.c - the SIL port: the application driven in lockstep from a caller-owned buffer.
 *
 * The board's port implements the context-free pcw_port.h for its one CAN controller; the SIL
 * needs many independent instances in one process, so it does not: it is the port's main loop
 * itself (push, step, pop) over an instance the caller allocates. The application and core code
 * are the very objects the firmware links (same flags), only the driver differs.
 */
#include "pcw_sil.h"

#include <stdalign.h>
#include <string.h>

#include "pcw/pcw_app.h"
#include "pcw_can.h"
#include "pcw_e2e.h"

#define SIL_MAGIC 0x5053494Cu /* "PSIL" */
/* The per-joint limit reason of the core's output (pcw_ctrl_out_t.limit_reason). */
#define PCW_SIL_LIMIT_REASON(o) ((uint32_t)(o)->limit_reason)

typedef struct {
    uint32_t magic;
    pcw_e2e_tx_t tick_tx;
    pcw_app_t app;
} sil_t;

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
    s->magic = SIL_MAGIC;
    return PCW_OK;
}

int pcw_sil_rx(void *mem, uint32_t id, const uint8_t *data, uint32_t len)
{
    sil_t *s = as_sil(mem);
    if (s == NULL || id > PCW_CAN_STD_ID_MAX || len > PCW_CAN_MAX_DLEN ||
        (data == NULL && len > 0u)) {
        return PCW_ERR_ARG;
    }
    pcw_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = id;
    f.len = (uint8_t)len;
    if (len > 0u) {
        memcpy(f.data, data, len);
    }
    return (int)pcw_app_rx_push(&s->app, &f, s->app.now_us);
}

int pcw_sil_step(void *mem, uint64_t now_us)
{
    sil_t *s = as_sil(mem);
    if (s == NULL) {
        return PCW_ERR_ARG;
    }
    return (int)pcw_app_step(&s->app, now_us);
}

int pcw_sil_tick(void *mem)
{
    sil_t *s = as_sil(mem);
    if (s == NULL) {
        return PCW_ERR_ARG;
    }
    uint8_t buf[8];
    struct pcw_can_sim_tick_t m = {0};
    m.sim_time = (uint32_t)(s->app.now_us + s->app.cfg.control_period_us);
    if (pcw_can_sim_tick_pack(buf, &m, sizeof buf) != (int)PCW_CAN_SIM_TICK_LENGTH ||
        pcw_e2e_tx_protect(&s->tick_tx, PCW_CAN_SIM_TICK_FRAME_ID, buf,
                           PCW_CAN_SIM_TICK_LENGTH) != PCW_OK) {
        return PCW_ERR_ARG;
    }
    const int st = pcw_sil_rx(mem, PCW_CAN_SIM_TICK_FRAME_ID, buf, PCW_CAN_SIM_TICK_LENGTH);
    if (st != PCW_OK) {
        return st;
    }
    pcw_app_counters_t c;
    (void)pcw_app_get_counters(&s->app, &c);
    const uint32_t ticks0 = c.ticks;
    /* Each step runs at most one cycle; stop when ours ran or the ring is empty (the SimTick
     * itself may be rejected, e.g. if the caller sent one with the same counter). */
    for (uint32_t n = 0; n <= PCW_CFG_APP_RX_RING_LEN; n++) {
        (void)pcw_app_step(&s->app, 0u);
        (void)pcw_app_get_counters(&s->app, &c);
        if (pcw_app_rx_pending(&s->app) == 0u) {
            break;
        }
    }
    return c.ticks != ticks0 ? PCW_OK : PCW_ERR_NOT_READY;
}

int pcw_sil_tx_pop(void *mem, uint32_t *id, uint8_t *data, uint32_t *len)
{
    sil_t *s = as_sil(mem);
    if (s == NULL || id == NULL || data == NULL || len == NULL) {
        return PCW_ERR_ARG;
    }
    pcw_can_frame_t f;
    const pcw_status_t st = pcw_app_tx_pop(&s->app, &f);
    if (st != PCW_OK) {
        return (int)st;
    }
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
    const pcw_ctrl_out_t *o = &s->app.out;
    out->out_valid = s->app.out_valid ? 1u : 0u;
    if (s->app.out_valid) {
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
