/*
 * pcw_port.h - the one contract a port implements (in the spirit of FreeRTOS's portable.h).
 *
 * The control core (firmware/core) and the CAN application (firmware/app) are pure: they never
 * include this header and never call these functions. The port runner (pcw_runner.h) is their
 * only caller; a port's main loop calls the runner:
 *
 *     CAN RX (ISR or reader)  -> pcw_app_rx_push(app, &frame, pcw_port_time_us(port))
 *     main loop               -> pcw_runner_cycle(&runner, port, app)
 *                                (bus status, step, cycle time, TX, watchdog: pcw_runner.c)
 *
 * Every function takes the port's context, `pcw_port_t`, which each port defines for itself: the
 * board and pcw-fw have one (a static), the SIL library one per simulated controller. A CAN
 * controller is named by its index (pcw_can_frame_t.bus, PCW_CAN_BUSES): 0 is the protocol bus;
 * a second one (CANopen drives, issue 15) is the next index on the same contract.
 *
 * Ports: firmware/ports/linux (pcw-fw on SocketCAN), firmware/ports/sil (in-process shared library),
 * firmware/ports/stm32f405 (bxCAN on the board). A port is selected by the build's source list and
 * include path, never by #ifdef in the core or the application. The runner links against the
 * port's functions directly (no function pointers: the stack analysis of the board image needs
 * every call edge).
 */
#ifndef PCW_PORT_H
#define PCW_PORT_H

#include <stdint.h>

#include "pcw/pcw_can_types.h"
#include "pcw/pcw_status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The port's own state; each port defines struct pcw_port. */
typedef struct pcw_port pcw_port_t;

/*
 * Monotonic time in microseconds since an arbitrary origin. Never goes backwards and does not wrap
 * in the lifetime of the device (64 bits; a 32-bit hardware timer is extended by the port).
 */
uint64_t pcw_port_time_us(pcw_port_t *port);

/*
 * Queue one frame for transmission on controller frame->bus without blocking.
 * Returns PCW_OK when queued, PCW_ERR_BUSY when the controller's TX queue is full
 * (the caller keeps the frame and retries later), PCW_ERR_NOT_READY when the controller is stopped
 * or bus-off, PCW_ERR_ARG for a NULL frame, a length above 8 or a bus the port does not have.
 */
pcw_status_t pcw_port_can_send(pcw_port_t *port, const pcw_can_frame_t *frame);

/*
 * Read controller `bus`'s state, error counters and statistics into *status.
 * Returns PCW_OK, or PCW_ERR_ARG for a NULL pointer or a bus the port does not have.
 */
pcw_status_t pcw_port_can_status(pcw_port_t *port, uint8_t bus, pcw_can_status_t *status);

/*
 * Critical section around data shared with interrupt context (the application's RX ring is
 * lock-free single-producer/single-consumer and needs none; this is for the port's own state).
 * Nests: every enter is matched by one exit.
 */
void pcw_port_critical_enter(pcw_port_t *port);
void pcw_port_critical_exit(pcw_port_t *port);

/* Feed the watchdog. Called by the runner only after a completed step, never from a timer
 * interrupt. */
void pcw_port_watchdog_kick(pcw_port_t *port);

#ifdef __cplusplus
}
#endif

#endif /* PCW_PORT_H */
