/*
 * pcw_app_internal.h - functions shared by the application's source files. Not installed: the
 * public API is pcw_app.h.
 */
#ifndef PCW_APP_INTERNAL_H
#define PCW_APP_INTERNAL_H

#include "pcw/pcw_app.h"

/* pcw_app_rx.c: validate and act on one received frame. Sets *tick when the frame is a SimTick
 * accepted in lockstep (the caller runs the control tick). */
void pcw_app_rx_handle(pcw_app_t *app, const pcw_app_rx_slot_t *slot, bool *tick);
void pcw_app_reject(pcw_app_t *app, pcw_app_reject_t reason);

/* pcw_app.c: state changes, used by the command handlers. */
void pcw_app_enter_fault(pcw_app_t *app, pcw_app_fault_t fault);
void pcw_app_enter_estop(pcw_app_t *app);
void pcw_app_enter_idle(pcw_app_t *app);
void pcw_app_enter_enabled(pcw_app_t *app);
void pcw_app_begin_stop(pcw_app_t *app, bool to_fault, pcw_app_fault_t fault);
bool pcw_app_host_fresh(const pcw_app_t *app);
bool pcw_app_drives_ready(const pcw_app_t *app);
void pcw_app_abort_move(pcw_app_t *app);
/* Start planning a goal from the hold pose. */
void pcw_app_start_goal(pcw_app_t *app, const pcw_vec3_t *goal, float duration, uint8_t counter);

/* Application config and core parameters checked together (cross rules included). */
pcw_status_t pcw_app_validate_all(const pcw_app_cfg_t *cfg, const pcw_params_t *p,
                                  const char **reason);
/* Re-initialise every E2E receiver (after counter_max_jump changed). */
void pcw_app_reconfigure_e2e(pcw_app_t *app);

/* pcw_app_tx.c */
void pcw_app_tx_drive_cmds(pcw_app_t *app);
void pcw_app_tx_telemetry(pcw_app_t *app);
/* Queue a frame after protecting it with the stream's E2E counter; reserve = slots to keep free. */
bool pcw_app_tx_send(pcw_app_t *app, pcw_app_tx_stream_t stream, uint32_t id, uint8_t *data,
                     uint8_t len, uint32_t reserve);
/* Single-precision scaling of a physical value to a raw signal, clamped to [lo, hi]; NaN -> 0. */
int32_t pcw_app_to_raw(float value, float scale, int32_t lo, int32_t hi);

void pcw_app_tx_param_response(pcw_app_t *app, uint8_t op, uint8_t field, uint8_t index,
                               float value, uint8_t result);

/* pcw_app_param.c */
void pcw_app_param_handle(pcw_app_t *app, uint8_t op, uint8_t field, uint8_t index, float value);

#endif /* PCW_APP_INTERNAL_H */
