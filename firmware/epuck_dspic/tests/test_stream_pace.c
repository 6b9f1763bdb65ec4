/* test_stream_pace.c: the stream's byte budget (serial.md 9, -'s' flags bit 3): a host whose
 * radio drains slower than the UART makes the robot send no more than the radio takes, so
 * sensor packets never queue behind image chunks in the radio's buffer. */
#include <string.h>
#include "t.h"
#include "harness.h"
#include "stream_rx.h"

static const uint8_t start_20_all[] = { 0x8d, 20, 7, 0 };
/* -'s' 20 Hz, all flags, bit 3: a budget byte follows, 80 x 100 B/s (a radio's 8000 B/s) */
static const uint8_t start_20_all_8000[] = { 0x8d, 20, 7 | 8, 80, 0 };

typedef struct {
    srx rx;
    unsigned n[5];                  /* packets per type */
    unsigned long bytes;
    unsigned frames;                /* image chunks that completed a frame */
    uint16_t frame_bytes;           /* from the info packet */
    long last_sensor_tick, worst_gap, best_gap;
    int seq_errors, last_seq;
    srx_packet last[5];
} run_stats;

static void stats_init(run_stats *s)
{
    memset(s, 0, sizeof *s);
    s->last_sensor_tick = -1;
    s->best_gap = 1000000;
    s->last_seq = -1;
}

/* Runs `ticks`, one at a time, decoding everything the robot sends. */
static void run_stream(epuck_host *h, run_stats *s, uint32_t ticks)
{
    uint8_t buf[256];
    uint32_t i;
    srx_packet p;
    for (i = 0; i < ticks; i++) {
        size_t n;
        epuck_host_run(h, 1);
        n = epuck_host_uart_out(h, buf, sizeof buf);
        s->bytes += n;
        (void)srx_feed(&s->rx, buf, n);
        while (srx_next(&s->rx, &p)) {
            long t = (long)epuck_host_time_ticks(h);
            if (s->last_seq >= 0 && p.seq != (uint8_t)(s->last_seq + 1))
                s->seq_errors++;
            s->last_seq = p.seq;
            if (p.type < 5) {
                s->n[p.type]++;
                s->last[p.type] = p;
            }
            if (p.type == SRX_INFO)
                s->frame_bytes = (uint16_t)(p.payload[8] | p.payload[9] << 8);
            if (p.type == SRX_SENSORS) {
                if (s->last_sensor_tick >= 0 && s->n[SRX_SENSORS] > 2) {
                    long gap = t - s->last_sensor_tick;
                    if (gap > s->worst_gap)
                        s->worst_gap = gap;
                    if (gap < s->best_gap)
                        s->best_gap = gap;
                }
                s->last_sensor_tick = t;
            }
            if (p.type == SRX_IMAGE) {
                uint16_t off = (uint16_t)(p.payload[0] | p.payload[1] << 8);
                if (s->frame_bytes && off + p.len - 2u == s->frame_bytes)
                    s->frames++;
            }
        }
    }
}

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
