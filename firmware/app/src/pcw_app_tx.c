/*
 * pcw_app_tx.c - drive commands, parameter answers and telemetry, packed from a const snapshot.
 *
 * TX reads nothing but the snapshot the glue made after the state machine's step, and its own
 * state (E2E senders, the telemetry schedule, the CtrlDiag page). Values are scaled to raw
 * integers here in single precision with the DBC's scales (build/gen/pcw_wire.h) and clamped to
 * the signal's DBC range before the generated _pack (whose _encode helpers would wrap an
 * out-of-range value and use double). Every frame gets its stream's alive counter and CRC from
 * pcw_e2e_tx_protect(). Telemetry is due by the application's clock at the DBC's cycle times and
 * goes out only while PCW_APP_TX_RESERVE slots stay free for the next DriveCmd pair.
 */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "pcw_app_internal.h"

/* The torque frames share one layout (checked by protocol/gen_wire.py). */
#define TORQUE_SCALE PCW_WIRE_DRIVE_CMD12_TORQUE_ROLL1_SCALE
#define TORQUE_RAW_MIN PCW_WIRE_DRIVE_CMD12_TORQUE_ROLL1_RAW_MIN
#define TORQUE_RAW_MAX PCW_WIRE_DRIVE_CMD12_TORQUE_ROLL1_RAW_MAX

int32_t pcw_app_to_raw(float value, float scale, int32_t lo, int32_t hi)
{
    if (isnan(value)) {
        value = 0.0f; /* callers never pass NaN on purpose; 0 is the safe raw value */
    }
    const float r = value / scale;
    if (r <= (float)lo) {
        return lo;
    }
    if (r >= (float)hi) {
        return hi;
    }
    return (int32_t)(r >= 0.0f ? r + 0.5f : r - 0.5f);
}

static uint16_t u16_wrap(uint32_t v)
{
    return (uint16_t)(v & 0xFFFFu);
}

static uint8_t u8_wrap(uint32_t v)
{
    return (uint8_t)(v & 0xFFu);
}

static uint16_t u16_sat(uint64_t v)
{
    return v > 0xFFFFu ? (uint16_t)0xFFFFu : (uint16_t)v;
}

void pcw_app_tx_init(pcw_app_tx_t *tx)
{
    memset(tx, 0, sizeof *tx);
    for (size_t i = 0; i < PCW_APP_TX_STREAMS; i++) {
        (void)pcw_e2e_tx_init(&tx->e2e[i]);
    }
}

void pcw_app_tx_start(pcw_app_tx_t *tx, uint64_t now_us, uint32_t period_us)
{
    /* Stagger the telemetry by one control period per message so the 20 ms group does not
     * leave in one burst (the first of each still goes out within PCW_APP_TLM_COUNT ticks). */
    for (size_t i = 0; i < PCW_APP_TLM_COUNT; i++) {
        tx->tlm_due_us[i] = now_us + (uint64_t)i * period_us;
    }
}

/* Protect with the stream's counter and queue; reserve = slots to keep free. */
static bool send(pcw_app_tx_t *tx, pcw_app_tx_queue_t *q, pcw_app_tx_stream_t stream,
                 uint32_t id, uint8_t *data, int len, uint32_t reserve)
{
    if (len <= 0 || len > (int)PCW_CAN_MAX_DLEN) {
        return false;
    }
    (void)pcw_e2e_tx_protect(&tx->e2e[stream], id, data, (uint8_t)len);
    pcw_can_frame_t f;
    f.id = id;
    f.len = (uint8_t)len;
    f.flags = 0u;
    f.bus = 0u;
    memset(f.data, 0, sizeof f.data);
    memcpy(f.data, data, (size_t)len);
    if (pcw_app_tx_queue_free(q) <= reserve || !pcw_app_tx_queue_put(q, &f)) {
        tx->dropped++;
        return false;
    }
    return true;
}

/* ------------------------------------------------------------------- drive side --------- */

static int16_t torque_raw(float t)
{
    return (int16_t)pcw_app_to_raw(t, TORQUE_SCALE, TORQUE_RAW_MIN, TORQUE_RAW_MAX);
}

static void send_drive_cmds(pcw_app_tx_t *tx, const pcw_app_snapshot_t *s, pcw_app_tx_queue_t *q)
{
    uint8_t buf[8];
    struct pcw_can_drive_cmd12_t a = {0};
    a.torque_roll1 = torque_raw(s->torque[0]);
    a.torque_steer1 = torque_raw(s->torque[1]);
    a.torque_roll2 = torque_raw(s->torque[2]);
    a.torque_steer2 = torque_raw(s->torque[3]);
    (void)send(tx, q, PCW_APP_TXS_DRIVE12, PCW_CAN_DRIVE_CMD12_FRAME_ID, buf,
               pcw_can_drive_cmd12_pack(buf, &a, sizeof buf), 0u);
    struct pcw_can_drive_cmd34_t b = {0};
    b.torque_roll3 = torque_raw(s->torque[4]);
    b.torque_steer3 = torque_raw(s->torque[5]);
    b.torque_roll4 = torque_raw(s->torque[6]);
    b.torque_steer4 = torque_raw(s->torque[7]);
    (void)send(tx, q, PCW_APP_TXS_DRIVE34, PCW_CAN_DRIVE_CMD34_FRAME_ID, buf,
               pcw_can_drive_cmd34_pack(buf, &b, sizeof buf), 0u);
}

static void send_param(pcw_app_tx_t *tx, const pcw_app_param_resp_t *r, pcw_app_tx_queue_t *q)
{
    uint8_t buf[8];
    struct pcw_can_ctrl_param_response_t m = {0};
    m.op = r->op;
    m.field = r->field;
    m.index = r->index;
    m.value = r->value;
    m.result = r->result;
    (void)send(tx, q, PCW_APP_TXS_PARAM, PCW_CAN_CTRL_PARAM_RESPONSE_FRAME_ID, buf,
               pcw_can_ctrl_param_response_pack(buf, &m, sizeof buf), PCW_APP_TX_RESERVE);
}

/* -------------------------------------------------------------------- telemetry --------- */

static int pack_status(const pcw_app_snapshot_t *s, uint8_t *buf)
{
    struct pcw_can_ctrl_status_t m = {0};
    m.state = (uint8_t)s->state;
    m.scheme = (uint8_t)s->mode.scheme;
    m.compensation = s->mode.compensation ? 1u : 0u;
    m.torque_limits = s->mode.torque_limits ? 1u : 0u;
    m.fault_code = (uint8_t)s->fault;
    m.limited_joints = s->limited;
    m.slip_wheels = (uint8_t)(s->slip_mask & 0x0Fu);
    m.goal_status = (uint8_t)s->goal_status;
    m.move_progress = (uint8_t)pcw_app_to_raw(s->move_progress * 100.0f,
                                              PCW_WIRE_CTRL_STATUS_MOVE_PROGRESS_SCALE,
                                              (int32_t)PCW_WIRE_CTRL_STATUS_MOVE_PROGRESS_RAW_MIN,
                                              (int32_t)PCW_WIRE_CTRL_STATUS_MOVE_PROGRESS_RAW_MAX);
    m.rx_rejects = u8_wrap(s->cnt.rx_rejects);
    m.goal_counter = (uint8_t)(s->goal_counter & 0x0Fu);
    return pcw_can_ctrl_status_pack(buf, &m, 8u);
}

static int pack_pose(const pcw_app_snapshot_t *s, uint8_t *buf)
{
    struct pcw_can_ctrl_pose_t m = {0};
    m.x = pcw_app_to_raw(s->pose.v[0], PCW_WIRE_CTRL_POSE_X_SCALE, PCW_WIRE_CTRL_POSE_X_RAW_MIN,
                         PCW_WIRE_CTRL_POSE_X_RAW_MAX);
    m.y = pcw_app_to_raw(s->pose.v[1], PCW_WIRE_CTRL_POSE_Y_SCALE, PCW_WIRE_CTRL_POSE_Y_RAW_MIN,
                         PCW_WIRE_CTRL_POSE_Y_RAW_MAX);
    m.theta = (int16_t)pcw_app_to_raw(pcw_kin_wrap_angle(s->pose.v[2]),
                                      PCW_WIRE_CTRL_POSE_THETA_SCALE,
                                      PCW_WIRE_CTRL_POSE_THETA_RAW_MIN,
                                      PCW_WIRE_CTRL_POSE_THETA_RAW_MAX);
    return pcw_can_ctrl_pose_pack(buf, &m, 8u);
}

static int pack_twist(const pcw_app_snapshot_t *s, uint8_t *buf)
{
    struct pcw_can_ctrl_twist_t m = {0};
    if (s->out_valid) {
        m.vx = (int16_t)pcw_app_to_raw(s->twist.v[0], PCW_WIRE_CTRL_TWIST_VX_SCALE,
                                       PCW_WIRE_CTRL_TWIST_VX_RAW_MIN,
                                       PCW_WIRE_CTRL_TWIST_VX_RAW_MAX);
        m.vy = (int16_t)pcw_app_to_raw(s->twist.v[1], PCW_WIRE_CTRL_TWIST_VY_SCALE,
                                       PCW_WIRE_CTRL_TWIST_VY_RAW_MIN,
                                       PCW_WIRE_CTRL_TWIST_VY_RAW_MAX);
        m.w = (int16_t)pcw_app_to_raw(s->twist.v[2], PCW_WIRE_CTRL_TWIST_W_SCALE,
                                      PCW_WIRE_CTRL_TWIST_W_RAW_MIN,
                                      PCW_WIRE_CTRL_TWIST_W_RAW_MAX);
    }
    return pcw_can_ctrl_twist_pack(buf, &m, 8u);
}

static int pack_torque12(const pcw_app_snapshot_t *s, uint8_t *buf)
{
    struct pcw_can_ctrl_torque12_t a = {0};
    a.torque_roll1 = torque_raw(s->torque[0]);
    a.torque_steer1 = torque_raw(s->torque[1]);
    a.torque_roll2 = torque_raw(s->torque[2]);
    a.torque_steer2 = torque_raw(s->torque[3]);
    return pcw_can_ctrl_torque12_pack(buf, &a, 8u);
}

static int pack_torque34(const pcw_app_snapshot_t *s, uint8_t *buf)
{
    struct pcw_can_ctrl_torque34_t b = {0};
    b.torque_roll3 = torque_raw(s->torque[4]);
    b.torque_steer3 = torque_raw(s->torque[5]);
    b.torque_roll4 = torque_raw(s->torque[6]);
    b.torque_steer4 = torque_raw(s->torque[7]);
    return pcw_can_ctrl_torque34_pack(buf, &b, 8u);
}

static uint16_t slip_raw(float v)
{
    return (uint16_t)pcw_app_to_raw(v, PCW_WIRE_CTRL_SLIP_SLIP1_SCALE,
                                    (int32_t)PCW_WIRE_CTRL_SLIP_SLIP1_RAW_MIN,
                                    (int32_t)PCW_WIRE_CTRL_SLIP_SLIP1_RAW_MAX);
}

static int pack_slip(const pcw_app_snapshot_t *s, uint8_t *buf)
{
    struct pcw_can_ctrl_slip_t m = {0};
    float delivered = 1.0f;
    if (s->out_valid) {
        m.slip1 = slip_raw(s->slip[0]);
        m.slip2 = slip_raw(s->slip[1]);
        m.slip3 = slip_raw(s->slip[2]);
        m.slip4 = slip_raw(s->slip[3]);
        m.scaled = s->scaled ? 1u : 0u;
        delivered = s->delivered;
    }
    m.delivered = (uint8_t)pcw_app_to_raw(delivered, PCW_WIRE_CTRL_SLIP_DELIVERED_SCALE,
                                          (int32_t)PCW_WIRE_CTRL_SLIP_DELIVERED_RAW_MIN,
                                          (int32_t)PCW_WIRE_CTRL_SLIP_DELIVERED_RAW_MAX);
    return pcw_can_ctrl_slip_pack(buf, &m, 8u);
}

/* The CtrlDiag pages the application fills, in turn: every page of the DBC but STEP_CYCLES, the
 * last one, which only the board's bench image sends (tests/target/bench_board.c). */
#define DIAG_PAGES_SENT (PCW_WIRE_CTRL_DIAG_PAGE_COUNT - 1u)
_Static_assert(PCW_CAN_CTRL_DIAG_PAGE_STEP_CYCLES_CHOICE == DIAG_PAGES_SENT,
               "STEP_CYCLES must be the last CtrlDiag page");

static int pack_diag(const pcw_app_snapshot_t *s, uint8_t page, uint8_t *buf)
{
    const pcw_app_counters_t *c = &s->cnt;
    struct pcw_can_ctrl_diag_t m = {0};
    m.page = page;
    switch (page) {
    case PCW_CAN_CTRL_DIAG_PAGE_REJECTS_1_CHOICE:
        m.rej_bad_crc = u16_wrap(c->rejects[PCW_APP_REJ_BAD_CRC]);
        m.rej_bad_counter = u16_wrap(c->rejects[PCW_APP_REJ_BAD_COUNTER]);
        break;
    case PCW_CAN_CTRL_DIAG_PAGE_REJECTS_2_CHOICE:
        m.rej_bad_length = u16_wrap(c->rejects[PCW_APP_REJ_BAD_LENGTH]);
        m.rej_unknown_id = u16_wrap(c->rejects[PCW_APP_REJ_UNKNOWN_ID]);
        break;
    case PCW_CAN_CTRL_DIAG_PAGE_REJECTS_3_CHOICE:
        /* The DBC has one counter for both: a non-finite value is out of every range. */
        m.rej_out_of_range = u16_wrap(c->rejects[PCW_APP_REJ_OUT_OF_RANGE] +
                                      c->rejects[PCW_APP_REJ_NONFINITE]);
        m.rej_not_allowed = u16_wrap(c->rejects[PCW_APP_REJ_NOT_ALLOWED]);
        break;
    case PCW_CAN_CTRL_DIAG_PAGE_REJECTS_4_CHOICE:
        m.counter_jumps = u16_wrap(c->counter_jumps);
        m.rej_total = u16_wrap(c->rx_rejects);
        break;
    case PCW_CAN_CTRL_DIAG_PAGE_CAN_CHOICE:
        m.can_state = (uint8_t)s->bus.state;
        m.tx_err_count = s->bus.tx_err_cnt;
        m.rx_err_count = s->bus.rx_err_cnt;
        m.bus_off_count = u8_wrap(s->bus.bus_off_count);
        m.tx_dropped = u8_wrap(c->tx_overflows);
        break;
    case PCW_CAN_CTRL_DIAG_PAGE_TIMING_CHOICE:
        m.cycle_overruns =
            (uint16_t)(c->cycle_overruns & PCW_WIRE_CTRL_DIAG_CYCLE_OVERRUNS_RAW_MAX);
        m.cycle_time_last = u16_sat(c->cycle_time_last_us);
        m.cycle_time_max = u16_sat(c->cycle_time_max_us);
        break;
    default: {
        m.drive_missed1 = u8_wrap(s->drive_missed[0]);
        m.drive_missed2 = u8_wrap(s->drive_missed[1]);
        m.drive_missed3 = u8_wrap(s->drive_missed[2]);
        m.drive_missed4 = u8_wrap(s->drive_missed[3]);
        uint64_t age_ms = PCW_WIRE_CTRL_DIAG_HOST_HEARTBEAT_AGE_RAW_MAX;
        if (s->host_seen) {
            age_ms = s->host_age_us / 1000u;
        }
        m.host_heartbeat_age = age_ms > PCW_WIRE_CTRL_DIAG_HOST_HEARTBEAT_AGE_RAW_MAX
                                   ? (uint16_t)PCW_WIRE_CTRL_DIAG_HOST_HEARTBEAT_AGE_RAW_MAX
                                   : (uint16_t)age_ms;
        break;
    }
    }
    return pcw_can_ctrl_diag_pack(buf, &m, 8u);
}

static int pack_info(const pcw_app_snapshot_t *s, uint8_t *buf)
{
    struct pcw_can_ctrl_info_t m = {0};
    m.protocol_version = (uint8_t)PCW_PROTOCOL_VERSION;
    m.fw_major = (uint8_t)PCW_APP_FW_MAJOR;
    m.fw_minor = (uint8_t)PCW_APP_FW_MINOR;
    m.fw_patch = (uint8_t)PCW_APP_FW_PATCH;
    m.control_period = u16_sat(s->control_period_us);
    m.lockstep = s->lockstep ? 1u : 0u;
    return pcw_can_ctrl_info_pack(buf, &m, 8u);
}

typedef struct {
    uint32_t id;
    uint32_t period_us; /* the DBC's GenMsgCycleTime */
} tlm_entry_t;

static const tlm_entry_t tlm_table[PCW_APP_TLM_COUNT] = {
    [PCW_APP_TLM_STATUS] = {PCW_CAN_CTRL_STATUS_FRAME_ID, PCW_WIRE_CTRL_STATUS_PERIOD_US},
    [PCW_APP_TLM_POSE] = {PCW_CAN_CTRL_POSE_FRAME_ID, PCW_WIRE_CTRL_POSE_PERIOD_US},
    [PCW_APP_TLM_TWIST] = {PCW_CAN_CTRL_TWIST_FRAME_ID, PCW_WIRE_CTRL_TWIST_PERIOD_US},
    [PCW_APP_TLM_TORQUE12] = {PCW_CAN_CTRL_TORQUE12_FRAME_ID, PCW_WIRE_CTRL_TORQUE12_PERIOD_US},
    [PCW_APP_TLM_TORQUE34] = {PCW_CAN_CTRL_TORQUE34_FRAME_ID, PCW_WIRE_CTRL_TORQUE34_PERIOD_US},
    [PCW_APP_TLM_SLIP] = {PCW_CAN_CTRL_SLIP_FRAME_ID, PCW_WIRE_CTRL_SLIP_PERIOD_US},
    [PCW_APP_TLM_DIAG] = {PCW_CAN_CTRL_DIAG_FRAME_ID, PCW_WIRE_CTRL_DIAG_PERIOD_US},
    [PCW_APP_TLM_INFO] = {PCW_CAN_CTRL_INFO_FRAME_ID, PCW_WIRE_CTRL_INFO_PERIOD_US},
};

/* A switch rather than a table of function pointers keeps the call graph checkable. */
static int pack_tlm(pcw_app_tx_t *tx, const pcw_app_snapshot_t *s, pcw_app_tlm_t which,
                    uint8_t *buf)
{
    switch (which) {
    case PCW_APP_TLM_STATUS:
        return pack_status(s, buf);
    case PCW_APP_TLM_POSE:
        return pack_pose(s, buf);
    case PCW_APP_TLM_TWIST:
        return pack_twist(s, buf);
    case PCW_APP_TLM_TORQUE12:
        return pack_torque12(s, buf);
    case PCW_APP_TLM_TORQUE34:
        return pack_torque34(s, buf);
    case PCW_APP_TLM_SLIP:
        return pack_slip(s, buf);
    case PCW_APP_TLM_DIAG: {
        const uint8_t page = tx->diag_page;
        tx->diag_page = (uint8_t)((page + 1u) % DIAG_PAGES_SENT);
        return pack_diag(s, page, buf);
    }
    case PCW_APP_TLM_INFO:
        return pack_info(s, buf);
    default:
        return -1;
    }
}

static void send_telemetry(pcw_app_tx_t *tx, const pcw_app_snapshot_t *s, pcw_app_tx_queue_t *q)
{
    for (size_t i = 0; i < PCW_APP_TLM_COUNT; i++) {
        if (s->now_us < tx->tlm_due_us[i]) {
            continue;
        }
        uint8_t buf[8];
        const int len = pack_tlm(tx, s, (pcw_app_tlm_t)i, buf);
        (void)send(tx, q, (pcw_app_tx_stream_t)(PCW_APP_TXS_TLM0 + i), tlm_table[i].id, buf, len,
                   PCW_APP_TX_RESERVE);
        const uint64_t cycle_us = tlm_table[i].period_us;
        tx->tlm_due_us[i] += cycle_us;
        if (s->now_us >= tx->tlm_due_us[i]) {
            tx->tlm_due_us[i] = s->now_us + cycle_us; /* fell behind: do not burst */
        }
    }
}

void pcw_app_tx_emit(pcw_app_tx_t *tx, const pcw_app_snapshot_t *snap, pcw_app_tx_queue_t *q)
{
    /* Answers first (they keep PCW_APP_TX_RESERVE free for the drive commands), as the
     * requests came before the tick in the step. */
    for (uint8_t k = 0; k < snap->n_param_out; k++) {
        send_param(tx, &snap->param_out[k], q);
    }
    if (snap->drive_cmds && (snap->tick || snap->drive_now)) {
        send_drive_cmds(tx, snap, q);
    }
    if (snap->tick) {
        send_telemetry(tx, snap, q);
    }
}
