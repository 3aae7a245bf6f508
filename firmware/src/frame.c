/* Wire protocol encoders and the command decoder; the host side is src/core/wire/ in
 * the Rust crate. Both are checked against firmware/protocol/golden_v*.txt. */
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

uint8_t frame_crc8(const uint8_t *data, uint8_t len)
{
    uint8_t crc = 0;
    while (len--) {
        crc ^= *data++;
        for (uint8_t i = 0; i < 8; i++)
            crc = (crc & 0x80) ? (uint8_t)((crc << 1) ^ 0x07) : (uint8_t)(crc << 1);
    }
    return crc;
}

void frame_cobs_encode(const uint8_t *in, uint8_t len, uint8_t *out)
{
    /* Below 254 bytes no block reaches the 0xFF code, so exactly one code byte is added. */
    uint8_t code_pos = 0, w = 1, code = 1;
    for (uint8_t i = 0; i < len; i++) {
        if (in[i] == 0) {
            out[code_pos] = code;
            code_pos = w++;
            code = 1;
        } else {
            out[w++] = in[i];
            code++;
        }
    }
    out[code_pos] = code;
    out[w] = 0;
}

uint8_t frame_cobs_decode(const uint8_t *in, uint8_t len, uint8_t *out)
{
    uint8_t i = 0, o = 0;
    while (i < len) {
        uint8_t code = in[i];
        /* A zero cannot be inside a block; a code must not point past the end. */
        if (code == 0 || code > (uint8_t)(len - i)) return 0xFF;
        for (uint8_t k = 1; k < code; k++) {
            if (in[i + k] == 0) return 0xFF;
            out[o++] = in[i + k];
        }
        i = (uint8_t)(i + code);
        if (i < len && code != 0xFF) out[o++] = 0;
    }
    return o;
}

static uint8_t *put16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    return p + 2;
}

static uint8_t *put32(uint8_t *p, uint32_t v)
{
    p = put16(p, (uint16_t)v);
    return put16(p, (uint16_t)(v >> 16));
}

static uint16_t get16(const uint8_t *p)
{
    return (uint16_t)(p[0] | (uint16_t)p[1] << 8);
}

void frame_payload(const struct frame *f, uint8_t out[FRAME_PAYLOAD_LEN])
{
    uint8_t *p = out;
    uint8_t i;
    *p++ = f->version;
    *p++ = f->status;
    p = put16(p, f->counter);
    p = put32(p, f->sample_clock);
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
    frame_payload(f, payload);
    frame_cobs_encode(payload, FRAME_PAYLOAD_LEN, out);
}

void reply_encode(const struct reply *r, uint8_t out[REPLY_WIRE_LEN])
{
    uint8_t payload[REPLY_PAYLOAD_LEN];
    uint8_t *p = payload;
    *p++ = REPLY_KIND;
    *p++ = r->seq;
    *p++ = r->command;
    *p++ = r->result;
    p = put16(p, r->smpl_prd);
    p = put16(p, r->sens_avg);
    *p++ = r->mag_rate;
    *p++ = r->flags;
    *p++ = r->protocol;
    *p++ = r->mcu;
    p = put16(p, r->firmware);
    p = put32(p, r->build_id);
    p = put32(p, r->serial);
    p = put16(p, r->detail);
    put16(p, frame_crc16(payload, REPLY_PAYLOAD_LEN - 2));
    frame_cobs_encode(payload, REPLY_PAYLOAD_LEN, out);
}

uint8_t cmd_decode(const uint8_t coded[CMD_CODED_LEN], struct command *c)
{
    uint8_t p[CMD_PAYLOAD_LEN];
    if (frame_cobs_decode(coded, CMD_CODED_LEN, p) != CMD_PAYLOAD_LEN) return 0;
    if (frame_crc16(p, CMD_PAYLOAD_LEN - 2) != get16(p + 5)) return 0;
    c->kind = p[0];
    c->seq = p[1];
    c->command = p[2];
    c->arg = get16(p + 3);
    return 1;
}

uint8_t cmd_rx_push(struct cmd_rx *rx, uint8_t byte, struct command *c)
{
    if (byte != 0) {
        rx->win[rx->pos] = byte;
        rx->pos = (uint8_t)((rx->pos + 1) % CMD_CODED_LEN);
        if (rx->count < 0xFF) rx->count++;
        return 0;
    }
    /* Delimiter: fewer bytes than a command's block cannot be one; with more, the last
     * CMD_CODED_LEN are tried (garbage before a command whose delimiter was lost). */
    uint8_t enough = rx->count >= CMD_CODED_LEN;
    rx->count = 0;
    if (!enough) return 0;
    uint8_t coded[CMD_CODED_LEN];
    for (uint8_t i = 0; i < CMD_CODED_LEN; i++)
        coded[i] = rx->win[(uint8_t)((rx->pos + i) % CMD_CODED_LEN)];
    return cmd_decode(coded, c);
}

uint8_t cmd_arg_ok(uint8_t command, uint16_t arg)
{
    switch (command) {
    case CMD_GET_INFO:
    case CMD_SELF_TEST:
    case CMD_GYRO_AUTONULL:
    case CMD_RESET:
        return arg == 0;
    case CMD_SET_RATE:
        /* bits 15:8 reserved; time base 0 with N = 0 (1638.4/s) exceeds the line */
        return (arg & 0xFF00) == 0 && arg != 0;
    case CMD_SET_RANGE_FILTER: {
        uint8_t range = (uint8_t)((arg >> 8) & 7);
        return (arg & 0xF8F8) == 0 && (range == 1 || range == 2 || range == 4) && (arg & 7) <= 6;
    }
    case CMD_SET_MAG_RATE:
        return arg <= 3;
    default:
        return 0;
    }
}

void config_encode(const struct config *c, uint8_t out[CONFIG_BLOCK_LEN])
{
    out[0] = CONFIG_MAGIC;
    out[1] = CONFIG_LAYOUT;
    put16(out + 2, c->smpl_prd);
    put16(out + 4, c->sens_avg);
    out[6] = c->mag_rate;
    out[7] = frame_crc8(out, CONFIG_BLOCK_LEN - 1);
}

uint8_t config_decode(const uint8_t in[CONFIG_BLOCK_LEN], struct config *c)
{
    if (in[0] != CONFIG_MAGIC || in[1] != CONFIG_LAYOUT) return 0;
    if (frame_crc8(in, CONFIG_BLOCK_LEN - 1) != in[7]) return 0;
    struct config v = {get16(in + 2), get16(in + 4), in[6]};
    /* A block from a future layout or a bad writer is refused like a damaged one. */
    if (!cmd_arg_ok(CMD_SET_RATE, v.smpl_prd) || !cmd_arg_ok(CMD_SET_RANGE_FILTER, v.sens_avg) ||
        !cmd_arg_ok(CMD_SET_MAG_RATE, v.mag_rate))
        return 0;
    *c = v;
    return 1;
}
