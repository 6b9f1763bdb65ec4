/* stream_rx.h: a receiver of the streaming packets (serial.md 9) for the tests: finds packet
 * boundaries in a byte stream, checks length and CRC, resynchronises after bad bytes. */
#ifndef STREAM_RX_H
#define STREAM_RX_H

#include <stddef.h>
#include <stdint.h>

enum { SRX_SENSORS = 1, SRX_IMAGE = 2, SRX_INFO = 3, SRX_REPLY = 4 };

typedef struct {
    uint8_t type, seq;
    uint16_t len;
    uint8_t payload[1100];
} srx_packet;

typedef struct {
    uint8_t buf[4096];
    size_t n;
    unsigned long bad_crc, skipped;     /* packets refused, bytes skipped while hunting */
} srx;

/* Appends bytes; returns 0 if they do not fit (the test is wrong then). */
int srx_feed(srx *r, const uint8_t *b, size_t n);
/* Next complete packet, 1 if one was found. */
int srx_next(srx *r, srx_packet *p);
/* Whole-buffer check of one packet: "" when it is well formed, else the reason (bad_header,
 * bad_size, truncated, bad_crc). */
const char *srx_check(const uint8_t *b, size_t n, srx_packet *p);
/* Encodes a packet as the firmware does (independent of the core's emitter). */
size_t srx_encode(uint8_t type, uint8_t seq, const uint8_t *payload, uint16_t len, uint8_t *out);
uint16_t srx_crc16(const uint8_t *b, size_t n);
/* 8 x 12-bit proximity values of a sensors payload. */
void srx_prox(const uint8_t *payload, int16_t out[8]);

#endif
