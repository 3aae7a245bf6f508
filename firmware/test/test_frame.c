/* Host test of the firmware's frame code against the golden vectors that the Rust
 * decoder reads too (firmware/protocol/golden_v1.txt, golden_v2.txt): a reordered or
 * resized field breaks both.
 *   data vectors:    the fields encode to exactly the wire bytes
 *   reply vectors:   the fields encode to exactly the wire bytes
 *   command vectors: the wire bytes decode (byte by byte through the receiver) to the
 *                    fields; every single-bit flip, a lost byte and an extra byte are
 *                    rejected
 * usage: test_frame GOLDEN_FILE...  */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "../src/frame.h"

static int failures, checks;

#define MAX_FIELDS 32
struct block {
    char name[128];
    char kind[16]; /* "data" (v1 files have no 'frame' line), "reply", "command" */
    unsigned char wire[64];
    int wire_len;
    int n;
    char key[MAX_FIELDS][32];
    unsigned long val[MAX_FIELDS];
};

static void fail(const struct block *b, const char *what)
{
    failures++;
    fprintf(stderr, "FAIL %s: %s\n", b->name, what);
}

static unsigned long field(const struct block *b, const char *key, int *missing)
{
    for (int i = 0; i < b->n; i++)
        if (strcmp(b->key[i], key) == 0) return b->val[i];
    fprintf(stderr, "FAIL %s: no field %s\n", b->name, key);
    (*missing)++;
    return 0;
}

static void check_bytes(const struct block *b, const uint8_t *out, int len)
{
    checks++;
    if (b->wire_len != len || memcmp(out, b->wire, (size_t)len) != 0) {
        fail(b, "encoded bytes differ from the golden vector");
        for (int i = 0; i < len; i++) fprintf(stderr, "%02x ", out[i]);
        fprintf(stderr, "\n");
    }
}

static void check_data(const struct block *b)
{
    int miss = 0;
    struct frame f;
    static const char *g[3] = {"gyro_x", "gyro_y", "gyro_z"}, *a[3] = {"accel_x", "accel_y", "accel_z"};
    static const char *ms[3] = {"mag_set_x", "mag_set_y", "mag_set_z"};
    static const char *mr[3] = {"mag_reset_x", "mag_reset_y", "mag_reset_z"};
    memset(&f, 0, sizeof f);
    f.version = (uint8_t)field(b, "version", &miss);
    f.status = (uint8_t)field(b, "status", &miss);
    f.counter = (uint16_t)field(b, "counter", &miss);
    f.sample_clock = (uint32_t)field(b, "sample_clock", &miss);
    for (int i = 0; i < 3; i++) {
        f.gyro[i] = (uint16_t)field(b, g[i], &miss);
        f.accel[i] = (uint16_t)field(b, a[i], &miss);
        f.mag_set[i] = (uint16_t)field(b, ms[i], &miss);
        f.mag_reset[i] = (uint16_t)field(b, mr[i], &miss);
    }
    f.temp = (uint16_t)field(b, "temp", &miss);
    f.diag_stat = (uint16_t)field(b, "diag_stat", &miss);
    f.mag_counter = (uint8_t)field(b, "mag_counter", &miss);
    if (miss || b->n != 19) { fail(b, "data vector fields"); return; }
    uint8_t out[FRAME_WIRE_LEN];
    frame_encode(&f, out);
    check_bytes(b, out, FRAME_WIRE_LEN);
}

static void check_reply(const struct block *b)
{
    int miss = 0;
    struct reply r;
    memset(&r, 0, sizeof r);
    if (field(b, "kind", &miss) != REPLY_KIND) fail(b, "kind is not 0x52");
    r.seq = (uint8_t)field(b, "seq", &miss);
    r.command = (uint8_t)field(b, "command", &miss);
    r.result = (uint8_t)field(b, "result", &miss);
    r.smpl_prd = (uint16_t)field(b, "smpl_prd", &miss);
    r.sens_avg = (uint16_t)field(b, "sens_avg", &miss);
    r.mag_rate = (uint8_t)field(b, "mag_rate", &miss);
    r.flags = (uint8_t)field(b, "flags", &miss);
    r.protocol = (uint8_t)field(b, "protocol", &miss);
    r.mcu = (uint8_t)field(b, "mcu", &miss);
    r.firmware = (uint16_t)field(b, "firmware", &miss);
    r.build_id = (uint32_t)field(b, "build_id", &miss);
    r.serial = (uint32_t)field(b, "serial", &miss);
    r.detail = (uint16_t)field(b, "detail", &miss);
    if (miss || b->n != 14) { fail(b, "reply vector fields"); return; }
    uint8_t out[REPLY_WIRE_LEN];
    reply_encode(&r, out);
    check_bytes(b, out, REPLY_WIRE_LEN);
}

/* Feeds bytes through a fresh receiver (primed with a delimiter, as after earlier
 * traffic); returns how many commands it accepted, the last one in *c. */
static int feed(const uint8_t *bytes, int len, struct command *c)
{
    struct cmd_rx rx;
    memset(&rx, 0, sizeof rx);
    int got = 0;
    cmd_rx_push(&rx, 0, c);
    for (int i = 0; i < len; i++) got += cmd_rx_push(&rx, bytes[i], c);
    return got;
}

static void check_command(const struct block *b)
{
    int miss = 0;
    struct command want = {0, 0, 0, 0}, c;
    want.kind = (uint8_t)field(b, "kind", &miss);
    want.seq = (uint8_t)field(b, "seq", &miss);
    want.command = (uint8_t)field(b, "command", &miss);
    want.arg = (uint16_t)field(b, "arg", &miss);
    if (miss || b->n != 4) { fail(b, "command vector fields"); return; }
    checks++;
    if (b->wire_len != CMD_WIRE_LEN) { fail(b, "wire length is not 9"); return; }
    if (feed(b->wire, b->wire_len, &c) != 1 || c.kind != want.kind || c.seq != want.seq ||
        c.command != want.command || c.arg != want.arg) {
        fail(b, "did not decode to the listed fields");
        return;
    }
    /* Garbage before it (no delimiter) does not hide it: resynchronisation. */
    uint8_t buf[32] = {0x11, 0x22, 0x33};
    memcpy(buf + 3, b->wire, CMD_WIRE_LEN);
    checks++;
    if (feed(buf, 3 + CMD_WIRE_LEN, &c) != 1 || c.seq != want.seq) fail(b, "not found after garbage");
    /* Every single-bit flip of the coded bytes is rejected. A flip that makes a zero
     * splits the frame; neither part may decode. */
    for (int bit = 0; bit < CMD_CODED_LEN * 8; bit++) {
        memcpy(buf, b->wire, CMD_WIRE_LEN);
        buf[bit / 8] ^= (uint8_t)(1 << (bit % 8));
        checks++;
        if (feed(buf, CMD_WIRE_LEN, &c) != 0) {
            char msg[64];
            snprintf(msg, sizeof msg, "accepted with bit %d flipped", bit);
            fail(b, msg);
        }
    }
    /* Wrong length: a byte lost (each position) or a byte too many inside the frame. */
    for (int drop = 0; drop < CMD_CODED_LEN; drop++) {
        int n = 0;
        for (int i = 0; i < CMD_WIRE_LEN; i++)
            if (i != drop) buf[n++] = b->wire[i];
        checks++;
        if (feed(buf, n, &c) != 0) fail(b, "accepted with a byte lost");
    }
    for (int at = 1; at < CMD_CODED_LEN; at++) {
        int n = 0;
        for (int i = 0; i < CMD_WIRE_LEN; i++) {
            if (i == at) buf[n++] = 0x5A;
            buf[n++] = b->wire[i];
        }
        checks++;
        if (feed(buf, n, &c) != 0) fail(b, "accepted with a byte inserted");
    }
}

static int run_file(const char *path, int *vectors)
{
    FILE *fp = fopen(path, "r");
    if (!fp) { perror(path); return 2; }
    char line[512];
    struct block b;
    int have = 0;
    memset(&b, 0, sizeof b);
    strcpy(b.kind, "data");
    for (;;) {
        char *got = fgets(line, sizeof line, fp);
        int blank = !got || line[0] == '\n';
        if (blank && have) {
            (*vectors)++;
            if (strcmp(b.kind, "data") == 0) check_data(&b);
            else if (strcmp(b.kind, "reply") == 0) check_reply(&b);
            else if (strcmp(b.kind, "command") == 0) check_command(&b);
            else fail(&b, "unknown frame kind");
            memset(&b, 0, sizeof b);
            strcpy(b.kind, "data");
            have = 0;
        }
        if (!got) break;
        if (line[0] == '#' || line[0] == '\n') continue;
        if (sscanf(line, "name %127s", b.name) == 1) { have = 1; continue; }
        if (sscanf(line, "frame %15s", b.kind) == 1) continue;
        if (strncmp(line, "wire ", 5) == 0) {
            char *p = line + 5;
            unsigned v;
            int n;
            while (sscanf(p, "%2x%n", &v, &n) == 1 && b.wire_len < 64) { b.wire[b.wire_len++] = (unsigned char)v; p += n; }
            continue;
        }
        if (b.n == MAX_FIELDS || sscanf(line, "%31s %lu", b.key[b.n], &b.val[b.n]) != 2) {
            fprintf(stderr, "%s: bad line: %s", path, line);
            fclose(fp);
            return 2;
        }
        b.n++;
    }
    fclose(fp);
    return 0;
}

static void check_fixed(void)
{
    /* CRC catalogue check values (Greg Cook's CRC catalogue: CRC-16/IBM-3740 alias
     * CCITT-FALSE = 0x29B1, CRC-8/SMBUS poly 0x07 init 0 = 0xF4). */
    checks += 2;
    if (frame_crc16((const uint8_t *)"123456789", 9) != 0x29B1) { fprintf(stderr, "FAIL crc16 check value\n"); failures++; }
    if (frame_crc8((const uint8_t *)"123456789", 9) != 0xF4) { fprintf(stderr, "FAIL crc8 check value\n"); failures++; }

    /* Configuration block: round trip, and a damaged or invalid block is refused. */
    struct config c = {0x000F, 0x0104, 2}, d;
    uint8_t blk[CONFIG_BLOCK_LEN];
    config_encode(&c, blk);
    checks++;
    if (!config_decode(blk, &d) || d.smpl_prd != c.smpl_prd || d.sens_avg != c.sens_avg || d.mag_rate != c.mag_rate) {
        fprintf(stderr, "FAIL config round trip\n");
        failures++;
    }
    for (int bit = 0; bit < CONFIG_BLOCK_LEN * 8; bit++) {
        uint8_t x[CONFIG_BLOCK_LEN];
        memcpy(x, blk, sizeof x);
        x[bit / 8] ^= (uint8_t)(1 << (bit % 8));
        checks++;
        if (config_decode(x, &d)) { fprintf(stderr, "FAIL config accepted with bit %d flipped\n", bit); failures++; }
    }
    struct config bad = {0x0000, 0x0402, 3};
    config_encode(&bad, blk);
    checks++;
    if (config_decode(blk, &d)) { fprintf(stderr, "FAIL config with SMPL_PRD 0 accepted\n"); failures++; }
    uint8_t erased[CONFIG_BLOCK_LEN] = {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};
    checks++;
    if (config_decode(erased, &d)) { fprintf(stderr, "FAIL erased EEPROM accepted\n"); failures++; }

    /* Argument rules of PROTOCOL.md v2. */
    static const struct { uint8_t cmd; uint16_t arg; uint8_t ok; } args[] = {
        {CMD_SET_RATE, 0x0001, 1}, {CMD_SET_RATE, 0x000F, 1}, {CMD_SET_RATE, 0x0080, 1},
        {CMD_SET_RATE, 0x00FF, 1}, {CMD_SET_RATE, 0x0000, 0}, {CMD_SET_RATE, 0x0101, 0},
        {CMD_SET_RANGE_FILTER, 0x0402, 1}, {CMD_SET_RANGE_FILTER, 0x0104, 1},
        {CMD_SET_RANGE_FILTER, 0x0206, 1}, {CMD_SET_RANGE_FILTER, 0x0304, 0},
        {CMD_SET_RANGE_FILTER, 0x0407, 0}, {CMD_SET_RANGE_FILTER, 0x0002, 0},
        {CMD_SET_RANGE_FILTER, 0x0412, 0}, {CMD_SET_MAG_RATE, 3, 1}, {CMD_SET_MAG_RATE, 4, 0},
        {CMD_GET_INFO, 0, 1}, {CMD_GET_INFO, 1, 0}, {CMD_RESET, 0, 1}, {0x7F, 0, 0},
    };
    for (unsigned i = 0; i < sizeof args / sizeof args[0]; i++) {
        checks++;
        if (cmd_arg_ok(args[i].cmd, args[i].arg) != args[i].ok) {
            fprintf(stderr, "FAIL command 0x%02x arg 0x%04x: expected %s\n", args[i].cmd, args[i].arg,
                    args[i].ok ? "valid" : "refused");
            failures++;
        }
    }
}

int main(int argc, char **argv)
{
    int vectors = 0;
    if (argc < 2) { fprintf(stderr, "usage: test_frame GOLDEN_FILE...\n"); return 2; }
    for (int i = 1; i < argc; i++) {
        int before = vectors;
        if (run_file(argv[i], &vectors)) return 2;
        if (vectors - before < 4) { fprintf(stderr, "FAIL %s: only %d vectors read\n", argv[i], vectors - before); failures++; }
    }
    check_fixed();
    printf("%d vectors, %d checks: %d passed, %d failed\n", vectors, checks, checks - failures, failures);
    return failures ? 1 : 0;
}
