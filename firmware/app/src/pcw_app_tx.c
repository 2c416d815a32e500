/*
 * pcw_app_tx.c - drive commands and telemetry.
 *
 * Values are scaled to raw integers here in single precision and clamped to the signal's DBC
 * range before the generated _pack (whose _encode helpers would wrap an out-of-range value and
 * use double). Every frame gets its stream's alive counter and CRC from pcw_e2e_tx_protect().
 * Telemetry is due by the application's clock at the DBC's GenMsgCycleTime and goes out only
 * while PCW_APP_TX_RESERVE slots stay free for the next DriveCmd pair.
 */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "pcw_app_internal.h"
#include "pcw_can.h"

#define TORQUE_SCALE 0.005f
#define TORQUE_RAW_MIN (-4096)
#define TORQUE_RAW_MAX 4095
#define POSE_XY_SCALE 0.0002f
#define POSE_XY_RAW_MIN (-131072)
#define POSE_XY_RAW_MAX 131071
#define ANGLE_SCALE 0.0001f
#define TWIST_SCALE 0.0005f
#define SLIP_SCALE 0.001f
#define DELIVERED_SCALE 0.004f
#define DIAG_PAGES 7u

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

static int16_t raw16(float v, float scale)
{
    return (int16_t)pcw_app_to_raw(v, scale, INT16_MIN, INT16_MAX);
}

static uint16_t u16_wrap(uint32_t v)
{
    return (uint16_t)(v & 0xFFFFu);
}

static uint8_t u8_wrap(uint32_t v)
{
    return (uint8_t)(v & 0xFFu);
}

bool pcw_app_tx_send(pcw_app_t *app, pcw_app_tx_stream_t stream, uint32_t id, uint8_t *data,
                     uint8_t len, uint32_t reserve)
{
    (void)pcw_e2e_tx_protect(&app->e2e_tx[stream], id, data, len);
    if (pcw_app_tx_queue_free(&app->tx) <= reserve) {
        app->cnt.tx_overflows++;
        return false;
    }
    pcw_can_frame_t f;
    f.id = id;
    f.len = len;
    f.flags = 0u;
    memset(f.data, 0, sizeof f.data);
    memcpy(f.data, data, len);
    if (!pcw_app_tx_queue_put(&app->tx, &f)) {
        app->cnt.tx_overflows++;
        return false;
    }
    return true;
}

/* ------------------------------------------------------------------- drive side --------- */

static int16_t torque_raw(float t)
{
    return (int16_t)pcw_app_to_raw(t, TORQUE_SCALE, TORQUE_RAW_MIN, TORQUE_RAW_MAX);
}

void pcw_app_tx_drive_cmds(pcw_app_t *app)
{
    uint8_t buf[8];
    struct pcw_can_drive_cmd12_t a = {0};
    a.torque_roll1 = torque_raw(app->torque[0]);
    a.torque_steer1 = torque_raw(app->torque[1]);
    a.torque_roll2 = torque_raw(app->torque[2]);
    a.torque_steer2 = torque_raw(app->torque[3]);
    if (pcw_can_drive_cmd12_pack(buf, &a, sizeof buf) == (int)PCW_CAN_DRIVE_CMD12_LENGTH) {
        (void)pcw_app_tx_send(app, PCW_APP_TXS_DRIVE12, PCW_CAN_DRIVE_CMD12_FRAME_ID, buf,
                              PCW_CAN_DRIVE_CMD12_LENGTH, 0u);
    }
    struct pcw_can_drive_cmd34_t b = {0};
    b.torque_roll3 = torque_raw(app->torque[4]);
    b.torque_steer3 = torque_raw(app->torque[5]);
    b.torque_roll4 = torque_raw(app->torque[6]);
    b.torque_steer4 = torque_raw(app->torque[7]);
    if (pcw_can_drive_cmd34_pack(buf, &b, sizeof buf) == (int)PCW_CAN_DRIVE_CMD34_LENGTH) {
        (void)pcw_app_tx_send(app, PCW_APP_TXS_DRIVE34, PCW_CAN_DRIVE_CMD34_FRAME_ID, buf,
                              PCW_CAN_DRIVE_CMD34_LENGTH, 0u);
    }
}

/* -------------------------------------------------------------------- telemetry --------- */

static void tx_tlm(pcw_app_t *app, pcw_app_tlm_t which, uint32_t id, uint8_t *buf, int len)
{
    if (len > 0 && len <= 8) {
        (void)pcw_app_tx_send(app, (pcw_app_tx_stream_t)(PCW_APP_TXS_TLM0 + which), id, buf,
                              (uint8_t)len, PCW_APP_TX_RESERVE);
    }
}

static void send_status(pcw_app_t *app)
{
    uint8_t buf[8];
    pcw_app_info_t info;
    (void)pcw_app_get_info(app, &info);
    struct pcw_can_ctrl_status_t m = {0};
    m.state = (uint8_t)app->state;
    m.scheme = (uint8_t)app->mode.scheme;
    m.compensation = app->mode.compensation ? 1u : 0u;
    m.torque_limits = app->mode.torque_limits ? 1u : 0u;
    m.fault_code = (uint8_t)app->fault;
    m.limited_joints = info.limited;
    m.slip_wheels = (uint8_t)(info.slip_mask & 0x0Fu);
    m.goal_status = (uint8_t)app->goal_status;
    m.move_progress = (uint8_t)pcw_app_to_raw(info.move_progress * 100.0f, 0.5f, 0, 200);
    m.rx_rejects = u8_wrap(app->cnt.rx_rejects);
    m.goal_counter = (uint8_t)(app->goal_counter & 0x0Fu);
    tx_tlm(app, PCW_APP_TLM_STATUS, PCW_CAN_CTRL_STATUS_FRAME_ID, buf,
           pcw_can_ctrl_status_pack(buf, &m, sizeof buf));
}

static void send_pose(pcw_app_t *app)
{
    uint8_t buf[8];
    struct pcw_can_ctrl_pose_t m = {0};
    m.x = pcw_app_to_raw(app->ctrl.pose.v[0], POSE_XY_SCALE, POSE_XY_RAW_MIN, POSE_XY_RAW_MAX);
    m.y = pcw_app_to_raw(app->ctrl.pose.v[1], POSE_XY_SCALE, POSE_XY_RAW_MIN, POSE_XY_RAW_MAX);
    m.theta = raw16(pcw_kin_wrap_angle(app->ctrl.pose.v[2]), ANGLE_SCALE);
    tx_tlm(app, PCW_APP_TLM_POSE, PCW_CAN_CTRL_POSE_FRAME_ID, buf,
           pcw_can_ctrl_pose_pack(buf, &m, sizeof buf));
}

static void send_twist(pcw_app_t *app)
{
    uint8_t buf[8];
    struct pcw_can_ctrl_twist_t m = {0};
    if (app->out_valid) {
        m.vx = raw16(app->out.twist.v[0], TWIST_SCALE);
        m.vy = raw16(app->out.twist.v[1], TWIST_SCALE);
        m.w = raw16(app->out.twist.v[2], TWIST_SCALE);
    }
    tx_tlm(app, PCW_APP_TLM_TWIST, PCW_CAN_CTRL_TWIST_FRAME_ID, buf,
           pcw_can_ctrl_twist_pack(buf, &m, sizeof buf));
}

static void send_torques(pcw_app_t *app)
{
    uint8_t buf[8];
    struct pcw_can_ctrl_torque12_t a = {0};
    a.torque_roll1 = torque_raw(app->torque[0]);
    a.torque_steer1 = torque_raw(app->torque[1]);
    a.torque_roll2 = torque_raw(app->torque[2]);
    a.torque_steer2 = torque_raw(app->torque[3]);
    tx_tlm(app, PCW_APP_TLM_TORQUE12, PCW_CAN_CTRL_TORQUE12_FRAME_ID, buf,
           pcw_can_ctrl_torque12_pack(buf, &a, sizeof buf));
}

static void send_torques34(pcw_app_t *app)
{
    uint8_t buf[8];
    struct pcw_can_ctrl_torque34_t b = {0};
    b.torque_roll3 = torque_raw(app->torque[4]);
    b.torque_steer3 = torque_raw(app->torque[5]);
    b.torque_roll4 = torque_raw(app->torque[6]);
    b.torque_steer4 = torque_raw(app->torque[7]);
    tx_tlm(app, PCW_APP_TLM_TORQUE34, PCW_CAN_CTRL_TORQUE34_FRAME_ID, buf,
           pcw_can_ctrl_torque34_pack(buf, &b, sizeof buf));
}

static void send_slip(pcw_app_t *app)
{
    uint8_t buf[8];
    struct pcw_can_ctrl_slip_t m = {0};
    if (app->out_valid) {
        m.slip1 = (uint16_t)pcw_app_to_raw(app->out.slip[0], SLIP_SCALE, 0, 1023);
        m.slip2 = (uint16_t)pcw_app_to_raw(app->out.slip[1], SLIP_SCALE, 0, 1023);
        m.slip3 = (uint16_t)pcw_app_to_raw(app->out.slip[2], SLIP_SCALE, 0, 1023);
        m.slip4 = (uint16_t)pcw_app_to_raw(app->out.slip[3], SLIP_SCALE, 0, 1023);
        m.delivered = (uint8_t)pcw_app_to_raw(app->out.delivered, DELIVERED_SCALE, 0, 255);
        m.scaled = (app->out.flags & PCW_CTRL_FLAG_SCALED) != 0u ? 1u : 0u;
    } else {
        m.delivered = (uint8_t)pcw_app_to_raw(1.0f, DELIVERED_SCALE, 0, 255);
    }
    tx_tlm(app, PCW_APP_TLM_SLIP, PCW_CAN_CTRL_SLIP_FRAME_ID, buf,
           pcw_can_ctrl_slip_pack(buf, &m, sizeof buf));
}

static void send_diag(pcw_app_t *app)
{
    uint8_t buf[8];
    const pcw_app_counters_t *c = &app->cnt;
    struct pcw_can_ctrl_diag_t m = {0};
    m.page = app->diag_page;
    switch (app->diag_page) {
    case 0:
        m.rej_bad_crc = u16_wrap(c->rejects[PCW_APP_REJ_BAD_CRC]);
        m.rej_bad_counter = u16_wrap(c->rejects[PCW_APP_REJ_BAD_COUNTER]);
        break;
    case 1:
        m.rej_bad_length = u16_wrap(c->rejects[PCW_APP_REJ_BAD_LENGTH]);
        m.rej_unknown_id = u16_wrap(c->rejects[PCW_APP_REJ_UNKNOWN_ID]);
        break;
    case 2:
        /* The DBC has one counter for both: a non-finite value is out of every range. */
        m.rej_out_of_range = u16_wrap(c->rejects[PCW_APP_REJ_OUT_OF_RANGE] +
                                      c->rejects[PCW_APP_REJ_NONFINITE]);
        m.rej_not_allowed = u16_wrap(c->rejects[PCW_APP_REJ_NOT_ALLOWED]);
        break;
    case 3:
        m.counter_jumps = u16_wrap(c->counter_jumps);
        m.rej_total = u16_wrap(c->rx_rejects);
        break;
    case 4:
        m.can_state = (uint8_t)app->bus.state;
        m.tx_err_count = app->bus.tx_err_cnt;
        m.rx_err_count = app->bus.rx_err_cnt;
        m.bus_off_count = u8_wrap(app->bus.bus_off_count);
        m.tx_dropped = u8_wrap(c->tx_overflows);
        break;
    case 5:
        m.cycle_overruns = (uint16_t)(c->cycle_overruns & 0x0FFFu);
        m.cycle_time_last = c->cycle_time_last_us > 0xFFFFu ? 0xFFFFu
                                                            : (uint16_t)c->cycle_time_last_us;
        m.cycle_time_max = c->cycle_time_max_us > 0xFFFFu ? 0xFFFFu
                                                          : (uint16_t)c->cycle_time_max_us;
        break;
    default: {
        m.drive_missed1 = u8_wrap(app->drive[0].missed);
        m.drive_missed2 = u8_wrap(app->drive[1].missed);
        m.drive_missed3 = u8_wrap(app->drive[2].missed);
        m.drive_missed4 = u8_wrap(app->drive[3].missed);
        uint64_t age_ms = 4095u;
        if (app->host_seen && app->now_us >= app->host_last_us) {
            age_ms = (app->now_us - app->host_last_us) / 1000u;
        }
        m.host_heartbeat_age = (uint16_t)(age_ms > 4095u ? 4095u : age_ms);
        break;
    }
    }
    app->diag_page = (uint8_t)((app->diag_page + 1u) % DIAG_PAGES);
    tx_tlm(app, PCW_APP_TLM_DIAG, PCW_CAN_CTRL_DIAG_FRAME_ID, buf,
           pcw_can_ctrl_diag_pack(buf, &m, sizeof buf));
}

static void send_info(pcw_app_t *app)
{
    uint8_t buf[8];
    struct pcw_can_ctrl_info_t m = {0};
    m.protocol_version = (uint8_t)PCW_PROTOCOL_VERSION;
    m.fw_major = (uint8_t)PCW_APP_FW_MAJOR;
    m.fw_minor = (uint8_t)PCW_APP_FW_MINOR;
    m.fw_patch = (uint8_t)PCW_APP_FW_PATCH;
    m.control_period = app->cfg.control_period_us > 0xFFFFu ? 0xFFFFu
                                                            : (uint16_t)app->cfg.control_period_us;
    m.lockstep = app->cfg.lockstep ? 1u : 0u;
    tx_tlm(app, PCW_APP_TLM_INFO, PCW_CAN_CTRL_INFO_FRAME_ID, buf,
           pcw_can_ctrl_info_pack(buf, &m, sizeof buf));
}

/* Cycle times of the DBC (GenMsgCycleTime), ms. */
static const uint16_t tlm_cycle_ms[PCW_APP_TLM_COUNT] = {
    [PCW_APP_TLM_STATUS] = PCW_CAN_CTRL_STATUS_CYCLE_TIME_MS,
    [PCW_APP_TLM_POSE] = PCW_CAN_CTRL_POSE_CYCLE_TIME_MS,
    [PCW_APP_TLM_TWIST] = PCW_CAN_CTRL_TWIST_CYCLE_TIME_MS,
    [PCW_APP_TLM_TORQUE12] = PCW_CAN_CTRL_TORQUE12_CYCLE_TIME_MS,
    [PCW_APP_TLM_TORQUE34] = PCW_CAN_CTRL_TORQUE34_CYCLE_TIME_MS,
    [PCW_APP_TLM_SLIP] = PCW_CAN_CTRL_SLIP_CYCLE_TIME_MS,
    [PCW_APP_TLM_DIAG] = PCW_CAN_CTRL_DIAG_CYCLE_TIME_MS,
    [PCW_APP_TLM_INFO] = PCW_CAN_CTRL_INFO_CYCLE_TIME_MS,
};

/* A switch rather than a table of function pointers keeps the call graph checkable. */
static void send_tlm(pcw_app_t *app, pcw_app_tlm_t which)
{
    switch (which) {
    case PCW_APP_TLM_STATUS:
        send_status(app);
        break;
    case PCW_APP_TLM_POSE:
        send_pose(app);
        break;
    case PCW_APP_TLM_TWIST:
        send_twist(app);
        break;
    case PCW_APP_TLM_TORQUE12:
        send_torques(app);
        break;
    case PCW_APP_TLM_TORQUE34:
        send_torques34(app);
        break;
    case PCW_APP_TLM_SLIP:
        send_slip(app);
        break;
    case PCW_APP_TLM_DIAG:
        send_diag(app);
        break;
    case PCW_APP_TLM_INFO:
        send_info(app);
        break;
    default:
        break;
    }
}

void pcw_app_tx_telemetry(pcw_app_t *app)
{
    for (size_t i = 0; i < PCW_APP_TLM_COUNT; i++) {
        if (app->now_us < app->tlm_due_us[i]) {
            continue;
        }
        send_tlm(app, (pcw_app_tlm_t)i);
        const uint64_t cycle_us = (uint64_t)tlm_cycle_ms[i] * 1000u;
        app->tlm_due_us[i] += cycle_us;
        if (app->now_us >= app->tlm_due_us[i]) {
            app->tlm_due_us[i] = app->now_us + cycle_us; /* fell behind: do not burst */
        }
    }
}

void pcw_app_tx_param_response(pcw_app_t *app, uint8_t op, uint8_t field, uint8_t index,
                               float value, uint8_t result)
{
    uint8_t buf[8];
    struct pcw_can_ctrl_param_response_t m = {0};
    m.op = op;
    m.field = field;
    m.index = index;
    m.value = value;
    m.result = result;
    const int len = pcw_can_ctrl_param_response_pack(buf, &m, sizeof buf);
    if (len == (int)PCW_CAN_CTRL_PARAM_RESPONSE_LENGTH) {
        (void)pcw_app_tx_send(app, PCW_APP_TXS_PARAM, PCW_CAN_CTRL_PARAM_RESPONSE_FRAME_ID, buf,
                              (uint8_t)len, PCW_APP_TX_RESERVE);
    }
}
