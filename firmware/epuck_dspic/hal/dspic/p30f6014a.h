/* p30f6014a.h: our register definitions for the dsPIC30F6014A: the SFRs the port uses, by
 * data-space address (datasheet memory map), and the bits it touches. Plain C, so the port
 * also compiles with a host compiler (make dspic-check). */
#ifndef P30F6014A_H
#define P30F6014A_H

#include <stdint.h>

#if defined(EPK_DSPIC_CHECK)
/* Host compile check: the SFR space as one array, so the host compiler sees no fixed
 * addresses (it would flag them as out of bounds); never linked or run. */
extern volatile uint16_t epk_sfr_space[0x0800u / 2u];
#define SFR16(addr) (epk_sfr_space[(addr) / 2u])
#elif defined(EPK_DSPIC_SIM)
/* Host simulation (hal/dspic_sim): every SFR access goes through the harness, which advances
 * simulated time, lets peripherals act and takes pending interrupts, then hands back the
 * register's storage. Program-memory table reads go to the harness too. */
volatile uint16_t *epk_sim_sfr(uint16_t addr);
uint16_t epk_sim_prog_word(uint16_t page, uint16_t offset);
void epk_sim_cpu_reset(void);
#define SFR16(addr) (*epk_sim_sfr((uint16_t)(addr)))
#else
#define SFR16(addr) (*(volatile uint16_t *)(uintptr_t)(addr))
#endif

/* Core */
#define SR        SFR16(0x0042u)
#define SR_IPL_MASK 0x00E0u          /* CPU interrupt priority level, bits 7:5 */
#define TBLPAG    SFR16(0x0032u)

/* Interrupt controller */
#define IFS0      SFR16(0x0084u)
#define IFS1      SFR16(0x0086u)
#define IEC0      SFR16(0x008Cu)
#define IEC1      SFR16(0x008Eu)
#define IPC0      SFR16(0x0094u)
#define IPC2      SFR16(0x0098u)
#define IPC5      SFR16(0x009Eu)
#define IRQ0_T1   (1u << 3)          /* bit in IFS0/IEC0 */
#define IRQ0_U1RX (1u << 9)
#define IRQ0_U1TX (1u << 10)
#define IRQ0_AD   (1u << 11)
#define IRQ1_T4   (1u << 5)          /* bit in IFS1/IEC1 */
#define IRQ1_T5   (1u << 6)
#define IPC0_T1IP_SHIFT   12u
#define IPC2_U1RXIP_SHIFT 4u
#define IPC2_U1TXIP_SHIFT 8u
#define IPC2_ADIP_SHIFT   12u
#define IPC5_T4IP_SHIFT   4u
#define IPC5_T5IP_SHIFT   8u

/* Timers 1, 2, 4, 5. A timer counts up to PRx; the next clock resets it to 0 and sets TxIF
 * (period PRx + 1 clocks). TCS: clock from the TxCK pin instead of Fcy. */
#define TMR1      SFR16(0x0100u)
#define PR1       SFR16(0x0102u)
#define T1CON     SFR16(0x0104u)
#define TMR2      SFR16(0x0106u)
#define PR2       SFR16(0x010Cu)
#define T2CON     SFR16(0x0110u)
#define TMR4      SFR16(0x0114u)
#define TMR5      SFR16(0x0118u)
#define PR4       SFR16(0x011Au)
#define PR5       SFR16(0x011Cu)
#define T4CON     SFR16(0x011Eu)
#define T5CON     SFR16(0x0120u)
#define TCON_TON  (1u << 15)
#define TCON_TCS  (1u << 1)

/* I2C (camera) */
#define I2CRCV    SFR16(0x0200u)
#define I2CTRN    SFR16(0x0202u)
#define I2CBRG    SFR16(0x0204u)
#define I2CCON    SFR16(0x0206u)
#define I2CSTAT   SFR16(0x0208u)
#define I2CCON_I2CEN (1u << 15)
#define I2CCON_ACKDT (1u << 5)
#define I2CCON_ACKEN (1u << 4)
#define I2CCON_RCEN  (1u << 3)
#define I2CCON_PEN   (1u << 2)
#define I2CCON_RSEN  (1u << 1)
#define I2CCON_SEN   (1u << 0)
#define I2CSTAT_ACKSTAT (1u << 15)
#define I2CSTAT_TRSTAT  (1u << 14)

/* UART 1 */
#define U1MODE    SFR16(0x020Cu)
#define U1STA     SFR16(0x020Eu)
#define U1TXREG   SFR16(0x0210u)
#define U1RXREG   SFR16(0x0212u)
#define U1BRG     SFR16(0x0214u)
#define UMODE_UARTEN (1u << 15)
#define USTA_UTXISEL (1u << 15)
#define USTA_UTXEN   (1u << 10)
#define USTA_UTXBF   (1u << 9)
#define USTA_TRMT    (1u << 8)
#define USTA_OERR    (1u << 1)
#define USTA_URXDA   (1u << 0)

/* 12-bit ADC */
#define ADCBUF0   SFR16(0x0280u)
#define ADCBUF(n) SFR16(0x0280u + 2u * (n))   /* n = 0..15 */
#define ADCON1    SFR16(0x02A0u)
#define ADCON2    SFR16(0x02A2u)
#define ADCON3    SFR16(0x02A4u)
#define ADCHS     SFR16(0x02A6u)
#define ADPCFG    SFR16(0x02A8u)
#define ADCSSL    SFR16(0x02AAu)
#define ADCON1_ADON (1u << 15)
#define ADCON1_SSRC_AUTO (7u << 5)   /* conversion starts when auto-sampling ends */
#define ADCON1_ASAM (1u << 2)       /* sampling restarts by itself after each conversion */
#define ADCON1_SAMP (1u << 1)
#define ADCON1_DONE (1u << 0)
#define ADCON2_CSCNA (1u << 10)      /* scan the inputs selected in ADCSSL */
#define ADCON2_SMPI_SHIFT 2u         /* interrupt after SMPI + 1 conversions */

/* Ports */
#define TRISA     SFR16(0x02C0u)
#define LATA      SFR16(0x02C4u)
#define TRISC     SFR16(0x02CCu)
#define PORTC     SFR16(0x02CEu)
#define LATC      SFR16(0x02D0u)
#define TRISD     SFR16(0x02D2u)
#define PORTD     SFR16(0x02D4u)
#define LATD      SFR16(0x02D6u)
#define TRISF     SFR16(0x02DEu)
#define LATF      SFR16(0x02E2u)
#define TRISG     SFR16(0x02E4u)
#define PORTG     SFR16(0x02E6u)
#define LATG      SFR16(0x02E8u)

/* System */
#define RCON      SFR16(0x0740u)
#define RCON_POR  (1u << 0)

#endif
