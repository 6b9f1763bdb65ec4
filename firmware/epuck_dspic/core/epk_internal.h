/* epk_internal.h: functions shared between the core's files (not for ports). */
#ifndef EPK_INTERNAL_H
#define EPK_INTERNAL_H

#include "epk.h"

/* Reply buffer (epk_out.c). Writes past the end are dropped; epk_out_reserve returns NULL
 * (and counts reply_overflow) when n bytes do not fit. */
uint8_t *epk_out_reserve(epk_ctx *c, uint16_t n);
void epk_out_bytes(epk_ctx *c, const uint8_t *b, uint16_t n);
void epk_out_str(epk_ctx *c, const char *s);
void epk_out_int(epk_ctx *c, int32_t v);
void epk_out_uint(epk_ctx *c, uint32_t v);
void epk_out_hex(epk_ctx *c, uint16_t v);
void epk_out_crlf(epk_ctx *c);
void epk_out_i16le(epk_ctx *c, int16_t v);
void epk_out_commit(epk_ctx *c);        /* start sending what the buffer holds */
void epk_out_drain(epk_ctx *c);         /* move bytes into the UART (command loop) */

/* Parser (epk_parser.c). */
void epk_parse_byte(epk_ctx *c, uint8_t b);
uint8_t epk_parse_args(const char *s, int32_t *v, uint8_t n); /* returns fields parsed */

/* Commands (epk_ascii.c, epk_binary.c). */
void epk_ascii_dispatch(epk_ctx *c);    /* c->line holds the NUL-terminated line */
void epk_ascii_line_too_long(epk_ctx *c);
uint8_t epk_bin_args(uint8_t letter);   /* argument bytes of a binary command, 0xff unknown */
void epk_bin_exec(epk_ctx *c);          /* c->bin_code with c->bin_args complete */

/* Motors (epk_motors.c). */
void epk_motors_reset(epk_ctx *c);
void epk_motors_set_speed(epk_ctx *c, int16_t left, int16_t right);
void epk_motors_set_steps(epk_ctx *c, int16_t left, int16_t right);
int16_t epk_motors_steps(epk_ctx *c, uint8_t side);
void epk_motors_isr(epk_ctx *c);

/* IR and accelerometer (epk_sensors.c). */
void epk_sensors_reset(epk_ctx *c);
void epk_sensors_isr(epk_ctx *c);
int16_t epk_prox(const epk_ctx *c, uint8_t i);       /* calibrated, >= 0 */
uint16_t epk_ambient(const epk_ctx *c, uint8_t i);
uint16_t epk_acc(const epk_ctx *c, uint8_t axis);
void epk_cal_start(epk_ctx *c);
void epk_cal_poll(epk_ctx *c);
void epk_acc_spheric(const epk_ctx *c, float out[3]); /* acceleration, orientation, inclination */

/* Camera (epk_camera.c). */
void epk_cam_reset(epk_ctx *c);
void epk_cam_set(epk_ctx *c, int32_t mode, int32_t w, int32_t h, int32_t zoom,
                 int32_t x1, int32_t y1);
void epk_cam_capture(epk_ctx *c);       /* -'I': header + frame into the reply buffer */
void epk_cam_poll(epk_ctx *c);

/* LEDs (epk_core.c). state 0 off, 1 on, other toggle. */
void epk_led_set(epk_ctx *c, uint8_t led, int32_t state);
void epk_led_ring(epk_ctx *c, int32_t state);

/* Watchdog (epk_watchdog.c). */
void epk_wd_reset(epk_ctx *c);
void epk_wd_kick(epk_ctx *c);           /* a valid command arrived */
void epk_wd_set(epk_ctx *c, uint16_t ms);
void epk_wd_isr(epk_ctx *c);
void epk_wd_poll(epk_ctx *c);

/* Streaming (epk_stream.c). */
void epk_stream_reset(epk_ctx *c);
/* -'s' rate flags [budget]: pace 0xff is the old two-byte form (no budget). */
void epk_stream_command(epk_ctx *c, uint8_t rate, uint8_t flags, uint8_t pace);
#define EPK_ST_F_PACE 0x08u    /* -'s' flags bit 3: a budget byte follows */
void epk_stream_poll(epk_ctx *c);      /* command loop: schedule and send packets */
/* 1 while a -'s' waits for the port's queue to shrink to the look-ahead before the stream
 * starts: the commands behind it wait too, so their replies come framed. */
uint8_t epk_stream_start_held(epk_ctx *c);
void epk_stream_camera_changed(epk_ctx *c);
uint16_t epk_crc16(uint16_t crc, const uint8_t *p, uint16_t n);  /* CRC-16/CCITT-FALSE step */
uint8_t epk_cam_orientation(epk_ctx *c);

void epk_request_reset(epk_ctx *c);

#endif
