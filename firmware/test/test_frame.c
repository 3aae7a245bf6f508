/* Host test of the firmware's frame encoder against firmware/protocol/golden_v1.txt,
 * the vectors the Rust decoder reads too: a reordered field breaks both. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "../src/frame.h"

static int failures, vectors;

static void check(const char *name, struct frame *f, const unsigned char *wire, int wire_len)
{
    uint8_t out[FRAME_WIRE_LEN];
    frame_encode(f, out);
    vectors++;
    if (wire_len != FRAME_WIRE_LEN || memcmp(out, wire, FRAME_WIRE_LEN) != 0) {
        failures++;
        fprintf(stderr, "FAIL %s: encoded bytes differ from the golden vector\n", name);
        for (int i = 0; i < FRAME_WIRE_LEN; i++) fprintf(stderr, "%02x ", out[i]);
        fprintf(stderr, "\n");
    }
}

int main(int argc, char **argv)
{
    const char *path = argc > 1 ? argv[1] : "protocol/golden_v1.txt";
    FILE *fp = fopen(path, "r");
    if (!fp) { perror(path); return 2; }
    char line[512], name[128] = "";
    unsigned char wire[64];
    int wire_len = 0, have = 0;
    struct frame f;
    memset(&f, 0, sizeof f);
    unsigned long v;
    char key[64];
    for (;;) {
        char *got = fgets(line, sizeof line, fp);
        int blank = !got || line[0] == '\n';
        if (blank && have) {
            check(name, &f, wire, wire_len);
            memset(&f, 0, sizeof f);
            have = 0;
            wire_len = 0;
        }
        if (!got) break;
        if (line[0] == '#' || line[0] == '\n') continue;
        if (sscanf(line, "name %127s", name) == 1) { have = 1; continue; }
        if (strncmp(line, "wire ", 5) == 0) {
            char *p = line + 5;
            unsigned b;
            int n;
            while (sscanf(p, "%2x%n", &b, &n) == 1 && wire_len < 64) { wire[wire_len++] = (unsigned char)b; p += n; }
            continue;
        }
        if (sscanf(line, "%63s %lu", key, &v) != 2) { fprintf(stderr, "bad line: %s", line); return 2; }
#define FIELD(k, lv) else if (strcmp(key, k) == 0) lv = v
        if (0) {}
        else if (strcmp(key, "version") == 0) {
            if (v != FRAME_VERSION) { fprintf(stderr, "FAIL %s: version %lu\n", name, v); failures++; }
        }
        FIELD("status", f.status);
        FIELD("counter", f.counter);
        FIELD("sample_clock", f.sample_clock);
        FIELD("gyro_x", f.gyro[0]); FIELD("gyro_y", f.gyro[1]); FIELD("gyro_z", f.gyro[2]);
        FIELD("accel_x", f.accel[0]); FIELD("accel_y", f.accel[1]); FIELD("accel_z", f.accel[2]);
        FIELD("temp", f.temp);
        FIELD("diag_stat", f.diag_stat);
        FIELD("mag_counter", f.mag_counter);
        FIELD("mag_set_x", f.mag_set[0]); FIELD("mag_set_y", f.mag_set[1]); FIELD("mag_set_z", f.mag_set[2]);
        FIELD("mag_reset_x", f.mag_reset[0]); FIELD("mag_reset_y", f.mag_reset[1]); FIELD("mag_reset_z", f.mag_reset[2]);
        else { fprintf(stderr, "unknown field %s\n", key); return 2; }
    }
    fclose(fp);
    /* CRC catalogue check value. */
    if (frame_crc16((const uint8_t *)"123456789", 9) != 0x29B1) { fprintf(stderr, "FAIL crc check value\n"); failures++; }
    if (vectors < 4) { fprintf(stderr, "FAIL only %d vectors read\n", vectors); failures++; }
    printf("%d passed, %d failed\n", vectors + 1 - failures, failures);
    return failures ? 1 : 0;
}
