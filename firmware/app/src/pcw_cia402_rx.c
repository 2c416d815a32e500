/*
 * pcw_cia402_rx.c - drive-bus frames -> CiA 402 adapter events (decode only).
 *
 * What the controller consumes on the drive bus (COB-IDs of the CiA 301 pre-defined connection
 * set, node IDs and PDO layout from build/gen/pcw_cia402_cfg.h): the drives' heartbeats and boot-up
 * (0x700 + node), EMCY (0x080 + node), SDO answers (0x580 + node) and the two TPDOs. Everything
 * else on a CANopen bus (SYNC, NMT, RPDOs, other nodes) is someone else's: IGNORED, not an error.
 * A frame of ours with the wrong length, a remote or an extended frame is BAD. No state is read
 * or changed here.
 */
#include <stddef.h>

#include "pcw/pcw_cia402.h"

static const uint8_t node_ids[PCW_CIA402_DRIVES] = PCW_CIA402_NODE_IDS;

static uint16_t u16le(const uint8_t *p)
{
    return (uint16_t)((uint16_t)p[0] | (uint16_t)((uint16_t)p[1] << 8));
}

static uint32_t u32le(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static int32_t i32le(const uint8_t *p)
{
    const uint32_t u = u32le(p);
    /* two's complement without implementation-defined conversion */
    return u <= 0x7FFFFFFFu ? (int32_t)u : -(int32_t)(~u) - 1;
}

/* Drive index of a node ID, or -1. */
static int drive_of(uint32_t node)
{
    for (size_t i = 0; i < PCW_CIA402_DRIVES; i++) {
        if (node_ids[i] == node) {
            return (int)i;
        }
    }
    return -1;
}

pcw_cia402_rx_result_t pcw_cia402_rx_frame(const pcw_can_frame_t *f, pcw_cia402_event_t *ev)
{
    if (f == NULL || ev == NULL) {
        return PCW_CIA402_RX_BAD;
    }
    const uint32_t id = f->id;
    const uint32_t node = id & 0x7Fu;
    const uint32_t fn = id & 0x780u;
    const int d = (id <= PCW_CAN_STD_ID_MAX) ? drive_of(node) : -1;
    if (d < 0 || node == 0u) {
        return PCW_CIA402_RX_IGNORED;
    }
    pcw_cia402_event_kind_t kind;
    uint8_t want_len;
    if (fn == PCW_CIA402_COB_HEARTBEAT) {
        kind = PCW_CIA402_EV_HEARTBEAT;
        want_len = 1u;
    } else if (fn == PCW_CIA402_COB_EMCY) {
        kind = PCW_CIA402_EV_EMCY;
        want_len = 8u;
    } else if (fn == PCW_CIA402_COB_SDO_TX) {
        kind = PCW_CIA402_EV_SDO;
        want_len = 8u;
    } else if (fn == PCW_CIA402_TPDO1_COB) {
        kind = PCW_CIA402_EV_TPDO1;
        want_len = (uint8_t)PCW_CIA402_TPDO1_LEN;
    } else if (fn == PCW_CIA402_TPDO2_COB) {
        kind = PCW_CIA402_EV_TPDO2;
        want_len = (uint8_t)PCW_CIA402_TPDO2_LEN;
    } else {
        return PCW_CIA402_RX_IGNORED;
    }
    if ((f->flags & (PCW_CAN_FLAG_EXT | PCW_CAN_FLAG_RTR | PCW_CAN_FLAG_ERR)) != 0u ||
        f->len != want_len) {
        return PCW_CIA402_RX_BAD;
    }
    const uint8_t *b = f->data;
    ev->kind = kind;
    ev->drive = (uint8_t)d;
    switch (kind) {
    case PCW_CIA402_EV_HEARTBEAT:
        ev->u.nmt_state = (uint8_t)(b[0] & 0x7Fu); /* bit 7 is the node-guarding toggle */
        break;
    case PCW_CIA402_EV_EMCY:
        ev->u.emcy.code = u16le(&b[0]);
        ev->u.emcy.reg = b[2];
        break;
    case PCW_CIA402_EV_SDO:
        ev->u.sdo.cmd = b[0];
        ev->u.sdo.index = u16le(&b[1]);
        ev->u.sdo.sub = b[3];
        ev->u.sdo.data = u32le(&b[4]);
        break;
    case PCW_CIA402_EV_TPDO1:
        ev->u.tpdo1.position = i32le(&b[PCW_CIA402_TPDO1_POSITION_STEER]);
        ev->u.tpdo1.velocity = i32le(&b[PCW_CIA402_TPDO1_VELOCITY_STEER]);
        break;
    default:
        ev->u.tpdo2.velocity = i32le(&b[PCW_CIA402_TPDO2_VELOCITY_ROLL]);
        ev->u.tpdo2.statusword[0] = u16le(&b[PCW_CIA402_TPDO2_STATUSWORD_ROLL]);
        ev->u.tpdo2.statusword[1] = u16le(&b[PCW_CIA402_TPDO2_STATUSWORD_STEER]);
        break;
    }
    return PCW_CIA402_RX_EVENT;
}
