/* fuzz_parser.c: libFuzzer target over the command parser and the streaming state (-'s')
 * through the host port. The input is split into chunks fed to the UART with simulated time
 * in between; invariants of the host API are checked (a stream never leaves more than its
 * look-ahead queued), and ASan/UBSan catch out-of-bounds or undefined behaviour. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "epuck_host.h"

static void frame(void *user, const epuck_host_cam_req *r, uint8_t *d, size_t n)
{
    size_t expect = (size_t)r->width * r->height * (r->mode ? 2u : 1u);
    (void)user;
    if (n != expect || r->width < 1 || r->height < 1 || r->x0 < 0 || r->y0 < 0 ||
        r->x0 + r->width * r->zoom > 640 || r->y0 + r->height * r->zoom > 480)
        abort();                        /* the core must only ask for valid windows */
    memset(d, 0xa5, n);
}

/* time after a chunk, ticks of 100 us: up to 1.2 s, so K, images and the watchdog happen */
static const uint32_t run_ticks[8] = { 1, 3, 10, 30, 100, 300, 2500, 12000 };

static void drain(epuck_host *h)
{
    uint8_t buf[512];
    while (epuck_host_uart_out(h, buf, sizeof buf))
        ;
}

/* Sends like a well-behaved client: never more than the receive ring has room for. The ring
 * may stay full while the K commands queued in it run, 1 s each (up to 32 of them plus the one
 * in progress, see below), so the client waits up to 36 s of robot time. */
static void send_all(epuck_host *h, const char *s, size_t n)
{
    unsigned guard;
    for (guard = 0; n && guard < 360000u; guard++) {
        size_t room = epuck_host_rx_space(h), k = n < room ? n : room;
        k = epuck_host_uart_in(h, (const uint8_t *)s, k);
        s += k;
        n -= k;
        if (n) {
            epuck_host_run(h, 1);
            drain(h);
        }
    }
    if (n)
        abort();                        /* the firmware stopped reading for 36 s */
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    epuck_host *h = epuck_host_new();
    size_t i = 0;
    unsigned s;
    uint32_t t;
    if (!h)
        return 0;
    epuck_host_set_camera(h, frame, NULL);
    for (s = 0; s < 8; s++)
        epuck_host_set_ir(h, s, (uint16_t)(s * 500), (uint16_t)(s * 97));
    epuck_host_power_on(h);
    /* chunk header byte: low 5 bits = chunk length, high 3 bits = time to run after it */
    while (i < size) {
        uint8_t hdr = data[i++];
        size_t len = hdr & 31u, room;
        uint32_t ticks = run_ticks[hdr >> 5];
        if (len > size - i)
            len = size - i;
        room = epuck_host_rx_space(h);
        if (epuck_host_uart_in(h, data + i, len) > (len < room ? room : len))
            abort();
        i += len;
        for (t = 0; t < ticks; t++) {
            epuck_host_run(h, 1);
            /* EPK_ST_AHEAD: while a stream is on, the port never holds more than its
             * look-ahead (nothing is read here, so it is the most the stream let queue) */
            if (epuck_host_stream_rate(h) && epuck_host_tx_pending(h) > 512u)
                abort();
        }
        if (epuck_host_stream_rate(h) > 100u)
            abort();
        drain(h);
        if (epuck_host_rx_space(h) > 64 || epuck_host_motor_speed(h, 0) > 1000 ||
            epuck_host_motor_speed(h, 0) < -1000 || epuck_host_leds(h) > 0x3ff)
            abort();
        if (epuck_host_reset_requested(h))
            epuck_host_power_on(h);
    }
    /* whatever came in, the robot must answer a resync (with stop-streaming) + command */
    send_all(h, "\0\0\0\0\0\r\x8d\0\0\0", 10);
    /* Every K ahead of the stop runs first, 1 s each: one in progress, each "K\r" still in the
     * 64-byte ring (up to 32) and one the resync's CR may complete: allow 35 s. */
    for (s = 0; s < 3500; s++) {
        epuck_host_run(h, 100);
        drain(h);
        if (epuck_host_rx_space(h) == 64 && !epuck_host_stream_rate(h))
            break;
    }
    if (epuck_host_stream_rate(h))
        abort();                        /* the stop did not stop the stream */
    epuck_host_run(h, 1);               /* an R whose reply just left resets now */
    if (epuck_host_reset_requested(h))
        epuck_host_power_on(h);
    epuck_host_run(h, 1);
    drain(h);
    send_all(h, "C\r", 2);
    for (s = 0; s < 150 && epuck_host_tx_pending(h) == 0; s++)
        epuck_host_run(h, 100);         /* behind a K just started by the resync CR */
    if (epuck_host_tx_pending(h) == 0)
        abort();
    epuck_host_free(h);
    return 0;
}
