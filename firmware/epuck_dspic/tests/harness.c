/* harness.c: robot driving helpers shared by the firmware tests. */
#include <stdio.h>
#include <string.h>
#include "harness.h"

static uint8_t rx_buf[16384];

epuck_host *r_boot(void)
{
    epuck_host *h = epuck_host_new();
    size_t n;
    if (!h)
        return NULL;
    epuck_host_power_on(h);
    (void)r_run_read(h, 10, &n);
    return h;
}

void r_send(epuck_host *h, const void *data, size_t n)
{
    const uint8_t *p = data;
    while (n) {     /* never overrun the 64-byte ring: let the firmware consume */
        size_t room = epuck_host_rx_space(h);
        size_t k = epuck_host_uart_in(h, p, n < room ? n : room);
        p += k;
        n -= k;
        if (n)
            epuck_host_run(h, 1);
    }
}

void r_sends(epuck_host *h, const char *s)
{
    r_send(h, s, strlen(s));
}

const uint8_t *r_run_read(epuck_host *h, uint32_t ticks, size_t *n)
{
    size_t len = 0;
    uint32_t i;
    for (i = 0; i < ticks; i++) {
        epuck_host_run(h, 1);
        len += epuck_host_uart_out(h, rx_buf + len, sizeof rx_buf - 1 - len);
    }
    rx_buf[len] = 0;
    *n = len;
    return rx_buf;
}

static void hex(const char *label, const uint8_t *b, size_t n)
{
    size_t i;
    fprintf(stderr, "    %s (%zu):", label, n);
    for (i = 0; i < n && i < 48; i++)
        fprintf(stderr, " %02x", b[i]);
    fprintf(stderr, "%s\n", n > 48 ? " ..." : "");
}

int r_bytes_equal(const uint8_t *got, size_t got_n, const uint8_t *want, size_t want_n,
                  const char *what)
{
    size_t i;
    if (got_n == want_n && memcmp(got, want, got_n) == 0)
        return 1;
    for (i = 0; i < got_n && i < want_n && got[i] == want[i]; i++)
        ;
    fprintf(stderr, "  %s: mismatch at byte %zu\n", what, i);
    hex("got ", got, got_n);
    hex("want", want, want_n);
    return 0;
}

int r_exchange(epuck_host *h, const void *req, size_t req_n, const void *want, size_t want_n)
{
    size_t n;
    const uint8_t *got;
    r_send(h, req, req_n);
    got = r_run_read(h, 20 * MS, &n);
    return r_bytes_equal(got, n, want, want_n, "reply");
}

int r_ascii(epuck_host *h, const char *req, const char *want)
{
    return r_exchange(h, req, strlen(req), want, strlen(want));
}
