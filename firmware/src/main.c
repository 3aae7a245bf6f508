/* trifuse board firmware: ADIS16350 + HMC1043/AD7706 -> wire protocol v1 over the UART.
 *
 * Timing: the ADIS16350 samples at 819.2 Hz (SMPL_PRD = 1) and signals data ready on
 * DIO1, which drives Timer1's input capture: the capture register is the sample clock
 * (F_CPU/8 = 1.8432 MHz), extended to 32 bits by the overflow count. Per sample the main
 * loop reads the ADIS16350 words, advances the magnetometer state machine by one step,
 * and queues one 41-byte frame for the interrupt-driven UART (0.89 ms of a 1.22 ms
 * period). Facts: ../shared/docs/board.md; protocol: firmware/PROTOCOL.md. */
#include "board.h" /* first: F_CPU for util/delay.h */

#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/delay.h>

#include "frame.h"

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
#define ADIS_DIAG_STAT 0x3C
#define ADIS_WORD_EA 0x4000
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
#define ADC_CLOCK_500HZ 0x0F /* CLKDIV 0, CLK 1 (2.4576 MHz), 500 Hz update */
/* Readings per channel and phase. /DRDY after a channel change comes only once the
 * digital filter settled (3 update periods), so the first reading is good. */
#define ADC_READS_PER_CHANNEL 1
/* A conversion takes 2 ms at 500 Hz; give up on one after this many sample periods. */
#define ADC_TIMEOUT_PERIODS 20

/* Stack paint (avr-libc FAQ technique): before main, RAM from the end of .bss to RAMEND
 * is filled with 0xC5; the firmware-in-the-loop harness finds the lowest byte the stack
 * overwrote, which gives the measured stack peak. */
extern uint8_t _end;
void stack_paint(void) __attribute__((naked, used, section(".init3")));
void stack_paint(void)
{
    uint8_t *p = &_end;
    while (p <= (uint8_t *)RAMEND) *p++ = 0xC5;
}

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

/* ---- UART transmit ring --------------------------------------------------------- */
#define TX_SIZE 128 /* three frames */
static volatile uint8_t tx_buf[TX_SIZE];
static volatile uint8_t tx_head, tx_tail;

ISR(UART_UDRE_VECT)
{
    if (tx_head == tx_tail) {
        UART_UCSRB &= (uint8_t)~(1 << UART_UDRIE);
        return;
    }
    UART_UDR = tx_buf[tx_tail];
    tx_tail = (uint8_t)((tx_tail + 1) % TX_SIZE);
}

static uint8_t tx_free(void)
{
    return (uint8_t)((tx_tail + TX_SIZE - tx_head - 1) % TX_SIZE);
}

/* Queues a whole frame or nothing (so the stream never carries half a frame). */
static uint8_t tx_frame(const uint8_t *bytes)
{
    if (tx_free() < FRAME_WIRE_LEN) return 0;
    for (uint8_t i = 0; i < FRAME_WIRE_LEN; i++) {
        tx_buf[tx_head] = bytes[i];
        tx_head = (uint8_t)((tx_head + 1) % TX_SIZE);
    }
    UART_UCSRB |= (1 << UART_UDRIE);
    return 1;
}

/* ---- SPI ---------------------------------------------------------------------- */
static uint8_t spi_byte(uint8_t out)
{
    SPDR = out;
    while (!(SPSR & (1 << SPIF))) {
    }
    return SPDR;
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

static void adis_write(uint8_t addr, uint16_t value)
{
    /* One byte per frame: low byte to addr, high byte to addr + 1. */
    adis_frame((uint16_t)(((0x80 | addr) << 8) | (value & 0xFF)));
    adis_frame((uint16_t)(((0x80 | (addr + 1)) << 8) | (value >> 8)));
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

static void adc_select(uint8_t axis)
{
    adc_transfer((uint8_t)(ADC_COMM_CLOCK_WRITE | adc_channel_code[axis]));
    adc_transfer(ADC_CLOCK_500HZ);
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
struct mag_state {
    uint8_t phase;   /* 0 = SET, 1 = RESET */
    uint8_t axis;
    uint8_t reads;
    uint8_t waited;
    uint16_t set[3], reset[3];
};

/* Returns 1 when a full SET/RESET cycle of three axes completed, 2 on a timeout. */
static uint8_t mag_step(struct mag_state *m)
{
    if (ADC_DRDY_PIN & (1 << ADC_DRDY_BIT)) {
        if (++m->waited > ADC_TIMEOUT_PERIODS) {
            m->waited = 0;
            m->reads = 0;
            adc_select(m->axis);
            return 2;
        }
        return 0;
    }
    m->waited = 0;
    uint16_t v = adc_read_data(m->axis);
    if (++m->reads < ADC_READS_PER_CHANNEL) return 0;
    m->reads = 0;
    if (m->phase == 0) m->set[m->axis] = v;
    else m->reset[m->axis] = v;
    if (++m->axis < 3) {
        adc_select(m->axis);
        return 0;
    }
    m->axis = 0;
    uint8_t done = m->phase == 1;
    m->phase ^= 1;
    strap_pulse(m->phase == 0 ? SR_SET_BIT : SR_RESET_BIT);
    _delay_us(20);
    adc_select(0);
    return done;
}

int main(void)
{
    /* Outputs: chip selects high, strap low, SPI master, mode 3, F_CPU/8 (1.84 MHz). */
    DDRB = (1 << ADIS_CS_BIT) | (1 << ADC_CS_BIT) | (1 << PB3) | (1 << PB5);
    PORTB = (1 << ADIS_CS_BIT) | (1 << ADC_CS_BIT);
    DDRD = (1 << PD1) | (1 << SR_SET_BIT) | (1 << SR_RESET_BIT);
    SPCR = (1 << SPE) | (1 << MSTR) | (1 << CPOL) | (1 << CPHA) | (1 << SPR0);
    SPSR = (1 << SPI2X);
    uart_set_format();
    UART_UCSRB = (1 << UART_TXEN);

    /* Timer1 free-running at F_CPU/8, capture on the rising data-ready edge. */
    TCCR1A = 0;
    TCCR1B = (1 << ICES1) | (1 << CS11);
    TIMER1_MASK = (1 << TOIE1) | (1 << TIMER1_CAPT_IE);

    for (uint16_t i = 0; i < ADIS_STARTUP_MS; i++) _delay_ms(1);
    adis_write(ADIS_SMPL_PRD, 0x0001);   /* 1638.4 / (1 + 1) = 819.2 SPS */
    adis_write(ADIS_MSC_CTRL, 0x0006);   /* data ready on, active high, DIO1 */

    /* Interface reset of the AD7706 (32 ones), then the first channel after a SET. */
    for (uint8_t i = 0; i < 4; i++) adc_transfer(0xFF);
    struct mag_state mag = {0};
    strap_pulse(SR_SET_BIT);
    _delay_us(20);
    adc_select(0);

    static const uint8_t order[8] = {ADIS_XGYRO, ADIS_YGYRO, ADIS_ZGYRO, ADIS_XACCL,
                                     ADIS_YACCL, ADIS_ZACCL, ADIS_XTEMP, ADIS_DIAG_STAT};
    struct frame f = {0};
    uint8_t wire[FRAME_WIRE_LEN];
    uint8_t pending_status = 0;
    sei();
    for (;;) {
        while (!sample_ready) {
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

        uint8_t m = mag_step(&mag);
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
        f.status = (uint8_t)(STATUS_ADIS_READY | (pending_status & (STATUS_MAG_VALID | STATUS_MAG_TIMEOUT | STATUS_TX_OVERFLOW)) |
                             (alarm ? STATUS_ADIS_ALARM : 0));
        frame_encode(&f, wire);
        if (tx_frame(wire)) {
            pending_status &= (uint8_t)~STATUS_TX_OVERFLOW;
        } else {
            pending_status |= STATUS_TX_OVERFLOW; /* reported in the next frame sent */
        }
        f.counter++; /* even for a frame not sent: the host sees the gap */
    }
}
