/* epk_stream.c: the streaming extension (serial.md §9): after -'s' the robot pushes framed
 * packets by itself (sensors at the host's rate, camera frames chunked into the gaps, replies
 * to commands framed too), paced at the wire's byte rate, or at the host's byte budget when
 * a slower radio lies behind the UART, so a sensor packet never waits behind a queue.
 * Packet: [0xA0|type][seq][len u16][payload][CRC-16/CCITT-FALSE u16]. */
#include "epk_internal.h"

#define SYNC 0xA0u
#define T_SENSORS 1u
#define T_IMAGE 2u
#define T_INFO 3u
#define T_REPLY 4u
#define F_PROX 0x01u
#define F_STEPS 0x02u
#define F_CAMERA 0x04u
#define F_ALL (F_PROX | F_STEPS | F_CAMERA)
#define VERSION 1u
#define INFO_LEN 11u               /* version 1; version 2 (a budget was given) adds it: 12 */
#define CHUNK_HDR 2u               /* offset u16 in the frame */
#define OVERHEAD 6u                /* header 4 + CRC 2 */
#define MIN_CHUNK 8u               /* image bytes below which a gap is left to the sensors */
#define MILLI_PER_TICK 1152u       /* 115200 baud, 10 bits a byte: 1.152 bytes per 100 us */
#define CREDIT_CAP 64000u          /* at most 64 bytes banked: no burst after a stall */

/* CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final xor), one byte at a
 * time without a table (a table would cost RAM on a data-in-RAM target). */
uint16_t epk_crc16(uint16_t crc, const uint8_t *p, uint16_t n)
{
    uint16_t i;
    for (i = 0; i < n; i++) {
        uint16_t x = (uint16_t)(((crc >> 8) ^ p[i]) & 0xffu);
        x = (uint16_t)(x ^ (x >> 4));
        crc = (uint16_t)((crc << 8) ^ (uint16_t)(x << 12) ^ (uint16_t)(x << 5) ^ x);
    }
    return crc;
}

/* Camera mounting as the port reports it (hal.h EPK_CAM_*: 0 upright, 1 turned +90, 2 turned
 * -90, 3 upside down). */
uint8_t epk_cam_orientation(epk_ctx *c)
{
    return hal_camera_orientation(c->port);
}

void epk_stream_reset(epk_ctx *c)
{
    epk_stream *s = &c->st;
    uint16_t now = s->now, tx_cap = s->tx_cap;
    uint8_t *b = (uint8_t *)s;
    uint16_t i;
    for (i = 0; i < sizeof *s; i++)
        b[i] = 0;
    s->now = now;
    s->tx_cap = tx_cap;     /* the port's size, not the stream's: a restart while bytes are
                             * still queued must not take the queue for empty (fuzz finding) */
}

/* Output pace of a budget byte (100 B/s units; 0 and above the maximum: the wire), in
 * 1/1000 byte per 100 us tick. */
static uint16_t pace_mpt(uint8_t pace)
{
    if (pace == 0u || pace == 0xffu || pace > EPK_ST_PACE_MAX)
        return MILLI_PER_TICK;
    if (pace < EPK_ST_PACE_MIN)
        pace = EPK_ST_PACE_MIN;
    return (uint16_t)(pace * 10u);
}

void epk_stream_command(epk_ctx *c, uint8_t rate, uint8_t flags, uint8_t pace)
{
    epk_stream *s = &c->st;
    if (rate == 0) {
        s->start_pending = 0;
        if (s->active)
            s->stop_pending = 1;
        return;
    }
    if (rate < EPK_ST_RATE_MIN)
        rate = EPK_ST_RATE_MIN;
    if (rate > EPK_ST_RATE_MAX)
        rate = EPK_ST_RATE_MAX;
    s->start_rate = rate;
    s->start_flags = (uint8_t)(flags & F_ALL);
    if (pace != 0xffu && pace > EPK_ST_PACE_MAX)
        pace = 0;                   /* the wire */
    else if (pace != 0xffu && pace != 0u && pace < EPK_ST_PACE_MIN)
        pace = EPK_ST_PACE_MIN;
    s->start_pace = pace;
    s->start_pending = 1;
}

void epk_stream_camera_changed(epk_ctx *c)
{
    if (c->st.active)
        c->st.info_pending = 1;     /* sent before the next frame, which has the new window */
}

static void put16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xffu);
    p[1] = (uint8_t)(v >> 8);
}

/* Starts a packet whose payload is head[4..4+extra) then out[body..body+body_len). */
static void begin(epk_stream *s, uint8_t type, uint8_t extra, uint16_t body, uint16_t body_len)
{
    s->head[0] = (uint8_t)(SYNC | type);
    s->head[1] = s->seq;
    s->seq = (uint8_t)(s->seq + 1u);
    put16(&s->head[2], (uint16_t)(extra + body_len));
    s->head_len = (uint8_t)(4u + extra);
    s->head_pos = 0;
    s->body = body;
    s->body_len = body_len;
    s->body_pos = 0;
    s->crc = 0xffffu;
    s->crc_pos = 0;
    s->sending = 1;
}

static void begin_info(epk_ctx *c, uint8_t rate)
{
    epk_stream *s = &c->st;
    uint8_t *p = &s->head[4];
    uint8_t cam = (uint8_t)((s->flags & F_CAMERA) && rate);
    p[0] = VERSION;
    p[1] = rate;
    p[2] = s->flags;
    p[3] = c->cam.mode;
    put16(&p[4], c->cam.width);
    put16(&p[6], c->cam.height);
    put16(&p[8], cam ? (uint16_t)(3u + c->cam.size) : 0u);
    p[10] = epk_cam_orientation(c);
    if (s->pace == 0xffu) {
        begin(s, T_INFO, INFO_LEN, 0, 0);
        return;
    }
    p[0] = 2u;                  /* version 2: the budget in effect follows */
    p[11] = s->pace;
    begin(s, T_INFO, INFO_LEN + 1u, 0, 0);
}

static void begin_sensors(epk_ctx *c)
{
    epk_stream *s = &c->st;
    uint8_t *p = &s->head[4];
    uint8_t n = 0, i;
    if (s->flags & F_PROX) {
        for (i = 0; i < 8; i = (uint8_t)(i + 2u)) {   /* two 12-bit values in 3 bytes, low first */
            int16_t a = epk_prox(c, i), b = epk_prox(c, (uint8_t)(i + 1u));
            uint16_t ua = (uint16_t)(a > 4095 ? 4095 : a), ub = (uint16_t)(b > 4095 ? 4095 : b);
            p[n++] = (uint8_t)(ua & 0xffu);
            p[n++] = (uint8_t)((ua >> 8) | ((ub & 0x0fu) << 4));
            p[n++] = (uint8_t)(ub >> 4);
        }
    }
    if (s->flags & F_STEPS) {
        put16(&p[n], (uint16_t)epk_motors_steps(c, 0));
        put16(&p[n + 2], (uint16_t)epk_motors_steps(c, 1));
        n = (uint8_t)(n + 4u);
    }
    begin(s, T_SENSORS, n, 0, 0);
}

static void leave(epk_ctx *c)
{
    epk_stream_reset(c);
    c->out_len = c->out_pos = 0;
    c->out_sending = 0;
}

static void enter(epk_ctx *c)
{
    epk_stream *s = &c->st;
    uint8_t was = s->active;
    uint8_t had_camera = (uint8_t)(s->flags & F_CAMERA);
    s->start_pending = 0;
    s->rate = s->start_rate;
    s->flags = s->start_flags;
    s->pace = s->start_pace;
    s->mpt = pace_mpt(s->pace);
    if (s->flags & (F_PROX | F_STEPS)) {
        /* Sensor packets take at most half the output, so replies, a stop and image chunks
         * always get through (a small budget at 100 Hz starved them: a fuzz finding); the
         * info packet reports the lowered rate. mpt * 10 is the output in bytes per second. */
        uint16_t bytes = (uint16_t)(OVERHEAD + ((s->flags & F_PROX) ? 12u : 0u) +
                                    ((s->flags & F_STEPS) ? 4u : 0u));
        uint32_t fit = ((uint32_t)s->mpt * 10u) / (2u * bytes);
        if (s->rate > fit)
            s->rate = (uint8_t)(fit < EPK_ST_RATE_MIN ? EPK_ST_RATE_MIN : fit);
    }
    s->period = (uint16_t)(10000u / s->rate);
    s->due = s->now;
    s->info_pending = 1;
    s->stop_pending = 0;
    if (!was) {
        s->active = 1;
        s->seq = 0;
        s->credit = 0;
        s->last_now = s->now;
        s->frame_len = 0;
        c->out_len = c->out_pos = EPK_ST_REPLY_BASE;
    } else if (had_camera && !(s->flags & F_CAMERA)) {
        s->frame_len = 0;
    }
}

/* Bytes in the port's queue, whoever wrote them. */
static uint16_t queued(epk_ctx *c)
{
    epk_stream *s = &c->st;
    uint16_t space = hal_uart_tx_space(c->port);
    if (space > s->tx_cap)
        s->tx_cap = space;
    return (uint16_t)(s->tx_cap - space);
}

/* Bytes the wire has room for now: banked credit, the port's queue, the look-ahead bound. */
static uint16_t room(epk_ctx *c)
{
    epk_stream *s = &c->st;
    uint16_t q = queued(c), space = (uint16_t)(s->tx_cap - q), n = (uint16_t)(s->credit / 1000u);
    if (q >= EPK_ST_AHEAD)
        return 0;
    if (n > space)
        n = space;
    if (n > EPK_ST_AHEAD - q)
        n = (uint16_t)(EPK_ST_AHEAD - q);
    return n;
}

static uint16_t emit(epk_ctx *c, const uint8_t *p, uint16_t n, uint8_t crc)
{
    epk_stream *s = &c->st;
    if (crc)
        s->crc = epk_crc16(s->crc, p, n);
    hal_uart_tx_write(c->port, p, n);
    s->credit = (uint16_t)(s->credit - n * 1000u);
    return n;
}

/* Sends what the wire takes of the packet in progress; 1 when it is complete. */
static uint8_t send_some(epk_ctx *c)
{
    epk_stream *s = &c->st;
    uint16_t r = room(c), n;
    if (s->head_pos < s->head_len && r) {
        n = (uint16_t)(s->head_len - s->head_pos);
        if (n > r)
            n = r;
        s->head_pos = (uint8_t)(s->head_pos + emit(c, &s->head[s->head_pos], n, 1));
        r = (uint16_t)(r - n);
    }
    if (s->head_pos == s->head_len && s->body_pos < s->body_len && r) {
        n = (uint16_t)(s->body_len - s->body_pos);
        if (n > r)
            n = r;
        s->body_pos = (uint16_t)(s->body_pos + emit(c, &c->out[s->body + s->body_pos], n, 1));
        r = (uint16_t)(r - n);
    }
    if (s->head_pos == s->head_len && s->body_pos == s->body_len && r) {
        uint8_t t[2];
        put16(t, s->crc);
        n = (uint16_t)(2u - s->crc_pos);
        if (n > r)
            n = r;
        s->crc_pos = (uint8_t)(s->crc_pos + emit(c, &t[s->crc_pos], n, 0));
    }
    if (s->crc_pos < 2u)
        return 0;
    s->sending = 0;
    return 1;
}

/* Image bytes that fit before the next sensor packet is due (all of them without sensors). */
static uint16_t chunk_fit(epk_ctx *c)
{
    epk_stream *s = &c->st;
    uint16_t left = (uint16_t)(s->frame_len - s->frame_off), fit = EPK_ST_CHUNK_MAX;
    if (s->flags & (F_PROX | F_STEPS)) {
        int16_t ticks = (int16_t)(s->due - s->now);
        uint32_t bytes;
        if (ticks <= 0)
            return 0;
        bytes = ((uint32_t)(uint16_t)ticks * s->mpt + s->credit) / 1000u;
        if (bytes < OVERHEAD + CHUNK_HDR + MIN_CHUNK)
            return 0;
        bytes -= OVERHEAD + CHUNK_HDR;
        if (bytes < fit)
            fit = (uint16_t)bytes;
    }
    return left < fit ? left : fit;
}

/* Next packet, by priority; 0 when there is nothing to send now. */
static uint8_t schedule(epk_ctx *c)
{
    epk_stream *s = &c->st;
    uint8_t committed = (uint8_t)(c->out_sending && c->out_len > c->out_pos);
    if (committed && (c->reset_pending || !(s->flags & (F_PROX | F_STEPS)) ||
                      (int16_t)(s->due - s->now) > 0)) {
        begin(s, T_REPLY, 0, c->out_pos, (uint16_t)(c->out_len - c->out_pos));
        c->out_len = c->out_pos = EPK_ST_REPLY_BASE;
        c->out_sending = 0;
        return 1;
    }
    if (c->reset_pending) {
        leave(c);               /* R: the robot goes quiet and resets (epk_poll) */
        return 0;
    }
    if (s->info_pending && s->frame_len == 0) {
        s->info_pending = 0;
        begin_info(c, s->rate);
        return 1;
    }
    if ((s->flags & (F_PROX | F_STEPS)) && (int16_t)(s->due - s->now) <= 0) {
        s->due = (uint16_t)(s->due + s->period);
        if ((int16_t)(s->due - s->now) <= 0)
            s->due = (uint16_t)(s->now + s->period);   /* fell behind: no burst */
        begin_sensors(c);
        return 1;
    }
    if (s->stop_pending) {
        s->stop_pending = 0;
        s->leaving = 1;
        begin_info(c, 0);
        return 1;
    }
    if (!(s->flags & F_CAMERA))
        return 0;
    if (s->capturing) {
        if (!hal_cam_capture_done(c->port))
            return 0;
        s->capturing = 0;
        s->frame_off = 0;
    } else if (s->frame_len == 0) {
        c->out[0] = c->cam.mode;
        c->out[1] = (uint8_t)(c->cam.width & 0xffu);
        c->out[2] = (uint8_t)(c->cam.height & 0xffu);
        s->frame_len = (uint16_t)(3u + c->cam.size);
        s->capturing = 1;
        hal_cam_capture_start(c->port, &c->out[3], c->cam.size);
        return schedule(c);
    }
    {
        uint16_t n = chunk_fit(c);
        uint8_t *p = &s->head[4];
        if (n == 0)
            return 0;
        put16(&p[0], s->frame_off);
        begin(s, T_IMAGE, CHUNK_HDR, s->frame_off, n);
        s->frame_off = (uint16_t)(s->frame_off + n);
        if (s->frame_off >= s->frame_len)
            s->frame_len = 0;   /* the buffer is free once these bytes are out (send_some) */
        return 1;
    }
}

/* A stream starts once the reply buffer is empty and the camera idle (serial.md §9). */
static uint8_t start_ready(const epk_ctx *c)
{
    return (uint8_t)(!c->out_sending && c->out_len == 0 && !c->cam_busy);
}

/* Room() bounds only what the stream writes. Plain replies may have queued more (the last
 * ones before a stop, behind the stream's look-ahead: a fuzz finding), so a stream starts
 * only on a queue no longer than its look-ahead, or it would be on with more queued. Once
 * it had to wait, the parser waits until it is on: a command read in the poll in which the
 * queue got short enough would still be answered plain. */
uint8_t epk_stream_start_held(epk_ctx *c)
{
    epk_stream *s = &c->st;
    if (!s->start_pending || s->active) {
        s->start_held = 0;
        return 0;
    }
    if (!c->reset_pending && start_ready(c) && queued(c) > EPK_ST_AHEAD)
        s->start_held = 1;
    return s->start_held;
}

void epk_stream_poll(epk_ctx *c)
{
    epk_stream *s = &c->st;
    uint16_t now = s->now, elapsed;
    uint32_t credit;
    if (s->start_pending && !c->reset_pending &&
        (s->active || (start_ready(c) && queued(c) <= EPK_ST_AHEAD)))
        enter(c);
    if (!s->active)
        return;
    elapsed = (uint16_t)(now - s->last_now);
    s->last_now = now;
    credit = (uint32_t)s->credit + (uint32_t)elapsed * s->mpt;
    s->credit = (uint16_t)(credit > CREDIT_CAP ? CREDIT_CAP : credit);
    for (;;) {
        if (!s->sending) {
            /* A new frame may only be captured once the last chunk of the previous one
             * has left the buffer: keep sending before scheduling. */
            if (!schedule(c))
                return;
        }
        if (!send_some(c))
            return;
        if (s->leaving) {
            leave(c);
            return;
        }
    }
}
