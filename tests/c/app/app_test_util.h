/*
 * app_test_util.h - a mock CAN side for the application tests.
 *
 * Frames are built with the generated pack functions and protected with pcw_e2e (the host's and
 * the drives' counters live in the fixture), pushed with pcw_app_rx_push(), and every frame the
 * application queues is popped, CRC-checked and decoded with the generated unpack functions.
 * A kinematic plant stands in for the drives: it follows the application's reference perfectly
 * (twist from the reference, joint rates from J_I), which is enough to exercise the state
 * machine; the dynamics are the SIL's business (issue 4).
 */
#ifndef APP_TEST_UTIL_H
#define APP_TEST_UTIL_H

#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdbool.h>
#include <stdint.h>

#include <cmocka.h>

#include "pcw/pcw_app.h"
#include "pcw/pcw_kin.h"
#include "pcw_can.h"
#include "pcw_e2e.h"

typedef struct {
    pcw_app_t app;
    pcw_app_cfg_t cfg;
    uint64_t now_us;
    /* host/drive/sim E2E counters */
    pcw_e2e_tx_t tx_cmd, tx_hb, tx_goal, tx_param, tx_tick, tx_drive[4];
    /* plant */
    bool plant_on;       /* send drive states every cycle */
    bool drive_mute[4];  /* drive i sends nothing */
    bool plant_stuck;    /* the robot does not move, whatever the torques (blocked wheels) */
    uint8_t drive_status[4];
    float phi[4];
    float qd[8];
    pcw_vec3_t pose;     /* plant pose (world) */
    bool hb_on;          /* send a heartbeat every hb_period_us */
    uint64_t hb_period_us;
    uint64_t hb_last_us;
    /* decoded TX */
    uint32_t tx_count[0x800];
    float last_torque[8];
    float max_abs_torque[8];
    float max_over_limit[8]; /* max of |torque| - the limit of the step that produced it */
    bool nonzero_torque_seen;
    uint32_t tx_bad_crc;
    struct pcw_can_ctrl_status_t status;
    bool have_status;
    struct pcw_can_ctrl_param_response_t param_resp;
    uint32_t param_resp_count;
    struct pcw_can_ctrl_info_t info;
    struct pcw_can_ctrl_diag_t diag[7];
    bool have_diag[7];
} tu_fx_t;

/* Allocates (test code may use the heap) and initialises with cfg (NULL: defaults). */
tu_fx_t *tu_new(const pcw_app_cfg_t *cfg);
void tu_free(tu_fx_t *fx);

/* Push a raw frame (no E2E added). */
void tu_push_raw(tu_fx_t *fx, uint32_t id, const uint8_t *data, uint8_t len);
/* Pack helpers: fill buf (8 bytes) with the protected frame; return the length. The counter
 * of the stream advances. */
uint8_t tu_build_heartbeat(tu_fx_t *fx, uint8_t *buf);
uint8_t tu_build_command(tu_fx_t *fx, uint8_t *buf, uint8_t cmd, uint8_t scheme, uint8_t comp,
                         uint8_t limits);
uint8_t tu_build_goal(tu_fx_t *fx, uint8_t *buf, float x, float y, float theta, float dur);
uint8_t tu_build_param(tu_fx_t *fx, uint8_t *buf, uint8_t op, uint8_t field, uint8_t index,
                       float value);
uint8_t tu_build_drive(tu_fx_t *fx, size_t i, uint8_t *buf);
uint8_t tu_build_simtick(tu_fx_t *fx, uint8_t *buf);

/* Build and push. */
void tu_heartbeat(tu_fx_t *fx);
void tu_command(tu_fx_t *fx, uint8_t cmd, uint8_t scheme, uint8_t comp, uint8_t limits);
void tu_goal(tu_fx_t *fx, float x, float y, float theta, float dur);
void tu_param(tu_fx_t *fx, uint8_t op, uint8_t field, uint8_t index, float value);
void tu_drive_states(tu_fx_t *fx);
void tu_simtick(tu_fx_t *fx);

/* Step at the current time, then pop and decode everything queued. */
void tu_step(tu_fx_t *fx);
/* One control period: plant (if on) sends drive states, heartbeat if due, time advances by one
 * period (free-running) or a SimTick is sent (lockstep), step, drain TX, plant integrates. */
void tu_cycle(tu_fx_t *fx);
void tu_cycles(tu_fx_t *fx, uint32_t n);
/* Cycles until pred holds or max cycles pass; returns whether it held. */
bool tu_run_until_state(tu_fx_t *fx, pcw_app_state_t s, uint32_t max_cycles);

/* Plant and heartbeat on, ENABLE with MIFDC, compensation and limits on; asserts ENABLED. */
void tu_enable(tu_fx_t *fx);

pcw_app_state_t tu_state(const tu_fx_t *fx);
pcw_app_fault_t tu_fault(const tu_fx_t *fx);
pcw_app_counters_t tu_counters(const tu_fx_t *fx);
pcw_app_info_t tu_info(const tu_fx_t *fx);

/* T_lim per joint of the default parameters. */
void tu_torque_limits(const tu_fx_t *fx, float t_lim[8]);
/* The limits of the last control step (per-wheel loads, load transfer); static if none ran. */
void tu_step_limits(const tu_fx_t *fx, float t_lim[8]);

#endif /* APP_TEST_UTIL_H */
