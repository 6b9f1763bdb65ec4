/* test_chunking.c: the parser is byte-at-a-time and non-blocking: the same request stream
 * gives the same replies however it is split across receive interrupts and ticks. */
#include <string.h>
#include "t.h"
#include "harness.h"

static const uint8_t stream[] =
    "D,100,-100\r\nE\rc\n\xb2\xaf\x00"
    "\xbc\x10\x00\x20\x00\xbb\x00"
    "J,0,8,4,8\r\xb7\x00"
    "\xb4\x03\x01"                      /* unterminated: swallows the next line */
    "V\r\x00"
    "#W,1500\r#E\r\r\n\x00\x00Q\r";

/* seed 0: as much as the ring takes at once; otherwise random splits of 1..9 bytes. */
static size_t collect(uint32_t seed, uint8_t *out, size_t max)
{
    epuck_host *h = r_boot();
    const int whole = seed == 0;
    size_t i = 0, n = 0, len = sizeof stream - 1;
    while (i < len) {
        size_t chunk, room = epuck_host_rx_space(h);
        seed = seed * 1103515245u + 12345u;
        chunk = whole ? len : 1 + (seed >> 16) % 9;
        if (chunk > len - i)
            chunk = len - i;
        if (chunk > room)
            chunk = room;
        i += epuck_host_uart_in(h, stream + i, chunk);
        epuck_host_run(h, 1 + (seed >> 8) % 3);
        n += epuck_host_uart_out(h, out + n, max - n);
    }
    epuck_host_run(h, 50 * MS);
    n += epuck_host_uart_out(h, out + n, max - n);
    epuck_host_free(h);
    return n;
}

TEST(parser_output_independent_of_chunking)
{
    static uint8_t ref[8192], got[8192];
    size_t ref_n = collect(0, ref, sizeof ref), n;
    uint32_t seed;
    CHECK(ref_n > 100);
    CHECK(memcmp(ref, "d\r\ne,100,-100\r\nc,0\r\n", 20) == 0);
    for (seed = 1; seed < 40; seed++) {
        n = collect(seed, got, sizeof got);
        if (!r_bytes_equal(got, n, ref, ref_n, "chunked")) {
            t_fail(__FILE__, __LINE__, "split %u differs", seed);
            return;
        }
    }
}
