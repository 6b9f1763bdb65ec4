/* epuck_host.h: one simulated e-puck (firmware core + fake hardware) for tests and the HIL
 * stub (sim/hil_stub loads it with ctypes); plain C, no globals, one robot per handle. */
#ifndef EPUCK_HOST_H
#define EPUCK_HOST_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct epuck_host epuck_host;

epuck_host *epuck_host_new(void);                   /* NULL on OOM; call power_on to boot */
void epuck_host_free(epuck_host *h);
void epuck_host_power_on(epuck_host *h);            /* (re)boot: the banner is queued */
size_t epuck_host_rx_space(const epuck_host *h);    /* free bytes of the 64-byte RX ring */
/* host -> robot; returns bytes accepted (the rest is dropped and counted, as on the robot) */
size_t epuck_host_uart_in(epuck_host *h, const uint8_t *data, size_t n);
/* robot -> host; returns bytes taken from the TX queue */
size_t epuck_host_uart_out(epuck_host *h, uint8_t *buf, size_t max);
size_t epuck_host_tx_pending(const epuck_host *h);
/* Advance time by `ticks` of 100 us: per tick the timer ISR (motors, IR, watchdog) then
 * the main loop. */
void epuck_host_run(epuck_host *h, uint32_t ticks);
uint64_t epuck_host_time_ticks(const epuck_host *h);
/* The ADC reads ambient_adc with the sensor's IR LED off, max(0, ambient_adc - reflected)
 * with it on; 12-bit values (clamped to 4095). sensor 0..7, others ignored. */
void epuck_host_set_ir(epuck_host *h, unsigned sensor, uint16_t ambient_adc, uint16_t reflected);
void epuck_host_set_selector(epuck_host *h, uint8_t pos);           /* 0..15 */
/* raw 12-bit, ~2048 at 0 g, ~800 per g; default 2048, 2048, 2848 (flat, at rest) */
void epuck_host_set_acc(epuck_host *h, int16_t x, int16_t y, int16_t z);

typedef struct {
    uint8_t mode;               /* 0 grey, 1 RGB565 */
    uint16_t width, height, zoom;
    int16_t x0, y0;             /* window origin on the 640x480 sensor */
} epuck_host_cam_req;
/* Fill dst with the pixel bytes in wire order: grey 1 byte/px; RGB565 2 bytes/px big-endian
 * (RRRRRGGG GGGBBBBB); row-major, width px per row. dst_len = width*height*(mode?2:1). */
typedef void (*epuck_host_frame_fn)(void *user, const epuck_host_cam_req *req, uint8_t *dst,
                                    size_t dst_len);
/* NULL fn: mid-grey test pattern (grey 0x80; RGB565 0x8410, bytes 84 10). */
void epuck_host_set_camera(epuck_host *h, epuck_host_frame_fn fn, void *user);
/* Camera mounting the firmware reports (hal_camera_orientation): 0 upright (default), 1 turned
 * +90 degrees, 2 turned -90, 3 turned 180 (core/hal.h EPK_CAM_*). Returns 0, or -1 (and
 * changes nothing) for any other value. The frame callback still fills the image as sent. */
int epuck_host_set_camera_orientation(epuck_host *h, uint8_t orientation);

/* side 0 left, 1 right: signed steps the coils executed (forward positive), counted from the
 * phase patterns since epuck_host_new; never wraps and is not reset by power_on, so deltas
 * stay valid across R. */
int64_t epuck_host_motor_steps(const epuck_host *h, int side);
uint8_t epuck_host_motor_phase(const epuck_host *h, int side);     /* 4-bit coil pattern */
int16_t epuck_host_motor_speed(const epuck_host *h, int side);     /* after clamping, steps/s */
uint16_t epuck_host_leds(const epuck_host *h);  /* bit i = LED i: 0..7 ring, 8 body, 9 front */
/* 1 once after the firmware executed R (emulate the bootloader, then call power_on). */
int epuck_host_reset_requested(epuck_host *h);
uint32_t epuck_host_watchdog_trips(const epuck_host *h);
uint16_t epuck_host_watchdog_ms(const epuck_host *h);   /* command watchdog timeout, 0 off */
/* Streaming (serial.md 9): 0 off, else the sensor packet rate in Hz. */
unsigned epuck_host_stream_rate(const epuck_host *h);

#ifdef __cplusplus
}
#endif
#endif
