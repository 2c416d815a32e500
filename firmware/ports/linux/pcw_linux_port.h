/*
 * pcw_linux_port.h - the Linux port: its context and set-up calls (the contract is pcw_port.h).
 */
#ifndef PCW_LINUX_PORT_H
#define PCW_LINUX_PORT_H

#include <stdint.h>

#include "pcw/pcw_can_types.h"
#include "pcw/pcw_status.h"
#include "pcw_port.h"

/* Frames written, refused with EAGAIN/ENOBUFS, and error frames seen. */
typedef struct {
    uint64_t tx_frames;
    uint64_t tx_busy;
    uint64_t rx_frames;
    uint64_t err_frames;
} pcw_linux_port_stats_t;

/* The port's context (one per process). One CAN_RAW socket per controller: fd[0] the protocol
 * bus, fd[1] the drive bus of CiA 402 drives (-1 when pcw-fw runs the native drives). */
struct pcw_port {
    int fd[PCW_CAN_BUSES];
    int critical_depth;
    uint64_t watchdog_kicks;
    pcw_can_status_t status[PCW_CAN_BUSES];
    pcw_linux_port_stats_t stats;
};

/* Open a non-blocking CAN_RAW socket on ifname with every error class enabled
 * (CAN_RAW_ERR_FILTER = CAN_ERR_MASK). PCW_ERR_NOT_READY (errno kept) if the interface or PF_CAN
 * is missing; PCW_ERR_ARG for a NULL port or name, or a too long name. */
pcw_status_t pcw_linux_port_open(pcw_port_t *port, const char *ifname);
/* Open the drive bus (bus 1) on a second interface, after pcw_linux_port_open. */
pcw_status_t pcw_linux_port_open_bus(pcw_port_t *port, uint8_t bus, const char *ifname);
void pcw_linux_port_close(pcw_port_t *port);
/* The socket of bus 0, for poll(). -1 when closed. */
int pcw_linux_port_fd(const pcw_port_t *port);
/* The socket of a bus, -1 when not open. */
int pcw_linux_port_bus_fd(const pcw_port_t *port, uint8_t bus);

/* Read one frame of bus 0 without blocking. PCW_OK: *frame holds a data frame (bus 0);
 * PCW_ERR_BUSY: an error frame was read and folded into the port's CAN status (*frame untouched);
 * PCW_ERR_NOT_READY: nothing to read (EAGAIN) or a read error (errno kept). */
pcw_status_t pcw_linux_port_read(pcw_port_t *port, pcw_can_frame_t *frame);
/* The same on a given bus (frame->bus set). */
pcw_status_t pcw_linux_port_read_bus(pcw_port_t *port, uint8_t bus, pcw_can_frame_t *frame);

void pcw_linux_port_stats(const pcw_port_t *port, pcw_linux_port_stats_t *out);

#endif /* PCW_LINUX_PORT_H */
