/* stream_run.h: runs a streaming robot (the host port) tick by tick and decodes what it sends
 * (stream_rx), keeping per-type counts, sensor-packet gaps, seq errors and completed frames:
 * what the stream tests (test_stream.c, test_stream_pace.c) measure. */
#ifndef STREAM_RUN_H
#define STREAM_RUN_H

#include <stdint.h>
#include "epuck_host.h"
#include "stream_rx.h"

typedef struct {
    srx rx;
    unsigned n[5];                  /* packets per type */
    unsigned long bytes, pixels;
    unsigned frames;                /* image chunks that completed a frame */
    uint16_t frame_bytes;           /* from the info packet */
    long last_sensor_tick, worst_gap, best_gap;
    int seq_errors, last_seq;
    srx_packet last[5];
    size_t most_queued;             /* in the port while a stream was on, before each read */
} run_stats;

void stats_init(run_stats *s);
/* Runs `ticks`, one at a time, decoding everything the robot sends. */
void run_stream(epuck_host *h, run_stats *s, uint32_t ticks);
/* The same, reading at most `per_tick` bytes a tick (a host or radio slower than the wire:
 * 1 is 10000 B/s; 0 reads nothing, the port keeps what is sent). */
void run_stream_reading(epuck_host *h, run_stats *s, uint32_t ticks, size_t per_tick);

#endif
