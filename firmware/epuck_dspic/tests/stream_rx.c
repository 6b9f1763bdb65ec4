/* stream_rx.c: the tests' streaming receiver (bitwise CRC, unlike the core's, so the two
 * check each other). */
#include <string.h>
#include "stream_rx.h"

uint16_t srx_crc16(const uint8_t *b, size_t n)
{
    uint16_t crc = 0xffff;
    size_t i;
    int k;
    for (i = 0; i < n; i++) {
        crc ^= (uint16_t)(b[i] << 8);
        for (k = 0; k < 8; k++)
            crc = (uint16_t)((crc & 0x8000u) ? ((unsigned)crc << 1) ^ 0x1021u : (unsigned)crc << 1);
    }
    return crc;
}

static long max_len(uint8_t type)
{
    switch (type) {
    case SRX_SENSORS: return 16;
    case SRX_IMAGE: return 2 + 1024;
    case SRX_INFO: return 12;
    case SRX_REPLY: return 141;
    default: return -1;
    }
}

static int len_ok(uint8_t type, uint16_t len)
{
    if (type == SRX_SENSORS)
        return len == 0 || len == 4 || len == 12 || len == 16;
    if (type == SRX_INFO)
        return len == 11 || len == 12;      /* version 1, or 2 with the byte budget */
    if (type == SRX_IMAGE)
        return len > 2 && len <= max_len(type);
    return len >= 1 && len <= max_len(type);
}

const char *srx_check(const uint8_t *b, size_t n, srx_packet *p)
{
    uint16_t len;
    if (n < 4)
        return "truncated";
    if ((b[0] & 0xf0u) != 0xa0u || max_len(b[0] & 0x0fu) < 0)
        return "bad_header";
    len = (uint16_t)(b[2] | b[3] << 8);
    if (!len_ok(b[0] & 0x0fu, len))
        return "bad_size";
    if (n < (size_t)len + 6u)
        return "truncated";
    if (n > (size_t)len + 6u)
        return "bad_size";
    if (srx_crc16(b, (size_t)len + 4u) != (uint16_t)(b[len + 4] | b[len + 5] << 8))
        return "bad_crc";
    p->type = b[0] & 0x0fu;
    p->seq = b[1];
    p->len = len;
    memcpy(p->payload, b + 4, len);
    return "";
}

int srx_feed(srx *r, const uint8_t *b, size_t n)
{
    if (n > sizeof r->buf - r->n)
        return 0;
    memcpy(r->buf + r->n, b, n);
    r->n += n;
    return 1;
}

static void drop(srx *r, size_t k)
{
    memmove(r->buf, r->buf + k, r->n - k);
    r->n -= k;
}

int srx_next(srx *r, srx_packet *p)
{
    while (r->n >= 4) {
        uint16_t len = (uint16_t)(r->buf[2] | r->buf[3] << 8);
        const char *why;
        if ((r->buf[0] & 0xf0u) != 0xa0u || max_len(r->buf[0] & 0x0fu) < 0 ||
            !len_ok(r->buf[0] & 0x0fu, len)) {
            drop(r, 1);
            r->skipped++;
            continue;
        }
        if (r->n < (size_t)len + 6u)
            return 0;
        why = srx_check(r->buf, (size_t)len + 6u, p);
        if (*why) {
            r->bad_crc++;
            drop(r, 1);
            r->skipped++;
            continue;
        }
        drop(r, (size_t)len + 6u);
        return 1;
    }
    return 0;
}

size_t srx_encode(uint8_t type, uint8_t seq, const uint8_t *payload, uint16_t len, uint8_t *out)
{
    uint16_t crc;
    out[0] = (uint8_t)(0xa0u | type);
    out[1] = seq;
    out[2] = (uint8_t)(len & 0xffu);
    out[3] = (uint8_t)(len >> 8);
    memcpy(out + 4, payload, len);
    crc = srx_crc16(out, (size_t)len + 4u);
    out[len + 4] = (uint8_t)(crc & 0xffu);
    out[len + 5] = (uint8_t)(crc >> 8);
    return (size_t)len + 6u;
}

void srx_prox(const uint8_t *p, int16_t out[8])
{
    int i;
    for (i = 0; i < 4; i++) {
        const uint8_t *q = p + 3 * i;
        out[2 * i] = (int16_t)(q[0] | (q[1] & 0x0f) << 8);
        out[2 * i + 1] = (int16_t)((q[1] >> 4) | q[2] << 4);
    }
}
