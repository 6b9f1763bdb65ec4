/* dspic_port.h: the dsPIC30F6014A port's shared definitions: clock, pins of the e-puck
 * (HWRev 1.x), interrupt-routine declaration and the port state. */
#ifndef DSPIC_PORT_H
#define DSPIC_PORT_H

#include <stdint.h>
#include "p30f6014a.h"
#include "epk.h"

#define FCY 14745600UL                 /* 7.3728 MHz crystal x 8 PLL / 4 */
#define BAUD 115200UL
#define TICK_HZ 10000UL                /* epk_isr_tick rate */

/* Pins (e-puck library e_epuck_ports.h): ring LEDs RA6 RA7 RA9 RA12 RA10 RA13 RA14 RA15,
 * front LED RC1, body LED RC2, motor phases RD0-3 (left) RD4-7 (right), IR pulses RF7 RF8
 * RG0 RG1 (pairs 0..3), selector RG6-9, camera data RD8-15, HREF RC3, VSYNC RC4, PCLK RC14,
 * camera reset RC13, I2C RG2/RG3. ADC: IR i on AN(8+i), accelerometer x/y/z on AN5/6/7. */
#define RING_LED_BITS 0xF6C0u
#define FRONT_LED_BIT (1u << 1)
#define BODY_LED_BIT  (1u << 2)
#define CAM_HREF_BIT  (1u << 3)
#define CAM_VSYNC_BIT (1u << 4)
#define CAM_RESET_BIT (1u << 13)
#define CAM_PCLK_BIT  (1u << 14)
#define CAM_I2C_ADDR  0xDCu             /* PO3030K / PO6030K write address */

#ifdef __XC16__
#define EPK_ISR(name) void __attribute__((__interrupt__, __no_auto_psv__)) name(void)
#else
#define EPK_ISR(name) void name(void)   /* dspic-check: compiled as a plain function */
#endif

#define TX_RING 32u                     /* power of 2 */

struct epk_port {
    volatile uint8_t tx[TX_RING];
    volatile uint8_t tx_head, tx_tail;  /* head: command loop, tail: TX interrupt */
    uint16_t saved_ipl;
    uint8_t cam_present;
    uint8_t cam_done;
};

extern epk_ctx g_epk;                   /* the robot's one firmware context */
extern struct epk_port g_port;

void dspic_uart_init(void);
void dspic_io_init(void);
void dspic_timer_init(void);
void dspic_camera_init(void);

EPK_ISR(_U1RXInterrupt);
EPK_ISR(_U1TXInterrupt);
EPK_ISR(_T1Interrupt);

#endif
