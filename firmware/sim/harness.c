/* Firmware in the loop: runs the unmodified firmware ELF (ATmega328P build) in simavr,
 * with models of the parts on its pins, and puts its UART on a pseudo-terminal.
 *
 *   ADIS16350  SPI mode 3 on /CS = PB1: 16-bit frames; a read returns the register
 *              named in the previous frame (datasheet read latency); a write frame
 *              (0x80 | address, data) stores one byte. Data ready on PB0 (ICP1) at the
 *              SMPL_PRD rate (1638.4/(N+1) or 52.85/(N+1) Hz) once MSC_CTRL enables it.
 *              Register values come from the stimulus line of the sample's time,
 *              line = floor(t * 819.2), t from the first data-ready, so the stimulus stays
 *              time-aligned at any rate. SENS_AVG: at +-150 / +-75 deg/s the gyro words
 *              are x2 / x4 the stimulus (which is at the +-300 scale), saturated to 14
 *              bits; the filter taps are stored and read back. MSC_CTRL bit 10 (self-test)
 *              clears 35 ms after it was set; with -F the self-test fails: DIAG_STAT bit 5
 *              is set then (cleared when read). GLOB_CMD bit 0 (auto-null) stores the
 *              current gyro words as offsets later reads subtract; bit 7 resets the part
 *              (registers to defaults, data ready off).
 *   AD7706     SPI on /CS = PB2: communication register, setup/clock writes, 16-bit
 *              data reads; /DRDY on PD3 goes low 3 update periods after a channel select
 *              (settling) and 1 after a read, at the clock register's update rate (CLK=1:
 *              50/60/250/500 Hz, CLK=0: 20/25/100/200 Hz, halved by CLKDIV; a 2.4576 MHz
 *              crystal). -S MS: from simulated time MS on, for 200 ms, a byte to the ADC
 *              never completes (SPIF is not raised): the firmware hangs in it.
 *   HMC1043    after a SET pulse (PD4) the ADC reads each bridge's SET code of the
 *              stimulus line current at that conversion, after a RESET pulse (PD5) its
 *              RESET code: the field is sampled when it is converted, as on the board.
 *   UART0      board -> host bytes to a pty master; the slave's path goes to stdout and,
 *              with -l, a symlink (so `trifuse run --port LINK` waits for it). Host ->
 *              board bytes written to the pty go into the UART's receiver, paced at the
 *              line rate (one byte per 10 bit times at 460 800 baud).
 *   EEPROM     -E FILE: loaded at start if FILE exists, saved at exit. A byte write keeps
 *              EEPE set for 8.5 ms (the ATmega8's time; the 328P's is 3.4 ms), so a
 *              firmware that waited for it would lose frames here.
 *   Watchdog   simavr models it for the megax8 cores (WDE reset, WDRF in MCUSR); the
 *              harness counts the resets and prints each one's time and MCUSR.
 *
 * simavr's ATmega8 UART model mishandles the shared UBRRH/UCSRC address (5-bit
 * characters), so the loop runs the ATmega328P build of the same sources.
 *
 * usage: harness -f FIRMWARE.elf -s STIMULUS -t SECONDS [-l LINK] [-e BSS_END_HEX]
 *                [-E EEPROM_FILE] [-F] [-S STALL_MS]
 * Stimulus: one line per sample at 819.2 Hz, 14 decimal words: gyro xyz, accel xyz,
 * temp, diag, mag SET xyz, mag RESET xyz. SIGTERM/SIGINT end the run early (the summary
 * is still printed). Prints "frames N" (0x00 delimiters sent), "samples N" (data-ready
 * pulses), "bytes N" (sent), "rx_bytes N" (received), "cycles N", "resets N" with one
 * "reset K at_ms T mcusr 0xNN cause C" line each, "dr_last_ms T" (the last data-ready), "stall_to_reset_ms X" (with -S),
 * "stack_peak_bytes N" (with -e: the largest over all starts) and model counters. */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <simavr/avr_eeprom.h>
#include <simavr/avr_ioport.h>
#include <simavr/avr_spi.h>
#include <simavr/avr_uart.h>
#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>

#define F_CPU 14745600
#define CYCLES_PER_LINE 18000 /* stimulus lines are 819.2 Hz apart: 14745600 / 819.2 */
#define MS(x) ((avr_cycle_count_t)((x) * (F_CPU / 1000.0)))
#define UART_BYTE_CYCLES 320 /* 10 bits at 460 800 baud */
#define RX_IDLE_POLL_CYCLES (10 * UART_BYTE_CYCLES)
#define STALL_CYCLES MS(200)
#define SELF_TEST_CYCLES MS(35)
#define EE_WRITE_CYCLES MS(8.5)

struct sample { unsigned short w[14]; };

static struct sample *stim;
static long n_stim;
static long sample_idx = -1; /* stimulus line of the last data-ready */
static long samples;
static avr_t *avr;
static int pty_master = -1;
static long frames_out, bytes_out, rx_bytes;
static volatile sig_atomic_t stop;

static avr_irq_t *pin_dr, *pin_drdy, *uart_in;
static int adis_cs = 1, adc_cs = 1;

static const struct sample *line_sample(long line)
{
    if (line < 0) line = 0;
    if (line >= n_stim) line = n_stim - 1;
    return &stim[line];
}

/* ---- ADIS16350 model ---------------------------------------------------------- */
static int adis_byte;
static unsigned char adis_cmd;
static unsigned short adis_pending;
static unsigned char adis_regs[64]; /* byte-addressed register file */
static int dr_enabled;
static avr_cycle_count_t dr_t0, dr_next, dr_last;
static int dr_have_t0, dr_high;
static int fail_self_test;
static int st_running;
static avr_cycle_count_t st_end;
static unsigned short diag_latched;
static int null_off[3];
static long self_tests, autonulls, adis_resets;

static unsigned reg16(unsigned addr) { return adis_regs[addr & 0x3E] | adis_regs[(addr & 0x3E) + 1] << 8; }

static void adis_defaults(void)
{
    memset(adis_regs, 0, sizeof adis_regs);
    adis_regs[0x36] = 0x01; /* SMPL_PRD 0x0001: 819.2 SPS */
    adis_regs[0x38] = 0x02; /* SENS_AVG 0x0402: +-300 deg/s, 4 taps */
    adis_regs[0x39] = 0x04;
    dr_enabled = 0;
    st_running = 0;
    diag_latched = 0;
    memset(null_off, 0, sizeof null_off);
}

static avr_cycle_count_t dr_period(void)
{
    unsigned s = reg16(0x36), n1 = (s & 0x7F) + 1;
    if (s & 0x80) return (avr_cycle_count_t)llround((double)F_CPU * n1 / 52.85);
    return (avr_cycle_count_t)9000 * n1; /* 14745600 / 1638.4 */
}

static int sext14(unsigned w) { return (w & 0x2000) ? (int)(w & 0x3FFF) - 0x4000 : (int)(w & 0x3FFF); }

/* The gyro word at the range in force, before the auto-null offset. */
static int gyro_scaled(const struct sample *s, int axis)
{
    int range = adis_regs[0x39] & 7, mul = range == 1 ? 4 : range == 2 ? 2 : 1;
    return sext14(s->w[axis]) * mul;
}

static unsigned short gyro_word(const struct sample *s, int axis)
{
    int v = gyro_scaled(s, axis) - null_off[axis];
    if (v > 8191) v = 8191;
    if (v < -8192) v = -8192;
    return (unsigned short)((s->w[axis] & 0xC000) | (v & 0x3FFF));
}

static unsigned short adis_reg(unsigned addr)
{
    const struct sample *s = line_sample(sample_idx);
    switch (addr & 0x3E) {
    case 0x04: return gyro_word(s, 0);
    case 0x06: return gyro_word(s, 1);
    case 0x08: return gyro_word(s, 2);
    case 0x0A: return s->w[3];
    case 0x0C: return s->w[4];
    case 0x0E: return s->w[5];
    case 0x10: case 0x12: case 0x14: return s->w[6];
    case 0x3C: {
        unsigned short v = (unsigned short)(s->w[7] | diag_latched);
        diag_latched = 0; /* the self-test flag is cleared by reading */
        return v;
    }
    default: return (unsigned short)reg16(addr);
    }
}

static avr_cycle_count_t self_test_done(avr_t *a, avr_cycle_count_t when, void *p)
{
    (void)a; (void)when; (void)p;
    st_running = 0;
    adis_regs[0x35] &= (unsigned char)~0x04;
    if (fail_self_test) diag_latched |= 0x20;
    return 0;
}

static void adis_write(unsigned addr, unsigned char v)
{
    addr &= 0x3F;
    adis_regs[addr] = v;
    switch (addr) {
    case 0x34: dr_enabled = (v & 0x04) != 0; break; /* MSC_CTRL bit 2: data ready */
    case 0x35:
        if (v & 0x04) { /* MSC_CTRL bit 10: self-test */
            self_tests++;
            st_running = 1;
            st_end = avr->cycle + SELF_TEST_CYCLES;
            avr_cycle_timer_cancel(avr, self_test_done, NULL);
            avr_cycle_timer_register(avr, SELF_TEST_CYCLES, self_test_done, NULL);
        }
        break;
    case 0x3E:
        if (v & 0x80) { /* GLOB_CMD bit 7: software reset */
            adis_resets++;
            avr_cycle_timer_cancel(avr, self_test_done, NULL);
            adis_defaults();
        } else if (v & 0x01) { /* GLOB_CMD bit 0: auto-null */
            autonulls++;
            const struct sample *s = line_sample(sample_idx);
            for (int i = 0; i < 3; i++) null_off[i] = gyro_scaled(s, i);
        }
        adis_regs[0x3E] = 0; /* command bits self-clear */
        break;
    }
}

/* ---- AD7706 + HMC1043 model ------------------------------------------------------ */
enum { ADC_COMM, ADC_SETUP, ADC_CLOCK, ADC_DATA_HI, ADC_DATA_LO };
static int adc_state = ADC_COMM;
static int adc_channel;
static unsigned short adc_word;
static unsigned char adc_clock = 0x05; /* power-on value */
static int strap_set = 1;
static avr_cycle_count_t adc_ready_at; /* 0: no conversion pending */
static double stall_ms = -1;
static long stalled_bytes;
static avr_cycle_count_t first_stalled_byte;

static avr_cycle_count_t adc_period(void)
{
    static const double rate[2][4] = {{20, 25, 100, 200}, {50, 60, 250, 500}};
    double hz = rate[(adc_clock >> 2) & 1][adc_clock & 3];
    if (adc_clock & 0x08) hz /= 2; /* CLKDIV halves the master clock */
    return (avr_cycle_count_t)llround(F_CPU / hz);
}

static avr_cycle_count_t adc_ready(avr_t *a, avr_cycle_count_t when, void *p)
{
    (void)a; (void)when; (void)p;
    adc_ready_at = 0;
    avr_raise_irq(pin_drdy, 0);
    return 0;
}

static void adc_start_conversion(avr_cycle_count_t cycles)
{
    avr_raise_irq(pin_drdy, 1);
    avr_cycle_timer_cancel(avr, adc_ready, NULL);
    avr_cycle_timer_register(avr, cycles, adc_ready, NULL);
    adc_ready_at = avr->cycle + cycles;
}

static long line_now(void)
{
    if (!dr_have_t0) return 0;
    return (long)((avr->cycle - dr_t0) / CYCLES_PER_LINE);
}

static unsigned char adc_byte(unsigned char b)
{
    unsigned char out = 0xFF;
    switch (adc_state) {
    case ADC_COMM:
        if (b == 0xFF) break; /* interface reset clocks */
        {
            int rs = (b >> 4) & 7, rd = (b >> 3) & 1;
            adc_channel = b & 3;
            if (rs == 1 && !rd) adc_state = ADC_SETUP;
            else if (rs == 2 && !rd) adc_state = ADC_CLOCK;
            else if (rs == 3 && rd) {
                int axis = adc_channel == 3 ? 2 : adc_channel;
                const struct sample *now = line_sample(line_now());
                adc_word = strap_set ? now->w[8 + axis] : now->w[11 + axis];
                adc_state = ADC_DATA_HI;
            }
        }
        break;
    case ADC_SETUP: adc_state = ADC_COMM; adc_start_conversion(3 * adc_period()); break;
    case ADC_CLOCK: adc_state = ADC_COMM; adc_clock = b; break;
    case ADC_DATA_HI: out = (unsigned char)(adc_word >> 8); adc_state = ADC_DATA_LO; break;
    case ADC_DATA_LO: out = (unsigned char)adc_word; adc_state = ADC_COMM; adc_start_conversion(adc_period()); break;
    }
    return out;
}

static int adc_stalled(void)
{
    if (stall_ms < 0) return 0;
    avr_cycle_count_t s = MS(stall_ms);
    return avr->cycle >= s && avr->cycle < s + STALL_CYCLES;
}

/* Debian's simavr (1.6) takes 100 us per SPI byte whatever the clock divisor, 24 times
 * slower than the firmware's F_CPU/8 SCK, so a sample period could not fit its reads.
 * The harness therefore takes over SPDR writes: the reply is computed at once and SPIF
 * is set after 8 SCK periods, as on the part (ATmega328P datasheet, SPI section). */
#define SPCR_ADDR 0x4C
#define SPSR_ADDR 0x4D
#define SPDR_ADDR 0x4E
#define MCUSR_ADDR 0x54
#define EECR_ADDR 0x3F
static unsigned char spi_reply(unsigned char b);

static avr_cycle_count_t spi_done(avr_t *a, avr_cycle_count_t when, void *p)
{
    (void)when; (void)p;
    a->data[SPSR_ADDR] |= 0x80; /* SPIF */
    return 0;
}

static void spdr_write(avr_t *a, avr_io_addr_t addr, uint8_t v, void *param)
{
    (void)addr; (void)param;
    static const unsigned div[4] = {4, 16, 64, 128};
    unsigned d = div[a->data[SPCR_ADDR] & 3];
    if (a->data[SPSR_ADDR] & 1) d /= 2; /* SPI2X */
    a->data[SPSR_ADDR] &= (uint8_t)~0x80;
    if (!adc_cs && adc_stalled()) {
        /* The stalled ADC never completes the byte: SPIF stays clear. */
        if (!stalled_bytes++) first_stalled_byte = a->cycle;
        return;
    }
    a->data[SPDR_ADDR] = spi_reply(v);
    avr_cycle_timer_register(a, 8 * d, spi_done, NULL);
}

static uint8_t spdr_read(avr_t *a, avr_io_addr_t addr, void *param)
{
    (void)param;
    a->data[SPSR_ADDR] &= (uint8_t)~0x80; /* reading SPDR after SPSR clears SPIF */
    return a->data[addr];
}

static unsigned char spi_reply(unsigned char b)
{
    unsigned char reply = 0xFF;
    if (!adis_cs) {
        if (adis_byte == 0) { adis_cmd = b; reply = (unsigned char)(adis_pending >> 8); }
        else if (adis_byte == 1) {
            reply = (unsigned char)adis_pending;
            if (adis_cmd & 0x80) adis_write(adis_cmd & 0x3F, b);
            else adis_pending = adis_reg(adis_cmd);
        }
        adis_byte++;
    } else if (!adc_cs) {
        reply = adc_byte(b);
    }
    return reply;
}

static void cs_adis(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq; (void)param;
    adis_cs = value != 0;
    if (!adis_cs) adis_byte = 0;
}
static void cs_adc(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq; (void)param;
    adc_cs = value != 0;
}
static void strap(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    if (!value) return;
    strap_set = param != NULL; /* PD4 = SET, PD5 = RESET */
}

/* ---- UART ------------------------------------------------------------------------- */
static void uart_out(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq; (void)param;
    unsigned char b = (unsigned char)value;
    bytes_out++;
    if (b == 0) frames_out++;
    while (pty_master >= 0 && write(pty_master, &b, 1) < 0 && errno == EINTR && !stop) {}
}

/* Host -> board: bytes the host wrote to the pty, one per byte time on the line. The
 * pty's buffer holds what the line has not taken yet, like a USB-serial adapter's. */
static unsigned char rx_buf[256];
static int rx_len, rx_pos;

static avr_cycle_count_t rx_pump(avr_t *a, avr_cycle_count_t when, void *p)
{
    (void)a; (void)p;
    if (rx_pos == rx_len) {
        rx_pos = rx_len = 0;
        struct pollfd pfd = {pty_master, POLLIN, 0};
        if (poll(&pfd, 1, 0) > 0 && (pfd.revents & POLLIN)) {
            ssize_t n = read(pty_master, rx_buf, sizeof rx_buf);
            if (n > 0) rx_len = (int)n;
        }
        if (rx_len == 0) return when + RX_IDLE_POLL_CYCLES;
    }
    avr_raise_irq(uart_in, rx_buf[rx_pos++]);
    rx_bytes++;
    return when + UART_BYTE_CYCLES;
}

/* ---- data ready ------------------------------------------------------------------- */
static avr_cycle_count_t dr_low(avr_t *a, avr_cycle_count_t when, void *p)
{
    (void)a; (void)when; (void)p;
    dr_high = 0;
    avr_raise_irq(pin_dr, 0);
    return 0;
}

static avr_cycle_count_t dr_tick(avr_t *a, avr_cycle_count_t when, void *p)
{
    (void)p;
    if (dr_enabled) {
        if (!dr_have_t0) {
            dr_t0 = when;
            dr_have_t0 = 1;
        }
        long line = (long)((when - dr_t0) / CYCLES_PER_LINE);
        if (line < n_stim) {
            sample_idx = line;
            samples++;
            dr_last = when;
            dr_high = 1;
            avr_raise_irq(pin_dr, 1);
            avr_cycle_timer_register(a, 100, dr_low, NULL);
        }
    }
    dr_next = when + dr_period();
    return dr_next;
}

/* ---- EEPROM write time ------------------------------------------------------------ */
static avr_io_write_t ee_orig_write;
static void *ee_orig_param;
static avr_cycle_count_t ee_busy_until;
static long ee_writes;

static void eecr_write(avr_t *a, avr_io_addr_t addr, uint8_t v, void *param)
{
    (void)param;
    if ((a->data[addr] & 0x04) && (v & 0x02) && a->cycle >= ee_busy_until) { /* EEMPE then EEPE */
        ee_busy_until = a->cycle + EE_WRITE_CYCLES;
        ee_writes++;
    }
    ee_orig_write(a, addr, v, ee_orig_param);
}

static uint8_t eecr_read(avr_t *a, avr_io_addr_t addr, void *param)
{
    (void)param;
    uint8_t v = a->data[addr] & (uint8_t)~0x02;
    if (a->cycle < ee_busy_until) v |= 0x02; /* EEPE: write in progress */
    return v;
}

static int eeprom_io(const char *path, int save)
{
    static uint8_t image[4096];
    uint32_t size = avr->e2end + 1;
    if (size > sizeof image) size = sizeof image;
    avr_eeprom_desc_t d = {image, 0, size};
    if (save) {
        if (avr_ioctl(avr, AVR_IOCTL_EEPROM_GET, &d) < -1) return -1;
        FILE *f = fopen(path, "wb");
        if (!f || fwrite(image, 1, size, f) != size) { perror(path); if (f) fclose(f); return -1; }
        fclose(f);
        return 0;
    }
    FILE *f = fopen(path, "rb");
    if (!f) return 0; /* no file yet: an erased EEPROM */
    memset(image, 0xFF, sizeof image);
    size_t n = fread(image, 1, size, f);
    fclose(f);
    d.size = (uint32_t)(n ? n : 1);
    return avr_ioctl(avr, AVR_IOCTL_EEPROM_SET, &d) < -1 ? -1 : 0;
}

/* ---- MCU resets ------------------------------------------------------------------- */
#define MAX_RESETS 64
static void (*core_reset)(avr_t *);
static long resets;
static unsigned bss_end;
static unsigned stack_peak;

/* Stack peak: the firmware paints RAM from the end of .noinit upward with 0xC5 at each
 * start, so it is measured before every reset and at the end, and the largest kept. */
static void measure_stack(void)
{
    if (!bss_end) return;
    unsigned a = bss_end;
    while (a <= avr->ramend && avr->data[a] == 0xC5) a++;
    if (avr->ramend + 1 - a > stack_peak) stack_peak = avr->ramend + 1 - a;
}
static avr_cycle_count_t reset_at[MAX_RESETS];
static int reset_mcusr[MAX_RESETS];

static avr_cycle_count_t reset_cause_read(avr_t *a, avr_cycle_count_t when, void *p)
{
    (void)when; (void)p;
    if (resets <= MAX_RESETS) reset_mcusr[resets - 1] = a->data[MCUSR_ADDR];
    return 0;
}

/* avr_reset() drops every cycle timer before it calls the core's reset: put the
 * models' timers back, in phase (the parts around the MCU were not reset). */
static void on_reset(avr_t *a)
{
    if (core_reset) core_reset(a);
    measure_stack(); /* SRAM is intact: avr_reset() clears only the I/O registers */
    if (resets < MAX_RESETS) reset_at[resets] = a->cycle;
    resets++;
    avr_cycle_timer_register(a, 1, reset_cause_read, NULL);
    avr_cycle_timer_register(a, dr_next > a->cycle ? dr_next - a->cycle : 1, dr_tick, NULL);
    if (dr_high) avr_cycle_timer_register(a, 1, dr_low, NULL);
    if (adc_ready_at) avr_cycle_timer_register(a, adc_ready_at > a->cycle ? adc_ready_at - a->cycle : 1, adc_ready, NULL);
    if (st_running) avr_cycle_timer_register(a, st_end > a->cycle ? st_end - a->cycle : 1, self_test_done, NULL);
    avr_cycle_timer_register(a, UART_BYTE_CYCLES, rx_pump, NULL);
}

static void on_signal(int sig)
{
    (void)sig;
    stop = 1;
}

static int load_stimulus(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f) { perror(path); return -1; }
    long cap = 1 << 14;
    stim = malloc(sizeof *stim * cap);
    unsigned v[14];
    while (fscanf(f, "%u %u %u %u %u %u %u %u %u %u %u %u %u %u", &v[0], &v[1], &v[2], &v[3], &v[4],
                  &v[5], &v[6], &v[7], &v[8], &v[9], &v[10], &v[11], &v[12], &v[13]) == 14) {
        if (n_stim == cap) stim = realloc(stim, sizeof *stim * (cap *= 2));
        for (int i = 0; i < 14; i++) stim[n_stim].w[i] = (unsigned short)v[i];
        n_stim++;
    }
    fclose(f);
    return n_stim > 0 ? 0 : -1;
}

int main(int argc, char **argv)
{
    const char *fw = NULL, *stimulus = NULL, *link = NULL, *eeprom_file = NULL;
    double seconds = 10;
    int opt;
    while ((opt = getopt(argc, argv, "f:s:t:l:e:E:FS:")) != -1) {
        switch (opt) {
        case 'f': fw = optarg; break;
        case 's': stimulus = optarg; break;
        case 't': seconds = atof(optarg); break;
        case 'l': link = optarg; break;
        case 'e': bss_end = (unsigned)strtoul(optarg, NULL, 16); break;
        case 'E': eeprom_file = optarg; break;
        case 'F': fail_self_test = 1; break;
        case 'S': stall_ms = atof(optarg); break;
        default:
            fprintf(stderr, "usage: harness -f ELF -s STIMULUS -t SECONDS [-l LINK] [-e BSS_END] [-E EEPROM] [-F] [-S STALL_MS]\n");
            return 2;
        }
    }
    if (!fw || !stimulus) { fprintf(stderr, "harness: -f and -s are required\n"); return 2; }
    if (load_stimulus(stimulus)) { fprintf(stderr, "harness: no stimulus in %s\n", stimulus); return 2; }

    elf_firmware_t f;
    memset(&f, 0, sizeof f);
    if (elf_read_firmware(fw, &f)) { fprintf(stderr, "harness: cannot read %s\n", fw); return 2; }
    avr = avr_make_mcu_by_name("atmega328p");
    if (!avr) { fprintf(stderr, "harness: no atmega328p in simavr\n"); return 2; }
    avr_init(avr);
    avr_load_firmware(avr, &f);
    avr->frequency = F_CPU;
    avr->log = 1;
    if (eeprom_file && eeprom_io(eeprom_file, 0)) { fprintf(stderr, "harness: cannot load %s\n", eeprom_file); return 2; }

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal; /* no SA_RESTART: a blocked write to the pty returns */
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);

    int slave;
    char name[256];
    if (openpty(&pty_master, &slave, name, NULL, NULL) < 0) { perror("openpty"); return 2; }
    struct termios t;
    tcgetattr(slave, &t);
    cfmakeraw(&t);
    tcsetattr(slave, TCSANOW, &t);
    printf("pty %s\n", name);
    fflush(stdout);
    if (link) {
        char tmp[512];
        snprintf(tmp, sizeof tmp, "%s.new", link);
        unlink(tmp);
        if (symlink(name, tmp) || rename(tmp, link)) { perror(link); return 2; }
    }

    uint32_t flags = 0;
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags); /* no stdio echo */
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), uart_out, NULL);
    uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    /* Replace simavr's SPDR handlers (see spdr_write). */
    avr->io[AVR_DATA_TO_IO(SPDR_ADDR)].w.c = spdr_write;
    avr->io[AVR_DATA_TO_IO(SPDR_ADDR)].w.param = NULL;
    avr->io[AVR_DATA_TO_IO(SPDR_ADDR)].r.c = spdr_read;
    avr->io[AVR_DATA_TO_IO(SPDR_ADDR)].r.param = NULL;
    /* EECR: the write time (see eecr_read). */
    ee_orig_write = avr->io[AVR_DATA_TO_IO(EECR_ADDR)].w.c;
    ee_orig_param = avr->io[AVR_DATA_TO_IO(EECR_ADDR)].w.param;
    if (!ee_orig_write) { fprintf(stderr, "harness: no EEPROM model at EECR\n"); return 2; }
    avr->io[AVR_DATA_TO_IO(EECR_ADDR)].w.c = eecr_write;
    avr->io[AVR_DATA_TO_IO(EECR_ADDR)].r.c = eecr_read;
    avr->io[AVR_DATA_TO_IO(EECR_ADDR)].r.param = NULL;
    core_reset = avr->reset;
    avr->reset = on_reset;

    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 1), cs_adis, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 2), cs_adc, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 4), strap, (void *)1);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 5), strap, NULL);
    pin_dr = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 0);
    pin_drdy = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 3);
    avr_raise_irq(pin_dr, 0);
    avr_raise_irq(pin_drdy, 1);
    adis_defaults();
    dr_next = 9000 * 2; /* SMPL_PRD default */
    avr_cycle_timer_register(avr, dr_next, dr_tick, NULL);
    avr_cycle_timer_register(avr, UART_BYTE_CYCLES, rx_pump, NULL);

    avr_cycle_count_t end = (avr_cycle_count_t)(seconds * F_CPU);
    int state = cpu_Running;
    while (!stop && avr->cycle < end && state != cpu_Done && state != cpu_Crashed) state = avr_run(avr);
    if (state == cpu_Crashed) { fprintf(stderr, "harness: firmware crashed at pc 0x%04x\n", avr->pc); return 1; }
    if (eeprom_file && eeprom_io(eeprom_file, 1)) return 1;

    measure_stack();
    if (bss_end) printf("stack_peak_bytes %u\n", stack_peak);
    printf("samples %ld\nframes %ld\nbytes %ld\nrx_bytes %ld\ncycles %llu\n", samples, frames_out, bytes_out,
           rx_bytes, (unsigned long long)avr->cycle);
    printf("dr_last_ms %.3f\nresets %ld\n", dr_last * 1000.0 / F_CPU, resets);
    for (long i = 0; i < resets && i < MAX_RESETS; i++) {
        int m = reset_mcusr[i];
        printf("reset %ld at_ms %.3f mcusr 0x%02x cause %s\n", i + 1, reset_at[i] * 1000.0 / F_CPU, m,
               (m & 0x08) ? "watchdog" : (m & 0x04) ? "brown-out" : (m & 0x02) ? "external" : "other");
    }
    if (stall_ms >= 0) {
        double to_reset = -1, hang_to_reset = -1;
        for (long i = 0; i < resets && i < MAX_RESETS; i++)
            if (reset_at[i] >= MS(stall_ms)) {
                to_reset = (reset_at[i] - MS(stall_ms)) * 1000.0 / F_CPU;
                if (stalled_bytes) hang_to_reset = (reset_at[i] - first_stalled_byte) * 1000.0 / F_CPU;
                break;
            }
        printf("stall_bytes %ld\nstall_to_reset_ms %.3f\nstall_hang_to_reset_ms %.3f\n", stalled_bytes, to_reset,
               hang_to_reset);
    }
    printf("ee_writes %ld\nself_tests %ld\nautonulls %ld\nadis_resets %ld\n", ee_writes, self_tests, autonulls,
           adis_resets);
    fflush(stdout);
    /* Let the reader drain the pty before it closes. */
    tcdrain(pty_master);
    sleep(1);
    close(pty_master);
    close(slave);
    return 0;
}
