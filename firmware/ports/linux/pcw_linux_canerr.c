/*
 * pcw_linux_canerr.c - decode SocketCAN error frames into the port-neutral CAN status.
 *
 * Reference: Linux include/uapi/linux/can/error.h and Documentation/networking/can.rst
 * ("Network Problem Notifications"). Error frames arrive on a CAN_RAW socket only when
 * CAN_RAW_ERR_FILTER selects their classes (pcw-fw asks for all of them).
 *
 * Assumptions and limitations:
 * - vcan never generates error frames; on vcan the status stays error-active with zero counters.
 * - Not every driver fills data[6]/data[7]; they are trusted only when CAN_ERR_CNT is set.
 * - The state is the kernel's last notification: CAN_ERR_CRTL warning/passive bits raise it,
 *   CAN_ERR_CRTL_ACTIVE and CAN_ERR_RESTARTED lower it, CAN_ERR_BUSOFF sets bus-off.
 */
#include "pcw_linux_canerr.h"

#include <linux/can.h>
#include <linux/can/error.h>
#include <stddef.h>

pcw_status_t pcw_linux_canerr_reset(pcw_can_status_t *status)
{
    if (status == NULL) {
        return PCW_ERR_ARG;
    }
    *status = (pcw_can_status_t){0};
    status->state = PCW_CAN_STATE_ERROR_ACTIVE;
    return PCW_OK;
}

/* The state the two error counters imply (ISO 11898-1 thresholds). */
static pcw_can_state_t state_from_counters(uint8_t tec, uint8_t rec)
{
    if (tec >= CAN_ERROR_PASSIVE_THRESHOLD || rec >= CAN_ERROR_PASSIVE_THRESHOLD) {
        return PCW_CAN_STATE_ERROR_PASSIVE;
    }
    if (tec >= CAN_ERROR_WARNING_THRESHOLD || rec >= CAN_ERROR_WARNING_THRESHOLD) {
        return PCW_CAN_STATE_ERROR_WARNING;
    }
    return PCW_CAN_STATE_ERROR_ACTIVE;
}

pcw_status_t pcw_linux_canerr_apply(pcw_can_status_t *status, uint32_t can_id,
                                    const uint8_t data[8])
{
    if (status == NULL || data == NULL || (can_id & CAN_ERR_FLAG) == 0u) {
        return PCW_ERR_ARG;
    }
    const uint32_t cls = can_id & CAN_ERR_MASK;

    if ((cls & CAN_ERR_CRTL) != 0u) {
        const uint8_t c = data[1];
        if ((c & CAN_ERR_CRTL_RX_OVERFLOW) != 0u) {
            status->rx_overruns++;
        }
        if ((c & CAN_ERR_CRTL_TX_OVERFLOW) != 0u) {
            status->tx_overruns++;
        }
        if ((c & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) != 0u) {
            status->state = PCW_CAN_STATE_ERROR_PASSIVE;
        } else if ((c & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) != 0u) {
            status->state = PCW_CAN_STATE_ERROR_WARNING;
        } else if ((c & CAN_ERR_CRTL_ACTIVE) != 0u) {
            status->state = PCW_CAN_STATE_ERROR_ACTIVE;
        }
    }
    if ((cls & CAN_ERR_PROT) != 0u) {
        const uint8_t type = data[2];
        const uint8_t loc = data[3];
        if ((type & (CAN_ERR_PROT_BIT | CAN_ERR_PROT_BIT0 | CAN_ERR_PROT_BIT1)) != 0u) {
            status->bit_errors++;
        }
        if ((type & CAN_ERR_PROT_FORM) != 0u) {
            status->form_errors++;
        }
        if ((type & CAN_ERR_PROT_STUFF) != 0u) {
            status->stuff_errors++;
        }
        if (loc == CAN_ERR_PROT_LOC_CRC_SEQ || loc == CAN_ERR_PROT_LOC_CRC_DEL) {
            status->crc_errors++;
        }
    }
    if ((cls & CAN_ERR_ACK) != 0u) {
        status->ack_errors++;
    }
    if ((cls & CAN_ERR_CNT) != 0u) {
        status->tx_err_cnt = data[6];
        status->rx_err_cnt = data[7];
        /* Counters are the better witness than a missed class bit, except in bus-off. */
        if (status->state != PCW_CAN_STATE_BUS_OFF && (cls & CAN_ERR_BUSOFF) == 0u) {
            status->state = state_from_counters(data[6], data[7]);
        }
    }
    if ((cls & CAN_ERR_RESTARTED) != 0u) {
        status->state = PCW_CAN_STATE_ERROR_ACTIVE;
        status->tx_err_cnt = 0u;
        status->rx_err_cnt = 0u;
    }
    if ((cls & CAN_ERR_BUSOFF) != 0u) {
        if (status->state != PCW_CAN_STATE_BUS_OFF) {
            status->bus_off_count++;
        }
        status->state = PCW_CAN_STATE_BUS_OFF;
    }
    return PCW_OK;
}

const char *pcw_linux_canerr_state_name(pcw_can_state_t state)
{
    switch (state) {
    case PCW_CAN_STATE_ERROR_ACTIVE:
        return "error-active";
    case PCW_CAN_STATE_ERROR_WARNING:
        return "error-warning";
    case PCW_CAN_STATE_ERROR_PASSIVE:
        return "error-passive";
    case PCW_CAN_STATE_BUS_OFF:
        return "bus-off";
    case PCW_CAN_STATE_STOPPED:
        return "stopped";
    default:
        return "unknown";
    }
}
