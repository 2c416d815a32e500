/*
 * pcw_fw_main.c - pcw-fw: the controller firmware as a Linux process on SocketCAN.
 *
 *     pcw-fw --can vcan0 [--drive-can vcan1] [--lockstep] [--period-us N] [--host-timeout-ms N]
 *            [--verbose]
 *
 * With --drive-can the drives are four CiA 402 (CANopen) drives on that second interface
 * (firmware/app/include/pcw/pcw_cia402.h); without it, pcw's native drive protocol on --can.
 *
 * One thread, one poll() loop over three descriptors:
 *   - the CAN_RAW socket (non-blocking; error frames enabled and folded into the bus status,
 *     which goes into CtrlDiag and is logged on every state change),
 *   - a timerfd on CLOCK_MONOTONIC: the control tick in real time (free-running mode), or a slow
 *     housekeeping tick in lockstep mode, where SimTick frames drive the control cycle,
 *   - a signalfd for SIGINT/SIGTERM: clean shutdown, zero-torque DriveCmd frames sent before exit.
 * Frames are pushed into the application's RX ring as they are read; after each batch the one
 * port runner (firmware/port/pcw_runner.h) passes the bus status, steps the application, reports
 * the cycle time, writes the TX queue out until the socket would block (the frame that did not
 * fit is kept and retried when poll() reports POLLOUT) and feeds the (counting) watchdog.
 *
 * Assumptions and limitations:
 * - Real-time behaviour is best effort (no SCHED_FIFO, no mlockall); a late tick is counted in
 *   CtrlDiag (CycleOverruns) and the schedule resynchronises instead of bursting.
 * - Every received ID is passed to the application (no kernel filter), so frames not meant for
 *   the controller are counted as UNKNOWN_ID rejects, as the protocol asks.
 * - Exit status: 0 after a signal, 1 on a usage error, 2 when the CAN interface cannot be opened.
 */
#include <errno.h>
#include <getopt.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/signalfd.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include "pcw/pcw_app.h"
#include "pcw_linux_canerr.h"
#include "pcw_linux_port.h"
#include "pcw_port.h"
#include "pcw_runner.h"

#define HOUSEKEEPING_US 10000u /* lockstep: timer only for bus status and TX retries */
#define SHUTDOWN_FLUSH_US 100000u

typedef struct {
    const char *ifname;
    const char *drive_ifname; /* NULL: native drives on ifname */
    bool lockstep;
    uint32_t period_us;
    uint32_t host_timeout_ms;
    bool verbose;
} options_t;

static void usage(FILE *out)
{
    fprintf(out,
            "usage: pcw-fw [--can IFACE] [--drive-can IFACE] [--lockstep] [--period-us N]\n"
            "              [--host-timeout-ms N] [--verbose] [--help] [--version]\n"
            "\n"
            "The pcw controller firmware as a Linux process on a SocketCAN interface.\n"
            "\n"
            "  --can IFACE          CAN interface (default vcan0)\n"
            "  --drive-can IFACE    CiA 402 (CANopen) drives on this second interface; without\n"
            "                       it the drives speak pcw's native protocol on --can\n"
            "  --lockstep           run the control cycle on SimTick frames (simulation) instead\n"
            "                       of the real-time clock; time advances one period per SimTick\n"
            "  --period-us N        control period in microseconds, 500..50000 (default 2000)\n"
            "  --host-timeout-ms N  host heartbeat watchdog, 10..10000 ms (default 250)\n"
            "  --verbose            log every frame rejection counter change once per second\n"
            "  --help               this text\n"
            "  --version            firmware and protocol version\n"
            "\n"
            "State changes and CAN bus state changes are logged to stderr. SIGINT/SIGTERM send\n"
            "zero-torque drive commands and exit 0.\n");
}

static bool parse_u32(const char *s, uint32_t lo, uint32_t hi, uint32_t *out)
{
    char *end = NULL;
    errno = 0;
    const unsigned long v = strtoul(s, &end, 10);
    if (errno != 0 || end == s || *end != '\0' || v < lo || v > hi) {
        return false;
    }
    *out = (uint32_t)v;
    return true;
}

static int parse_args(int argc, char **argv, options_t *o)
{
    static const struct option longopts[] = {
        {"can", required_argument, NULL, 'c'},
        {"drive-can", required_argument, NULL, 'd'},
        {"lockstep", no_argument, NULL, 'l'},
        {"period-us", required_argument, NULL, 'p'},
        {"host-timeout-ms", required_argument, NULL, 't'},
        {"verbose", no_argument, NULL, 'v'},
        {"help", no_argument, NULL, 'h'},
        {"version", no_argument, NULL, 'V'},
        {NULL, 0, NULL, 0},
    };
    o->ifname = "vcan0";
    o->drive_ifname = NULL;
    o->lockstep = false;
    o->period_us = 2000u;
    o->host_timeout_ms = 250u;
    o->verbose = false;
    int c;
    while ((c = getopt_long(argc, argv, "c:lp:t:vh", longopts, NULL)) != -1) {
        switch (c) {
        case 'c':
            o->ifname = optarg;
            break;
        case 'd':
            o->drive_ifname = optarg;
            break;
        case 'l':
            o->lockstep = true;
            break;
        case 'p':
            if (!parse_u32(optarg, 500u, 50000u, &o->period_us)) {
                fprintf(stderr, "pcw-fw: --period-us: expected 500..50000, got '%s'\n", optarg);
                return 1;
            }
            break;
        case 't':
            if (!parse_u32(optarg, 10u, 10000u, &o->host_timeout_ms)) {
                fprintf(stderr, "pcw-fw: --host-timeout-ms: expected 10..10000, got '%s'\n",
                        optarg);
                return 1;
            }
            break;
        case 'v':
            o->verbose = true;
            break;
        case 'h':
            usage(stdout);
            exit(0);
        case 'V':
            printf("pcw-fw %u.%u.%u, protocol %u\n", PCW_APP_FW_MAJOR, PCW_APP_FW_MINOR,
                   PCW_APP_FW_PATCH, (unsigned)PCW_PROTOCOL_VERSION);
            exit(0);
        default:
            usage(stderr);
            return 1;
        }
    }
    if (optind != argc) {
        fprintf(stderr, "pcw-fw: unexpected argument '%s'\n", argv[optind]);
        usage(stderr);
        return 1;
    }
    return 0;
}

static void log_changes(const char *ifname, pcw_port_t *port, const pcw_app_t *app,
                        pcw_app_state_t *last_state, pcw_app_fault_t *last_fault,
                        pcw_can_state_t *last_bus)
{
    pcw_app_info_t info;
    (void)pcw_app_get_info(app, &info);
    if (info.state != *last_state || info.fault != *last_fault) {
        fprintf(stderr, "pcw-fw: state %s -> %s, fault %s\n", pcw_app_state_str(*last_state),
                pcw_app_state_str(info.state), pcw_app_fault_str(info.fault));
        *last_state = info.state;
        *last_fault = info.fault;
    }
    pcw_can_status_t bus;
    (void)pcw_port_can_status(port, 0u, &bus);
    if (bus.state != *last_bus) {
        fprintf(stderr, "pcw-fw: CAN %s %s -> %s (TEC %u, REC %u, bus-off %u times)\n", ifname,
                pcw_linux_canerr_state_name(*last_bus), pcw_linux_canerr_state_name(bus.state),
                bus.tx_err_cnt, bus.rx_err_cnt, (unsigned)bus.bus_off_count);
        *last_bus = bus.state;
    }
}

static int arm_timer(int tfd, uint32_t period_us)
{
    struct itimerspec its;
    memset(&its, 0, sizeof its);
    its.it_interval.tv_sec = (time_t)(period_us / 1000000u);
    its.it_interval.tv_nsec = (long)(period_us % 1000000u) * 1000L;
    its.it_value = its.it_interval;
    return timerfd_settime(tfd, 0, &its, NULL);
}

int main(int argc, char **argv)
{
    options_t opt;
    if (parse_args(argc, argv, &opt) != 0) {
        return 1;
    }
    setvbuf(stderr, NULL, _IOLBF, 0);

    /* The application is large (planner, control state): static storage, never the stack. */
    static pcw_app_t app;
    pcw_app_cfg_t cfg;
    pcw_app_cfg_default(&cfg);
    cfg.lockstep = opt.lockstep;
    cfg.control_period_us = opt.period_us;
    cfg.host_timeout_us = opt.host_timeout_ms * 1000u;
    cfg.drives = opt.drive_ifname != NULL ? PCW_APP_DRIVES_CIA402 : PCW_APP_DRIVES_NATIVE;
    const char *why = NULL;
    if (pcw_app_cfg_validate(&cfg, &why) != PCW_OK) {
        fprintf(stderr, "pcw-fw: invalid configuration: %s\n", why != NULL ? why : "?");
        return 1;
    }
    if (pcw_app_init(&app, &cfg) != PCW_OK) {
        fprintf(stderr, "pcw-fw: application init failed\n");
        return 1;
    }
    static pcw_port_t port;
    if (pcw_linux_port_open(&port, opt.ifname) != PCW_OK) {
        fprintf(stderr, "pcw-fw: cannot open CAN interface %s: %s\n", opt.ifname,
                strerror(errno));
        return 2;
    }
    if (opt.drive_ifname != NULL &&
        pcw_linux_port_open_bus(&port, PCW_CAN_BUS_DRIVES, opt.drive_ifname) != PCW_OK) {
        fprintf(stderr, "pcw-fw: cannot open the drive bus %s: %s\n", opt.drive_ifname,
                strerror(errno));
        return 2;
    }

    sigset_t sigs;
    sigemptyset(&sigs);
    sigaddset(&sigs, SIGINT);
    sigaddset(&sigs, SIGTERM);
    if (sigprocmask(SIG_BLOCK, &sigs, NULL) != 0) {
        perror("pcw-fw: sigprocmask");
        return 1;
    }
    const int sfd = signalfd(-1, &sigs, SFD_NONBLOCK | SFD_CLOEXEC);
    const int tfd = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
    if (sfd < 0 || tfd < 0 || arm_timer(tfd, opt.lockstep ? HOUSEKEEPING_US : opt.period_us) != 0) {
        perror("pcw-fw: signalfd/timerfd");
        return 1;
    }

    fprintf(stderr, "pcw-fw %u.%u.%u protocol %u on %s: period %u us, host timeout %u ms, %s\n",
            PCW_APP_FW_MAJOR, PCW_APP_FW_MINOR, PCW_APP_FW_PATCH, (unsigned)PCW_PROTOCOL_VERSION,
            opt.ifname, opt.period_us, opt.host_timeout_ms,
            opt.lockstep ? "lockstep (SimTick)" : "real time");
    if (opt.drive_ifname != NULL) {
        fprintf(stderr, "pcw-fw: CiA 402 drives on %s\n", opt.drive_ifname);
    }

    pcw_runner_t runner;
    pcw_runner_init(&runner, opt.lockstep ? HOUSEKEEPING_US : opt.period_us);
    pcw_app_state_t last_state = PCW_APP_STATE_BOOT;
    pcw_app_fault_t last_fault = PCW_APP_FAULT_NONE;
    pcw_can_state_t last_bus = PCW_CAN_STATE_ERROR_ACTIVE;
    uint32_t last_rejects = 0u;
    uint64_t last_report_us = pcw_port_time_us(&port);
    int exit_code = 0;

    (void)pcw_runner_cycle(&runner, &port, &app, NULL); /* BOOT -> IDLE, first telemetry */
    fprintf(stderr, "pcw-fw: ready\n");

    for (;;) {
        const int dfd = pcw_linux_port_bus_fd(&port, PCW_CAN_BUS_DRIVES);
        struct pollfd pfd[4] = {
            {.fd = pcw_linux_port_fd(&port),
             .events = (short)(POLLIN | (pcw_runner_tx_pending(&runner) ? POLLOUT : 0))},
            {.fd = tfd, .events = POLLIN},
            {.fd = sfd, .events = POLLIN},
            {.fd = dfd, .events = POLLIN}, /* poll() ignores a negative fd */
        };
        if (poll(pfd, 4, -1) < 0) {
            if (errno == EINTR) {
                continue;
            }
            perror("pcw-fw: poll");
            exit_code = 1;
            break;
        }
        if ((pfd[2].revents & POLLIN) != 0) {
            struct signalfd_siginfo si;
            if (read(sfd, &si, sizeof si) == (ssize_t)sizeof si) {
                fprintf(stderr, "pcw-fw: %s, shutting down\n", strsignal((int)si.ssi_signo));
            }
            break;
        }
        if ((pfd[1].revents & POLLIN) != 0) {
            uint64_t expirations = 0;
            (void)read(tfd, &expirations, sizeof expirations);
        }
        if ((pfd[0].revents & (POLLERR | POLLHUP | POLLNVAL)) != 0) {
            fprintf(stderr, "pcw-fw: CAN socket error on %s\n", opt.ifname);
            exit_code = 2;
            break;
        }
        /* Read everything available; run the loop whenever the ring is half full so a burst of
         * frames is never dropped for want of draining. */
        pcw_can_frame_t f;
        for (uint8_t bus = 0; bus < PCW_CAN_BUSES; bus++) {
            if (pcw_linux_port_bus_fd(&port, bus) < 0) {
                continue;
            }
            for (;;) {
                const pcw_status_t st = pcw_linux_port_read_bus(&port, bus, &f);
                if (st == PCW_ERR_NOT_READY || st == PCW_ERR_ARG) {
                    break;
                }
                if (st == PCW_OK) {
                    (void)pcw_app_rx_push(&app, &f, pcw_port_time_us(&port));
                }
                if (pcw_app_rx_pending(&app) >= PCW_CFG_APP_RX_RING_LEN / 2u) {
                    (void)pcw_runner_cycle(&runner, &port, &app, NULL);
                }
            }
        }
        (void)pcw_runner_cycle(&runner, &port, &app, NULL);

        log_changes(opt.ifname, &port, &app, &last_state, &last_fault, &last_bus);
        const uint64_t now = pcw_port_time_us(&port);
        if (opt.verbose && now - last_report_us >= 1000000u) {
            pcw_app_counters_t c;
            (void)pcw_app_get_counters(&app, &c);
            if (c.rx_rejects != last_rejects) {
                fprintf(stderr,
                        "pcw-fw: rejects %u (crc %u, counter %u, length %u, id %u, range %u, "
                        "nonfinite %u, state %u), counter jumps %u\n",
                        c.rx_rejects, c.rejects[PCW_APP_REJ_BAD_CRC],
                        c.rejects[PCW_APP_REJ_BAD_COUNTER], c.rejects[PCW_APP_REJ_BAD_LENGTH],
                        c.rejects[PCW_APP_REJ_UNKNOWN_ID], c.rejects[PCW_APP_REJ_OUT_OF_RANGE],
                        c.rejects[PCW_APP_REJ_NONFINITE], c.rejects[PCW_APP_REJ_NOT_ALLOWED],
                        c.counter_jumps);
                last_rejects = c.rx_rejects;
            }
            last_report_us = now;
        }
    }

    /* Zero torque to the drives, then leave: retry a busy socket for a short while. */
    const uint64_t deadline = pcw_port_time_us(&port) + SHUTDOWN_FLUSH_US;
    pcw_status_t down = pcw_runner_shutdown(&runner, &port, &app);
    while (down != PCW_OK && pcw_port_time_us(&port) < deadline) {
        struct pollfd p = {.fd = pcw_linux_port_fd(&port), .events = POLLOUT};
        (void)poll(&p, 1, 5);
        down = pcw_runner_shutdown(&runner, &port, &app); /* queues the zero torque again */
    }
    if (down != PCW_OK) {
        fprintf(stderr, "pcw-fw: could not send the zero-torque frames before exit\n");
    } else {
        fprintf(stderr, "pcw-fw: zero torque sent, exit\n");
    }
    pcw_linux_port_close(&port);
    close(tfd);
    close(sfd);
    return exit_code;
}
