/*
 * pcw_e2e.c - CRC-8/SAE-J1850 and the 4-bit alive counter of the pcw protocol (see pcw_e2e.h).
 *
 * The CRC is computed bit by bit: at most 9 bytes per frame, so a 256-byte table would cost more
 * flash than the cycles it saves.
 */
#include "pcw_e2e.h"

uint8_t pcw_e2e_crc8_update(uint8_t crc, const uint8_t *data, size_t len)
{
    if (data == NULL) {
        return crc;
    }
    for (size_t i = 0; i < len; ++i) {
        crc = (uint8_t)(crc ^ data[i]);
        for (unsigned bit = 0; bit < 8u; ++bit) {
            if ((crc & 0x80u) != 0u) {
                crc = (uint8_t)((uint8_t)(crc << 1) ^ PCW_E2E_CRC_POLY);
            } else {
                crc = (uint8_t)(crc << 1);
            }
        }
    }
    return crc;
}

uint8_t pcw_e2e_crc8(const uint8_t *data, size_t len)
{
    return (uint8_t)(pcw_e2e_crc8_update(PCW_E2E_CRC_INIT, data, len) ^ PCW_E2E_CRC_XOROUT);
}

static bool frame_args_ok(uint32_t id, const uint8_t *data, uint8_t len)
{
    return data != NULL && id <= PCW_E2E_MAX_ID && len >= PCW_E2E_MIN_LEN && len <= PCW_E2E_MAX_LEN;
}

pcw_status_t pcw_e2e_frame_crc(uint32_t id, const uint8_t *data, uint8_t len, uint8_t *crc)
{
    if (!frame_args_ok(id, data, len) || crc == NULL) {
        return PCW_ERR_ARG;
    }
    const uint8_t id_le[2] = {(uint8_t)(id & 0xFFu), (uint8_t)(id >> 8)};
    uint8_t c = pcw_e2e_crc8_update(PCW_E2E_CRC_INIT, id_le, sizeof id_le);
    c = pcw_e2e_crc8_update(c, data, (size_t)len - 1u);
    *crc = (uint8_t)(c ^ PCW_E2E_CRC_XOROUT);
    return PCW_OK;
}

pcw_status_t pcw_e2e_frame_counter(const uint8_t *data, uint8_t len, uint8_t *counter)
{
    if (!frame_args_ok(0u, data, len) || counter == NULL) {
        return PCW_ERR_ARG;
    }
    *counter = (uint8_t)(data[len - 2u] >> 4);
    return PCW_OK;
}

pcw_status_t pcw_e2e_protect(uint32_t id, uint8_t *data, uint8_t len, uint8_t counter)
{
    if (!frame_args_ok(id, data, len) || counter >= PCW_E2E_COUNTER_MOD) {
        return PCW_ERR_ARG;
    }
    data[len - 2u] = (uint8_t)((data[len - 2u] & 0x0Fu) | (uint8_t)(counter << 4));
    return pcw_e2e_frame_crc(id, data, len, &data[len - 1u]);
}

pcw_status_t pcw_e2e_verify(uint32_t id, const uint8_t *data, uint8_t len, bool *crc_ok)
{
    uint8_t crc = 0u;
    if (crc_ok == NULL) {
        return PCW_ERR_ARG;
    }
    const pcw_status_t st = pcw_e2e_frame_crc(id, data, len, &crc);
    if (st != PCW_OK) {
        return st;
    }
    *crc_ok = (crc == data[len - 1u]);
    return PCW_OK;
}

pcw_status_t pcw_e2e_tx_init(pcw_e2e_tx_t *tx)
{
    if (tx == NULL) {
        return PCW_ERR_ARG;
    }
    tx->counter = 0u;
    return PCW_OK;
}

pcw_status_t pcw_e2e_tx_protect(pcw_e2e_tx_t *tx, uint32_t id, uint8_t *data, uint8_t len)
{
    if (tx == NULL || tx->counter >= PCW_E2E_COUNTER_MOD) {
        return PCW_ERR_ARG;
    }
    const pcw_status_t st = pcw_e2e_protect(id, data, len, tx->counter);
    if (st == PCW_OK) {
        tx->counter = (uint8_t)((tx->counter + 1u) % PCW_E2E_COUNTER_MOD);
    }
    return st;
}

pcw_status_t pcw_e2e_rx_init(pcw_e2e_rx_t *rx, uint8_t max_delta, uint8_t sync_count)
{
    if (rx == NULL || max_delta < 1u || max_delta >= PCW_E2E_COUNTER_MOD ||
        sync_count >= PCW_E2E_COUNTER_MOD) {
        return PCW_ERR_ARG;
    }
    rx->max_delta = max_delta;
    rx->sync_count = sync_count;
    return pcw_e2e_rx_reset(rx);
}

pcw_status_t pcw_e2e_rx_reset(pcw_e2e_rx_t *rx)
{
    if (rx == NULL) {
        return PCW_ERR_ARG;
    }
    rx->last = 0u;
    rx->sync_left = 0u;
    rx->have_last = false;
    return PCW_OK;
}

pcw_status_t pcw_e2e_rx_counter(pcw_e2e_rx_t *rx, uint8_t counter, pcw_e2e_check_t *result)
{
    if (rx == NULL || result == NULL || counter >= PCW_E2E_COUNTER_MOD ||
        rx->max_delta < 1u || rx->max_delta >= PCW_E2E_COUNTER_MOD) {
        return PCW_ERR_ARG;
    }
    if (!rx->have_last) {
        rx->have_last = true;
        rx->last = counter;
        rx->sync_left = 0u;
        *result = PCW_E2E_CHECK_INITIAL;
        return PCW_OK;
    }
    const uint8_t delta = (uint8_t)((counter + PCW_E2E_COUNTER_MOD - rx->last) % PCW_E2E_COUNTER_MOD);
    if (delta == 0u) {
        /* The reference stays: a stream of repeats never becomes acceptable. */
        *result = PCW_E2E_CHECK_REPEATED;
        return PCW_OK;
    }
    rx->last = counter;
    if (delta > rx->max_delta) {
        /* Adopt the new counter so the sender is back in sequence with its next frame. */
        rx->sync_left = rx->sync_count;
        *result = PCW_E2E_CHECK_WRONG_SEQUENCE;
        return PCW_OK;
    }
    if (rx->sync_left > 0u) {
        if (delta == 1u) {
            rx->sync_left--;
        } else {
            rx->sync_left = rx->sync_count; /* a jump while resynchronising starts over */
        }
        *result = PCW_E2E_CHECK_SYNC;
        return PCW_OK;
    }
    *result = (delta == 1u) ? PCW_E2E_CHECK_OK : PCW_E2E_CHECK_JUMP;
    return PCW_OK;
}

pcw_status_t pcw_e2e_rx_frame(pcw_e2e_rx_t *rx, uint32_t id, const uint8_t *data, uint8_t len,
                              pcw_e2e_check_t *result)
{
    bool crc_ok = false;
    uint8_t counter = 0u;
    if (rx == NULL || result == NULL) {
        return PCW_ERR_ARG;
    }
    pcw_status_t st = pcw_e2e_verify(id, data, len, &crc_ok);
    if (st != PCW_OK) {
        return st;
    }
    if (!crc_ok) {
        *result = PCW_E2E_CHECK_BAD_CRC;
        return PCW_OK;
    }
    st = pcw_e2e_frame_counter(data, len, &counter);
    if (st != PCW_OK) {
        return st;
    }
    return pcw_e2e_rx_counter(rx, counter, result);
}

bool pcw_e2e_check_accepted(pcw_e2e_check_t result)
{
    return result == PCW_E2E_CHECK_OK || result == PCW_E2E_CHECK_INITIAL ||
           result == PCW_E2E_CHECK_JUMP;
}

const char *pcw_e2e_check_str(pcw_e2e_check_t result)
{
    switch (result) {
    case PCW_E2E_CHECK_OK:
        return "OK";
    case PCW_E2E_CHECK_INITIAL:
        return "INITIAL";
    case PCW_E2E_CHECK_JUMP:
        return "JUMP";
    case PCW_E2E_CHECK_REPEATED:
        return "REPEATED";
    case PCW_E2E_CHECK_WRONG_SEQUENCE:
        return "WRONG_SEQUENCE";
    case PCW_E2E_CHECK_SYNC:
        return "SYNC";
    case PCW_E2E_CHECK_BAD_CRC:
        return "BAD_CRC";
    default:
        return "?";
    }
}
