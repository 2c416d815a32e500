/*
 * pcw_port.h - the one contract a port implements (in the spirit of FreeRTOS's portable.h).
 *
 * The control core (firmware/core) and the CAN application (firmware/app) are pure: they never
 * include this header and never call these functions. A port's main loop is the only caller:
 *
 *     CAN RX (ISR or reader)  -> pcw_app_rx_push(app, &frame, pcw_port_time_us())
 *     control tick            -> pcw_app_set_bus_status(app, &st)   (st from pcw_port_can_status)
 *                                pcw_app_step(app, pcw_port_time_us())
 *                                while (pcw_app_tx_pop(app, &f) == PCW_OK)
 *                                    pcw_port_can_send(&f)          (keep f on PCW_ERR_BUSY)
 *                                pcw_port_watchdog_kick()           (only after a completed step)
 *
 * Ports: firmware/ports/linux (pcw-fw on SocketCAN), firmware/ports/sil (in-process shared library),
 * firmware/ports/stm32f405 (bxCAN on the board). A port is selected by the build's source list and
 * include path, never by #ifdef in the core or the application.
 */
#ifndef PCW_PORT_H
#define PCW_PORT_H

#include <stdint.h>

#include "pcw/pcw_can_types.h"
#include "pcw/pcw_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/*
 * Monotonic time in microseconds since an arbitrary origin. Never goes backwards and does not wrap
 * in the lifetime of the device (64 bits; a 32-bit hardware timer is extended by the port).
 */
uint64_t pcw_port_time_us(void);

/*
 * Queue one frame for transmission without blocking.
 * Returns PCW_OK when queued, PCW_ERR_BUSY when the controller's TX queue is full
 * (the caller keeps the frame and retries later), PCW_ERR_NOT_READY when the controller is stopped
 * or bus-off, PCW_ERR_ARG for a NULL frame or a length above 8.
 */
pcw_status_t pcw_port_can_send(const pcw_can_frame_t *frame);

/*
 * Read the controller's state, error counters and statistics into *status.
 * Returns PCW_OK, or PCW_ERR_ARG for a NULL pointer.
 */
pcw_status_t pcw_port_can_status(pcw_can_status_t *status);

/*
 * Critical section around data shared with interrupt context (the application's RX ring is
 * lock-free single-producer/single-consumer and needs none; this is for the port's own state).
 * Nests: every enter is matched by one exit.
 */
void pcw_port_critical_enter(void);
void pcw_port_critical_exit(void);

/* Feed the watchdog. Called once per completed control step, never from a timer interrupt. */
void pcw_port_watchdog_kick(void);

#ifdef __cplusplus
}
#endif

#endif /* PCW_PORT_H */
