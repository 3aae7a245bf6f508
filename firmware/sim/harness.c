/* Firmware in the loop: runs the unmodified firmware ELF (ATmega328P build) in simavr,
 * with models of the parts on its pins, and puts its UART on a pseudo-terminal.
 *
 *   ADIS16350  SPI mode 3 on /CS = PB1: 16-bit frames; a read returns the register
 *              named in the previous frame (datasheet read latency). Data ready on
 *              PB0 (ICP1) every 18000 cycles = 819.2 Hz at 14.7456 MHz, once the
 *              firmware enabled it in MSC_CTRL. Register values: one stimulus line per
 *              sample.
 *   AD7706     SPI on /CS = PB2: communication register, setup/clock writes, 16-bit
 *              data reads; /DRDY on PD3 goes low 6 ms after a channel select (settling,
 *              3 update periods at 500 Hz) and 2 ms after a read.
 *   HMC1043    after a SET pulse (PD4) the ADC reads each bridge's SET code of the
 *              stimulus sample current at that conversion, after a RESET pulse (PD5) its
 *              RESET code: the field is sampled when it is converted, as on the board.
 *   UART0      bytes to a pty master; the slave's path goes to stdout and, with -l, a
 *              symlink (so `trifuse run --port LINK` waits for it).
 *
 * simavr's ATmega8 UART model mishandles the shared UBRRH/UCSRC address (5-bit
 * characters), so the loop runs the ATmega328P build of the same sources.
 *
 * usage: harness -f FIRMWARE.elf -s STIMULUS -t SECONDS [-l LINK] [-e BSS_END_HEX]
 * Stimulus: one line per sample, 14 decimal words: gyro xyz, accel xyz, temp, diag,
 * mag SET xyz, mag RESET xyz. Prints "frames N", "samples N", "stack_peak_bytes N". */
#include <errno.h>
#include <fcntl.h>
#include <pty.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <simavr/avr_ioport.h>
#include <simavr/avr_spi.h>
#include <simavr/avr_uart.h>
#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>

#define F_CPU 14745600
#define CYCLES_PER_SAMPLE 18000 /* 14745600 / 819.2 */
#define ADC_CONVERSION_CYCLES 29491 /* 2 ms at 500 Hz */
#define ADC_SETTLING_CYCLES (3 * ADC_CONVERSION_CYCLES)

struct sample { unsigned short w[14]; };

static struct sample *stim;
static long n_stim;
static long sample_idx = -1;
static avr_t *avr;
static int pty_master = -1;
static long frames_out, bytes_out;

static avr_irq_t *pin_dr, *pin_drdy;
static int adis_cs = 1, adc_cs = 1;

/* ADIS16350 model */
static int adis_byte;
static unsigned char adis_cmd;
static unsigned short adis_pending;
static int dr_enabled;

static unsigned short adis_reg(unsigned addr)
{
    const struct sample *s = &stim[sample_idx < 0 ? 0 : sample_idx % n_stim];
    switch (addr & 0x3E) {
    case 0x04: return s->w[0];
    case 0x06: return s->w[1];
    case 0x08: return s->w[2];
    case 0x0A: return s->w[3];
    case 0x0C: return s->w[4];
    case 0x0E: return s->w[5];
    case 0x10: case 0x12: case 0x14: return s->w[6];
    case 0x3C: return s->w[7];
    default: return 0;
    }
}

/* AD7706 + HMC1043 model */
enum { ADC_COMM, ADC_SETUP, ADC_CLOCK, ADC_DATA_HI, ADC_DATA_LO };
static int adc_state = ADC_COMM;
static int adc_channel;
static unsigned short adc_word;
static int strap_set = 1;

static avr_cycle_count_t adc_ready(avr_t *a, avr_cycle_count_t when, void *p)
{
    (void)a; (void)when; (void)p;
    avr_raise_irq(pin_drdy, 0);
    return 0;
}

static void adc_start_conversion(avr_cycle_count_t cycles)
{
    avr_raise_irq(pin_drdy, 1);
    avr_cycle_timer_cancel(avr, adc_ready, NULL);
    avr_cycle_timer_register(avr, cycles, adc_ready, NULL);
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
                const struct sample *now = &stim[sample_idx < 0 ? 0 : sample_idx % n_stim];
                adc_word = strap_set ? now->w[8 + axis] : now->w[11 + axis];
                adc_state = ADC_DATA_HI;
            }
        }
        break;
    case ADC_SETUP: adc_state = ADC_COMM; adc_start_conversion(ADC_SETTLING_CYCLES); break;
    case ADC_CLOCK: adc_state = ADC_COMM; break;
    case ADC_DATA_HI: out = (unsigned char)(adc_word >> 8); adc_state = ADC_DATA_LO; break;
    case ADC_DATA_LO: out = (unsigned char)adc_word; adc_state = ADC_COMM; adc_start_conversion(ADC_CONVERSION_CYCLES); break;
    }
    return out;
}

/* Debian's simavr (1.6) takes 100 us per SPI byte whatever the clock divisor, 24 times
 * slower than the firmware's F_CPU/8 SCK, so a sample period could not fit its reads.
 * The harness therefore takes over SPDR writes: the reply is computed at once and SPIF
 * is set after 8 SCK periods, as on the part (ATmega328P datasheet, SPI section). */
#define SPCR_ADDR 0x4C
#define SPSR_ADDR 0x4D
#define SPDR_ADDR 0x4E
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
            if (adis_cmd & 0x80) {
                if ((adis_cmd & 0x3F) == 0x34 && (b & 0x04)) dr_enabled = 1; /* MSC_CTRL DR enable */
            } else {
                adis_pending = adis_reg(adis_cmd);
            }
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

static void uart_out(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq; (void)param;
    unsigned char b = (unsigned char)value;
    bytes_out++;
    if (b == 0) frames_out++;
    while (pty_master >= 0 && write(pty_master, &b, 1) < 0 && errno == EINTR) {}
}

static avr_cycle_count_t dr_low(avr_t *a, avr_cycle_count_t when, void *p)
{
    (void)a; (void)when; (void)p;
    avr_raise_irq(pin_dr, 0);
    return 0;
}

static avr_cycle_count_t dr_tick(avr_t *a, avr_cycle_count_t when, void *p)
{
    (void)p;
    if (dr_enabled && sample_idx + 1 < n_stim) {
        sample_idx++;
        avr_raise_irq(pin_dr, 1);
        avr_cycle_timer_register(a, 100, dr_low, NULL);
    }
    return when + CYCLES_PER_SAMPLE;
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
    const char *fw = NULL, *stimulus = NULL, *link = NULL;
    double seconds = 10;
    unsigned bss_end = 0;
    int opt;
    while ((opt = getopt(argc, argv, "f:s:t:l:e:")) != -1) {
        switch (opt) {
        case 'f': fw = optarg; break;
        case 's': stimulus = optarg; break;
        case 't': seconds = atof(optarg); break;
        case 'l': link = optarg; break;
        case 'e': bss_end = (unsigned)strtoul(optarg, NULL, 16); break;
        default: fprintf(stderr, "usage: harness -f ELF -s STIMULUS -t SECONDS [-l LINK] [-e BSS_END]\n"); return 2;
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
    /* Replace simavr's SPDR handlers (see spdr_write). */
    avr->io[AVR_DATA_TO_IO(SPDR_ADDR)].w.c = spdr_write;
    avr->io[AVR_DATA_TO_IO(SPDR_ADDR)].w.param = NULL;
    avr->io[AVR_DATA_TO_IO(SPDR_ADDR)].r.c = spdr_read;
    avr->io[AVR_DATA_TO_IO(SPDR_ADDR)].r.param = NULL;
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 1), cs_adis, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 2), cs_adc, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 4), strap, (void *)1);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 5), strap, NULL);
    pin_dr = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 0);
    pin_drdy = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 3);
    avr_raise_irq(pin_dr, 0);
    avr_raise_irq(pin_drdy, 1);
    avr_cycle_timer_register(avr, CYCLES_PER_SAMPLE, dr_tick, NULL);

    avr_cycle_count_t end = (avr_cycle_count_t)(seconds * F_CPU);
    int state = cpu_Running;
    while (avr->cycle < end && state != cpu_Done && state != cpu_Crashed) state = avr_run(avr);
    if (state == cpu_Crashed) { fprintf(stderr, "harness: firmware crashed at pc 0x%04x\n", avr->pc); return 1; }

    /* Stack peak: the firmware paints RAM from the end of .bss upward with 0xC5 at start. */
    if (bss_end) {
        unsigned a = bss_end;
        while (a <= avr->ramend && avr->data[a] == 0xC5) a++;
        printf("stack_peak_bytes %u\n", avr->ramend + 1 - a);
    }
    printf("samples %ld\nframes %ld\nbytes %ld\ncycles %llu\n", sample_idx + 1, frames_out, bytes_out,
           (unsigned long long)avr->cycle);
    fflush(stdout);
    /* Let the reader drain the pty before it closes. */
    tcdrain(pty_master);
    sleep(1);
    close(pty_master);
    close(slave);
    return 0;
}
