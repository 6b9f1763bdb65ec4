/* test_stream.c: the streaming extension (serial.md 9): packet framing and CRC, the sensor
 * rate, image chunks filling the gaps, framed replies, stop, reset, resynchronisation. */
#include <string.h>
#include "t.h"
#include "harness.h"
#include "stream_rx.h"
#include "stream_run.h"

static const uint8_t start_20_all[] = { 0x8d, 20, 7, 0 };
static const uint8_t start_20_sensors[] = { 0x8d, 20, 3, 0 };
static const uint8_t stop_stream[] = { 0x8d, 0, 0, 0 };

TEST(stream_sensor_packets_at_the_chosen_rate)
{
    epuck_host *h = r_boot();
    run_stats s;
    int16_t prox[8];
    stats_init(&s);
    epuck_host_set_ir(h, 2, 1000, 700);
    epuck_host_set_ir(h, 7, 3000, 4095);
    CHECK_ASCII(h, "P,-5,1234\r", "p\r\n");
    r_send(h, start_20_sensors, sizeof start_20_sensors);
    run_stream(h, &s, 10000);       /* 1 s */
    CHECK_INT(epuck_host_stream_rate(h), 20);
    CHECK_INT(s.n[SRX_INFO], 1);
    CHECK(s.n[SRX_SENSORS] >= 20 && s.n[SRX_SENSORS] <= 21);
    CHECK_INT(s.n[SRX_IMAGE], 0);
    CHECK_INT(s.seq_errors, 0);
    CHECK_INT(s.rx.bad_crc, 0);
    CHECK_INT(s.rx.skipped, 0);
    CHECK_INT(s.worst_gap, 500);    /* exactly 50 ms apart */
    CHECK_INT(s.best_gap, 500);
    CHECK_INT(s.last[SRX_SENSORS].len, 16);
    srx_prox(s.last[SRX_SENSORS].payload, prox);
    CHECK_INT(prox[2], 700);
    CHECK_INT(prox[7], 3000);       /* all reflected: ambient - 0 */
    CHECK_INT(prox[0], 0);
    CHECK_INT((int16_t)(s.last[SRX_SENSORS].payload[12] | s.last[SRX_SENSORS].payload[13] << 8), -5);
    CHECK_INT((int16_t)(s.last[SRX_SENSORS].payload[14] | s.last[SRX_SENSORS].payload[15] << 8), 1234);
    epuck_host_free(h);
}

TEST(stream_images_fill_the_gaps_and_keep_the_wire_busy)
{
    epuck_host *h = r_boot();
    run_stats s;
    stats_init(&s);
    r_send(h, start_20_all, sizeof start_20_all);
    run_stream(h, &s, 50000);       /* 5 s */
    CHECK_INT(s.frame_bytes, 3203);
    CHECK_INT(s.rx.bad_crc, 0);
    CHECK_INT(s.seq_errors, 0);
    CHECK(s.worst_gap <= 502);      /* a chunk never delays a sensor packet */
    CHECK(s.best_gap >= 498);
    CHECK(s.n[SRX_SENSORS] >= 100);
    /* the wire: 11520 bytes/s; at least 99 % of it used, at least 3.4 frames per second */
    CHECK(s.bytes * 100 >= 5UL * 11520UL * 99UL);
    CHECK(s.frames >= 17);
    CHECK(s.pixels * 100 >= 5UL * 11520UL * 93UL);
    epuck_host_free(h);
}

TEST(stream_reply_to_a_command_is_framed)
{
    epuck_host *h = r_boot();
    run_stats s;
    stats_init(&s);
    r_send(h, start_20_sensors, sizeof start_20_sensors);
    run_stream(h, &s, 1000);
    r_sends(h, "#W,500\r");
    run_stream(h, &s, 1000);
    CHECK_INT(s.n[SRX_REPLY], 1);
    CHECK_INT(s.last[SRX_REPLY].len, 10);
    CHECK(memcmp(s.last[SRX_REPLY].payload, "#w,500,0\r\n", 10) == 0);
    CHECK_INT(epuck_host_watchdog_ms(h), 500);
    epuck_host_free(h);
}

TEST(stream_motor_commands_act_without_replies)
{
    epuck_host *h = r_boot();
    static const uint8_t speeds[] = { 0xbc, 100, 0, 0x9c, 0xff, 0 };
    run_stats s;
    stats_init(&s);
    r_send(h, start_20_all, sizeof start_20_all);
    run_stream(h, &s, 1000);
    r_send(h, speeds, sizeof speeds);
    run_stream(h, &s, 1000);
    CHECK_INT(epuck_host_motor_speed(h, 0), 100);
    CHECK_INT(epuck_host_motor_speed(h, 1), -100);
    CHECK_INT(s.n[SRX_REPLY], 0);
    CHECK_INT(s.rx.bad_crc, 0);
    epuck_host_free(h);
}

TEST(stream_stop_sends_a_final_info_and_returns_to_commands)
{
    epuck_host *h = r_boot();
    run_stats s;
    size_t n;
    stats_init(&s);
    r_send(h, start_20_all, sizeof start_20_all);
    run_stream(h, &s, 3000);
    r_send(h, stop_stream, sizeof stop_stream);
    run_stream(h, &s, 1000);
    CHECK_INT(epuck_host_stream_rate(h), 0);
    CHECK_INT(s.last[SRX_INFO].payload[1], 0);       /* rate 0: stopped */
    CHECK_INT(s.rx.n, 0);                            /* nothing after it */
    (void)r_run_read(h, 1000, &n);
    CHECK_INT(n, 0);                                 /* quiet */
    CHECK_ASCII(h, "C\r", "c,0\r\n");
    CHECK_INT(s.rx.bad_crc, 0);
    epuck_host_free(h);
}

TEST(stream_restarted_while_bytes_are_queued_still_queues_at_most_512)
{
    /* A stream stopped, then plain replies left queued in the port (a stalled radio), then a
     * new start: the new stream must count those bytes in its 512-byte look-ahead, not take
     * the queue for empty (found by the fuzzer). */
    epuck_host *h = r_boot();
    run_stats s;
    uint32_t i;
    size_t most = 0, queued;
    stats_init(&s);
    r_send(h, start_20_all, sizeof start_20_all);
    run_stream(h, &s, 2000);
    r_send(h, stop_stream, sizeof stop_stream);
    run_stream(h, &s, 1000);
    CHECK_INT(epuck_host_stream_rate(h), 0);
    for (i = 0; i < 4; i++) {           /* nobody reads: the replies stay queued */
        r_sends(h, "V\r");
        epuck_host_run(h, 100);
    }
    queued = epuck_host_tx_pending(h);
    CHECK(queued >= 200u);
    r_send(h, start_20_all, sizeof start_20_all);
    for (i = 0; i < 5000; i++) {
        epuck_host_run(h, 1);
        if (epuck_host_tx_pending(h) > most)
            most = epuck_host_tx_pending(h);
    }
    CHECK_INT(epuck_host_stream_rate(h), 20);
    CHECK(most <= 512u);
    epuck_host_free(h);
}

TEST(stream_budget_too_small_for_the_sensor_rate_lowers_the_rate_and_still_stops)
{
    /* 100 sensor packets/s (22 bytes each) do not fit a 1000 B/s budget: the rate in effect is
     * lowered so that they take at most half of it, and replies and the stop still get out
     * (before, they waited behind the sensors for ever: a fuzz finding). */
    static const uint8_t start[] = { 0x8d, 100, 3 | 8, 10, 0 };
    epuck_host *h = r_boot();
    run_stats s;
    stats_init(&s);
    r_send(h, start, sizeof start);
    run_stream(h, &s, 5000);
    CHECK(epuck_host_stream_rate(h) <= 22u && epuck_host_stream_rate(h) >= 20u);
    CHECK_INT(s.last[SRX_INFO].payload[1], epuck_host_stream_rate(h));
    r_sends(h, "V\r");
    run_stream(h, &s, 5000);
    CHECK(s.n[SRX_REPLY] >= 1u);
    r_send(h, stop_stream, sizeof stop_stream);
    run_stream(h, &s, 5000);
    CHECK_INT(epuck_host_stream_rate(h), 0);
    CHECK_INT(s.rx.bad_crc, 0);
    epuck_host_free(h);
}

TEST(stream_stopped_by_the_hosts_resync_prefix)
{
    /* the agent host's resync: 00 x5, CR, then -'s' 0 0 and 00 (serial.md 7) */
    static const uint8_t seq[] = { 0, 0, 0, 0, 0, '\r', 0x8d, 0, 0, 0 };
    static const uint8_t half[] = { 0x8d, 20 };      /* a start cut off after its rate */
    epuck_host *h = r_boot();
    run_stats s;
    stats_init(&s);
    r_send(h, start_20_all, sizeof start_20_all);
    run_stream(h, &s, 2000);
    r_send(h, half, sizeof half);
    r_send(h, seq, sizeof seq);
    run_stream(h, &s, 1000);
    CHECK_INT(epuck_host_stream_rate(h), 0);
    CHECK_ASCII(h, "V\r", "v,Version 1.1.0 epuck-mas sercom\r\nHW version: FFFF\r\n");
    epuck_host_free(h);
}

TEST(stream_rate_is_clamped_and_reported)
{
    static const uint8_t slow[] = { 0x8d, 5, 1, 0 }, fast[] = { 0x8d, 250, 1, 0 };
    epuck_host *h = r_boot();
    run_stats s;
    stats_init(&s);
    r_send(h, slow, sizeof slow);
    run_stream(h, &s, 100);
    CHECK_INT(s.last[SRX_INFO].payload[1], 20);
    CHECK_INT(s.last[SRX_INFO].payload[2], 1);
    r_send(h, fast, sizeof fast);
    run_stream(h, &s, 2000);
    CHECK_INT(s.last[SRX_INFO].payload[1], 100);
    CHECK_INT(s.worst_gap, 100);
    CHECK_INT(s.last[SRX_SENSORS].len, 12);          /* proximity only */
    CHECK_INT(s.n[SRX_INFO], 2);
    epuck_host_free(h);
}

TEST(stream_reset_goes_quiet_then_boots_as_stock)
{
    epuck_host *h = r_boot();
    run_stats s;
    int i;
    stats_init(&s);
    r_send(h, start_20_all, sizeof start_20_all);
    run_stream(h, &s, 2000);
    r_sends(h, "R\r");
    for (i = 0; i < 2000 && !epuck_host_reset_requested(h); i++)
        run_stream(h, &s, 1);
    CHECK(i < 2000);
    CHECK(memcmp(s.last[SRX_REPLY].payload, "r\r\n", 3) == 0);
    epuck_host_power_on(h);
    CHECK_INT(epuck_host_stream_rate(h), 0);
    epuck_host_free(h);
}

TEST(stream_image_getter_refused_while_streaming)
{
    static const uint8_t img[] = { 0xb7, 0 };
    epuck_host *h = r_boot();
    run_stats s;
    stats_init(&s);
    r_send(h, start_20_sensors, sizeof start_20_sensors);
    run_stream(h, &s, 200);
    r_send(h, img, sizeof img);
    run_stream(h, &s, 2000);
    CHECK_INT(s.n[SRX_REPLY], 0);
    CHECK_INT(s.rx.bad_crc, 0);
    r_sends(h, "#E\r");
    run_stream(h, &s, 500);
    CHECK(memcmp(s.last[SRX_REPLY].payload, "#e,0,0,1,0\r\n", 12) == 0);
    epuck_host_free(h);
}

TEST(stream_camera_window_change_is_announced_between_frames)
{
    epuck_host *h = r_boot();
    run_stats s;
    stats_init(&s);
    r_send(h, start_20_all, sizeof start_20_all);
    run_stream(h, &s, 1500);
    r_sends(h, "J,0,16,8,4\r");
    run_stream(h, &s, 5000);
    CHECK_INT(s.n[SRX_INFO], 2);
    CHECK_INT(s.frame_bytes, 3 + 128);
    CHECK_INT(s.n[SRX_IMAGE] > 0, 1);
    CHECK_INT(s.rx.bad_crc, 0);
    CHECK_INT(s.seq_errors, 0);
    epuck_host_free(h);
}

TEST(stream_receiver_resynchronises_after_corruption)
{
    epuck_host *h = r_boot();
    srx rx;
    srx_packet p;
    uint8_t buf[4096];
    size_t n;
    unsigned good = 0;
    memset(&rx, 0, sizeof rx);
    r_send(h, start_20_all, sizeof start_20_all);
    (void)r_run_read(h, 3000, &n);
    memcpy(buf, r_run_read(h, 3000, &n), n);
    buf[n / 3] ^= 0x40;                               /* a flipped bit */
    memmove(buf + 2 * n / 3, buf + 2 * n / 3 + 5, n - 2 * n / 3 - 5);   /* 5 lost bytes */
    n -= 5;
    CHECK(srx_feed(&rx, buf, n));
    while (srx_next(&rx, &p))
        good++;
    CHECK(rx.bad_crc >= 1);
    CHECK(good >= 6);                                 /* 300 ms: ~8 packets, 2 damaged */
    epuck_host_free(h);
}
