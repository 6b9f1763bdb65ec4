/* epk.h: the portable e-puck firmware core (protocol/serial.md): its one context struct and
 * the entry points a port calls. C99, fixed-width types, no chip headers. */
#ifndef EPK_H
#define EPK_H

#include <stdint.h>
#include "hal.h"

#define EPK_RX_SIZE 64u        /* UART receive ring, bytes (as the stock firmware); power of 2 */
#define EPK_LINE_MAX 63u       /* ASCII line content, bytes */
#define EPK_IMG_MAX 3456u      /* largest image, bytes (48 x 36 x 2, the stock buffer) */
#define EPK_OUT_SIZE 3600u     /* reply buffer: one full image + every other getter once */
#define EPK_CAL_SAMPLES 64u    /* readings per sensor averaged by K */
#define EPK_SPEED_MAX 1000     /* steps/s */
#define EPK_WD_DEFAULT_MS 0u      /* command watchdog off at power-on, as stock (serial.md 5.3) */

/* Streaming (serial.md §9). */
#define EPK_ST_RATE_MIN 20u       /* sensor packets per second */
#define EPK_ST_RATE_MAX 100u
#define EPK_ST_CHUNK_MAX 1024u    /* image bytes per chunk packet */
#define EPK_ST_REPLY_BASE (3u + EPK_IMG_MAX) /* replies while streaming: out[3459..3600) */
#define EPK_ST_AHEAD 512u         /* bytes the core leaves queued in the port at most */
#define EPK_ST_PACE_MIN 10u       /* byte budget, 100 B/s units: 1000 B/s at least */
#define EPK_ST_PACE_MAX 115u      /* 11500 B/s; 0 or above: the wire (11520 B/s) */

/* Parser states (serial.md §2-4). */
enum { EPK_P_IDLE, EPK_P_LINE, EPK_P_DISCARD, EPK_P_BIN_CMD, EPK_P_BIN_ARGS };

typedef struct {
    volatile int16_t speed;    /* in effect, steps/s, -1000..1000 (read by the ISR) */
    int16_t commanded;         /* as last sent by the client, unclamped (E reports it) */
    uint16_t acc;              /* ISR: step phase accumulator, 0..9999 (units of 1/10000 step) */
    uint8_t phase;             /* ISR: index into EPK_PHASE_SEQ, 0..3 */
    uint8_t energized;         /* ISR: coils currently driven */
    volatile uint16_t steps;   /* ISR: step counter, i16 on the wire, wraps */
} epk_motor;

typedef struct {
    uint32_t rx_overflow;      /* bytes dropped: receive ring full */
    uint32_t line_too_long;    /* ASCII lines discarded */
    uint32_t unknown;          /* unknown ASCII commands + skipped binary command bytes */
    uint32_t reply_overflow;   /* getters dropped: reply buffer full */
} epk_counters;

/* Streaming state (epk_stream.c). Times are ticks of 100 us, 16-bit, compared wrap-safe. */
typedef struct {
    volatile uint16_t now;     /* ISR: tick counter */
    uint8_t active;            /* packets flow */
    uint8_t start_rate, start_flags, start_pending;  /* -'s' parsed, applied when idle */
    uint8_t start_pace;        /* -'s' byte budget, 100 B/s (0: the wire); 0xff: old form */
    uint8_t start_held;        /* the start waits for the port's queue: so do the commands */
    uint8_t rate, flags;       /* in effect */
    uint8_t pace;              /* in effect, as start_pace: 0xff sends version 1 info packets */
    uint16_t mpt;              /* output pace, 1/1000 byte per tick (1152: the wire) */
    uint8_t stop_pending;      /* rate 0 received: final info packet, then normal mode */
    uint8_t info_pending;      /* an info packet is owed (start, new rate, camera window) */
    uint8_t leaving;           /* the packet being sent is the last one */
    uint8_t seq;               /* of the next packet */
    uint16_t period;           /* ticks between sensor packets */
    uint16_t due;              /* tick of the next sensor packet */
    uint16_t last_now;         /* tick of the last credit update */
    uint16_t credit;           /* wire time banked, 1/1000 byte (1152 per tick at 115200 8N1) */
    uint16_t tx_cap;           /* largest hal_uart_tx_space seen: the port's queue when empty */
    /* Packet being sent: head[] (header and small payloads), then out[body..body+body_len),
     * then the CRC. */
    uint8_t sending;
    uint8_t head[20];          /* header 4 + the largest small payload (info 12) */
    uint8_t head_len, head_pos, crc_pos;
    uint16_t body, body_len, body_pos;
    uint16_t crc;
    /* Camera frame being streamed: the -'I' reply bytes in out[0..frame_len). */
    uint8_t capturing;
    uint16_t frame_len, frame_off;  /* frame_len 0: no frame held */
} epk_stream;

typedef struct epk_ctx {
    epk_port *port;

    /* UART receive ring: written by the ISR (head), read by the command loop (tail). */
    uint8_t rx[EPK_RX_SIZE];
    volatile uint8_t rx_head, rx_tail;

    /* Parser (command loop only). */
    uint8_t pstate;
    uint8_t line_len;
    char line[EPK_LINE_MAX + 1];
    uint8_t bin_code;          /* command letter of the binary command being read */
    uint8_t bin_need, bin_have;
    uint8_t bin_args[4];

    /* Replies: filled by commands, drained into the UART by epk_poll. */
    uint8_t out[EPK_OUT_SIZE];
    uint16_t out_len, out_pos;
    uint8_t out_sending;       /* a committed reply is being transmitted */

    /* Motors. */
    epk_motor motor[2];

    /* IR + accelerometer sampling (ISR writes, command loop reads). */
    uint16_t ir_slot_acc;      /* ISR: 256 Hz slot accumulator, units of 1/10000 slot */
    uint8_t ir_pair;           /* ISR: pair sampled in the current slot, 0..3 */
    uint8_t ir_countdown;      /* ISR: ticks until the lit reading, 0 = none pending */
    volatile uint16_t ambient[8];   /* ADC 0..4095, IR LED off */
    volatile int16_t prox_raw[8];   /* ambient - lit */
    volatile uint8_t ir_seq[4];     /* incremented per completed pair sample */
    volatile uint16_t acc_raw[3];   /* ADC 0..4095 */
    int16_t cal_mean[8];       /* subtracted by N */
    uint8_t cal_active;
    uint8_t cal_count[8];
    uint8_t cal_seen[4];
    int32_t cal_sum[8];

    /* Camera. */
    epk_cam_window cam;
    uint8_t cam_busy;

    /* LEDs: bit i = LED i (0..7 ring, 8 body, 9 front). */
    uint16_t leds;

    /* Command watchdog (serial.md §5.3). */
    uint16_t wd_timeout_ms;    /* 0 = off */
    uint32_t wd_limit;         /* ticks; written with interrupts masked */
    uint32_t wd_ticks;         /* ISR */
    volatile uint8_t wd_kick;  /* loop -> ISR: a valid command arrived */
    volatile uint8_t wd_fire;  /* ISR -> loop: timeout elapsed */
    uint32_t wd_trips;

    epk_stream st;

    epk_counters err;
    uint8_t reset_pending;
    uint8_t halted;            /* after R until the next epk_power_on */
} epk_ctx;

/* Bind a context to its port (once). */
void epk_init(epk_ctx *c, epk_port *p);
/* (Re)boot: all state to power-on defaults, camera configured, banner queued. */
void epk_power_on(epk_ctx *c);
/* ISR context: one received byte; returns 0 if the ring was full (byte dropped, counted). */
uint8_t epk_isr_uart_rx(epk_ctx *c, uint8_t byte);
/* Free bytes in the receive ring. */
uint8_t epk_rx_space(const epk_ctx *c);
/* ISR context, every 100 us: motor agenda, IR/accelerometer sampling, watchdog timer. */
void epk_isr_tick(epk_ctx *c);
/* Command loop, as often as possible: parse received bytes, run commands, send replies. */
void epk_poll(epk_ctx *c);

#endif
