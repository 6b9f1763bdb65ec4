/* test_host_api.c: the host-port contract the HIL stub relies on: independent robots in one
 * process, time accounting, step counts that survive a reboot, the reset handshake. */
#include "t.h"
#include "harness.h"

TEST(host_robots_are_independent)
{
    epuck_host *a = r_boot(), *b = r_boot();
    epuck_host_set_selector(a, 3);
    epuck_host_set_selector(b, 12);
    r_sends(a, "D,1000,1000\r");
    r_sends(b, "C\r");
    CHECK_ASCII(a, "C\r", "d\r\nc,3\r\n");      /* a's D reply, then its C */
    CHECK_ASCII(b, "E\r", "c,12\r\ne,0,0\r\n");
    CHECK_INT(epuck_host_motor_speed(a, 0), 1000);
    CHECK_INT(epuck_host_motor_speed(b, 0), 0);
    CHECK(epuck_host_motor_steps(a, 0) > 0);
    CHECK_INT(epuck_host_motor_steps(b, 0), 0);
    epuck_host_free(a);
    epuck_host_free(b);
}

TEST(host_time_and_queues)
{
    epuck_host *h = epuck_host_new();
    uint8_t buf[8];
    CHECK(h != NULL);
    CHECK_INT(epuck_host_time_ticks(h), 0);
    epuck_host_power_on(h);
    CHECK(epuck_host_tx_pending(h) == 0);       /* queued in the core, sent on the first tick */
    epuck_host_run(h, 25);
    CHECK_INT(epuck_host_time_ticks(h), 25);
    CHECK_INT(epuck_host_tx_pending(h), 88);    /* the banner */
    CHECK_INT(epuck_host_uart_out(h, buf, 2), 2);
    CHECK(buf[0] == 0x0c && buf[1] == 0x07);
    CHECK_INT(epuck_host_tx_pending(h), 86);
    epuck_host_free(h);
}

TEST(host_steps_survive_reboot)
{
    epuck_host *h = r_boot();
    int64_t before, before_r;
    size_t n;
    CHECK_ASCII(h, "#W,0\r", "#w,0,0\r\n");
    CHECK_ASCII(h, "D,500,-500\r", "d\r\n");
    epuck_host_run(h, 1000);
    CHECK_ASCII(h, "R\r", "r\r\n");
    CHECK_INT(epuck_host_reset_requested(h), 1);
    before = epuck_host_motor_steps(h, 0);
    before_r = epuck_host_motor_steps(h, 1);
    CHECK(before >= 55 && before <= 62);        /* 500 steps/s for ~120 ms */
    CHECK_INT(epuck_host_motor_phase(h, 0), 0);  /* coils released */
    epuck_host_power_on(h);
    (void)r_run_read(h, 10, &n);
    CHECK_ASCII(h, "D,500,-500\r", "d\r\n");     /* 200 ticks at 500 steps/s: 9 steps */
    CHECK_INT(epuck_host_motor_steps(h, 0) - before, 9);    /* the coil count goes on */
    CHECK_INT(epuck_host_motor_steps(h, 1) - before_r, -9);
    CHECK_ASCII(h, "Q\r", "q,10,-10\r\n");       /* the firmware counters restart at 0 */
    epuck_host_free(h);
}
