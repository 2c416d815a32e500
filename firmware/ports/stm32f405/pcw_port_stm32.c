/*
 * pcw_port_stm32.c - firmware/port/pcw_port.h for the STM32F405 board.
 *
 * The board has one clock, one watchdog and two CAN controllers (CAN1 = bus 0, the protocol;
 * CAN2 = bus 1, the drive bus of CiA 402 drives), so its pcw_port_t carries nothing: the drivers
 * keep their own state (pcw_stm32_*.c).
 *
 * Status mapping of pcw_port_can_send (the contract's names -> pcw_status_t):
 * queued -> PCW_OK, TX queue full -> PCW_ERR_BUSY, stopped or bus-off -> PCW_ERR_NOT_READY,
 * bad frame or bus -> PCW_ERR_ARG.
 */
#include "pcw_port.h"
#include "pcw_stm32.h"

struct pcw_port {
    uint32_t kicks;
};

static pcw_port_t s_port;

pcw_port_t *pcw_stm32_port(void)
{
    return &s_port;
}

uint64_t pcw_port_time_us(pcw_port_t *port)
{
    (void)port;
    return pcw_stm32_time_us();
}

pcw_status_t pcw_port_can_send(pcw_port_t *port, const pcw_can_frame_t *frame)
{
    (void)port;
    if (frame == NULL || frame->bus >= PCW_STM32_CAN_CONTROLLERS) {
        return PCW_ERR_ARG;
    }
    return pcw_stm32_can_send(frame);
}

pcw_status_t pcw_port_can_status(pcw_port_t *port, uint8_t bus, pcw_can_status_t *status)
{
    (void)port;
    return pcw_stm32_can_status(bus, status);
}

void pcw_port_critical_enter(pcw_port_t *port)
{
    (void)port;
    pcw_stm32_critical_enter();
}

void pcw_port_critical_exit(pcw_port_t *port)
{
    (void)port;
    pcw_stm32_critical_exit();
}

void pcw_port_watchdog_kick(pcw_port_t *port)
{
    port->kicks++;
    pcw_stm32_iwdg_kick();
}
