/* Wire protocol v1 encoder; the host decoder is src/wire/ in the Rust crate. Both are
 * checked against firmware/protocol/golden_v1.txt. */
#include "frame.h"

uint16_t frame_crc16(const uint8_t *data, uint8_t len)
{
    uint16_t crc = 0xFFFF;
    while (len--) {
        crc ^= (uint16_t)(*data++) << 8;
        for (uint8_t i = 0; i < 8; i++)
            crc = (crc & 0x8000) ? (uint16_t)((crc << 1) ^ 0x1021) : (uint16_t)(crc << 1);
    }
    return crc;
}

static uint8_t *put16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    return p + 2;
}

void frame_payload(const struct frame *f, uint8_t out[FRAME_PAYLOAD_LEN])
{
    uint8_t *p = out;
    uint8_t i;
    *p++ = FRAME_VERSION;
    *p++ = f->status;
    p = put16(p, f->counter);
    p = put16(p, (uint16_t)f->sample_clock);
    p = put16(p, (uint16_t)(f->sample_clock >> 16));
    for (i = 0; i < 3; i++) p = put16(p, f->gyro[i]);
    for (i = 0; i < 3; i++) p = put16(p, f->accel[i]);
    p = put16(p, f->temp);
    p = put16(p, f->diag_stat);
    *p++ = f->mag_counter;
    for (i = 0; i < 3; i++) p = put16(p, f->mag_set[i]);
    for (i = 0; i < 3; i++) p = put16(p, f->mag_reset[i]);
    put16(p, frame_crc16(out, FRAME_PAYLOAD_LEN - 2));
}

void frame_encode(const struct frame *f, uint8_t out[FRAME_WIRE_LEN])
{
    uint8_t payload[FRAME_PAYLOAD_LEN];
    uint8_t code_pos = 0, w = 1, code = 1;
    frame_payload(f, payload);
    /* COBS (Cheshire & Baker 1999); 39 bytes < 254, so exactly one code byte is added. */
    for (uint8_t i = 0; i < FRAME_PAYLOAD_LEN; i++) {
        if (payload[i] == 0) {
            out[code_pos] = code;
            code_pos = w++;
            code = 1;
        } else {
            out[w++] = payload[i];
            code++;
        }
    }
    out[code_pos] = code;
    out[FRAME_WIRE_LEN - 1] = 0;
}
