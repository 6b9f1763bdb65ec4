/* dspic_port.h: the dsPIC30F6014A port's shared definitions: clock, pins of the e-puck
 * (HWRev 1.x), interrupt priorities, interrupt-routine declarations and the port state. */
#ifndef DSPIC_PORT_H
#define DSPIC_PORT_H

#include <stdint.h>
#include "p30f6014a.h"
#include "epk.h"

#define FCY 14745600UL                 /* 7.3728 MHz crystal x 8 PLL / 4 */
#define BAUD 115200UL
#define TICK_TCY 1474u                 /* epk_isr_tick period in Tcy: 10003.8 Hz, 0.04 % fast */
#define TICK_CATCH_UP_MAX 8u           /* ticks one T1 interrupt may run after a long delay */

/* Pins (e-puck library e_epuck_ports.h): ring LEDs RA6 RA7 RA9 RA12 RA10 RA13 RA14 RA15,
 * front LED RC1, body LED RC2, motor phases RD0-3 (left) RD4-7 (right), IR pulses RF7 RF8
 * RG0 RG1 (pairs 0..3), selector RG6-9, camera data RD8-15, HREF RC3 (T4CK), VSYNC RC4
 * (T5CK), PCLK RC14, camera reset RC13, I2C RG2/RG3. ADC: IR i on AN(8+i), accelerometer
 * x/y/z on AN5/6/7. */
#define RING_LED_BITS 0xF6C0u
#define FRONT_LED_BIT (1u << 1)
#define BODY_LED_BIT  (1u << 2)
#define CAM_HREF_BIT  (1u << 3)
#define CAM_VSYNC_BIT (1u << 4)
#define CAM_RESET_BIT (1u << 13)
#define CAM_PCLK_BIT  (1u << 14)

/* Interrupt priorities. The camera's line interrupt must start polling PCLK before the
 * line's first byte goes by, so nothing may delay it: it has the highest level in use and
 * hal_irq_disable masks only up to IPL_MASKED. */
#define IPL_CAMERA 6u                  /* T5 (VSYNC, frame start) and T4 (HREF, kept line) */
#define IPL_MASKED 5u                  /* hal_irq_disable: CPU priority while masked */
#define IPL_UART_RX 5u
#define IPL_ADC 5u                     /* above the tick: fresh readings before each tick */
#define IPL_UART_TX 4u
#define IPL_TICK 4u

#ifdef __XC16__
#define EPK_ISR(name) void __attribute__((__interrupt__, __no_auto_psv__)) name(void)
#else
#define EPK_ISR(name) void name(void)   /* host builds: a plain function */
#endif

#define TX_RING 32u                     /* power of 2 */
#define ADC_CHANNELS 11u                /* AN5..AN15 in scan order: acc x, y, z, IR 0..7 */

/* Camera sensors (identification registers 0x00/0x01). */
enum { CAM_NONE = 0, CAM_PO3030K, CAM_PO6030K, CAM_PO8030D };

/* One frame being captured: written by hal_cam_capture_start, then owned by the camera
 * interrupts until done is set. */
typedef struct {
    uint8_t *dst;
    uint16_t len, pos;
    uint16_t rows_left;
    uint16_t line_bytes;                /* bytes read per kept line (take + skip) */
    uint8_t bpp;                        /* bytes per pixel, 1 or 2 */
    uint8_t skip_px;                    /* pixels skipped after each one taken (zoom 8: 1) */
    uint16_t first_line;                /* HREF pulses from frame start to the first kept line */
    uint16_t line_step;                 /* HREF pulses between kept lines */
    uint32_t started_tick;
} dspic_capture;

struct epk_port {
    volatile uint8_t tx[TX_RING];
    volatile uint8_t tx_head, tx_tail;  /* head: command loop, tail: TX interrupt */
    uint16_t saved_ipl;
    uint16_t tick_due;                  /* TMR2 time of the next tick */
    volatile uint32_t ticks;            /* ticks run since boot */
    uint32_t ticks_dropped;             /* ticks beyond TICK_CATCH_UP_MAX after a delay */
    volatile uint16_t adc[ADC_CHANNELS];
    volatile uint16_t adc_scans;        /* completed scans (wraps) */
    uint32_t uart_overruns;             /* receive FIFO overruns: bytes lost in hardware */
    /* camera */
    uint8_t cam_sensor;                 /* CAM_* */
    uint16_t cam_id;                    /* as read, 0 when nothing answered */
    epk_cam_window cam_win;
    dspic_capture cap;
    volatile uint8_t cam_done;
    uint32_t cam_sync_errors;           /* frames cut short: lost PCLK/HREF or timeout */
};

extern epk_ctx g_epk;                   /* the robot's one firmware context */
extern struct epk_port g_port;

void dspic_boot(void);                  /* everything main() does before the command loop */
void dspic_uart_init(void);
void dspic_io_init(void);
void dspic_adc_init(void);
void dspic_timer_init(void);
void dspic_camera_init(void);

/* I2C master (dspic_i2c.c), command-loop context only: blocking, bounded waits. */
void dspic_i2c_init(void);
uint8_t dspic_i2c_write(uint8_t addr, uint8_t reg, uint8_t val);   /* 1 = acknowledged */
uint8_t dspic_i2c_read(uint8_t addr, uint8_t reg, uint8_t *val);

/* Sensor set-up (dspic_sensor.c): identification and the register writes for a window.
 * Fills the capture geometry the interrupts follow. Returns 0 if a write was refused. */
uint8_t dspic_sensor_identify(uint16_t *id);                        /* CAM_* */
uint8_t dspic_sensor_configure(uint8_t sensor, const epk_cam_window *w, dspic_capture *cap);
#define CAM_I2C_ADDR 0xDCu              /* write address; read is 0xDD */

EPK_ISR(_U1RXInterrupt);
EPK_ISR(_U1TXInterrupt);
EPK_ISR(_T1Interrupt);
EPK_ISR(_ADCInterrupt);
EPK_ISR(_T4Interrupt);
EPK_ISR(_T5Interrupt);

#endif
