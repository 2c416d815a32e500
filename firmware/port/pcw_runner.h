/*
 * pcw_runner.h - the one port runner: what every port's main loop does with the application.
 *
 * The Linux process (pcw-fw), the SIL library and the board all call this, so the loop is
 * written once: bus status in, step, cycle time, TX out, watchdog. It reads nothing but what
 * pcw_app_step() returns (whether a control cycle ran, the period, when the next one is due);
 * it never diffs the application's counters. It calls the port through pcw_port.h only.
 *
 *     static pcw_runner_t runner;
 *     pcw_runner_init(&runner, PCW_CFG_TICK_US);          (the port's own loop period, 0 if none)
 *     rx ISR / reader:   pcw_app_rx_push(&app, &frame, pcw_port_time_us(port));
 *     each wake-up:      pcw_runner_cycle(&runner, port, &app, &report);
 *     socket writable:   pcw_runner_flush(&runner, port, &app);
 *     exit / brown-out:  pcw_runner_shutdown(&runner, port, &app);
 *
 * Watchdog policy (pcw_runner_cycle): the port's watchdog is fed only after a step returned OK,
 * and only while control cycles complete on schedule: in a step whose cycle ran, or in a
 * free-running step that came before the next cycle was overdue by more than the loop period. A
 * stuck loop, a failing step or control cycles that stop coming are not fed. In lockstep only
 * steps that ran a cycle feed it.
 */
#ifndef PCW_RUNNER_H
#define PCW_RUNNER_H

#include <stdbool.h>
#include <stdint.h>

#include "pcw/pcw_app.h"
#include "pcw_port.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    uint32_t loop_period_us; /* how often the port's loop wakes without traffic (0: event driven) */
    pcw_can_frame_t held;    /* popped, refused with PCW_ERR_BUSY: sent first next time */
    bool has_held;
    uint32_t steps;
    uint32_t ticks;
    uint32_t kicks;
    uint32_t tx_sent;
    uint32_t tx_busy;        /* sends refused with PCW_ERR_BUSY (the frame was kept) */
    uint32_t tx_unsendable;  /* frames dropped: controller stopped, bus-off or refused */
} pcw_runner_t;

/* What one pcw_runner_cycle() did. */
typedef struct {
    uint32_t steps;      /* pcw_app_step calls */
    uint32_t ticks;      /* control cycles that ran */
    bool kicked;         /* the watchdog was fed */
    uint32_t last_cycle_us; /* execution time of the last step that ran a cycle (0 if none) */
} pcw_runner_report_t;

void pcw_runner_init(pcw_runner_t *r, uint32_t loop_period_us);

/* Bus status of every controller -> pcw_app_step (repeated while frames wait, at most the RX ring
 * length times: lockstep runs one SimTick per step) -> cycle time of each step that ran a cycle
 * -> TX queue into pcw_port_can_send -> watchdog (policy above). *report may be NULL. Returns the
 * first failing status of pcw_app_step (the watchdog is then not fed). */
pcw_status_t pcw_runner_cycle(pcw_runner_t *r, pcw_port_t *port, pcw_app_t *app,
                              pcw_runner_report_t *report);

/* Send what waits (the held frame, then the TX queue) until the port reports BUSY. */
void pcw_runner_flush(pcw_runner_t *r, pcw_port_t *port, pcw_app_t *app);

/* Whether a frame is held back after a BUSY send (e.g. to poll for POLLOUT). */
bool pcw_runner_tx_pending(const pcw_runner_t *r);

/* The exit path: pcw_app_shutdown (zero-torque DriveCmd frames) and a flush. PCW_ERR_BUSY while
 * frames are still waiting: call pcw_runner_flush again when the port can send. */
pcw_status_t pcw_runner_shutdown(pcw_runner_t *r, pcw_port_t *port, pcw_app_t *app);

#ifdef __cplusplus
}
#endif

#endif /* PCW_RUNNER_H */
