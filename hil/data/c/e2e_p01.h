/*
 * AUTOSAR E2E profile 1 protection for this bus's frames, as firmware/e2e.py does it.
 *
 * Byte 0 of every frame holds the CRC, the low nibble of byte 1 the alive counter (0..14;
 * 15 is reserved). The CRC is CRC8 SAE J1850 (polynomial 0x1D) over the data id's low byte,
 * its high byte, then payload bytes 1..n-1, from a start register of 0x00 with no final XOR
 * (profile 1 chaining; the data id is the frame id). Written by `regen-hil dbc c-header`.
 */
#ifndef E2E_P01_H
#define E2E_P01_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define E2E_P01_COUNTER_MODULO (15u)

/* The profile 1 CRC of a frame (byte 0 is not included). length >= 2. */
uint8_t e2e_p01_crc(uint16_t data_id, const uint8_t *payload, size_t length);

/* Write counter (0..14) into byte 1's low nibble, then the CRC into byte 0. length >= 2. */
void e2e_p01_protect(uint16_t data_id, uint8_t *payload, size_t length, uint8_t counter);

/* 1 when byte 0 is the CRC of the rest of the frame, 0 otherwise (or when length < 2). */
int e2e_p01_check(uint16_t data_id, const uint8_t *payload, size_t length);

/* The alive counter a frame carries. */
uint8_t e2e_p01_counter(const uint8_t *payload);

/* The counter a sender uses after counter. */
uint8_t e2e_p01_next_counter(uint8_t counter);

#ifdef __cplusplus
}
#endif

#endif
