/* Wire protocol v1 frame (firmware/PROTOCOL.md): payload layout, CRC, COBS.
 * Portable C: built for the AVR and for the host tests (firmware/test/). */
#ifndef TRIFUSE_FRAME_H
#define TRIFUSE_FRAME_H

#include <stdint.h>

#define FRAME_VERSION 1
#define FRAME_PAYLOAD_LEN 39
#define FRAME_WIRE_LEN (FRAME_PAYLOAD_LEN + 2)

/* status bits (payload byte 1) */
#define STATUS_ADIS_READY  0x01
#define STATUS_MAG_VALID   0x02
#define STATUS_TX_OVERFLOW 0x04
#define STATUS_MAG_TIMEOUT 0x08
#define STATUS_ADIS_ALARM  0x10

struct frame {
    uint8_t status;
    uint16_t counter;
    uint32_t sample_clock;   /* Timer1 ticks at F_CPU/8 */
    uint16_t gyro[3];        /* ADIS16350 words as read */
    uint16_t accel[3];
    uint16_t temp;
    uint16_t diag_stat;
    uint8_t mag_counter;
    uint16_t mag_set[3];     /* AD7706 codes after SET */
    uint16_t mag_reset[3];   /* AD7706 codes after RESET */
};

/* CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF). */
uint16_t frame_crc16(const uint8_t *data, uint8_t len);

/* The 39-byte payload, CRC included. */
void frame_payload(const struct frame *f, uint8_t out[FRAME_PAYLOAD_LEN]);

/* COBS-encodes the payload of f and appends the 0x00 delimiter: exactly
 * FRAME_WIRE_LEN bytes into out. */
void frame_encode(const struct frame *f, uint8_t out[FRAME_WIRE_LEN]);

#endif
