/* bench_host.c: how fast the host port simulates a robot (ticks per second of CPU, as a
 * real-time factor) under Webots-style traffic: one full sensor batch with an image per
 * 100 ms of simulated time. Prints figures; asserts nothing. */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "epuck_host.h"

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(void)
{
    static const uint8_t batch[] = { 0xbc, 50, 0, 60, 0, 0x9f, 0xb3, 0xb2, 0xb1, 0xaf, 0xb7, 0 };
    uint8_t out[4096];
    const uint32_t sim_s = 60;
    size_t replies = 0;
    uint32_t t;
    double t0, dt;
    epuck_host *h = epuck_host_new();
    epuck_host_power_on(h);
    t0 = now();
    for (t = 0; t < sim_s * 10; t++) {          /* 10 requests per simulated second */
        epuck_host_uart_in(h, batch, sizeof batch);
        epuck_host_run(h, 1000);
        replies += epuck_host_uart_out(h, out, sizeof out);
    }
    dt = now() - t0;
    printf("host port: %u s simulated in %.3f s CPU: %.0fx real time, %.1f Mticks/s, "
           "%zu reply bytes\n", sim_s, dt, sim_s / dt, sim_s * 1e4 / dt / 1e6, replies);
    epuck_host_free(h);
    return 0;
}
