/* test_watchdog.c: the command watchdog extension: off at power-on as on a stock robot (a
 * client that sets a speed once keeps driving), trips after the timeout once armed, never for
 * a client polling faster, configurable and off at 0. */
#include "t.h"
#include "harness.h"

TEST(watchdog_off_at_power_on_stock_client_keeps_driving)
{
    epuck_host *h = r_boot();
    static const uint8_t d[] = { 0xbc, 0x2c, 0x01, 0x2c, 0x01, 0 };   /* -'D' 300 300 */
    CHECK_ASCII(h, "#W\r", "#w,0,0\r\n");
    CHECK_ASCII(h, "D,300,300\r", "d\r\n");
    epuck_host_run(h, 10000 * MS);                 /* 10 s without a word */
    CHECK_INT(epuck_host_motor_speed(h, 0), 300);
    CHECK_INT(epuck_host_motor_speed(h, 1), 300);
    r_send(h, d, sizeof d);                        /* binary, as ROS epuck_driver */
    epuck_host_run(h, 10000 * MS);
    CHECK_INT(epuck_host_motor_speed(h, 0), 300);
    CHECK_INT(epuck_host_watchdog_trips(h), 0);
    epuck_host_free(h);
}

TEST(watchdog_trips_after_timeout_once_armed)
{
    epuck_host *h = r_boot();
    CHECK_ASCII(h, "#W,2000\r", "#w,2000,0\r\n");
    CHECK_ASCII(h, "D,300,300\r", "d\r\n");
    epuck_host_run(h, 1970 * MS);                  /* 20 ms already ran in the exchange */
    CHECK_INT(epuck_host_motor_speed(h, 0), 300);
    epuck_host_run(h, 20 * MS);
    CHECK_INT(epuck_host_motor_speed(h, 0), 0);
    CHECK_INT(epuck_host_watchdog_trips(h), 1);
    CHECK_ASCII(h, "E\r", "e,0,0\r\n");
    epuck_host_run(h, 5000 * MS);                  /* stopped: no further trips */
    CHECK_ASCII(h, "#W\r", "#w,2000,1\r\n");
    epuck_host_free(h);
}

TEST(watchdog_polling_client_never_trips)
{
    epuck_host *h = r_boot();
    int i;
    CHECK_ASCII(h, "#W,2000\r", "#w,2000,0\r\n");
    CHECK_ASCII(h, "D,300,300\r", "d\r\n");
    for (i = 0; i < 20; i++) {                     /* 1 Hz polling, binary getter */
        static const uint8_t e[2] = { 0xbb, 0 }, want[4] = { 0x2c, 1, 0x2c, 1 };
        size_t n;
        const uint8_t *got;
        r_send(h, e, 2);
        got = r_run_read(h, 1000 * MS, &n);
        CHECK(r_bytes_equal(got, n, want, 4, "E"));
    }
    CHECK_INT(epuck_host_watchdog_trips(h), 0);
    CHECK_INT(epuck_host_motor_speed(h, 0), 300);
    epuck_host_free(h);
}

TEST(watchdog_configurable_and_off)
{
    epuck_host *h = r_boot();
    CHECK_ASCII(h, "#W,100\r", "#w,100,0\r\n");
    CHECK_ASCII(h, "D,300,300\r", "d\r\n");
    epuck_host_run(h, 90 * MS);
    CHECK_INT(epuck_host_motor_speed(h, 0), 0);
    CHECK_ASCII(h, "#w,0\r", "#w,0,1\r\n");
    CHECK_ASCII(h, "D,300,300\r", "d\r\n");
    epuck_host_run(h, 10000 * MS);
    CHECK_INT(epuck_host_motor_speed(h, 0), 300);
    CHECK_ASCII(h, "#W,70000\r", "#w,65535,1\r\n");  /* saturated */
    epuck_host_free(h);
}

TEST(watchdog_off_again_after_reboot)
{
    epuck_host *h = r_boot();
    CHECK_ASCII(h, "#W,500\r", "#w,500,0\r\n");
    epuck_host_power_on(h);
    epuck_host_run(h, 10);
    while (epuck_host_uart_out(h, (uint8_t[128]){ 0 }, 128))
        ;
    CHECK_ASCII(h, "#W\r", "#w,0,0\r\n");
    epuck_host_free(h);
}

TEST(watchdog_unknown_commands_do_not_feed_it)
{
    epuck_host *h = r_boot();
    int i;
    CHECK_ASCII(h, "#W,500\r", "#w,500,0\r\n");
    CHECK_ASCII(h, "D,300,300\r", "d\r\n");
    for (i = 0; i < 30; i++)
        CHECK_ASCII(h, "G\r", "z,Command not found\r\n");   /* 30 x 20 ms */
    CHECK_INT(epuck_host_watchdog_trips(h), 1);
    epuck_host_free(h);
}

/* The agent host's lease (serial.md 5.3): a batch of -'x' t then -'D' speeds restarts the
 * count at t, so the robot stops t after the last one unless a -'x' alone renews it. */
TEST(watchdog_binary_lease_restarts_its_count_and_stops_at_its_end)
{
    epuck_host *h = r_boot();
    static const uint8_t go[] = { 0x88, 200, 0, 0xbc, 0x2c, 0x01, 0x2c, 0x01, 0 };  /* x 200, D 300 300 */
    static const uint8_t renew[] = { 0x88, 200, 0, 0 };                              /* x 200 alone */
    CHECK_ASCII(h, "#W,500\r", "#w,500,0\r\n");
    r_send(h, go, sizeof go);
    epuck_host_run(h, 150 * MS);
    CHECK_INT(epuck_host_motor_speed(h, 0), 300);
    r_send(h, renew, sizeof renew);              /* at 150 ms: the lease ends at 350 ms now */
    epuck_host_run(h, 150 * MS);
    CHECK_INT(epuck_host_motor_speed(h, 0), 300);  /* 300 ms after the first: renewed */
    epuck_host_run(h, 70 * MS);
    CHECK_INT(epuck_host_motor_speed(h, 0), 0);
    CHECK_INT(epuck_host_motor_speed(h, 1), 0);
    CHECK_INT(epuck_host_watchdog_trips(h), 1);
    CHECK_ASCII(h, "#W\r", "#w,200,1\r\n");      /* the lease stays the timeout until set again */
    epuck_host_free(h);
}
