/*
 * pcw_runner.c - the one port runner (see pcw_runner.h).
 */
#include "pcw_runner.h"

#include <stddef.h>
#include <string.h>

void pcw_runner_init(pcw_runner_t *r, uint32_t loop_period_us)
{
    if (r == NULL) {
        return;
    }
    memset(r, 0, sizeof *r);
    r->loop_period_us = loop_period_us;
}

bool pcw_runner_tx_pending(const pcw_runner_t *r)
{
    return r != NULL && r->has_held;
}

void pcw_runner_flush(pcw_runner_t *r, pcw_port_t *port, pcw_app_t *app)
{
    if (r == NULL || app == NULL) {
        return;
    }
    for (;;) {
        if (!r->has_held) {
            if (pcw_app_tx_pop(app, &r->held) != PCW_OK) {
                return;
            }
            r->has_held = true;
        }
        const pcw_status_t st = pcw_port_can_send(port, &r->held);
        if (st == PCW_ERR_BUSY) {
            r->tx_busy++;
            return; /* kept: the application's order is the bus order */
        }
        /* Sent, or unsendable (stopped, bus-off): either way the frame is done. A torque
         * command must never go out late. */
        if (st == PCW_OK) {
            r->tx_sent++;
        } else {
            r->tx_unsendable++;
        }
        r->has_held = false;
    }
}

static uint32_t elapsed_us(uint64_t t0, uint64_t t1)
{
    const uint64_t d = t1 >= t0 ? t1 - t0 : 0u;
    return d > UINT32_MAX ? UINT32_MAX : (uint32_t)d;
}

pcw_status_t pcw_runner_cycle(pcw_runner_t *r, pcw_port_t *port, pcw_app_t *app,
                              pcw_runner_report_t *report)
{
    if (r == NULL || app == NULL) {
        return PCW_ERR_ARG;
    }
    pcw_runner_report_t rep = {0u, 0u, false, 0u};
    for (uint8_t bus = 0; bus < PCW_CAN_BUSES; bus++) {
        pcw_can_status_t st;
        if (pcw_port_can_status(port, bus, &st) == PCW_OK) {
            (void)pcw_app_set_bus_status(app, bus, &st);
        }
    }
    pcw_status_t rc = PCW_OK;
    bool on_schedule = false;
    /* Step until the ring is empty (lockstep: one SimTick per step); always at least once, which
     * runs a free-running cycle that is due. */
    for (uint32_t n = 0; n <= PCW_CFG_APP_RX_RING_LEN; n++) {
        const uint64_t t0 = pcw_port_time_us(port);
        pcw_app_step_result_t res;
        rc = pcw_app_step(app, t0, &res);
        if (rc != PCW_OK) {
            break;
        }
        rep.steps++;
        if (res.tick_ran) {
            rep.ticks++;
            rep.last_cycle_us = elapsed_us(t0, pcw_port_time_us(port));
            (void)pcw_app_report_cycle_time(app, rep.last_cycle_us);
            on_schedule = true;
        } else if (res.next_tick_us != 0u &&
                   t0 <= res.next_tick_us + (uint64_t)r->loop_period_us) {
            on_schedule = true; /* free-running: the next cycle is not overdue */
        }
        pcw_runner_flush(r, port, app);
        if (res.rx_pending == 0u) {
            break;
        }
    }
    if (rc == PCW_OK && on_schedule) {
        pcw_port_watchdog_kick(port);
        rep.kicked = true;
        r->kicks++;
    }
    r->steps += rep.steps;
    r->ticks += rep.ticks;
    if (report != NULL) {
        *report = rep;
    }
    return rc;
}

pcw_status_t pcw_runner_shutdown(pcw_runner_t *r, pcw_port_t *port, pcw_app_t *app)
{
    if (r == NULL || app == NULL) {
        return PCW_ERR_ARG;
    }
    const pcw_status_t st = pcw_app_shutdown(app);
    pcw_runner_flush(r, port, app);
    return (st == PCW_OK && !r->has_held) ? PCW_OK : PCW_ERR_BUSY;
}
