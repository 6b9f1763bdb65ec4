/* test_parser.c: garbage, over-long lines, resynchronisation, the unterminated-batch quirk
 * and receive-ring overflow (serial.md §2, §3, §7). */
#include <string.h>
#include "t.h"
#include "harness.h"

TEST(parser_line_endings_and_case)
{
    epuck_host *h = r_boot();
    CHECK_ASCII(h, "c\n", "c,0\r\n");
    CHECK_ASCII(h, "C\r\n", "c,0\r\n");
    CHECK_ASCII(h, "\r\n\r\nC\r", "c,0\r\n");
    CHECK_ASCII(h, "V\n", "v,Version 1.1.0 epuck-mas sercom\r\nHW version: FFFF\r\n");
    CHECK_ASCII(h, "D, 7 ,-8\r", "d\r\n");
    CHECK_ASCII(h, "E\r", "e,7,-8\r\n");
    CHECK_ASCII(h, "D,12x,5\r", "d\r\n");       /* malformed field: it and the rest 0 */
    CHECK_ASCII(h, "E\r", "e,0,0\r\n");
    CHECK_ASCII(h, "D,99999,-99999\r", "d\r\n");
    CHECK_ASCII(h, "E\r", "e,32767,-32768\r\n");
    epuck_host_free(h);
}

TEST(parser_overlong_line_discarded_with_error)
{
    epuck_host *h = r_boot();
    char line[200];
    memset(line, 'D', sizeof line);
    line[sizeof line - 2] = '\r';
    line[sizeof line - 1] = 0;
    CHECK_ASCII(h, line, "z,Line too long\r\n");
    CHECK_ASCII(h, "C\r", "c,0\r\n");           /* and carries on */
    memset(line, '0', 63);
    line[0] = 'T';
    line[63] = '\r';
    line[64] = 0;
    CHECK_ASCII(h, line, "t\r\n");              /* exactly 63 bytes is fine */
    CHECK_ASCII(h, "#E\r", "#e,0,1,0,0\r\n");
    epuck_host_free(h);
}

TEST(parser_garbage_then_resync)
{
    epuck_host *h = r_boot();
    static const uint8_t junk[] = { 0xbc, 0x12, 0x00, 0x00, 0x00, 0x00, 0x00, '\r' };
    static const uint8_t none[1] = { 0 };
    size_t n;
    uint32_t seed = 12345;
    int i;
    /* random bytes, then the documented resync sequence */
    for (i = 0; i < 5000; i++) {
        uint8_t b;
        seed = seed * 1103515245u + 12345u;
        b = (uint8_t)(seed >> 16);
        (void)epuck_host_uart_in(h, &b, 1);     /* a full ring drops it, as a real line */
        epuck_host_run(h, 1);
        (void)epuck_host_uart_out(h, (uint8_t[64]){ 0 }, 64);
        if (epuck_host_reset_requested(h))
            epuck_host_power_on(h);     /* random bytes may well contain "R\r" */
    }
    /* the resync of serial.md 7, with the stop-streaming command: random bytes may well
     * have started a stream (-'s' r f) */
    r_send(h, "\0\0\0\0\0\r\x8d\0\0\0", 10);
    (void)r_run_read(h, 3000 * MS, &n);         /* let any K or image finish */
    CHECK_INT(epuck_host_stream_rate(h), 0);
    CHECK_ASCII(h, "S\r", "s\r\n");
    CHECK_ASCII(h, "C\r", "c,0\r\n");
    CHECK(r_exchange(h, junk, sizeof junk, none, 0));   /* half a -'D' completed by zeros */
    CHECK_ASCII(h, "E\r", "e,18,0\r\n");
    epuck_host_free(h);
}

TEST(parser_unterminated_batch_swallows_ascii)
{
    epuck_host *h = r_boot();
    static const uint8_t l[] = { 0xb4, 0x03, 0x01 };
    static const uint8_t n_req[] = { 0xb2, 0x00 };
    static const uint8_t none[1] = { 0 };
    uint8_t n_r[16] = { 0 };
    CHECK(r_exchange(h, l, sizeof l, none, 0));
    CHECK_INT(epuck_host_leds(h), 1 << 3);      /* acted at once */
    CHECK(r_exchange(h, "V\r", 2, none, 0));    /* swallowed: still binary */
    CHECK_BIN(h, n_req, n_r);                   /* the next 0x00 closes the batch */
    CHECK_ASCII(h, "C\r", "c,0\r\n");
    epuck_host_free(h);
}

TEST(parser_rx_ring_overflow_counted)
{
    epuck_host *h = r_boot();
    uint8_t many[100];
    size_t took;
    memset(many, 'x', sizeof many);
    CHECK_INT(epuck_host_rx_space(h), 64);
    took = epuck_host_uart_in(h, many, sizeof many);
    CHECK_INT(took, 64);
    CHECK_INT(epuck_host_rx_space(h), 0);
    epuck_host_run(h, 1);
    CHECK_INT(epuck_host_rx_space(h), 64);
    r_sends(h, "\r");
    epuck_host_run(h, 20 * MS);
    while (epuck_host_uart_out(h, many, sizeof many))
        ;
    CHECK_ASCII(h, "#E\r", "#e,36,1,0,0\r\n");
    epuck_host_free(h);
}

TEST(parser_waits_while_reply_is_sent)
{
    epuck_host *h = r_boot();
    uint8_t buf[64];
    size_t n;
    /* a 3203-byte image queued, then a command right behind it */
    r_send(h, "\xb7\x00" "C\r", 4);
    epuck_host_run(h, 5);
    CHECK_INT(epuck_host_tx_pending(h), 3203 + 5);
    n = epuck_host_uart_out(h, buf, 3);
    CHECK_INT(n, 3);
    CHECK(buf[0] == 1 && buf[1] == 40 && buf[2] == 40);
    epuck_host_free(h);
}
