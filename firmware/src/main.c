/* trifuse board firmware: ADIS16350 + HMC1043/AD7706 -> wire protocol v2 over the UART.
 *
 * Timing: the ADIS16350 samples at its SMPL_PRD rate (819.2 Hz by default) and signals
 * data ready on DIO1, which drives Timer1's input capture: the capture register is the
 * sample clock (F_CPU/8 = 1.8432 MHz), extended to 32 bits by the overflow count. Per
 * sample the main loop reads the ADIS16350 words, advances the magnetometer state
 * machine by one step and queues one 41-byte frame for the interrupt-driven UART (0.89
 * ms of a 1.22 ms period). Only then does it look at host commands (at most one per
 * 10 ms), so a command never delays a sample's capture or read.
 * Facts: ../shared/docs/board.md; protocol: firmware/PROTOCOL.md ("Protocol v2"). */
#include "board.h" /* first: F_CPU for util/delay.h */

#include <string.h>

#include <avr/eeprom.h>
#include <avr/fuse.h>
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/wdt.h>
#include <util/atomic.h>
#include <util/delay.h>

#include "frame.h"

#ifndef BUILD_ID
#define BUILD_ID 0 /* the Makefile passes the first 32 bits of the git commit */
#endif
#define FIRMWARE_VERSION 0x0200 /* 2.0 */
#define PROTOCOL_VERSION 2

/* ---- Fuses (in the ELF's .fuse section; `make fuses` writes them, `make fuse-check`
 * compares them with README.md). 0 = programmed. */
#if defined(__AVR_ATmega8__)
/* ATmega8 datasheet (2486): "Device Clocking Options" and "Crystal Oscillator Operating
 * Modes": CKSEL3..0 = 1111 with CKOPT programmed, the only crystal mode above 8 MHz;
 * "Start-up Times for the Crystal Oscillator": SUT = 11 (16K CK + 64 ms, slowly rising
 * power); "Fuse Low Byte": BODEN and BODLEVEL programmed (brown-out at 4.0 V). "Fuse High
 * Byte": SPIEN, CKOPT, EESAVE (chip erase keeps serial and configuration), BOOTSZ 00
 * (default). lfuse 0x3F, hfuse 0xC1. */
FUSES = {
    .low = FUSE_BODLEVEL & FUSE_BODEN,
    .high = FUSE_SPIEN & FUSE_CKOPT & FUSE_EESAVE & FUSE_BOOTSZ1 & FUSE_BOOTSZ0,
};
#else
/* ATmega328P datasheet: "Low Power Crystal Oscillator Operating Modes": CKSEL3..1 = 111
 * for 8-16 MHz, CKSEL0 = 1 and SUT = 11 (16K CK + 14 CK + 65 ms, slowly rising power);
 * CKDIV8 unprogrammed. High byte: SPIEN, EESAVE, BOOTSZ 00. Extended: BODLEVEL = 100,
 * 4.3 V (4.0 V is not offered). lfuse 0xFF, hfuse 0xD1, efuse 0xFC. */
FUSES = {
    .low = 0xFF,
    .high = FUSE_SPIEN & FUSE_EESAVE & FUSE_BOOTSZ1 & FUSE_BOOTSZ0,
    .extended = FUSE_BODLEVEL1 & FUSE_BODLEVEL0,
};
#endif

/* ---- Timer1 ticks (F_CPU/8) ------------------------------------------------- */
#define TICKS_PER_S (F_CPU / 8)
#define TICKS_10MS (TICKS_PER_S / 100)
#define TICKS_50MS (TICKS_PER_S / 20)
#define TICKS_100MS (TICKS_PER_S / 10)
/* Data-ready deadline: two sample periods plus this margin (the watchdog's 30 ms come on top). */
#define DR_MARGIN_TICKS (TICKS_PER_S / 200)

/* ---- ADIS16350 ---------------------------------------------------------------- */
#define ADIS_XGYRO 0x04
#define ADIS_YGYRO 0x06
#define ADIS_ZGYRO 0x08
#define ADIS_XACCL 0x0A
#define ADIS_YACCL 0x0C
#define ADIS_ZACCL 0x0E
#define ADIS_XTEMP 0x10
#define ADIS_MSC_CTRL 0x34
#define ADIS_SMPL_PRD 0x36
#define ADIS_SENS_AVG 0x38
#define ADIS_DIAG_STAT 0x3C
#define ADIS_GLOB_CMD 0x3E
#define ADIS_WORD_EA 0x4000
#define ADIS_MSC_DR 0x0006        /* data ready on, active high, DIO1 */
#define ADIS_MSC_SELF_TEST 0x0400 /* bit 10: internal self-test, clears when done */
#define ADIS_GLOB_AUTONULL 0x01   /* GLOB_CMD bit 0 */
#define ADIS_GLOB_RESET 0x80      /* GLOB_CMD bit 7 */
/* Start-up time: 220 ms (staging driver) to 290 ms (mainline); we wait 300 ms. */
#define ADIS_STARTUP_MS 300
/* Stall between 16-bit SPI frames [U: the datasheet's tSTALL was not reachable; Linux
 * uses 50 us at low SCLK]. 16 us keeps a read of 9 words under 0.25 ms. */
#define ADIS_STALL_US 16

/* ---- AD7706 (the seed's "AD776") ------------------------------------------------- */
#define ADC_COMM_DATA_READ 0x38 /* RS = data register, read */
#define ADC_COMM_SETUP_WRITE 0x10
#define ADC_COMM_CLOCK_WRITE 0x20
#define ADC_SETUP_NORMAL_GAIN1_BIPOLAR 0x00
/* Clock register: 0 0 0 CLKDIS CLKDIV CLK FS1 FS0 (AD7705/06 datasheet). CLKDIV 0 and
 * CLK 1 for the 2.4576 MHz crystal [U: the board's crystal], FS = the rate code: 50, 60,
 * 250, 500 Hz. (v1 wrote 0x0F, which also set CLKDIV.) */
#define ADC_CLOCK_CLK 0x04
/* A conversion is due 3 update periods after a channel change (filter settling) and 1
 * after a read; give up after 8, in time, so the limit follows SET_MAG_RATE. */
#define ADC_TIMEOUT_PERIODS 8
static const uint16_t adc_period_ticks[4] = {TICKS_PER_S / 50, TICKS_PER_S / 60, TICKS_PER_S / 250,
                                             TICKS_PER_S / 500};

/* ---- Reset cause --------------------------------------------------------------- */
/* .noinit survives a watchdog reset (the C start-up clears only .bss). The RESET command
 * leaves the magic and its seq here, so the next start reports cause 1 and answers a
 * retried RESET without resetting again. */
#define RESET_MAGIC 0xC0DE
static uint16_t reset_magic __attribute__((section(".noinit")));
static uint8_t reset_seq __attribute__((section(".noinit")));
static uint8_t reset_flags __attribute__((section(".noinit")));

/* Runs before .data/.bss are set up. Reads and clears the reset flags and stops the
 * watchdog: on the 328P a watchdog reset leaves it running at its shortest period, and
 * WDE can be cleared only after WDRF (datasheet, "Watchdog Timer").
 * Then the stack paint (avr-libc FAQ technique): RAM from the end of .noinit to RAMEND
 * is filled with 0xC5; the firmware-in-the-loop harness finds the lowest byte the stack
 * overwrote, which gives the measured stack peak. */
extern uint8_t _end;
void early_init(void) __attribute__((naked, used, section(".init3")));
void early_init(void)
{
    reset_flags = RESET_FLAGS;
    RESET_FLAGS = 0;
    wdt_disable();
    uint8_t *p = &_end;
    while (p <= (uint8_t *)RAMEND) *p++ = 0xC5;
}

/* ---- Timer1: sample clock ---------------------------------------------------------- */
static volatile uint16_t t1_overflows;
static volatile uint32_t capture_ticks;
static volatile uint8_t sample_ready;

ISR(TIMER1_OVF_vect) { t1_overflows++; }

ISR(TIMER1_CAPT_vect)
{
    uint16_t icr = ICR1;
    uint16_t ovf = t1_overflows;
    /* An overflow pending with a small capture value happened before the capture. */
    if ((TIMER1_FLAGS & (1 << TOV1)) && icr < 0x8000) ovf++;
    capture_ticks = ((uint32_t)ovf << 16) | icr;
    sample_ready = 1;
}

/* The 32-bit Timer1 count now (same time base as the sample clock). */
static uint32_t now_ticks(void)
{
    uint16_t t, ovf;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        t = TCNT1;
        ovf = t1_overflows;
        if ((TIMER1_FLAGS & (1 << TOV1)) && t < 0x8000) ovf++;
    }
    return ((uint32_t)ovf << 16) | t;
}

/* ---- UART transmit ring --------------------------------------------------------- */
/* 256 bytes: uint8_t indices wrap by themselves, and a reply (28) fits beside five data
 * frames (41 each). */
static volatile uint8_t tx_buf[256];
static volatile uint8_t tx_head, tx_tail;

ISR(UART_UDRE_VECT)
{
    uint8_t t = tx_tail;
    if (tx_head == t) {
        UART_UCSRB &= (uint8_t)~(1 << UART_UDRIE);
        return;
    }
    UART_UDR = tx_buf[t];
    tx_tail = (uint8_t)(t + 1);
}

/* Queues a whole frame or nothing (so the stream never carries half a frame). */
static uint8_t tx_queue(const uint8_t *bytes, uint8_t len)
{
    uint8_t h = tx_head;
    if ((uint8_t)(tx_tail - h - 1) < len) return 0;
    for (uint8_t i = 0; i < len; i++) tx_buf[h++] = bytes[i];
    tx_head = h;
    UART_UCSRB |= (1 << UART_UDRIE);
    return 1;
}

/* ---- UART receive ring (commands) ---------------------------------------------- */
#define RX_SIZE 32 /* power of two; a byte arriving when it is full is lost */
static volatile uint8_t rx_buf[RX_SIZE];
static volatile uint8_t rx_head, rx_tail;

ISR(UART_RX_VECT)
{
    uint8_t b = UART_UDR; /* read even when full: clears RXC */
    uint8_t h = rx_head, next = (uint8_t)((h + 1) & (RX_SIZE - 1));
    if (next != rx_tail) {
        rx_buf[h] = b;
        rx_head = next;
    }
}

/* ---- SPI ---------------------------------------------------------------------- */
static uint8_t spi_byte(uint8_t out)
{
    SPDR = out;
    /* No time-out: a hung transfer is caught by the watchdog. */
    while (!(SPSR & (1 << SPIF))) {
    }
    return SPDR;
}

/* SPR0 set: F_CPU/8 with SPI2X, F_CPU/16 = 0.92 MHz without. The ADIS16350 allows SCLK
 * <= 1 MHz once SMPL_PRD[6:0] > 9 (board.md section 1); we slow down for time base 1 too. */
static void spi_set_slow(uint8_t slow) { SPSR = slow ? 0 : (1 << SPI2X); }

static uint8_t rate_needs_slow_spi(uint16_t smpl_prd)
{
    return (smpl_prd & 0x80) || (smpl_prd & 0x7F) > 9;
}

/* One sample period: 1638.4/(N+1) or 52.85/(N+1) SPS (board.md section 1). */
static uint32_t sample_period_ticks(uint16_t smpl_prd)
{
    uint32_t n1 = (uint32_t)(smpl_prd & 0x7F) + 1;
    return n1 * ((smpl_prd & 0x80) ? 34876UL /* 1843200 / 52.85 */ : 1125UL /* 1843200 / 1638.4 */);
}

/* One 16-bit ADIS16350 frame: sends `out`, returns the word the previous frame asked for. */
static uint16_t adis_frame(uint16_t out)
{
    ADIS_CS_PORT &= (uint8_t)~(1 << ADIS_CS_BIT);
    uint16_t in = (uint16_t)spi_byte((uint8_t)(out >> 8)) << 8;
    in |= spi_byte((uint8_t)out);
    ADIS_CS_PORT |= (1 << ADIS_CS_BIT);
    _delay_us(ADIS_STALL_US);
    return in;
}

/* One byte per write frame: 0x80 | address, data. */
static void adis_write_byte(uint8_t addr, uint8_t value)
{
    adis_frame((uint16_t)(((0x80 | addr) << 8) | value));
}

static void adis_write(uint8_t addr, uint16_t value)
{
    /* Low byte to addr, high byte to addr + 1. */
    adis_write_byte(addr, (uint8_t)value);
    adis_write_byte((uint8_t)(addr + 1), (uint8_t)(value >> 8));
}

static uint16_t adis_read(uint8_t addr)
{
    adis_frame((uint16_t)addr << 8);
    return adis_frame((uint16_t)addr << 8);
}

static uint8_t adc_transfer(uint8_t out)
{
    ADC_CS_PORT &= (uint8_t)~(1 << ADC_CS_BIT);
    uint8_t in = spi_byte(out);
    ADC_CS_PORT |= (1 << ADC_CS_BIT);
    return in;
}

/* AD7706 channels AIN1, AIN2, AIN3 have codes 00, 01, 11 (board.md section 3). */
static const uint8_t adc_channel_code[3] = {0, 1, 3};

/* The channel bits of every communication-register write select the channel, so the
 * data read must carry the current axis too. */
static uint16_t adc_read_data(uint8_t axis)
{
    ADC_CS_PORT &= (uint8_t)~(1 << ADC_CS_BIT);
    spi_byte((uint8_t)(ADC_COMM_DATA_READ | adc_channel_code[axis]));
    uint16_t v = (uint16_t)spi_byte(0xFF) << 8;
    v |= spi_byte(0xFF);
    ADC_CS_PORT |= (1 << ADC_CS_BIT);
    return v;
}

static struct config cfg;

static void adc_select(uint8_t axis)
{
    adc_transfer((uint8_t)(ADC_COMM_CLOCK_WRITE | adc_channel_code[axis]));
    adc_transfer((uint8_t)(ADC_CLOCK_CLK | cfg.mag_rate));
    adc_transfer((uint8_t)(ADC_COMM_SETUP_WRITE | adc_channel_code[axis]));
    adc_transfer(ADC_SETUP_NORMAL_GAIN1_BIPOLAR);
}

/* SET/RESET strap pulse: at least 2 us, reads 20 us or more later (HMC100x datasheet, AN213). */
static void strap_pulse(uint8_t bit)
{
    SR_PORT |= (1 << bit);
    _delay_us(3);
    SR_PORT &= (uint8_t)~(1 << bit);
}

/* ---- Magnetometer state machine: one step per sample period ------------------ */
static struct {
    uint8_t phase;    /* 0 = SET, 1 = RESET */
    uint8_t axis;
    uint32_t started; /* Timer1 ticks when the awaited conversion began */
    uint16_t set[3], reset[3];
} mag;

static void mag_select(uint8_t axis, uint32_t now)
{
    adc_select(axis);
    mag.started = now;
}

/* Returns 1 when a full SET/RESET cycle of three axes completed, 2 on a timeout. */
static uint8_t mag_step(uint32_t now)
{
    if (ADC_DRDY_PIN & (1 << ADC_DRDY_BIT)) {
        if (now - mag.started > (uint32_t)adc_period_ticks[cfg.mag_rate] * ADC_TIMEOUT_PERIODS) {
            mag_select(mag.axis, now);
            return 2;
        }
        return 0;
    }
    mag.started = now; /* the next conversion of this channel runs from here */
    uint16_t v = adc_read_data(mag.axis);
    if (mag.phase == 0) mag.set[mag.axis] = v;
    else mag.reset[mag.axis] = v;
    if (++mag.axis < 3) {
        mag_select(mag.axis, now);
        return 0;
    }
    mag.axis = 0;
    uint8_t done = mag.phase == 1;
    mag.phase ^= 1;
    strap_pulse(mag.phase == 0 ? SR_SET_BIT : SR_RESET_BIT);
    _delay_us(20);
    mag_select(0, now);
    return done;
}

/* ---- Configuration, identity, EEPROM ---------------------------------------- */
#define EE_SERIAL ((uint32_t *)0x000)
#define EE_CONFIG ((uint8_t *)0x010)

static uint8_t flags;       /* reply `flags` */
static uint32_t serial;
static uint8_t reset_cause; /* of this start: GET_INFO detail */
static uint8_t cause_shown; /* status bits 5-6 carry it until a GET_INFO was answered */
static uint32_t dr_timeout; /* data-ready deadline after a sample, ticks */

/* Non-blocking EEPROM writer: an ATmega8 byte write takes 8.5 ms, so each call writes at
 * most one changed byte, and only when the previous write is done. A byte that does not
 * read back after three writes marks the EEPROM failed (NACK EEPROM). */
static uint8_t ee_image[CONFIG_BLOCK_LEN];
static uint8_t ee_idx = CONFIG_BLOCK_LEN; /* next byte to compare; CONFIG_BLOCK_LEN = idle */
static uint8_t ee_tries, ee_failed;

static void ee_store(void)
{
    config_encode(&cfg, ee_image);
    ee_idx = 0;
    ee_tries = 0;
}

static void ee_step(void)
{
    if (ee_idx >= CONFIG_BLOCK_LEN || !eeprom_is_ready()) return;
    while (eeprom_read_byte(EE_CONFIG + ee_idx) == ee_image[ee_idx]) {
        ee_tries = 0;
        if (++ee_idx == CONFIG_BLOCK_LEN) return;
    }
    if (++ee_tries > 3) {
        ee_failed = 1;
        ee_idx = CONFIG_BLOCK_LEN;
        return;
    }
    eeprom_write_byte(EE_CONFIG + ee_idx, ee_image[ee_idx]);
}

/* ---- Replies and commands ----------------------------------------------------- */
static uint8_t reply_wire[REPLY_WIRE_LEN];
static uint8_t reply_pending, reply_clears_cause;
/* The last acknowledged command and its reply, for retries (PROTOCOL.md "Idempotent"). */
static uint8_t kept_wire[REPLY_WIRE_LEN];
static uint8_t kept_seq, kept_cmd;
static uint16_t kept_arg;

static struct cmd_rx crx;
static uint32_t last_cmd; /* ticks when the last command was taken */

static uint8_t busy;       /* the running long command (SELF_TEST, GYRO_AUTONULL) or 0 */
static uint32_t busy_start;
static uint8_t run_seq;    /* its seq: the reply comes when it ends */
static uint16_t st_diag;   /* DIAG_STAT bits seen during the self-test */
static uint32_t deadline;  /* the watchdog is fed in the wait loop only before this */

static void reply_build(uint8_t seq, uint8_t command, uint8_t result, uint16_t detail)
{
    struct reply r;
    r.seq = seq;
    r.command = command;
    r.result = result;
    r.smpl_prd = cfg.smpl_prd;
    r.sens_avg = cfg.sens_avg;
    r.mag_rate = cfg.mag_rate;
    r.flags = flags;
    r.protocol = PROTOCOL_VERSION;
    r.mcu = BOARD_MCU_ID;
    r.firmware = FIRMWARE_VERSION;
    r.build_id = BUILD_ID;
    r.serial = serial;
    r.detail = detail;
    reply_encode(&r, reply_wire);
}

/* Queues the pending reply if the ring has room; else it waits for the next period. */
static void reply_flush(void)
{
    if (!reply_pending || !tx_queue(reply_wire, REPLY_WIRE_LEN)) return;
    reply_pending = 0;
    if (reply_clears_cause) cause_shown = 0;
    reply_clears_cause = 0;
}

static void reply_send(uint8_t seq, uint8_t command, uint8_t result, uint16_t detail)
{
    reply_build(seq, command, result, detail);
    if (result == RESULT_ACK) {
        memcpy(kept_wire, reply_wire, REPLY_WIRE_LEN);
        kept_seq = seq;
        kept_cmd = command;
    }
    reply_pending = 1;
    reply_flush();
}

static void apply_rate_timing(void)
{
    spi_set_slow(rate_needs_slow_spi(cfg.smpl_prd));
    dr_timeout = 2 * sample_period_ticks(cfg.smpl_prd) + DR_MARGIN_TICKS;
}

/* SELF_TEST and GYRO_AUTONULL are answered when they end (PROTOCOL.md, Rules). */
static void start_busy(uint8_t cmd, uint8_t seq, uint32_t now)
{
    busy = cmd;
    run_seq = seq;
    busy_start = now;
    /* The part may pause data ready while it tests or nulls: wait for it longer. */
    deadline = now + TICKS_100MS + dr_timeout;
}

/* RESET: the reply leaves the UART, then the ADIS16350 and this MCU reset. */
static void __attribute__((noreturn)) reset_board(uint8_t seq)
{
    while (reply_pending) {
        wdt_reset();
        reply_flush();
    }
    while (tx_head != tx_tail) wdt_reset();
    while (!(UART_UCSRA & (1 << UART_UDRE))) {
    }
    /* UDR is empty, so the last byte is in the shift register: 10 bits = 21.7 us. */
    _delay_us(30);
    adis_write_byte(ADIS_GLOB_CMD, ADIS_GLOB_RESET);
    reset_magic = RESET_MAGIC;
    reset_seq = seq;
    cli();
    for (;;) {
    } /* the watchdog (30 ms) resets */
}

static void execute(const struct command *c, uint32_t now)
{
    uint8_t cmd = c->command;
    if (kept_cmd && c->kind == CMD_KIND && c->seq == kept_seq && cmd == kept_cmd && c->arg == kept_arg) {
        /* A retry: the kept reply, not executed again. */
        memcpy(reply_wire, kept_wire, REPLY_WIRE_LEN);
        reply_pending = 1;
        reply_flush();
        return;
    }
    if (busy && c->kind == CMD_KIND && cmd == busy && c->seq == run_seq && c->arg == 0)
        return; /* a repeat of the running command: its reply comes when it ends */
    if (c->kind != CMD_KIND || cmd == 0 || cmd > CMD_RESET) {
        reply_send(c->seq, cmd, RESULT_UNKNOWN_COMMAND, 0);
        return;
    }
    if (!cmd_arg_ok(cmd, c->arg)) {
        reply_send(c->seq, cmd, RESULT_BAD_ARGUMENT, 0);
        return;
    }
    if (busy && cmd != CMD_GET_INFO) {
        reply_send(c->seq, cmd, RESULT_BUSY, 0);
        return;
    }
    uint8_t is_set = cmd == CMD_SET_RATE || cmd == CMD_SET_RANGE_FILTER || cmd == CMD_SET_MAG_RATE;
    if (is_set && ee_failed) {
        reply_send(c->seq, cmd, RESULT_EEPROM, 0);
        return;
    }
    uint16_t detail = 0;
    switch (cmd) {
    case CMD_GET_INFO:
        detail = reset_cause;
        reply_clears_cause = 1;
        break;
    case CMD_SET_RATE: {
        /* Written at the current SPI clock, which suits the rate in force; then the
         * clock that suits the new one. The next data ready may still follow the old
         * period [U: when the part switches], so the longer deadline holds once. */
        uint32_t old_timeout = dr_timeout;
        adis_write(ADIS_SMPL_PRD, c->arg);
        cfg.smpl_prd = c->arg;
        apply_rate_timing();
        deadline = now + (old_timeout > dr_timeout ? old_timeout : dr_timeout);
        break;
    }
    case CMD_SET_RANGE_FILTER:
        adis_write(ADIS_SENS_AVG, c->arg);
        cfg.sens_avg = c->arg;
        break;
    case CMD_SELF_TEST:
        adis_write_byte(ADIS_MSC_CTRL + 1, (uint8_t)((ADIS_MSC_DR | ADIS_MSC_SELF_TEST) >> 8));
        st_diag = 0;
        start_busy(cmd, c->seq, now);
        return;
    case CMD_GYRO_AUTONULL:
        adis_write_byte(ADIS_GLOB_CMD, ADIS_GLOB_AUTONULL);
        start_busy(cmd, c->seq, now);
        return;
    case CMD_SET_MAG_RATE:
        cfg.mag_rate = (uint8_t)c->arg;
        mag_select(mag.axis, now); /* restart the conversion at the new rate */
        break;
    case CMD_RESET:
        reply_send(c->seq, cmd, RESULT_ACK, 0);
        reset_board(c->seq);
    }
    if (is_set) ee_store();
    kept_arg = c->arg;
    reply_send(c->seq, cmd, RESULT_ACK, detail);
}

static void busy_step(uint32_t now)
{
    uint16_t detail = 0;
    if (busy == CMD_GYRO_AUTONULL) {
        if (now - busy_start < TICKS_50MS) return; /* [U] duration, PROTOCOL.md */
    } else {
        if ((adis_read(ADIS_MSC_CTRL) & ADIS_MSC_SELF_TEST) && now - busy_start < TICKS_100MS) return;
        st_diag |= adis_read(ADIS_DIAG_STAT);
        detail = st_diag;
    }
    uint8_t cmd = busy;
    busy = 0;
    kept_arg = 0;
    reply_send(run_seq, cmd, RESULT_ACK, detail);
}

/* After a data frame was queued (or, at slow rates, while waiting for one): the pending
 * reply, the running self-test or auto-null, then at most one command per 10 ms. */
static void service(uint32_t now)
{
    reply_flush();
    if (reply_pending) return;
    if (busy) {
        busy_step(now);
        if (reply_pending) return;
    }
    if (now - last_cmd < TICKS_10MS) return;
    while (rx_tail != rx_head) {
        uint8_t t = rx_tail;
        uint8_t b = rx_buf[t];
        rx_tail = (uint8_t)((t + 1) & (RX_SIZE - 1));
        struct command c;
        if (cmd_rx_push(&crx, b, &c)) {
            last_cmd = now;
            execute(&c, now);
            return;
        }
    }
}

static void load_config(void)
{
    uint8_t blk[CONFIG_BLOCK_LEN];
    eeprom_read_block(blk, EE_CONFIG, CONFIG_BLOCK_LEN);
    if (!config_decode(blk, &cfg)) {
        cfg.smpl_prd = CONFIG_DEFAULT_SMPL_PRD;
        cfg.sens_avg = CONFIG_DEFAULT_SENS_AVG;
        cfg.mag_rate = CONFIG_DEFAULT_MAG_RATE;
        flags |= FLAG_CONFIG_DEFAULT;
    }
    serial = eeprom_read_dword(EE_SERIAL);
    if (serial == 0xFFFFFFFFUL) flags |= FLAG_SERIAL_UNSET;
}

int main(void)
{
    /* The reset cause (PROTOCOL.md v2): power-on first, since a supply ramp may also
     * trip the brown-out detector; a watchdog reset that the RESET command asked for
     * is cause 1. */
    uint8_t rf = reset_flags;
    if (rf & (1 << PORF)) reset_cause = CAUSE_POWER_ON;
    else if (rf & (1 << WDRF)) reset_cause = reset_magic == RESET_MAGIC ? CAUSE_RESET : CAUSE_WATCHDOG;
    else if (rf & (1 << BORF)) reset_cause = CAUSE_BROWN_OUT;
    else if (rf & (1 << EXTRF)) reset_cause = CAUSE_RESET;
    else reset_cause = CAUSE_POWER_ON;
    cause_shown = 1;
    uint8_t by_command = reset_cause == CAUSE_RESET && reset_magic == RESET_MAGIC;
    reset_magic = 0;
    /* 30 ms (32.5 ms typ. at 5 V on the ATmega8, 32 ms on the 328P): fed once per sample
     * and, while waiting, only before the data-ready deadline. */
    wdt_enable(WDTO_30MS);

    /* Outputs: chip selects high, strap low, SPI master, mode 3, F_CPU/16 until the
     * rate is known (the ADIS16350 may still run a slow rate after a watchdog reset). */
    DDRB = (1 << ADIS_CS_BIT) | (1 << ADC_CS_BIT) | (1 << PB3) | (1 << PB5);
    PORTB = (1 << ADIS_CS_BIT) | (1 << ADC_CS_BIT);
    DDRD = (1 << PD1) | (1 << SR_SET_BIT) | (1 << SR_RESET_BIT);
    SPCR = (1 << SPE) | (1 << MSTR) | (1 << CPOL) | (1 << CPHA) | (1 << SPR0);
    spi_set_slow(1);
    uart_set_format();
    UART_UCSRB = (1 << UART_TXEN);

    /* Timer1 free-running at F_CPU/8, capture on the rising data-ready edge. */
    TCCR1A = 0;
    TCCR1B = (1 << ICES1) | (1 << CS11);
    TIMER1_MASK = (1 << TOIE1) | (1 << TIMER1_CAPT_IE);

    load_config();
    if (by_command) {
        /* A retried RESET (same seq) gets this reply instead of a second reset. */
        reply_build(reset_seq, CMD_RESET, RESULT_ACK, 0);
        memcpy(kept_wire, reply_wire, REPLY_WIRE_LEN);
        kept_seq = reset_seq;
        kept_cmd = CMD_RESET;
    }

    for (uint16_t i = 0; i < ADIS_STARTUP_MS; i++) {
        _delay_ms(1);
        wdt_reset();
    }
    adis_write(ADIS_SMPL_PRD, cfg.smpl_prd);
    adis_write(ADIS_SENS_AVG, cfg.sens_avg);
    adis_write(ADIS_MSC_CTRL, ADIS_MSC_DR);
    apply_rate_timing();

    /* Interface reset of the AD7706 (32 ones), then the first channel after a SET. */
    for (uint8_t i = 0; i < 4; i++) adc_transfer(0xFF);
    strap_pulse(SR_SET_BIT);
    _delay_us(20);

    static const uint8_t order[8] = {ADIS_XGYRO, ADIS_YGYRO, ADIS_ZGYRO, ADIS_XACCL,
                                     ADIS_YACCL, ADIS_ZACCL, ADIS_XTEMP, ADIS_DIAG_STAT};
    struct frame f;
    memset(&f, 0, sizeof f);
    f.version = FRAME_VERSION;
    uint8_t wire[FRAME_WIRE_LEN];
    uint8_t pending_status = 0;
    UART_UCSRB = (1 << UART_TXEN) | (1 << UART_RXEN) | (1 << UART_RXCIE);
    sample_ready = 0;
    sei();
    uint32_t now = now_ticks();
    mag_select(0, now);
    last_cmd = now - TICKS_10MS;
    deadline = now + dr_timeout;
    for (;;) {
        while (!sample_ready) {
            now = now_ticks();
            /* Past the deadline data ready is missing: let the watchdog reset us. */
            if ((int32_t)(deadline - now) > 0) wdt_reset();
            /* At slow rates commands need not wait for the next sample. */
            if (now - f.sample_clock >= TICKS_10MS) service(now);
            ee_step();
        }
        cli();
        sample_ready = 0;
        f.sample_clock = capture_ticks;
        sei();

        /* Nine frames read eight registers: each returns the one asked for before. */
        uint16_t words[8];
        adis_frame((uint16_t)order[0] << 8);
        for (uint8_t i = 1; i <= 8; i++)
            words[i - 1] = adis_frame(i < 8 ? (uint16_t)order[i] << 8 : (uint16_t)order[0] << 8);
        uint8_t alarm = 0;
        for (uint8_t i = 0; i < 3; i++) {
            f.gyro[i] = words[i];
            f.accel[i] = words[3 + i];
            alarm |= (words[i] | words[3 + i]) & ADIS_WORD_EA ? 1 : 0;
        }
        f.temp = words[6];
        alarm |= f.temp & ADIS_WORD_EA ? 1 : 0;
        f.diag_stat = alarm ? words[7] : 0;
        if (busy == CMD_SELF_TEST) st_diag |= words[7];

        uint8_t m = mag_step(f.sample_clock);
        if (m == 1) {
            for (uint8_t i = 0; i < 3; i++) {
                f.mag_set[i] = mag.set[i];
                f.mag_reset[i] = mag.reset[i];
            }
            f.mag_counter++;
            pending_status |= STATUS_MAG_VALID;
            pending_status &= (uint8_t)~STATUS_MAG_TIMEOUT;
        } else if (m == 2) {
            pending_status |= STATUS_MAG_TIMEOUT;
        }
        f.status = (uint8_t)(STATUS_ADIS_READY |
                             (pending_status & (STATUS_MAG_VALID | STATUS_MAG_TIMEOUT | STATUS_TX_OVERFLOW)) |
                             (alarm ? STATUS_ADIS_ALARM : 0) |
                             (cause_shown ? (uint8_t)(reset_cause << STATUS_RESET_CAUSE_SHIFT) : 0) |
                             (busy ? STATUS_BUSY : 0));
        frame_encode(&f, wire);
        if (tx_queue(wire, FRAME_WIRE_LEN)) {
            pending_status &= (uint8_t)~STATUS_TX_OVERFLOW;
        } else {
            pending_status |= STATUS_TX_OVERFLOW; /* reported in the next frame sent */
        }
        f.counter++; /* even for a frame not sent: the host sees the gap */
        wdt_reset();
        uint32_t d = f.sample_clock + dr_timeout;
        if (!busy || (int32_t)(d - deadline) > 0) deadline = d;

        service(now_ticks());
        ee_step();
    }
}
