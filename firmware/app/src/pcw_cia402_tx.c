/*
 * pcw_cia402_tx.c - drive-bus frames packed from the adapter's const state.
 *
 * Order in one step: NMT commands, SDO requests, then (at a control tick) the RPDO of every
 * running drive and SYNC - so the drives apply this tick's torque at this SYNC and sample the
 * TPDOs there - and the controller's heartbeat when due. Torques go out as per mille of the
 * motor's rated torque (0x6071), rounded, within the drive's own limit (0x6072), and only to a
 * running drive whose demand is ENABLED (zero otherwise). TX reads nothing but *c.
 */
#include <stddef.h>
#include <string.h>

#include "pcw/pcw_cia402.h"

static void put16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)(v >> 8);
}

static void put32(uint8_t *p, uint32_t v)
{
    for (size_t k = 0; k < 4u; k++) {
        p[k] = (uint8_t)((v >> (8u * k)) & 0xFFu);
    }
}

static uint32_t put(pcw_app_tx_queue_t *q, uint32_t id, const uint8_t *data, uint8_t len)
{
    pcw_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = id;
    f.len = len;
    f.bus = PCW_CAN_BUS_DRIVES;
    if (len > 0u) {
        memcpy(f.data, data, len);
    }
    return pcw_app_tx_queue_put(q, &f) ? 0u : 1u;
}

static uint32_t send_sdo(const pcw_cia402_drive_t *d, pcw_app_tx_queue_t *q)
{
    const pcw_cia402_sdo_req_t *r = &d->sdo_req;
    uint8_t b[8] = {0};
    if (r->size == 0u) {
        b[0] = 0x40u; /* initiate upload */
    } else {
        /* initiate download, expedited, size indicated: n = 4 - size unused bytes */
        b[0] = (uint8_t)(0x23u | ((4u - (uint32_t)r->size) << 2));
        put32(&b[4], r->value);
    }
    put16(&b[1], r->index);
    b[3] = r->sub;
    return put(q, PCW_CIA402_COB_SDO_RX + d->node, b, 8u);
}

static uint32_t send_rpdo(const pcw_cia402_t *c, size_t i, pcw_app_tx_queue_t *q)
{
    const pcw_cia402_drive_t *d = &c->drive[i];
    uint8_t b[PCW_CIA402_RPDO1_LEN] = {0};
    const int16_t roll = pcw_cia402_torque_permille(c->torque[2u * i], PCW_CIA402_ROLL_NM_PER_PERMILLE,
                                                    PCW_CIA402_ROLL_MAX_PERMILLE);
    const int16_t steer = pcw_cia402_torque_permille(
        c->torque[2u * i + 1u], PCW_CIA402_STEER_NM_PER_PERMILLE, PCW_CIA402_STEER_MAX_PERMILLE);
    put16(&b[PCW_CIA402_RPDO1_TORQUE_ROLL], (uint16_t)roll);
    put16(&b[PCW_CIA402_RPDO1_TORQUE_STEER], (uint16_t)steer);
    put16(&b[PCW_CIA402_RPDO1_CONTROLWORD_ROLL], d->axis[0].controlword);
    put16(&b[PCW_CIA402_RPDO1_CONTROLWORD_STEER], d->axis[1].controlword);
    return put(q, PCW_CIA402_RPDO1_COB + d->node, b, (uint8_t)PCW_CIA402_RPDO1_LEN);
}

uint32_t pcw_cia402_tx_emit(const pcw_cia402_t *c, pcw_app_tx_queue_t *q)
{
    if (c == NULL || q == NULL) {
        return 0u;
    }
    uint32_t dropped = 0u;
    for (size_t i = 0; i < PCW_CIA402_DRIVES; i++) {
        if (c->out.nmt[i] != 0u) {
            const uint8_t b[2] = {c->out.nmt[i], c->drive[i].node};
            dropped += put(q, PCW_CIA402_COB_NMT, b, 2u);
        }
    }
    for (size_t i = 0; i < PCW_CIA402_DRIVES; i++) {
        if (c->out.sdo[i]) {
            dropped += send_sdo(&c->drive[i], q);
        }
    }
    if (c->out.process) {
        for (size_t i = 0; i < PCW_CIA402_DRIVES; i++) {
            if (c->drive[i].phase == PCW_CIA402_PHASE_RUN) {
                dropped += send_rpdo(c, i, q);
            }
        }
        dropped += put(q, PCW_CIA402_COB_SYNC, NULL, 0u);
    }
    if (c->out.heartbeat) {
        const uint8_t b[1] = {PCW_CIA402_HB_OPERATIONAL};
        dropped += put(q, PCW_CIA402_COB_HEARTBEAT + PCW_CIA402_CONTROLLER_NODE_ID, b, 1u);
    }
    return dropped;
}
