/*
 * pcw_linux_canerr.h - SocketCAN error frames -> pcw_can_status_t.
 *
 * Kept apart from the socket code so that it can be unit tested on a host whose kernel has no CAN
 * (tests/c/app/test_linux_canerr.c). The layout of an error frame is the kernel's
 * include/uapi/linux/can/error.h: class bits in can_id, details in data[0..7].
 */
#ifndef PCW_LINUX_CANERR_H
#define PCW_LINUX_CANERR_H

#include <stdint.h>

#include "pcw/pcw_can_types.h"
#include "pcw/pcw_types.h"

/* Reset *status to a started controller with no errors (error active, counters zero). */
pcw_status_t pcw_linux_canerr_reset(pcw_can_status_t *status);

/*
 * Fold one error frame (can_id with CAN_ERR_FLAG set, 8 data bytes) into *status: statistics are
 * incremented, the error counters copied when the frame carries them (CAN_ERR_CNT), the state
 * updated from the controller class bits, bus-off and restart.
 * Returns PCW_ERR_ARG (and changes nothing) if can_id is not an error frame.
 */
pcw_status_t pcw_linux_canerr_apply(pcw_can_status_t *status, uint32_t can_id,
                                    const uint8_t data[8]);

/* Short constant name of a state, for log lines ("error-active", "bus-off", ...). */
const char *pcw_linux_canerr_state_name(pcw_can_state_t state);

#endif /* PCW_LINUX_CANERR_H */
