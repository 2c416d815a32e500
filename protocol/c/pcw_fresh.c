/*
 * pcw_fresh.c - the freshness-bound CRC of the host's frames (see pcw_fresh.h).
 */
#include "pcw_fresh.h"

#include <stddef.h>

static bool key_ok(const pcw_fresh_key_t *key)
{
    return key != NULL && key->boot_nonce <= PCW_FRESH_BOOT_NONCE_MAX &&
           key->host_nonce <= PCW_FRESH_HOST_NONCE_MAX;
}

pcw_status_t pcw_fresh_crc(uint32_t id, const pcw_fresh_key_t *key, uint32_t fv,
                           const uint8_t *data, uint8_t len, uint8_t *crc)
{
    if (!key_ok(key) || data == NULL || crc == NULL || id > PCW_E2E_MAX_ID ||
        len < PCW_E2E_MIN_LEN || len > PCW_E2E_MAX_LEN) {
        return PCW_ERR_ARG;
    }
    const uint64_t k = (uint64_t)key->boot_nonce | ((uint64_t)key->seq << 24) |
                       ((uint64_t)key->host_nonce << 40);
    uint8_t head[2u + PCW_FRESH_KEY_LEN + 4u];
    head[0] = (uint8_t)(id & 0xFFu);
    head[1] = (uint8_t)(id >> 8);
    for (size_t i = 0; i < PCW_FRESH_KEY_LEN; i++) {
        head[2u + i] = (uint8_t)(k >> (8u * i));
    }
    for (size_t i = 0; i < 4u; i++) {
        head[2u + PCW_FRESH_KEY_LEN + i] = (uint8_t)(fv >> (8u * i));
    }
    uint8_t c = pcw_e2e_crc8_update(PCW_E2E_CRC_INIT, head, sizeof head);
    c = pcw_e2e_crc8_update(c, data, (size_t)len - 1u);
    *crc = (uint8_t)(c ^ PCW_E2E_CRC_XOROUT);
    return PCW_OK;
}

pcw_status_t pcw_fresh_protect(uint32_t id, const pcw_fresh_key_t *key, uint32_t fv,
                               uint8_t *data, uint8_t len)
{
    if (data == NULL || len < PCW_E2E_MIN_LEN || len > PCW_E2E_MAX_LEN) {
        return PCW_ERR_ARG;
    }
    data[len - 2u] = (uint8_t)((data[len - 2u] & 0x0Fu) | (uint8_t)((fv & 0x0Fu) << 4));
    return pcw_fresh_crc(id, key, fv, data, len, &data[len - 1u]);
}

pcw_status_t pcw_fresh_rx_init(pcw_fresh_rx_t *rx)
{
    if (rx == NULL) {
        return PCW_ERR_ARG;
    }
    rx->next_fv = 0u;
    return PCW_OK;
}

pcw_status_t pcw_fresh_rx_check(pcw_fresh_rx_t *rx, uint32_t id, const pcw_fresh_key_t *key,
                                const uint8_t *data, uint8_t len, pcw_e2e_check_t *result,
                                uint8_t *lost)
{
    uint8_t counter = 0u;
    if (rx == NULL || result == NULL) {
        return PCW_ERR_ARG;
    }
    pcw_status_t st = pcw_e2e_frame_counter(data, len, &counter);
    if (st != PCW_OK) {
        return st;
    }
    const uint8_t d = (uint8_t)((counter + PCW_E2E_COUNTER_MOD - (rx->next_fv & 0x0Fu)) %
                                PCW_E2E_COUNTER_MOD);
    uint8_t crc = 0u;
    if (lost != NULL) {
        *lost = 0u;
    }
    if (d <= PCW_FRESH_MAX_AHEAD) {
        const uint32_t fv = rx->next_fv + d;
        st = pcw_fresh_crc(id, key, fv, data, len, &crc);
        if (st != PCW_OK) {
            return st;
        }
        if (crc == data[len - 1u]) {
            rx->next_fv = fv + 1u;
            if (lost != NULL) {
                *lost = d;
            }
            *result = d == 0u ? PCW_E2E_CHECK_OK : PCW_E2E_CHECK_JUMP;
            return PCW_OK;
        }
        *result = PCW_E2E_CHECK_BAD_CRC;
        return PCW_OK;
    }
    *result = PCW_E2E_CHECK_BAD_CRC;
    if (rx->next_fv > 0u) {
        st = pcw_fresh_crc(id, key, rx->next_fv - 1u, data, len, &crc);
        if (st != PCW_OK) {
            return st;
        }
        if (crc == data[len - 1u]) {
            *result = PCW_E2E_CHECK_REPEATED;
        }
    }
    return PCW_OK;
}
