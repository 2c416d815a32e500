/*
 * test_app_cia402.c - the application with CiA 402 drives (issue 15): the adapter through boot,
 * faults (EMCY, heartbeat loss, a drive that stays in SWITCH ON DISABLED, an SDO abort) and quick
 * stop, through the application's public API only (frames in, frames out).
 *
 * The drives are a fake written here from CiA 301/402 (not from the adapter): NMT (boot-up after
 * reset communication, start), an SDO server that records every download and answers the device
 * type, the CiA 402 state machine per axis on the RPDO's controlwords at SYNC, TPDOs at SYNC,
 * heartbeat every 20 ms, EMCY on demand. The wheels do not move (the robot is lifted): the
 * torques are checked on the wire.
 */
#include <stdlib.h>
#include <string.h>

#include "app_test_util.h"
#include "pcw/pcw_cia402.h"

#define MAX_WRITES 64

typedef struct {
    bool operational;
    bool pre_op;
    bool silent;          /* no heartbeat */
    bool stuck_disabled;  /* refuses "shutdown": stays in SWITCH ON DISABLED (STO open) */
    bool fault_cause;     /* an injected fault that a reset cannot clear */
    uint16_t abort_index; /* abort the download of this object (0: none) */
    uint16_t sw[2];
    uint16_t cw[2];
    uint16_t last_cw[2];
    int16_t torque_pm[2];
    uint32_t qs_cycles[2];
    uint32_t quick_stops;   /* transitions into QUICK STOP ACTIVE */
    uint64_t hb_last_us;
    uint32_t n_writes;
    uint16_t w_index[MAX_WRITES];
    uint8_t w_sub[MAX_WRITES];
    uint32_t w_value[MAX_WRITES];
    uint32_t uploads;
} fake_drive_t;

typedef struct {
    tu_fx_t *fx;
    fake_drive_t d[4];
    pcw_can_frame_t pending[64]; /* the drives' frames, delivered at the next cycle */
    uint32_t n_pending;
    uint32_t syncs;
    int16_t rpdo_torque[4][2];   /* last RPDO seen on the wire */
    uint16_t rpdo_cw[4][2];
    uint32_t rpdos;
    uint32_t nonzero_rpdo_torque_while_stopped;
} rig_t;

static const uint8_t nodes[4] = PCW_CIA402_NODE_IDS;

static void emit(rig_t *r, uint32_t id, const uint8_t *data, uint8_t len)
{
    assert_true(r->n_pending < 64u);
    pcw_can_frame_t *f = &r->pending[r->n_pending++];
    memset(f, 0, sizeof *f);
    f->id = id;
    f->len = len;
    f->bus = PCW_CAN_BUS_DRIVES;
    memcpy(f->data, data, len);
}

static uint16_t rd16(const uint8_t *p)
{
    return (uint16_t)(p[0] | (p[1] << 8));
}

static void wr16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static void wr32(uint8_t *p, uint32_t v)
{
    for (int k = 0; k < 4; k++) {
        p[k] = (uint8_t)(v >> (8 * k));
    }
}

static uint32_t fake_last_write(const fake_drive_t *d, uint16_t index, uint8_t sub, bool *found)
{
    *found = false;
    uint32_t v = 0;
    for (uint32_t k = 0; k < d->n_writes; k++) {
        if (d->w_index[k] == index && d->w_sub[k] == sub) {
            v = d->w_value[k];
            *found = true;
        }
    }
    return v;
}

static void boot_up(rig_t *r, int i)
{
    fake_drive_t *d = &r->d[i];
    d->operational = false;
    d->pre_op = true;
    d->n_writes = 0;
    d->sw[0] = d->sw[1] = 0x0240; /* SWITCH ON DISABLED */
    const uint8_t b = 0x00;
    emit(r, 0x700u + nodes[i], &b, 1);
}

/* CiA 402 Fig. 13, drive side (the transitions the adapter uses). */
static void axis_step(fake_drive_t *d, int a)
{
    const uint16_t cw = d->cw[a];
    const bool rise = (cw & 0x80u) && !(d->last_cw[a] & 0x80u);
    d->last_cw[a] = cw;
    const uint16_t s = d->sw[a];
    const pcw_cia402_state_t st = pcw_cia402_state_of(s);
    if (st == PCW_CIA402_FAULT) {
        if (rise && !d->fault_cause) {
            d->sw[a] = 0x0240;
        }
    } else if (st == PCW_CIA402_QUICK_STOP_ACTIVE) {
        if (++d->qs_cycles[a] >= 2u) {
            d->sw[a] = 0x0240;
        }
    } else if ((cw & 0x82u) == 0x00u) {
        d->sw[a] = 0x0240;
    } else if ((cw & 0x86u) == 0x02u) {
        if (st == PCW_CIA402_OPERATION_ENABLED) {
            d->sw[a] = 0x0217;
            d->qs_cycles[a] = 0;
            d->quick_stops++;
        } else {
            d->sw[a] = 0x0240;
        }
    } else if ((cw & 0x87u) == 0x06u) {
        if ((st == PCW_CIA402_SWITCH_ON_DISABLED && !d->stuck_disabled) ||
            st == PCW_CIA402_SWITCHED_ON || st == PCW_CIA402_OPERATION_ENABLED) {
            d->sw[a] = 0x0231;
        }
    } else if ((cw & 0x8Fu) == 0x07u) {
        if (st == PCW_CIA402_READY_TO_SWITCH_ON || st == PCW_CIA402_OPERATION_ENABLED) {
            d->sw[a] = 0x0233;
        }
    } else if ((cw & 0x8Fu) == 0x0Fu) {
        if (st == PCW_CIA402_SWITCHED_ON) {
            d->sw[a] = 0x0237;
        }
    }
}

static void drive_rx(rig_t *r, const pcw_can_frame_t *f)
{
    assert_int_equal(f->bus, PCW_CAN_BUS_DRIVES);
    if (f->id == PCW_CIA402_COB_NMT) {
        assert_int_equal(f->len, 2);
        for (int i = 0; i < 4; i++) {
            if (f->data[1] != 0 && f->data[1] != nodes[i]) {
                continue;
            }
            if (f->data[0] == PCW_CIA402_NMT_RESET_COMM) {
                boot_up(r, i);
            } else if (f->data[0] == PCW_CIA402_NMT_START) {
                r->d[i].operational = true;
                r->d[i].pre_op = false;
            }
        }
        return;
    }
    if (f->id == PCW_CIA402_COB_SYNC) {
        assert_int_equal(f->len, 0);
        r->syncs++;
        for (int i = 0; i < 4; i++) {
            fake_drive_t *d = &r->d[i];
            if (!d->operational) {
                continue;
            }
            for (int a = 0; a < 2; a++) {
                axis_step(d, a);
            }
            uint8_t t1[8] = {0}, t2[8] = {0};
            wr32(&t1[PCW_CIA402_TPDO1_POSITION_STEER], 0u);
            wr32(&t1[PCW_CIA402_TPDO1_VELOCITY_STEER], 0u);
            wr32(&t2[PCW_CIA402_TPDO2_VELOCITY_ROLL], 0u);
            wr16(&t2[PCW_CIA402_TPDO2_STATUSWORD_ROLL], d->sw[0]);
            wr16(&t2[PCW_CIA402_TPDO2_STATUSWORD_STEER], d->sw[1]);
            emit(r, PCW_CIA402_TPDO1_COB + nodes[i], t1, PCW_CIA402_TPDO1_LEN);
            emit(r, PCW_CIA402_TPDO2_COB + nodes[i], t2, PCW_CIA402_TPDO2_LEN);
        }
        return;
    }
    for (int i = 0; i < 4; i++) {
        fake_drive_t *d = &r->d[i];
        if (f->id == PCW_CIA402_COB_SDO_RX + nodes[i]) {
            assert_int_equal(f->len, 8);
            const uint16_t idx = rd16(&f->data[1]);
            /* configuration before NMT start; while running only the SYNC period (0x1006) */
            assert_true(d->pre_op || (d->operational && idx == 0x1006u));
            const uint8_t sub = f->data[3];
            uint8_t resp[8] = {0};
            resp[1] = f->data[1];
            resp[2] = f->data[2];
            resp[3] = sub;
            if (f->data[0] == 0x40u) {
                assert_int_equal(idx, 0x1000);
                d->uploads++;
                resp[0] = 0x43;
                wr32(&resp[4], 0x00020192u);
            } else if (idx == d->abort_index) {
                resp[0] = 0x80;
                wr32(&resp[4], 0x06090030u); /* value range of parameter exceeded */
            } else {
                const uint8_t n = (uint8_t)(4u - ((f->data[0] >> 2) & 3u));
                assert_int_equal(f->data[0] & 0xF3u, 0x23u); /* expedited, size indicated */
                uint32_t v = 0;
                for (uint8_t k = 0; k < n; k++) {
                    v |= (uint32_t)f->data[4 + k] << (8 * k);
                }
                assert_true(d->n_writes < MAX_WRITES);
                d->w_index[d->n_writes] = idx;
                d->w_sub[d->n_writes] = sub;
                d->w_value[d->n_writes] = v;
                d->n_writes++;
                resp[0] = 0x60;
            }
            emit(r, PCW_CIA402_COB_SDO_TX + nodes[i], resp, 8);
            return;
        }
        if (f->id == PCW_CIA402_RPDO1_COB + nodes[i]) {
            assert_int_equal(f->len, PCW_CIA402_RPDO1_LEN);
            assert_true(d->operational);
            d->torque_pm[0] = (int16_t)rd16(&f->data[PCW_CIA402_RPDO1_TORQUE_ROLL]);
            d->torque_pm[1] = (int16_t)rd16(&f->data[PCW_CIA402_RPDO1_TORQUE_STEER]);
            d->cw[0] = rd16(&f->data[PCW_CIA402_RPDO1_CONTROLWORD_ROLL]);
            d->cw[1] = rd16(&f->data[PCW_CIA402_RPDO1_CONTROLWORD_STEER]);
            for (int a = 0; a < 2; a++) {
                r->rpdo_torque[i][a] = d->torque_pm[a];
                r->rpdo_cw[i][a] = d->cw[a];
            }
            r->rpdos++;
            return;
        }
    }
    /* the controller's heartbeat */
    assert_int_equal(f->id, PCW_CIA402_COB_HEARTBEAT + PCW_CIA402_CONTROLLER_NODE_ID);
}

static bool driving(const rig_t *r)
{
    const pcw_app_state_t s = tu_state(r->fx);
    return s == PCW_APP_STATE_ENABLED || s == PCW_APP_STATE_MOVING || s == PCW_APP_STATE_STOPPING;
}

/* One control period: the drives' frames of the last period in, host heartbeat, step, route. */
static void cycle(rig_t *r)
{
    tu_fx_t *fx = r->fx;
    for (uint32_t k = 0; k < r->n_pending; k++) {
        assert_int_equal(pcw_app_rx_push(&fx->app, &r->pending[k], fx->now_us), PCW_OK);
    }
    r->n_pending = 0;
    if (fx->now_us - fx->hb_last_us >= 20000u) {
        tu_heartbeat(fx);
    }
    for (int i = 0; i < 4; i++) {
        fake_drive_t *d = &r->d[i];
        if ((d->operational || d->pre_op) && !d->silent && fx->now_us - d->hb_last_us >= 20000u) {
            const uint8_t b = d->operational ? 0x05 : 0x7F;
            emit(r, 0x700u + nodes[i], &b, 1);
            d->hb_last_us = fx->now_us;
        }
    }
    assert_int_equal(pcw_app_step(&fx->app, fx->now_us, NULL), PCW_OK);
    pcw_can_frame_t f;
    const bool was_driving = driving(r);
    while (pcw_app_tx_pop(&fx->app, &f) == PCW_OK) {
        if (f.bus == PCW_CAN_BUS_DRIVES) {
            drive_rx(r, &f);
            if (!was_driving && f.id >= PCW_CIA402_RPDO1_COB && f.id < PCW_CIA402_RPDO1_COB + 0x80u &&
                (rd16(&f.data[0]) != 0u || rd16(&f.data[2]) != 0u)) {
                r->nonzero_rpdo_torque_while_stopped++;
            }
        } else {
            /* the native drive commands never go out with CiA 402 drives */
            assert_true(f.id != PCW_CAN_DRIVE_CMD12_FRAME_ID && f.id != PCW_CAN_DRIVE_CMD34_FRAME_ID);
        }
    }
    fx->now_us += fx->app.sm.cfg.control_period_us;
}

static void cycles(rig_t *r, uint32_t n)
{
    for (uint32_t k = 0; k < n; k++) {
        cycle(r);
    }
}

static pcw_cia402_info_t info(rig_t *r, uint32_t i)
{
    pcw_cia402_info_t in;
    assert_int_equal(pcw_app_get_cia402_info(&r->fx->app, i, &in), PCW_OK);
    return in;
}

static rig_t *rig_new(void)
{
    rig_t *r = calloc(1, sizeof *r);
    assert_non_null(r);
    pcw_app_cfg_t cfg;
    pcw_app_cfg_default(&cfg);
    cfg.drives = PCW_APP_DRIVES_CIA402;
    r->fx = tu_new(&cfg);
    return r;
}

static void rig_free(rig_t *r)
{
    tu_free(r->fx);
    free(r);
}

static void boot_all(rig_t *r)
{
    for (uint32_t n = 0; n < 200u; n++) {
        cycle(r);
        bool all = true;
        for (uint32_t i = 0; i < 4u; i++) {
            const pcw_cia402_info_t in = info(r, i);
            all = all && in.phase == PCW_CIA402_PHASE_RUN && in.state[0] == PCW_CIA402_SWITCHED_ON &&
                  in.state[1] == PCW_CIA402_SWITCHED_ON;
        }
        if (all) {
            cycles(r, 2);
            return;
        }
    }
    fail_msg("the drives did not reach RUN / SWITCHED ON within 200 cycles");
}

static void enable(rig_t *r)
{
    tu_command(r->fx, PCW_APP_CMD_ENABLE, 1, 1, 1);
    cycles(r, 5);
    assert_int_equal(tu_state(r->fx), PCW_APP_STATE_ENABLED);
    for (uint32_t i = 0; i < 4u; i++) {
        const pcw_cia402_info_t in = info(r, i);
        assert_int_equal(in.state[0], PCW_CIA402_OPERATION_ENABLED);
        assert_int_equal(in.state[1], PCW_CIA402_OPERATION_ENABLED);
    }
}

/* ---------------------------------------------------------------------------- boot ----- */

static void test_cia402_boot_configures_from_the_dcf(void **state)
{
    (void)state;
    rig_t *r = rig_new();
    boot_all(r);
    assert_int_equal(tu_state(r->fx), PCW_APP_STATE_IDLE);
    for (int i = 0; i < 4; i++) {
        const fake_drive_t *d = &r->d[i];
        assert_int_equal(d->uploads, 1);
        assert_int_equal(d->n_writes, PCW_CIA402_BOOT_SDO_LEN);
        bool found;
        /* the RPDO ends enabled on its node's COB-ID, mode 10, SYNC period = control period */
        assert_int_equal(fake_last_write(d, 0x1400, 1, &found), PCW_CIA402_RPDO1_COB + nodes[i]);
        assert_true(found);
        assert_int_equal(fake_last_write(d, 0x6060, 0, &found), 10);
        assert_int_equal(fake_last_write(d, 0x6860, 0, &found), 10);
        assert_int_equal(fake_last_write(d, 0x1006, 0, &found), r->fx->app.sm.cfg.control_period_us);
        assert_int_equal(fake_last_write(d, 0x1016, 1, &found),
                         (PCW_CIA402_CONTROLLER_NODE_ID << 16) | (PCW_CIA402_HEARTBEAT_TIMEOUT_US / 1000u));
        assert_int_equal(fake_last_write(d, 0x1A01, 0, &found), 3); /* TPDO2: 3 objects */
        const pcw_cia402_info_t in = info(r, (uint32_t)i);
        assert_int_equal(in.phase, PCW_CIA402_PHASE_RUN);
        assert_int_equal(in.nmt_state, PCW_CIA402_HB_OPERATIONAL);
        assert_int_equal(in.status, PCW_CAN_DRIVE1_STATE_DRIVE_STATUS_OK_CHOICE);
    }
    assert_int_equal(r->nonzero_rpdo_torque_while_stopped, 0);
    /* one SYNC per control tick once running */
    const uint32_t s0 = r->syncs;
    cycles(r, 10);
    assert_int_equal(r->syncs - s0, 10);
    enable(r);
    rig_free(r);
}

static void test_cia402_torque_goes_out_in_per_mille(void **state)
{
    (void)state;
    assert_int_equal(pcw_cia402_torque_permille(1.0f, 0.01f, 2000), 100);
    assert_int_equal(pcw_cia402_torque_permille(-0.004f, 0.005f, 2000), -1);
    assert_int_equal(pcw_cia402_torque_permille(50.0f, 0.01f, 2000), 2000);  /* drive limit */
    assert_int_equal(pcw_cia402_torque_permille(-50.0f, 0.01f, 2000), -2000);
    assert_int_equal(pcw_cia402_torque_permille(0.0f / 0.0f, 0.01f, 2000), 0); /* NaN: none */
    assert_int_equal(pcw_cia402_torque_permille(1.0f, 0.0f, 2000), 0);
    /* on the wire: the application's torques, scaled and rounded */
    rig_t *r = rig_new();
    boot_all(r);
    enable(r);
    cycles(r, 20);
    pcw_app_info_t ai = tu_info(r->fx);
    for (int i = 0; i < 4; i++) {
        assert_int_equal(r->rpdo_torque[i][0], pcw_cia402_torque_permille(
                                                   ai.torque[2 * i], PCW_CIA402_ROLL_NM_PER_PERMILLE,
                                                   PCW_CIA402_ROLL_MAX_PERMILLE));
        assert_int_equal(r->rpdo_cw[i][0], PCW_CIA402_CW_ENABLE_OPERATION);
    }
    rig_free(r);
}

static void test_cia402_states_decode(void **state)
{
    (void)state;
    assert_int_equal(pcw_cia402_state_of(0x0000), PCW_CIA402_NOT_READY_TO_SWITCH_ON);
    assert_int_equal(pcw_cia402_state_of(0x0250), PCW_CIA402_SWITCH_ON_DISABLED);
    assert_int_equal(pcw_cia402_state_of(0x0231), PCW_CIA402_READY_TO_SWITCH_ON);
    assert_int_equal(pcw_cia402_state_of(0x0233), PCW_CIA402_SWITCHED_ON);
    assert_int_equal(pcw_cia402_state_of(0x1637), PCW_CIA402_OPERATION_ENABLED);
    assert_int_equal(pcw_cia402_state_of(0x0217), PCW_CIA402_QUICK_STOP_ACTIVE);
    assert_int_equal(pcw_cia402_state_of(0x021F), PCW_CIA402_FAULT_REACTION_ACTIVE);
    assert_int_equal(pcw_cia402_state_of(0x0218), PCW_CIA402_FAULT);
    /* decode: ours with a bad length is BAD, other nodes and services are IGNORED */
    pcw_cia402_event_t ev;
    pcw_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.bus = PCW_CAN_BUS_DRIVES;
    f.id = PCW_CIA402_TPDO1_COB + nodes[0];
    f.len = 7;
    assert_int_equal(pcw_cia402_rx_frame(&f, &ev), PCW_CIA402_RX_BAD);
    f.len = 8;
    assert_int_equal(pcw_cia402_rx_frame(&f, &ev), PCW_CIA402_RX_EVENT);
    assert_int_equal(ev.kind, PCW_CIA402_EV_TPDO1);
    f.flags = PCW_CAN_FLAG_RTR;
    assert_int_equal(pcw_cia402_rx_frame(&f, &ev), PCW_CIA402_RX_BAD);
    f.flags = 0;
    f.id = PCW_CIA402_TPDO1_COB + 0x33u; /* not one of our nodes */
    assert_int_equal(pcw_cia402_rx_frame(&f, &ev), PCW_CIA402_RX_IGNORED);
    f.id = PCW_CIA402_COB_SYNC;
    f.len = 0;
    assert_int_equal(pcw_cia402_rx_frame(&f, &ev), PCW_CIA402_RX_IGNORED);
}

/* ---------------------------------------------------------------------------- faults --- */

static void test_cia402_emcy_faults_with_the_code_then_clears(void **state)
{
    (void)state;
    rig_t *r = rig_new();
    boot_all(r);
    enable(r);
    /* drive 2 reports an overcurrent (CiA 301 0x2310) and faults */
    fake_drive_t *d = &r->d[1];
    d->sw[0] = d->sw[1] = 0x0218;
    d->fault_cause = true;
    const uint8_t emcy[8] = {0x10, 0x23, 0x01, 0, 0, 0, 0, 0};
    emit(r, PCW_CIA402_COB_EMCY + nodes[1], emcy, 8);
    cycles(r, 3);
    assert_int_equal(tu_state(r->fx), PCW_APP_STATE_FAULT);
    assert_int_equal(tu_fault(r->fx), PCW_APP_FAULT_DRIVE_FAULT);
    pcw_cia402_info_t in = info(r, 1);
    assert_true(in.emcy_active);
    assert_int_equal(in.emcy_code, 0x2310);
    assert_int_equal(in.status, PCW_CAN_DRIVE1_STATE_DRIVE_STATUS_OVERCURRENT_CHOICE);
    cycles(r, 2);
    /* zero torque everywhere; the healthy drives were quick-stopped, the faulted one is kept in
     * FAULT (no reset while the application is in FAULT) */
    for (int i = 0; i < 4; i++) {
        assert_int_equal(r->rpdo_torque[i][0], 0);
        assert_int_equal(r->rpdo_torque[i][1], 0);
    }
    cycles(r, 5);
    assert_int_equal(info(r, 0).state[0], PCW_CIA402_SWITCH_ON_DISABLED);
    assert_int_equal(info(r, 1).state[0], PCW_CIA402_FAULT);
    assert_int_equal(r->rpdo_cw[1][0] & PCW_CIA402_CW_FAULT_RESET, 0);
    /* the cause is gone, the host clears: fault reset, EMCY "no error", SWITCHED ON, ENABLE */
    d->fault_cause = false;
    tu_command(r->fx, PCW_APP_CMD_CLEAR_FAULT, 1, 1, 1);
    cycles(r, 4);
    const uint8_t emcy0[8] = {0};
    emit(r, PCW_CIA402_COB_EMCY + nodes[1], emcy0, 8);
    cycles(r, 10);
    in = info(r, 1);
    assert_false(in.emcy_active);
    assert_int_equal(in.emcy_code, 0x2310); /* kept for diagnostics */
    assert_int_equal(in.state[0], PCW_CIA402_SWITCHED_ON);
    assert_int_equal(tu_state(r->fx), PCW_APP_STATE_IDLE);
    cycles(r, 30); /* the command gap of the DBC */
    enable(r);
    rig_free(r);
}

static void test_cia402_heartbeat_loss_faults(void **state)
{
    (void)state;
    rig_t *r = rig_new();
    boot_all(r);
    enable(r);
    r->d[2].silent = true;
    /* 60 ms consumer time, then the drive states stop and the drive watchdog (3 cycles) fires */
    uint32_t n = 0;
    while (tu_state(r->fx) == PCW_APP_STATE_ENABLED && n < 100u) {
        cycle(r);
        n++;
    }
    assert_int_equal(tu_state(r->fx), PCW_APP_STATE_FAULT);
    assert_int_equal(tu_fault(r->fx), PCW_APP_FAULT_DRIVE_TIMEOUT);
    assert_true(n >= 20u && n <= 40u); /* 40..80 ms after the last heartbeat */
    assert_true(info(r, 2).hb_lost);
    assert_int_equal(info(r, 2).hb_losses, 1);
    cycle(r);
    for (int i = 0; i < 4; i++) {
        assert_int_equal(r->rpdo_torque[i][0], 0);
        assert_int_equal(r->rpdo_torque[i][1], 0);
    }
    rig_free(r);
}

static void test_cia402_drive_stuck_in_switch_on_disabled_refuses_enable(void **state)
{
    (void)state;
    rig_t *r = rig_new();
    r->d[0].stuck_disabled = true;
    cycles(r, 150);
    pcw_cia402_info_t in = info(r, 0);
    assert_int_equal(in.phase, PCW_CIA402_PHASE_RUN);
    assert_int_equal(in.state[0], PCW_CIA402_SWITCH_ON_DISABLED);
    assert_int_equal(in.controlword[0], PCW_CIA402_CW_SHUTDOWN); /* still asking */
    assert_int_equal(in.status, PCW_CAN_DRIVE1_STATE_DRIVE_STATUS_DISABLED_CHOICE);
    const uint32_t rej = tu_counters(r->fx).rejects[PCW_APP_REJ_NOT_ALLOWED];
    tu_command(r->fx, PCW_APP_CMD_ENABLE, 1, 1, 1);
    cycles(r, 5);
    assert_int_equal(tu_state(r->fx), PCW_APP_STATE_IDLE);
    assert_int_equal(tu_counters(r->fx).rejects[PCW_APP_REJ_NOT_ALLOWED], rej + 1);
    assert_int_equal(r->nonzero_rpdo_torque_while_stopped, 0);
    /* the STO input closes: the drive switches on and ENABLE works */
    r->d[0].stuck_disabled = false;
    cycles(r, 30);
    enable(r);
    rig_free(r);
}

static void test_cia402_drive_leaving_operation_enabled_faults_disabled(void **state)
{
    (void)state;
    rig_t *r = rig_new();
    boot_all(r);
    enable(r);
    r->d[3].sw[1] = 0x0240; /* the steer axis drops to SWITCH ON DISABLED by itself */
    r->d[3].stuck_disabled = true;
    cycles(r, 40);
    assert_int_equal(tu_state(r->fx), PCW_APP_STATE_FAULT);
    assert_int_equal(tu_fault(r->fx), PCW_APP_FAULT_DRIVE_DISABLED);
    rig_free(r);
}

static void test_cia402_sdo_abort_fails_the_drive(void **state)
{
    (void)state;
    rig_t *r = rig_new();
    r->d[1].abort_index = 0x6060; /* "mode 10 not supported" */
    cycles(r, 150);
    const pcw_cia402_info_t in = info(r, 1);
    assert_int_equal(in.phase, PCW_CIA402_PHASE_FAILED);
    assert_int_equal(in.fail, PCW_CIA402_FAIL_SDO_ABORT);
    assert_int_equal(in.sdo_abort, 0x06090030u);
    assert_false(r->d[1].operational); /* never started */
    tu_command(r->fx, PCW_APP_CMD_ENABLE, 1, 1, 1);
    cycles(r, 5);
    assert_int_equal(tu_state(r->fx), PCW_APP_STATE_IDLE);
    rig_free(r);
}

/* ----------------------------------------------------------------------- quick stop ---- */

static void test_cia402_estop_quick_stops_every_axis(void **state)
{
    (void)state;
    rig_t *r = rig_new();
    boot_all(r);
    enable(r);
    tu_command(r->fx, PCW_APP_CMD_ESTOP, 1, 1, 1);
    cycle(r);
    cycle(r);
    assert_int_equal(tu_state(r->fx), PCW_APP_STATE_ESTOP);
    for (int i = 0; i < 4; i++) {
        for (int a = 0; a < 2; a++) {
            assert_int_equal(r->rpdo_cw[i][a], PCW_CIA402_CW_QUICK_STOP);
            assert_int_equal(r->rpdo_torque[i][a], 0);
        }
    }
    cycles(r, 5);
    for (uint32_t i = 0; i < 4; i++) {
        assert_int_equal(r->d[i].quick_stops, 2); /* both axes went through QUICK STOP ACTIVE */
        assert_int_equal(info(r, i).state[0], PCW_CIA402_SWITCH_ON_DISABLED);
        assert_int_equal(info(r, i).state[1], PCW_CIA402_SWITCH_ON_DISABLED);
    }
    /* cleared: the axes come back to SWITCHED ON, ready to enable */
    tu_command(r->fx, PCW_APP_CMD_CLEAR_FAULT, 1, 1, 1);
    cycles(r, 40);
    assert_int_equal(tu_state(r->fx), PCW_APP_STATE_IDLE);
    for (uint32_t i = 0; i < 4; i++) {
        assert_int_equal(info(r, i).state[0], PCW_CIA402_SWITCHED_ON);
    }
    enable(r);
    rig_free(r);
}

static void test_cia402_period_change_rewrites_the_sync_period(void **state)
{
    (void)state;
    rig_t *r = rig_new();
    boot_all(r);
    uint32_t idx = 0;
    while (pcw_app_param_name(idx) != NULL && strcmp(pcw_app_param_name(idx), "app_control_period") != 0) {
        idx++;
    }
    assert_non_null(pcw_app_param_name(idx));
    assert_int_equal(pcw_app_param_set(&r->fx->app, idx, 4000.0f), PCW_APP_PARAM_OK);
    const uint32_t writes = r->d[2].n_writes;
    cycles(r, 5);
    for (int i = 0; i < 4; i++) {
        bool found;
        assert_int_equal(fake_last_write(&r->d[i], 0x1006, 0, &found), 4000u);
        assert_true(found);
        assert_int_equal(info(r, (uint32_t)i).phase, PCW_CIA402_PHASE_RUN);
    }
    assert_int_equal(r->d[2].n_writes, writes + 1u); /* once */
    /* a drive that refuses it keeps running; the refusal is counted */
    r->d[1].abort_index = 0x1006;
    assert_int_equal(pcw_app_param_set(&r->fx->app, idx, 3000.0f), PCW_APP_PARAM_OK);
    cycles(r, 5);
    assert_int_equal(info(r, 1).phase, PCW_CIA402_PHASE_RUN);
    assert_int_equal(r->fx->app.cia402.drive[1].sdo_runtime_failures, 1u);
    rig_free(r);
}

static void test_cia402_native_mode_has_no_adapter_info(void **state)
{
    (void)state;
    tu_fx_t *fx = tu_new(NULL);
    pcw_cia402_info_t in;
    assert_int_equal(pcw_app_get_cia402_info(&fx->app, 0, &in), PCW_ERR_NOT_READY);
    /* a drive-bus frame in native mode is an unknown ID, as before */
    pcw_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.bus = PCW_CAN_BUS_DRIVES;
    f.id = PCW_CIA402_TPDO1_COB + 1u;
    f.len = 8;
    assert_int_equal(pcw_app_rx_push(&fx->app, &f, fx->now_us), PCW_OK);
    tu_step(fx);
    assert_int_equal(tu_counters(fx).rejects[PCW_APP_REJ_UNKNOWN_ID], 1);
    tu_free(fx);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cia402_boot_configures_from_the_dcf),
        cmocka_unit_test(test_cia402_torque_goes_out_in_per_mille),
        cmocka_unit_test(test_cia402_states_decode),
        cmocka_unit_test(test_cia402_emcy_faults_with_the_code_then_clears),
        cmocka_unit_test(test_cia402_heartbeat_loss_faults),
        cmocka_unit_test(test_cia402_drive_stuck_in_switch_on_disabled_refuses_enable),
        cmocka_unit_test(test_cia402_drive_leaving_operation_enabled_faults_disabled),
        cmocka_unit_test(test_cia402_sdo_abort_fails_the_drive),
        cmocka_unit_test(test_cia402_estop_quick_stops_every_axis),
        cmocka_unit_test(test_cia402_period_change_rewrites_the_sync_period),
        cmocka_unit_test(test_cia402_native_mode_has_no_adapter_info),
    };
    return cmocka_run_group_tests_name("app_cia402", tests, NULL, NULL);
}
