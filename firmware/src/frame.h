/* Wire protocol frames (firmware/PROTOCOL.md): v1/v2 data frames, v2 replies and
 * commands, the EEPROM configuration block; CRCs and COBS.
 * Portable C with no AVR dependency: built for the AVR and for the host tests
 * (firmware/test/), which check it against protocol/golden_v1.txt and golden_v2.txt. */
#ifndef TRIFUSE_FRAME_H
#define TRIFUSE_FRAME_H

#include <stdint.h>

/* ---- data frame (board -> host) ---------------------------------------------- */
#define FRAME_VERSION 2 /* what this firmware sends; the encoder takes f->version */
#define FRAME_PAYLOAD_LEN 39
#define FRAME_WIRE_LEN (FRAME_PAYLOAD_LEN + 2)

/* status bits (payload byte 1) */
#define STATUS_ADIS_READY  0x01
#define STATUS_MAG_VALID   0x02
#define STATUS_TX_OVERFLOW 0x04
#define STATUS_MAG_TIMEOUT 0x08
#define STATUS_ADIS_ALARM  0x10
#define STATUS_RESET_CAUSE_SHIFT 5 /* bits 5-6, v2 */
#define STATUS_BUSY        0x80   /* v2 */

/* reset causes (status bits 5-6, GET_INFO detail) */
#define CAUSE_POWER_ON 0
#define CAUSE_RESET    1 /* reset pin or RESET command */
#define CAUSE_BROWN_OUT 2
#define CAUSE_WATCHDOG 3

struct frame {
    uint8_t version;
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

/* ---- reply frame (board -> host) --------------------------------------------- */
#define REPLY_KIND 0x52
#define REPLY_PAYLOAD_LEN 26
#define REPLY_WIRE_LEN (REPLY_PAYLOAD_LEN + 2)

#define RESULT_ACK 0
#define RESULT_UNKNOWN_COMMAND 1
#define RESULT_BAD_ARGUMENT 2
#define RESULT_BUSY 3
#define RESULT_EEPROM 4

#define FLAG_CONFIG_DEFAULT 0x01
#define FLAG_SERIAL_UNSET 0x02

struct reply {
    uint8_t seq;
    uint8_t command;
    uint8_t result;
    uint16_t smpl_prd;
    uint16_t sens_avg;
    uint8_t mag_rate;
    uint8_t flags;
    uint8_t protocol;
    uint8_t mcu;
    uint16_t firmware;
    uint32_t build_id;
    uint32_t serial;
    uint16_t detail;
};

/* ---- command frame (host -> board) ------------------------------------------- */
#define CMD_KIND 0x43
#define CMD_PAYLOAD_LEN 7
#define CMD_CODED_LEN (CMD_PAYLOAD_LEN + 1) /* COBS block without the delimiter */
#define CMD_WIRE_LEN (CMD_PAYLOAD_LEN + 2)

#define CMD_GET_INFO 0x01
#define CMD_SET_RATE 0x02
#define CMD_SET_RANGE_FILTER 0x03
#define CMD_SELF_TEST 0x04
#define CMD_GYRO_AUTONULL 0x05
#define CMD_SET_MAG_RATE 0x06
#define CMD_RESET 0x07

struct command {
    uint8_t kind;
    uint8_t seq;
    uint8_t command;
    uint16_t arg;
};

/* Receive state of the command decoder: the last CMD_CODED_LEN bytes since the
 * previous delimiter, in a circular window. */
struct cmd_rx {
    uint8_t win[CMD_CODED_LEN];
    uint8_t pos;   /* next write index in win */
    uint8_t count; /* bytes since the last delimiter, saturating */
};

/* ---- EEPROM configuration block ---------------------------------------------- */
#define CONFIG_MAGIC 0x54
#define CONFIG_LAYOUT 1
#define CONFIG_BLOCK_LEN 8
#define CONFIG_DEFAULT_SMPL_PRD 0x0001
#define CONFIG_DEFAULT_SENS_AVG 0x0402
#define CONFIG_DEFAULT_MAG_RATE 3

struct config {
    uint16_t smpl_prd;
    uint16_t sens_avg;
    uint8_t mag_rate;
};

/* CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF). */
uint16_t frame_crc16(const uint8_t *data, uint8_t len);
/* CRC-8 (poly 0x07, init 0, no reflection, no final XOR): the configuration block's. */
uint8_t frame_crc8(const uint8_t *data, uint8_t len);

/* COBS (Cheshire & Baker 1999) for len < 254: writes len + 1 coded bytes and the 0x00
 * delimiter, len + 2 bytes in all. */
void frame_cobs_encode(const uint8_t *in, uint8_t len, uint8_t *out);
/* Decodes len coded bytes (no delimiter) into out; returns the decoded length, or
 * 0xFF if they are not a COBS block (a zero byte, or a code past the end). */
uint8_t frame_cobs_decode(const uint8_t *in, uint8_t len, uint8_t *out);

/* The 39-byte data payload, CRC included. */
void frame_payload(const struct frame *f, uint8_t out[FRAME_PAYLOAD_LEN]);
/* Data frame: exactly FRAME_WIRE_LEN bytes into out, delimiter included. */
void frame_encode(const struct frame *f, uint8_t out[FRAME_WIRE_LEN]);

/* Reply frame: exactly REPLY_WIRE_LEN bytes into out, delimiter included. */
void reply_encode(const struct reply *r, uint8_t out[REPLY_WIRE_LEN]);

/* Decodes the CMD_CODED_LEN bytes before a delimiter. Returns 1 if they are a COBS
 * block of 7 bytes with a good CRC (any kind), else 0. */
uint8_t cmd_decode(const uint8_t coded[CMD_CODED_LEN], struct command *c);
/* Feeds one received byte. Returns 1 when this byte was a delimiter that ended a
 * CRC-valid 7-byte frame (then *c holds it), else 0. */
uint8_t cmd_rx_push(struct cmd_rx *rx, uint8_t byte, struct command *c);

/* 1 if arg is a valid argument of the known command `command` (PROTOCOL.md v2), 0 if
 * it is out of range or has reserved bits set, or the command is unknown. */
uint8_t cmd_arg_ok(uint8_t command, uint16_t arg);

/* The 8-byte EEPROM configuration block. */
void config_encode(const struct config *c, uint8_t out[CONFIG_BLOCK_LEN]);
/* 1 if the block has the magic, the layout, a good CRC-8 and valid values. */
uint8_t config_decode(const uint8_t in[CONFIG_BLOCK_LEN], struct config *c);

#endif
