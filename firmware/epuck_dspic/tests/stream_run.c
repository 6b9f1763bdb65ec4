/* stream_run.c: see stream_run.h. */
#include <string.h>
#include "stream_run.h"

void stats_init(run_stats *s)
{
    memset(s, 0, sizeof *s);
    s->last_sensor_tick = -1;
    s->best_gap = 1000000;
    s->last_seq = -1;
}

void run_stream(epuck_host *h, run_stats *s, uint32_t ticks)
{
    run_stream_reading(h, s, ticks, 256);
}

void run_stream_reading(epuck_host *h, run_stats *s, uint32_t ticks, size_t per_tick)
{
    uint8_t buf[256];
    uint32_t i;
    srx_packet p;
    if (per_tick > sizeof buf)
        per_tick = sizeof buf;
    for (i = 0; i < ticks; i++) {
        size_t n;
        epuck_host_run(h, 1);
        if (epuck_host_stream_rate(h) && epuck_host_tx_pending(h) > s->most_queued)
            s->most_queued = epuck_host_tx_pending(h);
        n = per_tick ? epuck_host_uart_out(h, buf, per_tick) : 0;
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
                if (s->last_sensor_tick >= 0 && s->n[SRX_SENSORS] > 2) {   /* after the info */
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
                s->pixels += p.len - 2u;
                if (s->frame_bytes && off + p.len - 2u == s->frame_bytes)
                    s->frames++;
            }
        }
    }
}
