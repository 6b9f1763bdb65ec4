/* test_motors.c: step timing against the ideal rate at several speeds, clamping, the phase
 * sequence seen by the coils and 16-bit counter wrap. */
#include <stdio.h>
#include "t.h"
#include "harness.h"

static int16_t q_counter(epuck_host *h, int side)
{
    uint8_t req[2] = { 0xaf, 0 };
    size_t n;
    const uint8_t *r;
    r_send(h, req, 2);
    r = r_run_read(h, 1, &n);
    if (n != 4)
        return -1;
    return (int16_t)(uint16_t)(r[2 * side] | (r[2 * side + 1] << 8));
}

TEST(motor_steps_match_ideal_rate)
{
    static const int speeds[] = { 1, 7, 100, 333, 500, 999, 1000, -1, -250, -777 };
    unsigned i;
    for (i = 0; i < sizeof speeds / sizeof speeds[0]; i++) {
        epuck_host *h = r_boot();
        char cmd[32];
        int64_t l0, r0, l1, r1;
        double ideal = speeds[i] * 3.7;          /* steps over 3.7 s */
        CHECK_ASCII(h, "#W,0\r", "#w,0,0\r\n");  /* no watchdog stop in 3.7 s */
        snprintf(cmd, sizeof cmd, "D,%d,%d\r", speeds[i], -speeds[i]);
        size_t n;
        r_sends(h, cmd);
        (void)r_run_read(h, 1, &n);
        l0 = epuck_host_motor_steps(h, 0);
        r0 = epuck_host_motor_steps(h, 1);
        epuck_host_run(h, 37000);
        l1 = epuck_host_motor_steps(h, 0) - l0;
        r1 = epuck_host_motor_steps(h, 1) - r0;
        if (l1 - ideal > 1.0 || ideal - l1 > 1.0 || r1 + ideal > 1.0 || -r1 - ideal > 1.0) {
            t_fail(__FILE__, __LINE__, "speed %d: %lld / %lld steps, ideal %.1f", speeds[i],
                   (long long)l1, (long long)r1, ideal);
            return;
        }
        /* the firmware's own counters agree with the coils */
        CHECK_INT(q_counter(h, 0), (int16_t)(epuck_host_motor_steps(h, 0)));
        CHECK_INT(q_counter(h, 1), (int16_t)(epuck_host_motor_steps(h, 1)));
        epuck_host_free(h);
    }
}

TEST(motor_speed_clamped_to_1000)
{
    epuck_host *h = r_boot();
    int64_t s0;
    CHECK_ASCII(h, "D,5000,-5000\r", "d\r\n");
    s0 = epuck_host_motor_steps(h, 0);
    epuck_host_run(h, 10000);
    CHECK(epuck_host_motor_steps(h, 0) - s0 >= 999 && epuck_host_motor_steps(h, 0) - s0 <= 1001);
    CHECK_INT(epuck_host_motor_speed(h, 1), -1000);
    epuck_host_free(h);
}

TEST(motor_phase_sequence_and_coils_off_when_stopped)
{
    epuck_host *h = r_boot();
    static const uint8_t seq[4] = { 0x5, 0x9, 0xA, 0x6 };
    uint8_t seen[8];
    int i, k = 0, start = -1;
    CHECK_INT(epuck_host_motor_phase(h, 0), 0);
    CHECK_ASCII(h, "D,1000,0\r", "d\r\n");
    for (i = 0; i < 80 && k < 8; i++) {
        uint8_t ph = epuck_host_motor_phase(h, 0);
        if (k == 0 || seen[k - 1] != ph)
            seen[k++] = ph;
        epuck_host_run(h, 1);
    }
    for (i = 0; i < 4; i++)
        if (seq[i] == seen[1])
            start = i;
    CHECK(start >= 0);
    for (i = 1; i < 8; i++)          /* forward left: up the sequence, one coil at a time */
        CHECK_INT(seen[i], seq[(start + i - 1) % 4]);
    CHECK_INT(epuck_host_motor_phase(h, 1), 0);
    CHECK_ASCII(h, "S\r", "s\r\n");
    CHECK_INT(epuck_host_motor_phase(h, 0), 0);
    epuck_host_free(h);
}

TEST(motor_counter_wraps_at_16_bits)
{
    epuck_host *h = r_boot();
    CHECK_ASCII(h, "P,32760,-32760\r", "p\r\n");
    r_sends(h, "D,1000,-1000\r");               /* parsed in the first tick */
    size_t n;
    (void)r_run_read(h, 205, &n);                /* steps at ticks 11, 21 .. 201: 20 */
    CHECK_ASCII(h, "S\r", "s\r\n");
    CHECK_ASCII(h, "Q\r", "q,-32756,32756\r\n");
    CHECK_INT(epuck_host_motor_steps(h, 0), 20); /* the coil count never wraps */
    epuck_host_free(h);
}
