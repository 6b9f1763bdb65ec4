/* test_ascii.c: exact reply bytes of every ASCII command (serial.md §3). */
#include <string.h>
#include "t.h"
#include "harness.h"

TEST(ascii_banner_on_power_on)
{
    epuck_host *h = epuck_host_new();
    size_t n;
    const uint8_t *got;
    static const char want[] = "\f\aWELCOME to the SerCom protocol on e-Puck\r\n"
                               "the EPFL education robot type \"H\" for help\r\n";
    epuck_host_power_on(h);
    got = r_run_read(h, 10, &n);
    CHECK(r_bytes_equal(got, n, (const uint8_t *)want, strlen(want), "banner"));
    epuck_host_free(h);
}

TEST(ascii_sensors_and_getters)
{
    epuck_host *h = r_boot();
    unsigned i;
    epuck_host_set_acc(h, 2000, 2100, 2900);
    epuck_host_set_selector(h, 7);
    for (i = 0; i < 8; i++)
        epuck_host_set_ir(h, i, (uint16_t)(1000 + i), (uint16_t)(10 * i));
    epuck_host_run(h, 100 * MS);
    CHECK_ASCII(h, "A\r", "a,2000,2100,2900\r\n");
    CHECK_ASCII(h, "C\r", "c,7\r\n");
    CHECK_ASCII(h, "N\r", "n,0,10,20,30,40,50,60,70\r\n");
    CHECK_ASCII(h, "O\r", "o,1000,1001,1002,1003,1004,1005,1006,1007\r\n");
    CHECK_ASCII(h, "M\r", "m,0,0,0\r\n");
    CHECK_ASCII(h, "U\r", "u,0,0,0\r\n");
    CHECK_ASCII(h, "I\r", "i,1,40,40,8,3200\r\n");
    epuck_host_free(h);
}

TEST(ascii_motion_commands)
{
    epuck_host *h = r_boot();
    CHECK_ASCII(h, "E\r", "e,0,0\r\n");
    CHECK_ASCII(h, "D,-300,1200\r", "d\r\n");
    CHECK_ASCII(h, "E\r", "e,-300,1200\r\n");   /* commanded, unclamped */
    CHECK_INT(epuck_host_motor_speed(h, 0), -300);
    CHECK_INT(epuck_host_motor_speed(h, 1), 1000);
    CHECK_ASCII(h, "P,-5,32767\r", "p\r\n");
    CHECK_ASCII(h, "S\r", "s\r\n");
    CHECK_ASCII(h, "E\r", "e,0,0\r\n");
    CHECK_INT(epuck_host_motor_speed(h, 1), 0);
    epuck_host_free(h);
}

TEST(ascii_leds)
{
    epuck_host *h = r_boot();
    CHECK_INT(epuck_host_leds(h), 0);
    CHECK_ASCII(h, "L,3,1\r", "l\r\n");
    CHECK_INT(epuck_host_leds(h), 1 << 3);
    CHECK_ASCII(h, "L,8,1\r", "l\r\n");         /* any n outside 0..7: all ring LEDs */
    CHECK_INT(epuck_host_leds(h), 0xff);
    CHECK_ASCII(h, "L,0,2\r", "l\r\n");         /* toggle */
    CHECK_INT(epuck_host_leds(h), 0xfe);
    CHECK_ASCII(h, "B,1\r", "b\r\n");
    CHECK_ASCII(h, "F,1\r", "f\r\n");
    CHECK_INT(epuck_host_leds(h), 0x3fe);
    CHECK_ASCII(h, "F,2\r", "f\r\n");
    CHECK_INT(epuck_host_leds(h), 0x1fe);
    CHECK_ASCII(h, "S\r", "s\r\n");             /* ring off, body stays */
    CHECK_INT(epuck_host_leds(h), 0x100);
    epuck_host_free(h);
}

TEST(ascii_misc_commands)
{
    epuck_host *h = r_boot();
    CHECK_ASCII(h, "T,2\r", "t\r\n");
    CHECK_ASCII(h, "V\r", "v,Version 1.1.0 epuck-mas sercom\r\nHW version: FFFF\r\n");
    CHECK_ASCII(h, "J,0,20,10,2\r", "j\r\n");
    CHECK_ASCII(h, "I\r", "i,0,20,10,2,200\r\n");
    CHECK_ASCII(h, "#W\r", "#w,0,0\r\n");
    CHECK_ASCII(h, "#e\r", "#e,0,0,0,0\r\n");
    CHECK_ASCII(h, "G\r", "z,Command not found\r\n");
    CHECK_ASCII(h, "#x\r", "z,Command not found\r\n");
    epuck_host_free(h);
}

TEST(ascii_help_lists_every_command)
{
    epuck_host *h = r_boot();
    size_t n;
    const char *got;
    const char *letters = "ABCDEFHIJKLMNOPQRSTUV";
    r_sends(h, "h\n");
    got = (const char *)r_run_read(h, 20 * MS, &n);
    CHECK(n > 500);
    CHECK(strncmp(got, "A ", 2) == 0);
    for (; *letters; letters++) {           /* each command starts a line of its own */
        char plain[4] = { '\n', *letters, ' ', 0 }, with_args[4] = { '\n', *letters, ',', 0 };
        if (*letters != 'A' && !strstr(got, plain) && !strstr(got, with_args)) {
            t_fail(__FILE__, __LINE__, "help has no line for %c", *letters);
            return;
        }
    }
    CHECK(strstr(got, "\r\n#W[,#]") != NULL);
    CHECK(got[n - 2] == '\r' && got[n - 1] == '\n');
    epuck_host_free(h);
}

TEST(ascii_reset_then_reboot)
{
    epuck_host *h = r_boot();
    size_t n;
    const uint8_t *got;
    CHECK_ASCII(h, "D,500,500\r", "d\r\n");
    CHECK_ASCII(h, "R\r", "r\r\n");
    CHECK_INT(epuck_host_reset_requested(h), 1);
    CHECK_INT(epuck_host_reset_requested(h), 0);
    CHECK_INT(epuck_host_motor_speed(h, 0), 0);
    r_sends(h, "C\r");                          /* nobody listens until power-on */
    got = r_run_read(h, 20 * MS, &n);
    CHECK_INT(n, 0);
    epuck_host_power_on(h);
    got = r_run_read(h, 10, &n);
    CHECK(n > 10 && got[0] == '\f');
    CHECK_ASCII(h, "C\r", "c,0\r\n");
    epuck_host_free(h);
}
