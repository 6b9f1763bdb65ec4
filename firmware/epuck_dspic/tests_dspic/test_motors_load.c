/* test_motors_load.c: the coil patterns the dsPIC port drives on RD0..RD7 follow the
 * four-phase sequence in the commanded direction at the commanded rate, with the camera's
 * line interrupts delaying the tick (the tick catches up from Timer2). */
#include <string.h>
#include "t.h"
#include "dsim.h"

static const uint8_t seq[4] = EPK_PHASE_SEQ_INIT;

static int seq_idx(uint8_t p)
{
    int i;
    for (i = 0; i < 4; i++)
        if (seq[i] == p)
            return i;
    return -1;
}

/* Steps of one side in [from, to): +1 per move up the sequence, -1 down; fails on a skip or
 * an unknown pattern. Also the longest gap between two steps. */
static int count_steps(int side, uint64_t from, uint64_t to, long *steps, uint64_t *min_gap,
                       uint64_t *max_gap)
{
    size_t n, i;
    const sim_phase_event *e = sim_phases(&n);
    int last = -1;
    uint64_t last_t = 0;
    *steps = 0;
    *min_gap = UINT64_MAX;
    *max_gap = 0;
    for (i = 0; i < n; i++) {
        uint8_t p = side ? e[i].right : e[i].left;
        int k = seq_idx(p);
        if (i > 0 && p == (side ? e[i - 1].right : e[i - 1].left))
            continue;                   /* the other side changed */
        if (e[i].t < from || e[i].t >= to) {
            last = k;
            last_t = e[i].t;
            continue;
        }
        if (k < 0) {
            t_fail(__FILE__, __LINE__, "side %d: pattern 0x%x at %llu", side, p,
                   (unsigned long long)e[i].t);
            return 0;
        }
        if (last >= 0) {
            int d = (k - last + 4) % 4;
            if (d == 2) {
                t_fail(__FILE__, __LINE__, "side %d: a phase skipped", side);
                return 0;
            }
            *steps += d == 1 ? 1 : -1;
            if (last_t >= from) {
                uint64_t g = e[i].t - last_t;
                if (g < *min_gap)
                    *min_gap = g;
                if (g > *max_gap)
                    *max_gap = g;
            }
        }
        last = k;
        last_t = e[i].t;
    }
    return 1;
}

TEST(phase_sequence_matches_commanded_speeds_with_the_camera_running)
{
    static d_camera_load load;
    long l, r;
    uint64_t t0, t1, lmin, lmax, rmin, rmax;
    uint32_t i;
    d_boot(SIM_PO6030K);
    CHECK(strcmp(d_ascii("D,200,-500\r", 20), "d\r\n") == 0);
    t0 = sim_now() + 50u * MS_TCY;
    for (i = 0; i < 20000; i++) {          /* 2 s */
        d_load_step(&load);
        sim_run(SIM_US(100));
    }
    t1 = sim_now();
    CHECK(load.frames >= 10);
    CHECK(count_steps(0, t0, t1, &l, &lmin, &lmax));
    CHECK(count_steps(1, t0, t1, &r, &rmin, &rmax));
    /* left forward walks the sequence up; right wheel backward also walks it up (mirrored) */
    {
        double secs = (double)(t1 - t0) / SIM_FCY;
        CHECK(l > 0 && r > 0);
        CHECK(l >= (long)(200 * secs) - 2 && l <= (long)(200 * secs) + 2);
        CHECK(r >= (long)(500 * secs) - 2 && r <= (long)(500 * secs) + 2);
    }
    /* each step on time within one tick plus the longest camera line */
    CHECK(lmin + 2 * 1474u + 4000u >= SIM_FCY / 200u && lmax <= SIM_FCY / 200u + 2 * 1474u + 4000u);
    CHECK(rmin + 2 * 1474u + 4000u >= SIM_FCY / 500u && rmax <= SIM_FCY / 500u + 2 * 1474u + 4000u);
    CHECK_INT(g_port.ticks_dropped, 0);
}

TEST(ticks_keep_time_with_the_camera_running)
{
    static d_camera_load load;
    uint32_t ticks0, i;
    uint64_t t0;
    d_boot(SIM_PO3030K);
    ticks0 = g_port.ticks;
    t0 = sim_now();
    for (i = 0; i < 10000; i++) {
        d_load_step(&load);
        sim_run(SIM_US(100));
    }
    /* ticks run = elapsed / TICK_TCY, give or take the one in progress */
    {
        uint64_t want = (sim_now() - t0) / 1474u;
        uint32_t got = g_port.ticks - ticks0;
        CHECK(got + 2 >= want && got <= want + 2);
    }
    CHECK(sim_stats()->max_tcy[SIM_IRQ_T4] > 1474u);   /* lines did delay the tick */
}

TEST(stopped_motors_release_the_coils)
{
    size_t n;
    const sim_phase_event *e;
    d_boot(SIM_PO8030D);
    CHECK(strcmp(d_ascii("D,300,300\r", 200), "d\r\n") == 0);
    CHECK(strcmp(d_ascii("D,0,0\r", 20), "d\r\n") == 0);
    e = sim_phases(&n);
    CHECK(n > 10);
    CHECK_INT(e[n - 1].left, 0);
    CHECK_INT(e[n - 1].right, 0);
}
