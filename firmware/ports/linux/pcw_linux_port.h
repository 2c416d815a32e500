/*
 * pcw_linux_port.h - the Linux port's own set-up calls (the contract itself is pcw_port.h).
 */
#ifndef PCW_LINUX_PORT_H
#define PCW_LINUX_PORT_H

#include <stdint.h>

#include "pcw/pcw_can_types.h"
#include "pcw/pcw_types.h"

/* Open a non-blocking CAN_RAW socket on ifname with every error class enabled
 * (CAN_RAW_ERR_FILTER = CAN_ERR_MASK). PCW_ERR_NOT_READY (errno kept) if the interface or PF_CAN
 * is missing; PCW_ERR_ARG for a NULL or too long name. */
pcw_status_t pcw_linux_port_open(const char *ifname);
void pcw_linux_port_close(void);
/* The socket, for poll(). -1 when closed. */
int pcw_linux_port_fd(void);

/* Read one frame without blocking. PCW_OK: *frame holds a data frame; PCW_ERR_BUSY: an error
 * frame was read and folded into the port's CAN status (*frame untouched);
 * PCW_ERR_NOT_READY: nothing to read (EAGAIN) or a read error (errno kept). */
pcw_status_t pcw_linux_port_read(pcw_can_frame_t *frame);

/* Frames written, refused with EAGAIN/ENOBUFS, and error frames seen. */
typedef struct {
    uint64_t tx_frames;
    uint64_t tx_busy;
    uint64_t rx_frames;
    uint64_t err_frames;
} pcw_linux_port_stats_t;
void pcw_linux_port_stats(pcw_linux_port_stats_t *out);

#endif /* PCW_LINUX_PORT_H */
