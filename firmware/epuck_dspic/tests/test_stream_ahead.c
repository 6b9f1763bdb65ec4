/* test_stream_ahead.c: the stream's look-ahead (serial.md 9, EPK_ST_AHEAD): while a stream is
 * on, the port never holds more than 512 bytes, behind a host or radio slower than the wire,
 * across changes of rate and budget, stops and restarts, and replies between packets. */
#include <string.h>
#include "t.h"
#include "harness.h"
#include "stream_rx.h"
#include "stream_run.h"

static const uint8_t start_50_all[] = { 0x8d, 50, 7, 0 };
static const uint8_t stop_stream[] = { 0x8d, 0, 0, 0 };
static const char k_reply[] = "k, Calibration finished\r\n";

TEST(stream_restarted_behind_a_full_look_ahead_and_a_plain_reply_waits_for_the_queue)
{
    /* The fuzz input stream-change-while-queued: a full look-ahead, a stop, a K whose reply
     * goes out plain after the stop (behind the old stream's bytes), then -'s' with a new rate
     * and a budget. The new stream came on with 531 bytes queued. */
    static const uint8_t restart[] = { 0x8d, 35, 7 | 8, 80, 0 };
    epuck_host *h = r_boot();
    run_stats s;
    uint32_t i;
    unsigned before;
    stats_init(&s);
    r_send(h, start_50_all, sizeof start_50_all);
    run_stream_reading(h, &s, 5000, 1);             /* 10000 B/s: the queue fills */
    CHECK(epuck_host_tx_pending(h) >= 500u);
    r_send(h, stop_stream, sizeof stop_stream);
    r_sends(h, "K\r");
    r_send(h, restart, sizeof restart);
    for (i = 0; i < 5000 && epuck_host_stream_rate(h); i++)
        run_stream_reading(h, &s, 1, 1);
    CHECK(i < 5000);                                /* the old stream has stopped */
    CHECK(epuck_host_tx_pending(h) >= 480u);        /* its look-ahead is still queued */
    run_stream_reading(h, &s, 12000, 0);            /* nobody reads; K takes 1 s */
    CHECK(s.most_queued <= 512u);
    CHECK(epuck_host_tx_pending(h) > 512u);         /* the reply is queued behind it */
    CHECK_INT(epuck_host_stream_rate(h), 0);        /* so the start waits */
    before = s.n[SRX_SENSORS];
    run_stream(h, &s, 5000);
    CHECK(s.most_queued <= 512u);
    CHECK_INT(epuck_host_stream_rate(h), 35);
    CHECK_INT(s.n[SRX_INFO], 3);                    /* start, stop, the new start */
    CHECK_INT(s.last[SRX_INFO].payload[0], 2);
    CHECK_INT(s.last[SRX_INFO].payload[1], 35);
    CHECK_INT(s.last[SRX_INFO].payload[11], 80);
    CHECK_INT(s.rx.skipped, strlen(k_reply));       /* plain, between the streams */
    CHECK_INT(s.rx.bad_crc, 0);
    CHECK(s.n[SRX_SENSORS] - before >= 15u);        /* 35 Hz, 0.5 s */
    epuck_host_free(h);
}

TEST(stream_commands_after_a_waiting_start_are_answered_framed)
{
    /* Commands behind a -'s' that waits for the queue wait too: their replies belong in the
     * stream, not plain before it. */
    static const uint8_t start_20_sensors[] = { 0x8d, 20, 3, 0 };
    epuck_host *h = r_boot();
    run_stats s;
    stats_init(&s);
    r_sends(h, "V\r");
    run_stream_reading(h, &s, 100, 0);
    r_sends(h, "H\r");                              /* the help text: over 512 bytes */
    run_stream_reading(h, &s, 100, 0);
    CHECK(epuck_host_tx_pending(h) > 512u);
    r_send(h, start_20_sensors, sizeof start_20_sensors);
    r_sends(h, "#W,500\r");
    run_stream_reading(h, &s, 1000, 0);
    CHECK_INT(epuck_host_stream_rate(h), 0);
    CHECK_INT(epuck_host_watchdog_ms(h), 0);        /* not read yet */
    run_stream(h, &s, 2000);
    CHECK(s.most_queued <= 512u);
    CHECK_INT(epuck_host_stream_rate(h), 20);
    CHECK_INT(s.n[SRX_REPLY], 1);
    CHECK(memcmp(s.last[SRX_REPLY].payload, "#w,500,0\r\n", 10) == 0);
    CHECK_INT(epuck_host_watchdog_ms(h), 500);
    epuck_host_free(h);
}

TEST(stream_changes_mid_packet_with_a_full_look_ahead_stay_within_it)
{
    /* -'s' while streaming behind a slow reader: new rate and budget, then back to the wire at
     * 100 Hz with a reply between packets, then a stop and a restart at once. */
    static const uint8_t paced[] = { 0x8d, 35, 7 | 8, 80, 0 };
    static const uint8_t wire_100[] = { 0x8d, 100, 3 | 8, 0, 0 };
    epuck_host *h = r_boot();
    run_stats s;
    uint32_t i;
    stats_init(&s);
    r_send(h, start_50_all, sizeof start_50_all);
    run_stream_reading(h, &s, 5000, 1);
    CHECK(epuck_host_tx_pending(h) >= 500u);
    r_send(h, paced, sizeof paced);
    run_stream_reading(h, &s, 20000, 1);
    CHECK_INT(s.last[SRX_INFO].payload[11], 80);
    r_send(h, wire_100, sizeof wire_100);
    run_stream_reading(h, &s, 3000, 1);
    r_sends(h, "V\r");
    run_stream_reading(h, &s, 3000, 1);
    r_send(h, stop_stream, sizeof stop_stream);
    for (i = 0; i < 5000 && epuck_host_stream_rate(h); i++)
        run_stream_reading(h, &s, 1, 1);
    CHECK(i < 5000);
    r_send(h, start_50_all, sizeof start_50_all);   /* on what the old stream left queued */
    run_stream_reading(h, &s, 3000, 1);
    CHECK(s.most_queued <= 512u);
    CHECK(s.most_queued >= 500u);                   /* the look-ahead was full, not idle */
    CHECK_INT(epuck_host_stream_rate(h), 50);
    CHECK_INT(s.n[SRX_INFO], 5);                    /* start, two changes, stop, restart */
    CHECK_INT(s.n[SRX_REPLY], 1);
    CHECK(memcmp(s.last[SRX_REPLY].payload, "v,Version", 9) == 0);
    CHECK_INT(s.rx.bad_crc, 0);
    CHECK_INT(s.rx.skipped, 0);
    epuck_host_free(h);
}
