/* test_stream_pace.c: the stream's byte budget (serial.md 9, -'s' flags bit 3): a host whose
 * radio drains slower than the UART makes the robot send no more than the radio takes, so
 * sensor packets never queue behind image chunks in the radio's buffer. */
#include <string.h>
#include "t.h"
#include "harness.h"
#include "stream_rx.h"
#include "stream_run.h"

static const uint8_t start_20_all[] = { 0x8d, 20, 7, 0 };
/* -'s' 20 Hz, all flags, bit 3: a budget byte follows, 80 x 100 B/s (a radio's 8000 B/s) */
static const uint8_t start_20_all_8000[] = { 0x8d, 20, 7 | 8, 80, 0 };

TEST(stream_paced_at_the_hosts_byte_budget)
{
    /* A radio slower than the UART (Bluetooth: ~8000 B/s) must never see more than it drains,
     * or sensor packets queue behind image chunks in its buffer. */
    epuck_host *h = r_boot();
    run_stats s;
    unsigned long second = 0;
    stats_init(&s);
    r_send(h, start_20_all_8000, sizeof start_20_all_8000);
    run_stream(h, &s, 10000);
    second = s.bytes;
    run_stream(h, &s, 40000);       /* 4 s more */
    CHECK_INT(s.n[SRX_INFO], 1);
    CHECK_INT(s.last[SRX_INFO].len, 12);
    CHECK_INT(s.last[SRX_INFO].payload[0], 2);       /* version 2: the budget follows */
    CHECK_INT(s.last[SRX_INFO].payload[2], 7);       /* bit 3 is not a stream flag */
    CHECK_INT(s.last[SRX_INFO].payload[11], 80);
    CHECK_INT(s.rx.bad_crc, 0);
    CHECK_INT(s.seq_errors, 0);
    CHECK(s.worst_gap <= 502);      /* sensor packets keep their period */
    CHECK(s.best_gap >= 498);
    /* at most the budget (64 bytes banked at most), and at least 99 % of it */
    CHECK(s.bytes - second <= 4UL * 8000UL + 64UL);
    CHECK((s.bytes - second) * 100 >= 4UL * 8000UL * 99UL);
    /* what is left beside 20 sensor packets of 22 bytes: (8000 - 440) / 3259 = 2.32 frames/s */
    CHECK(s.frames >= 11);
    epuck_host_free(h);
}

TEST(stream_budget_changes_while_streaming_and_old_form_keeps_version_1)
{
    static const uint8_t wire[] = { 0x8d, 20, 7 | 8, 0, 0 };      /* budget 0: the wire */
    static const uint8_t tiny[] = { 0x8d, 20, 7 | 8, 3, 0 };      /* below 10: 1000 B/s */
    static const uint8_t above[] = { 0x8d, 20, 7 | 8, 200, 0 };   /* above 115: the wire */
    epuck_host *h = r_boot();
    run_stats s;
    unsigned long before;
    stats_init(&s);
    r_send(h, start_20_all, sizeof start_20_all);
    run_stream(h, &s, 1000);
    CHECK_INT(s.last[SRX_INFO].len, 11);             /* the old form: version 1, as before */
    CHECK_INT(s.last[SRX_INFO].payload[0], 1);
    r_send(h, tiny, sizeof tiny);
    run_stream(h, &s, 80000);       /* the info follows the frame in progress (~6 s at 1000 B/s) */
    CHECK_INT(s.n[SRX_INFO], 2);
    CHECK_INT(s.last[SRX_INFO].payload[11], 10);
    before = s.bytes;
    s.worst_gap = 0;                /* the chunk in flight at the change was sized for the wire */
    run_stream(h, &s, 10000);
    CHECK(s.bytes - before <= 1000UL + 64UL);
    CHECK((s.bytes - before) * 100 >= 1000UL * 95UL);
    CHECK(s.worst_gap <= 502);      /* 440 B/s of sensors still fit */
    r_send(h, above, sizeof above);
    run_stream(h, &s, 80000);
    CHECK_INT(s.last[SRX_INFO].payload[11], 0);
    r_send(h, wire, sizeof wire);
    run_stream(h, &s, 2000);
    before = s.bytes;
    run_stream(h, &s, 10000);
    CHECK((s.bytes - before) * 100 >= 11520UL * 99UL);
    CHECK_INT(s.last[SRX_INFO].len, 12);
    CHECK_INT(s.last[SRX_INFO].payload[11], 0);
    CHECK_INT(s.rx.bad_crc, 0);
    CHECK_INT(s.seq_errors, 0);
    epuck_host_free(h);
}
