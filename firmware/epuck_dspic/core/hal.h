/* hal.h: the one contract between the portable firmware core and the hardware. The core
 * includes this and nothing chip-specific; hal/dspic and hal/host each implement it. */
#ifndef EPK_HAL_H
#define EPK_HAL_H

#include <stdint.h>

/* Per-robot hardware handle, defined by each port (the dsPIC has exactly one; the host port
 * has one per simulated robot). The core only passes it back. */
typedef struct epk_port epk_port;

/* ---- Direction of calls --------------------------------------------------------------
 * The port calls the core (core/epk.h): epk_isr_uart_rx() from its UART receive interrupt,
 * epk_isr_tick() from a 10 kHz timer interrupt (one tick = 100 us), and epk_poll() from its
 * main loop. The core calls the functions below. Those marked ISR are called from
 * epk_isr_tick() and must be short and non-blocking. */

/* ---- UART transmit (115200 8N1) ---- */
/* Bytes the transmit queue can take now (0 when full). */
uint16_t hal_uart_tx_space(epk_port *p);
/* Queue n <= hal_uart_tx_space() bytes; the port sends them in order. */
void hal_uart_tx_write(epk_port *p, const uint8_t *data, uint16_t n);
/* Non-zero while queued bytes have not all left the shift register. */
uint8_t hal_uart_tx_busy(epk_port *p);

/* ---- Motors (ISR) ----
 * side 0 left, 1 right. pattern bit0..3 = coil phases A..D; 0 = all coils off.
 * Forward on the left wheel steps through EPK_PHASE_SEQ[0..3] upwards, forward on the right
 * wheel downwards (the motors are mounted mirrored). */
void hal_motor_phase(epk_port *p, uint8_t side, uint8_t pattern);
/* Two coils on at a time (A+C, A+D, B+D, B+C): one coil changes per step. */
#define EPK_PHASE_SEQ_INIT { 0x5u, 0x9u, 0xAu, 0x6u }

/* ---- IR and accelerometer (ISR) ----
 * pair 0..3 drives the IR LEDs of sensors pair and pair+4. hal_adc_read performs one
 * conversion and returns the 12-bit result 0..4095. */
void hal_ir_led(epk_port *p, uint8_t pair, uint8_t on);
enum { EPK_ADC_IR0 = 0, EPK_ADC_ACC_X = 8, EPK_ADC_ACC_Y = 9, EPK_ADC_ACC_Z = 10 };
uint16_t hal_adc_read(epk_port *p, uint8_t channel); /* EPK_ADC_IR0 + i for IR sensor i */

/* ---- LEDs, selector, identity ---- */
/* bit i = LED i on: 0..7 ring LEDs, 8 body LED, 9 front LED. */
void hal_leds(epk_port *p, uint16_t mask);
uint8_t hal_selector(epk_port *p);      /* 0..15 */
uint16_t hal_hw_version(epk_port *p);   /* last data-EEPROM word, 0xFFFF when unset */

/* ---- Camera ----
 * The window is validated by the core (0 grey / 1 RGB565; zoom 1,2,4,8; inside 640x480). */
typedef struct {
    uint8_t mode;             /* 0 grey (1 byte/px), 1 RGB565 (2 bytes/px, big-endian) */
    uint16_t width, height;   /* pixels of the image, >= 1 */
    uint16_t zoom;            /* subsampling factor */
    int16_t x0, y0;           /* window origin on the 640 x 480 sensor */
    uint16_t size;            /* image bytes, <= EPK_IMG_MAX */
} epk_cam_window;
void hal_cam_configure(epk_port *p, const epk_cam_window *w);
/* Start capturing one frame of the configured window into dst (len = w->size bytes, wire
 * order: row-major, top row first). The buffer belongs to the port until capture_done. */
void hal_cam_capture_start(epk_port *p, uint8_t *dst, uint16_t len);
uint8_t hal_cam_capture_done(epk_port *p);
/* How the sensor is mounted on this robot. Images are sent as the sensor delivers them (the
 * firmware never rotates); a client rotates them by the opposite angle to see them upright.
 * Angles are the sensor's turn seen from behind the robot, counter-clockwise positive. */
enum {
    EPK_CAM_UPRIGHT = 0,        /* not turned */
    EPK_CAM_TURNED_90 = 1,      /* turned +90 degrees: rotate images by -90 to show them upright */
    EPK_CAM_TURNED_270 = 2,     /* turned -90 degrees: rotate images by +90 */
    EPK_CAM_TURNED_180 = 3      /* upside down */
};
uint8_t hal_camera_orientation(epk_port *p);    /* one of EPK_CAM_*; fixed after boot */

/* ---- Reset ---- */
/* Jump to the bootloader (dsPIC RESET; never returns there). The host port records it. */
void hal_reset(epk_port *p);

/* ---- Interrupt masking, for the few multi-byte values shared with ISR context ---- */
void hal_irq_disable(epk_port *p);
void hal_irq_enable(epk_port *p);

#endif
