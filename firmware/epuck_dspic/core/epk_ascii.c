/* epk_ascii.c: ASCII-mode commands and their exact replies (serial.md §3). */
#include "epk_internal.h"

static const char *const help_lines[] = {
    "A               Accelerometer",
    "B,#             Body led 0=off 1=on 2=inverse",
    "C               Selector position",
    "D,#,#           Set motor speed left,right (steps/s)",
    "E               Get motor speed left,right",
    "F,#             Front led 0=off 1=on 2=inverse",
    "H               Help",
    "I               Get camera parameter",
    "J,#,#,#,#[,#,#] Camera mode,width,height,zoom[,x,y]",
    "K               Calibrate proximity sensors",
    "L,#,#           Led 0-7 (other=all),0=off 1=on 2=inverse",
    "M               Floor sensors",
    "N               Proximity",
    "O               Ambient light",
    "P,#,#           Set step counters left,right",
    "Q               Get step counters left,right",
    "R               Reset e-puck",
    "S               Stop e-puck and turn off leds",
    "T,#             Sound (none fitted)",
    "U               Microphone amplitudes",
    "V               Version",
    "#W[,#]          Command watchdog timeout ms (0=off), trips",
    "#E              Error counters",
};

static char upper(char ch)
{
    return (ch >= 'a' && ch <= 'z') ? (char)(ch - 'a' + 'A') : ch;
}

static int16_t sat16(int32_t v)
{
    return (int16_t)(v > 32767 ? 32767 : (v < -32768 ? -32768 : v));
}

/* Arguments with the defaults of serial.md §3 (0 for fields that are missing). */
static void args(const char *s, int32_t *v, uint8_t n)
{
    uint8_t i;
    for (i = epk_parse_args(s, v, n); i < n; i++)
        v[i] = 0;
}

static void reply_values(epk_ctx *c, const char *head, const int32_t *v, uint8_t n)
{
    uint8_t i;
    epk_out_str(c, head);
    for (i = 0; i < n; i++) {
        epk_out_str(c, ",");
        epk_out_int(c, v[i]);
    }
    epk_out_crlf(c);
}

static void reply_letter(epk_ctx *c, const char *s)
{
    epk_out_str(c, s);
    epk_out_crlf(c);
}

static void watchdog_reply(epk_ctx *c)
{
    epk_out_str(c, "#w,");
    epk_out_uint(c, c->wd_timeout_ms);
    epk_out_str(c, ",");
    epk_out_uint(c, c->wd_trips);
    epk_out_crlf(c);
}

/* '#' extensions; returns 0 if unknown. */
static uint8_t extension(epk_ctx *c, const char *line)
{
    int32_t v[1];
    switch (upper(line[1])) {
    case 'W':
        if (epk_parse_args(line + 2, v, 1) == 1)
            epk_wd_set(c, (uint16_t)(v[0] < 0 ? 0 : (v[0] > 65535L ? 65535L : v[0])));
        watchdog_reply(c);
        return 1;
    case 'E':
        epk_out_str(c, "#e,");
        epk_out_uint(c, c->err.rx_overflow);
        epk_out_str(c, ",");
        epk_out_uint(c, c->err.line_too_long);
        epk_out_str(c, ",");
        epk_out_uint(c, c->err.unknown);
        epk_out_str(c, ",");
        epk_out_uint(c, c->err.reply_overflow);
        epk_out_crlf(c);
        return 1;
    default:
        return 0;
    }
}

static void sensors8(epk_ctx *c, const char *head, uint8_t ambient)
{
    int32_t v[8];
    uint8_t i;
    for (i = 0; i < 8; i++)
        v[i] = ambient ? (int32_t)epk_ambient(c, i) : (int32_t)epk_prox(c, i);
    reply_values(c, head, v, 8);
}

void epk_ascii_dispatch(epk_ctx *c)
{
    const char *line = c->line;
    const char *a = line + 1;
    int32_t v[6];
    uint8_t i, known = 1;

    switch (upper(line[0])) {
    case 'A':
        for (i = 0; i < 3; i++)
            v[i] = epk_acc(c, i);
        reply_values(c, "a", v, 3);
        break;
    case 'B':
        args(a, v, 1);
        epk_led_set(c, 8, v[0]);
        reply_letter(c, "b");
        break;
    case 'C':
        v[0] = hal_selector(c->port) & 0x0f;
        reply_values(c, "c", v, 1);
        break;
    case 'D':
        args(a, v, 2);
        epk_motors_set_speed(c, sat16(v[0]), sat16(v[1]));
        reply_letter(c, "d");
        break;
    case 'E':
        v[0] = c->motor[0].commanded;
        v[1] = c->motor[1].commanded;
        reply_values(c, "e", v, 2);
        break;
    case 'F':
        args(a, v, 1);
        epk_led_set(c, 9, v[0]);
        reply_letter(c, "f");
        break;
    case 'H':
        for (i = 0; i < sizeof help_lines / sizeof help_lines[0]; i++)
            reply_letter(c, help_lines[i]);
        break;
    case 'I':
        v[0] = c->cam.mode;
        v[1] = c->cam.width;
        v[2] = c->cam.height;
        v[3] = c->cam.zoom;
        v[4] = c->cam.size;
        reply_values(c, "i", v, 5);
        break;
    case 'J':
        args(a, v, 4);
        v[4] = v[5] = -1;
        (void)epk_parse_args(a, v, 6);
        epk_cam_set(c, v[0], v[1], v[2], v[3], v[4], v[5]);
        reply_letter(c, "j");
        break;
    case 'K':
        reply_letter(c, "k, Starting calibration - Remove any object in sensors range");
        epk_cal_start(c);
        break;
    case 'L':
        args(a, v, 2);
        if (v[0] >= 0 && v[0] <= 7)
            epk_led_set(c, (uint8_t)v[0], v[1]);
        else
            epk_led_ring(c, v[1]);
        reply_letter(c, "l");
        break;
    case 'M':
        reply_letter(c, "m,0,0,0");
        break;
    case 'N':
        sensors8(c, "n", 0);
        break;
    case 'O':
        sensors8(c, "o", 1);
        break;
    case 'P':
        args(a, v, 2);
        epk_motors_set_steps(c, sat16(v[0]), sat16(v[1]));
        reply_letter(c, "p");
        break;
    case 'Q':
        v[0] = epk_motors_steps(c, 0);
        v[1] = epk_motors_steps(c, 1);
        reply_values(c, "q", v, 2);
        break;
    case 'R':
        reply_letter(c, "r");
        epk_request_reset(c);
        break;
    case 'S':
        epk_motors_set_speed(c, 0, 0);
        epk_led_ring(c, 0);
        reply_letter(c, "s");
        break;
    case 'T':
        reply_letter(c, "t");
        break;
    case 'U':
        reply_letter(c, "u,0,0,0");
        break;
    case 'V':
        reply_letter(c, "v,Version 1.1.0 epuck-mas sercom");
        epk_out_str(c, "HW version: ");
        epk_out_hex(c, hal_hw_version(c->port));
        epk_out_crlf(c);
        break;
    case '#':
        known = extension(c, line);
        break;
    default:
        known = 0;
        break;
    }
    if (known) {
        epk_wd_kick(c);
    } else {
        c->err.unknown++;
        reply_letter(c, "z,Command not found");
    }
    epk_out_commit(c);
}

void epk_ascii_line_too_long(epk_ctx *c)
{
    c->err.line_too_long++;
    reply_letter(c, "z,Line too long");
    epk_out_commit(c);
}
