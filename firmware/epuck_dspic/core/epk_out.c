/* epk_out.c: the reply buffer: bounded writes, number formatting (no stdio, which is too
 * big for the robot), and draining into the UART transmit queue. */
#include "epk_internal.h"

uint8_t *epk_out_reserve(epk_ctx *c, uint16_t n)
{
    uint8_t *p;
    if (n > EPK_OUT_SIZE - c->out_len) {
        c->err.reply_overflow++;
        return 0;
    }
    p = &c->out[c->out_len];
    c->out_len = (uint16_t)(c->out_len + n);
    return p;
}

void epk_out_bytes(epk_ctx *c, const uint8_t *b, uint16_t n)
{
    uint8_t *p = epk_out_reserve(c, n);
    uint16_t i;
    if (!p)
        return;
    for (i = 0; i < n; i++)
        p[i] = b[i];
}

void epk_out_str(epk_ctx *c, const char *s)
{
    uint16_t n = 0;
    while (s[n])
        n++;
    epk_out_bytes(c, (const uint8_t *)s, n);
}

void epk_out_uint(epk_ctx *c, uint32_t v)
{
    char tmp[11];
    uint8_t i = sizeof tmp;
    tmp[--i] = 0;
    do {
        tmp[--i] = (char)('0' + (uint8_t)(v % 10u));
        v /= 10u;
    } while (v);
    epk_out_str(c, &tmp[i]);
}

void epk_out_int(epk_ctx *c, int32_t v)
{
    if (v < 0) {
        epk_out_str(c, "-");
        epk_out_uint(c, (uint32_t)0 - (uint32_t)v);
    } else {
        epk_out_uint(c, (uint32_t)v);
    }
}

void epk_out_hex(epk_ctx *c, uint16_t v)
{
    static const char digits[] = "0123456789ABCDEF";
    char tmp[5];
    uint8_t i = sizeof tmp;
    tmp[--i] = 0;
    do {
        tmp[--i] = digits[v & 0xfu];
        v = (uint16_t)(v >> 4);
    } while (v);
    epk_out_str(c, &tmp[i]);
}

void epk_out_crlf(epk_ctx *c)
{
    epk_out_str(c, "\r\n");
}

void epk_out_i16le(epk_ctx *c, int16_t v)
{
    uint8_t b[2];
    uint16_t u = (uint16_t)v;
    b[0] = (uint8_t)(u & 0xffu);
    b[1] = (uint8_t)(u >> 8);
    epk_out_bytes(c, b, 2);
}

void epk_out_commit(epk_ctx *c)
{
    if (c->out_len > c->out_pos)
        c->out_sending = 1;
}

void epk_out_drain(epk_ctx *c)
{
    uint16_t n, space;
    if (!c->out_sending || c->st.active)
        return;                 /* while streaming, replies leave framed (epk_stream.c) */
    n = (uint16_t)(c->out_len - c->out_pos);
    space = hal_uart_tx_space(c->port);
    if (n > space)
        n = space;
    if (n) {
        hal_uart_tx_write(c->port, &c->out[c->out_pos], n);
        c->out_pos = (uint16_t)(c->out_pos + n);
    }
    if (c->out_pos == c->out_len) {
        c->out_pos = 0;
        c->out_len = 0;
        c->out_sending = 0;
    }
}
