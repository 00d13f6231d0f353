/* AUTOSAR E2E profile 1 protection: see e2e_p01.h. Written by `regen-hil dbc c-header`. */
#include "e2e_p01.h"

static uint8_t crc8_j1850_byte(uint8_t reg, uint8_t byte)
{
    int bit;

    reg ^= byte;
    for (bit = 0; bit < 8; bit++) {
        if (reg & 0x80u) {
            reg = (uint8_t)((unsigned)(reg << 1) ^ 0x1Du);
        } else {
            reg = (uint8_t)(reg << 1);
        }
    }
    return reg;
}

uint8_t e2e_p01_crc(uint16_t data_id, const uint8_t *payload, size_t length)
{
    uint8_t reg = 0x00u;
    size_t i;

    reg = crc8_j1850_byte(reg, (uint8_t)(data_id & 0xFFu));
    reg = crc8_j1850_byte(reg, (uint8_t)(data_id >> 8));
    for (i = 1u; i < length; i++) {
        reg = crc8_j1850_byte(reg, payload[i]);
    }
    return reg;
}

void e2e_p01_protect(uint16_t data_id, uint8_t *payload, size_t length, uint8_t counter)
{
    payload[1] = (uint8_t)((payload[1] & 0xF0u) | (counter & 0x0Fu));
    payload[0] = e2e_p01_crc(data_id, payload, length);
}

int e2e_p01_check(uint16_t data_id, const uint8_t *payload, size_t length)
{
    if (length < 2u) {
        return 0;
    }
    return payload[0] == e2e_p01_crc(data_id, payload, length);
}

uint8_t e2e_p01_counter(const uint8_t *payload)
{
    return (uint8_t)(payload[1] & 0x0Fu);
}

uint8_t e2e_p01_next_counter(uint8_t counter)
{
    return (uint8_t)((counter + 1u) % E2E_P01_COUNTER_MODULO);
}
