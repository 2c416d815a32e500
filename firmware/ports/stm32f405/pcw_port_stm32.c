/*
 * pcw_port_stm32.c - firmware/port/pcw_port.h for the STM32F405 board.
 *
 * Status mapping of pcw_port_can_send (the contract's names -> the core's pcw_status_t):
 * queued -> PCW_OK, TX queue full -> PCW_ERR_BUSY, stopped or bus-off -> PCW_ERR_NOT_READY,
 * bad frame -> PCW_ERR_ARG.
 */
#include "pcw_port.h"
#include "pcw_stm32.h"

uint64_t pcw_port_time_us(void)
{
    return pcw_stm32_time_us();
}

pcw_status_t pcw_port_can_send(const pcw_can_frame_t *frame)
{
    return pcw_stm32_can_send(frame);
}

pcw_status_t pcw_port_can_status(pcw_can_status_t *status)
{
    return pcw_stm32_can_status(status);
}

void pcw_port_critical_enter(void)
{
    pcw_stm32_critical_enter();
}

void pcw_port_critical_exit(void)
{
    pcw_stm32_critical_exit();
}

void pcw_port_watchdog_kick(void)
{
    pcw_stm32_iwdg_kick();
}
