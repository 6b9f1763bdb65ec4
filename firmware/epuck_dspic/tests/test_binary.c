/* test_binary.c: exact reply bytes of every binary command and of chained batches
 * (serial.md §4). */
#include <string.h>
#include "t.h"
#include "harness.h"

TEST(binary_getters)
{
    epuck_host *h = r_boot();
    static const uint8_t a[] = { 0x9f, 0 }, a_r[] = { 0xd0, 0x07, 0x34, 0x08, 0x54, 0x0b };
    static const uint8_t e[] = { 0xbb, 0 }, e_r[] = { 0x00, 0x00, 0x00, 0x00 };
    static const uint8_t m[] = { 0xb3, 0 }, zero6[6] = { 0 };
    static const uint8_t u[] = { 0x8b, 0 };
    static const uint8_t n[] = { 0xb2, 0 };
    static const uint8_t n_r[16] = { 0, 0, 1, 0, 2, 0, 3, 0, 4, 0, 5, 0, 0xff, 0x0f, 0, 0 };
    static const uint8_t o[] = { 0xb1, 0 };
    static const uint8_t o_r[16] = { 0xe8, 3, 0xe8, 3, 0xe8, 3, 0xe8, 3,
                                     0xe8, 3, 0xe8, 3, 0xff, 0x0f, 0, 0 };
    static const uint8_t y[] = { 0x87, 0 }, y_r[] = { 0, 0, 0, 0, 0, 0 };   /* off at boot */
    unsigned i;
    epuck_host_set_acc(h, 2000, 2100, 2900);
    for (i = 0; i < 6; i++)
        epuck_host_set_ir(h, i, 1000, (uint16_t)i);
    epuck_host_set_ir(h, 6, 4095, 4095);
    epuck_host_set_ir(h, 7, 0, 300);
    epuck_host_run(h, 100 * MS);
    CHECK_BIN(h, a, a_r);
    CHECK_BIN(h, e, e_r);
    CHECK_BIN(h, m, zero6);
    CHECK_BIN(h, u, zero6);
    CHECK_BIN(h, n, n_r);
    CHECK_BIN(h, o, o_r);
    CHECK_BIN(h, y, y_r);
    epuck_host_free(h);
}

TEST(binary_setters_act_and_reply_nothing)
{
    epuck_host *h = r_boot();
    static const uint8_t d[] = { 0xbc, 0x38, 0xff, 0xdc, 0x05, 0 };   /* -200, 1500 */
    static const uint8_t e[] = { 0xbb, 0 }, e_r[] = { 0x38, 0xff, 0xdc, 0x05 };
    static const uint8_t pq[] = { 0xb0, 0xff, 0x7f, 0x00, 0x80, 0xaf, 0 };
    static const uint8_t q_r[] = { 0xff, 0x7f, 0x00, 0x80 };
    static const uint8_t l[] = { 0xb4, 9, 1, 0xb4, 8, 1, 0xb4, 2, 1, 0xb4, 10, 2, 0 };
    static const uint8_t w[] = { 0xa9, 0, 0, 0, 0x88, 0xe8, 0x03, 0 };
    static const uint8_t y[] = { 0x87, 0 }, y_r[] = { 0xe8, 0x03, 0, 0, 0, 0 };
    static const uint8_t none[1] = { 0 };
    CHECK(r_exchange(h, d, sizeof d, none, 0));
    CHECK_INT(epuck_host_motor_speed(h, 0), -200);
    CHECK_INT(epuck_host_motor_speed(h, 1), 1000);
    CHECK_BIN(h, e, e_r);
    CHECK_BIN(h, pq, q_r);
    CHECK(r_exchange(h, l, sizeof l, none, 0));
    CHECK_INT(epuck_host_leds(h), 0x300 | 0xfb);     /* front, body, 2 on then all toggled */
    CHECK(r_exchange(h, w, sizeof w, none, 0));      /* -'W' eats 0x00 arguments */
    CHECK_BIN(h, y, y_r);
    epuck_host_free(h);
}

TEST(binary_chained_batch_one_reply_after_terminator)
{
    epuck_host *h = r_boot();
    static const uint8_t head[] = { 0xbc, 0x64, 0x00, 0x9c, 0xff, 0xbb, 0xaf };
    static const uint8_t want[] = { 0x64, 0x00, 0x9c, 0xff, 0, 0, 0, 0 };
    size_t n;
    const uint8_t *got;
    r_send(h, head, sizeof head);
    got = r_run_read(h, 50 * MS, &n);
    CHECK_INT(n, 0);                     /* nothing before the 0x00 */
    r_send(h, "\0", 1);
    got = r_run_read(h, 20 * MS, &n);
    CHECK_INT(n, 8);
    CHECK(memcmp(got, want, 8) == 0);    /* E then Q, values as parsed */
    CHECK_INT(epuck_host_motor_speed(h, 1), -100);
    epuck_host_free(h);
}

TEST(binary_accelerometer_spheric)
{
    epuck_host *h = r_boot();
    static const uint8_t a[] = { 0xbf, 0 };
    static const uint8_t want[] = { 0, 0, 0x48, 0x44, 0, 0, 0x34, 0x43, 0, 0, 0xb4, 0x42 };
    epuck_host_set_acc(h, 2048, 2848, 2048);
    epuck_host_run(h, 100 * MS);
    CHECK_BIN(h, a, want);               /* 800.0, 180.0, 90.0 */
    epuck_host_free(h);
}

TEST(binary_reply_buffer_bound)
{
    epuck_host *h = r_boot();
    uint8_t req[260];
    size_t n, i;
    for (i = 0; i < 240; i++)
        req[i] = 0xb2;                   /* 240 x 16 bytes > 3600 */
    req[240] = 0;
    r_send(h, req, 241);
    (void)r_run_read(h, 50 * MS, &n);
    CHECK_INT(n, (3600 / 16) * 16);
    CHECK_ASCII(h, "#E\r", "#e,0,0,0,15\r\n");
    epuck_host_free(h);
}
