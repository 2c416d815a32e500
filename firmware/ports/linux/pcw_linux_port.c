/*
 * pcw_linux_port.c - pcw_port.h on Linux: SocketCAN raw socket, CLOCK_MONOTONIC.
 *
 * References: Linux Documentation/networking/can.rst (CAN_RAW sockets, error frames, the
 * CAN_RAW_ERR_FILTER option), include/uapi/linux/can.h, can/raw.h, can/error.h.
 *
 * Assumptions and limitations:
 * - One process, one thread: the reader and pcw_app_step() run in the same poll() loop, so the
 *   critical section is a no-op (nesting is still counted, to catch unbalanced use).
 * - Classic CAN only (struct can_frame, 8 bytes); CAN FD frames are not enabled on the socket.
 * - TX: write() on a non-blocking socket returns EAGAIN/ENOBUFS when the qdisc or the driver
 *   queue is full; that is reported as PCW_ERR_BUSY and the caller keeps the frame.
 * - vcan has no error counters and generates no error frames: the status stays error-active.
 * - The watchdog kick only counts (there is no hardware watchdog; systemd's WatchdogSec= could be
 *   wired here).
 * State is the caller's pcw_port_t (pcw-fw keeps one); the application and the core keep none.
 */
#include "pcw_linux_port.h"

#include <errno.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "pcw_linux_canerr.h"
#include "pcw_port.h"

static pcw_status_t open_socket(const char *ifname, int *out);

pcw_status_t pcw_linux_port_open(pcw_port_t *port, const char *ifname)
{
    if (port == NULL) {
        return PCW_ERR_ARG;
    }
    memset(port, 0, sizeof *port);
    for (uint8_t b = 0; b < PCW_CAN_BUSES; b++) {
        port->fd[b] = -1;
        (void)pcw_linux_canerr_reset(&port->status[b]);
        port->status[b].state = PCW_CAN_STATE_STOPPED;
    }
    return pcw_linux_port_open_bus(port, 0u, ifname);
}

pcw_status_t pcw_linux_port_open_bus(pcw_port_t *port, uint8_t bus, const char *ifname)
{
    if (port == NULL || bus >= PCW_CAN_BUSES) {
        return PCW_ERR_ARG;
    }
    int fd = -1;
    const pcw_status_t st = open_socket(ifname, &fd);
    if (st != PCW_OK) {
        return st;
    }
    port->fd[bus] = fd;
    (void)pcw_linux_canerr_reset(&port->status[bus]);
    return PCW_OK;
}

static pcw_status_t open_socket(const char *ifname, int *out)
{
    if (ifname == NULL || strlen(ifname) >= IFNAMSIZ) {
        return PCW_ERR_ARG;
    }
    const int fd = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (fd < 0) {
        return PCW_ERR_NOT_READY;
    }
    const can_err_mask_t err_mask = CAN_ERR_MASK; /* every error class */
    if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) < 0) {
        const int e = errno;
        close(fd);
        errno = e;
        return PCW_ERR_NOT_READY;
    }
    struct ifreq ifr;
    memset(&ifr, 0, sizeof ifr);
    memcpy(ifr.ifr_name, ifname, strlen(ifname) + 1u);
    if (ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
        const int e = errno;
        close(fd);
        errno = e;
        return PCW_ERR_NOT_READY;
    }
    struct sockaddr_can addr;
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (bind(fd, (struct sockaddr *)&addr, sizeof addr) < 0) {
        const int e = errno;
        close(fd);
        errno = e;
        return PCW_ERR_NOT_READY;
    }
    *out = fd;
    return PCW_OK;
}

void pcw_linux_port_close(pcw_port_t *port)
{
    if (port == NULL) {
        return;
    }
    for (uint8_t b = 0; b < PCW_CAN_BUSES; b++) {
        if (port->fd[b] >= 0) {
            close(port->fd[b]);
        }
        port->fd[b] = -1;
        port->status[b].state = PCW_CAN_STATE_STOPPED;
    }
}

int pcw_linux_port_fd(const pcw_port_t *port)
{
    return pcw_linux_port_bus_fd(port, 0u);
}

int pcw_linux_port_bus_fd(const pcw_port_t *port, uint8_t bus)
{
    return (port == NULL || bus >= PCW_CAN_BUSES) ? -1 : port->fd[bus];
}

pcw_status_t pcw_linux_port_read(pcw_port_t *port, pcw_can_frame_t *frame)
{
    return pcw_linux_port_read_bus(port, 0u, frame);
}

pcw_status_t pcw_linux_port_read_bus(pcw_port_t *port, uint8_t bus, pcw_can_frame_t *frame)
{
    if (port == NULL || frame == NULL || bus >= PCW_CAN_BUSES || port->fd[bus] < 0) {
        return PCW_ERR_ARG;
    }
    struct can_frame cf;
    const ssize_t n = read(port->fd[bus], &cf, sizeof cf);
    if (n != (ssize_t)sizeof cf) {
        return PCW_ERR_NOT_READY;
    }
    if ((cf.can_id & CAN_ERR_FLAG) != 0u) {
        port->stats.err_frames++;
        (void)pcw_linux_canerr_apply(&port->status[bus], cf.can_id, cf.data);
        return PCW_ERR_BUSY;
    }
    port->stats.rx_frames++;
    memset(frame, 0, sizeof *frame);
    frame->bus = bus;
    if ((cf.can_id & CAN_EFF_FLAG) != 0u) {
        frame->id = cf.can_id & CAN_EFF_MASK;
        frame->flags |= PCW_CAN_FLAG_EXT;
    } else {
        frame->id = cf.can_id & CAN_SFF_MASK;
    }
    if ((cf.can_id & CAN_RTR_FLAG) != 0u) {
        frame->flags |= PCW_CAN_FLAG_RTR;
    }
    frame->len = cf.len > CAN_MAX_DLEN ? (uint8_t)CAN_MAX_DLEN : cf.len;
    memcpy(frame->data, cf.data, frame->len);
    return PCW_OK;
}

void pcw_linux_port_stats(const pcw_port_t *port, pcw_linux_port_stats_t *out)
{
    if (port != NULL && out != NULL) {
        *out = port->stats;
    }
}

/* ---------------------------------------------------------------- pcw_port.h ------------- */

uint64_t pcw_port_time_us(pcw_port_t *port)
{
    (void)port; /* CLOCK_MONOTONIC is the process's, not the socket's */
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

pcw_status_t pcw_port_can_send(pcw_port_t *port, const pcw_can_frame_t *frame)
{
    if (port == NULL || frame == NULL || frame->len > CAN_MAX_DLEN || frame->bus >= PCW_CAN_BUSES) {
        return PCW_ERR_ARG;
    }
    const uint8_t bus = frame->bus;
    if (port->fd[bus] < 0 || port->status[bus].state == PCW_CAN_STATE_BUS_OFF) {
        return PCW_ERR_NOT_READY;
    }
    struct can_frame cf;
    memset(&cf, 0, sizeof cf);
    cf.can_id = frame->id & CAN_SFF_MASK;
    if ((frame->flags & PCW_CAN_FLAG_EXT) != 0u) {
        cf.can_id = (frame->id & CAN_EFF_MASK) | CAN_EFF_FLAG;
    }
    cf.len = frame->len;
    memcpy(cf.data, frame->data, frame->len);
    const ssize_t n = write(port->fd[bus], &cf, sizeof cf);
    if (n == (ssize_t)sizeof cf) {
        port->stats.tx_frames++;
        return PCW_OK;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
        port->stats.tx_busy++;
        return PCW_ERR_BUSY;
    }
    port->status[bus].tx_overruns++;
    return PCW_ERR_NOT_READY;
}

pcw_status_t pcw_port_can_status(pcw_port_t *port, uint8_t bus, pcw_can_status_t *status)
{
    if (port == NULL || status == NULL || bus >= PCW_CAN_BUSES) {
        return PCW_ERR_ARG;
    }
    *status = port->status[bus];
    return PCW_OK;
}

void pcw_port_critical_enter(pcw_port_t *port)
{
    if (port != NULL) {
        port->critical_depth++;
    }
}

void pcw_port_critical_exit(pcw_port_t *port)
{
    if (port != NULL && port->critical_depth > 0) {
        port->critical_depth--;
    }
}

void pcw_port_watchdog_kick(pcw_port_t *port)
{
    if (port != NULL) {
        port->watchdog_kicks++;
    }
}
