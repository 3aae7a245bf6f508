/* Pins, clock and register-name differences of the two targets.
 * Board wiring (our decision, documented in firmware/README.md):
 *   PB0 ICP1  <- ADIS16350 DIO1 data ready (input capture timestamps each sample)
 *   PB1       -> ADIS16350 /CS
 *   PB2 SS    -> AD7706 /CS (SS is an output, so the SPI stays master)
 *   PB3/4/5   SPI MOSI / MISO / SCK (both parts run SPI mode 3)
 *   PD3       <- AD7706 /DRDY
 *   PD4, PD5  -> HMC1043 SET/RESET H-bridge: PD4 pulse = SET, PD5 pulse = RESET
 *   PD1 TXD   -> RS-232 level shifter
 *   PD0 RXD   <- RS-232 level shifter (protocol v2 commands) */
#ifndef TRIFUSE_BOARD_H
#define TRIFUSE_BOARD_H

#include <avr/io.h>

#ifndef F_CPU
#define F_CPU 14745600UL /* 0 % error at 460 800 baud (UBRR 1, U2X 0) */
#endif
#define UART_BAUD 460800UL
#define UART_UBRR ((F_CPU / 16 / UART_BAUD) - 1)

#define ADIS_CS_PORT PORTB
#define ADIS_CS_BIT PB1
#define ADC_CS_PORT PORTB
#define ADC_CS_BIT PB2
#define ADC_DRDY_PIN PIND
#define ADC_DRDY_BIT PD3
#define SR_PORT PORTD
#define SR_SET_BIT PD4
#define SR_RESET_BIT PD5

#if defined(__AVR_ATmega8__)
#define UART_UDR UDR
#define UART_UCSRA UCSRA
#define UART_UCSRB UCSRB
#define UART_UDRIE UDRIE
#define UART_UDRE UDRE
#define UART_TXEN TXEN
#define UART_RXEN RXEN
#define UART_RXCIE RXCIE
#define UART_UDRE_VECT USART_UDRE_vect
#define UART_RX_VECT USART_RXC_vect
#define RESET_FLAGS MCUCSR /* PORF, EXTRF, BORF, WDRF */
#define BOARD_MCU_ID 1     /* reply field `mcu` */
#define TIMER1_MASK TIMSK
#define TIMER1_FLAGS TIFR
#define TIMER1_CAPT_IE TICIE1
static inline void uart_set_format(void)
{
    UBRRH = (uint8_t)(UART_UBRR >> 8); /* URSEL = 0: UBRRH */
    UBRRL = (uint8_t)UART_UBRR;
    UCSRC = (1 << URSEL) | (1 << UCSZ1) | (1 << UCSZ0); /* 8N1: 0x86 */
}
#elif defined(__AVR_ATmega328P__)
#define UART_UDR UDR0
#define UART_UCSRA UCSR0A
#define UART_UCSRB UCSR0B
#define UART_UDRIE UDRIE0
#define UART_UDRE UDRE0
#define UART_TXEN TXEN0
#define UART_RXEN RXEN0
#define UART_RXCIE RXCIE0
#define UART_UDRE_VECT USART_UDRE_vect
#define UART_RX_VECT USART_RX_vect
#define RESET_FLAGS MCUSR /* same bits as the ATmega8's MCUCSR */
#define BOARD_MCU_ID 2
#define TIMER1_MASK TIMSK1
#define TIMER1_FLAGS TIFR1
#define TIMER1_CAPT_IE ICIE1
static inline void uart_set_format(void)
{
    UBRR0H = (uint8_t)(UART_UBRR >> 8);
    UBRR0L = (uint8_t)UART_UBRR;
    UCSR0C = (1 << UCSZ01) | (1 << UCSZ00); /* 8N1: 0x06 */
}
#else
#error "trifuse firmware targets the ATmega8 and the ATmega328P"
#endif

#endif
