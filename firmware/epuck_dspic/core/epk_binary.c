/* epk_binary.c: binary-mode commands (serial.md §4): argument lengths, setters that act at
 * once, getters that append little-endian bytes to the batch reply. */
#include "epk_internal.h"

uint8_t epk_bin_args(uint8_t letter)
{
    switch (letter) {
    case 'D': case 'P': return 4;
    case 'L': return 2;
    case 'W': return 3;
    case 'x': case 's': return 2;
    case 'a': case 'A': case 'E': case 'I': case 'M': case 'N':
    case 'O': case 'Q': case 'u': case 'y':
        return 0;
    default:
        return 0xffu;
    }
}

static int16_t arg16(const epk_ctx *c, uint8_t i)
{
    return (int16_t)(uint16_t)(c->bin_args[i] | ((uint16_t)c->bin_args[i + 1] << 8));
}

static void put_u32le(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v & 0xffu);
    p[1] = (uint8_t)((v >> 8) & 0xffu);
    p[2] = (uint8_t)((v >> 16) & 0xffu);
    p[3] = (uint8_t)(v >> 24);
}

static void put_i16le(uint8_t *p, int16_t v)
{
    uint16_t u = (uint16_t)v;
    p[0] = (uint8_t)(u & 0xffu);
    p[1] = (uint8_t)(u >> 8);
}

static void float_le(uint8_t *p, float f)
{
    union { float f; uint32_t u; } x;
    x.f = f;
    put_u32le(p, x.u);
}

static void sensors8(epk_ctx *c, uint8_t ambient)
{
    uint8_t *p = epk_out_reserve(c, 16);
    uint8_t i;
    if (!p)
        return;
    for (i = 0; i < 8; i++)
        put_i16le(p + 2 * i, ambient ? (int16_t)epk_ambient(c, i) : epk_prox(c, i));
}

static void zeros(epk_ctx *c, uint16_t n)
{
    uint8_t *p = epk_out_reserve(c, n);
    uint16_t i;
    if (!p)
        return;
    for (i = 0; i < n; i++)
        p[i] = 0;
}

void epk_bin_exec(epk_ctx *c)
{
    uint8_t *p;
    uint8_t i;
    float sph[3];

    switch (c->bin_code) {
    case 'a':
        if ((p = epk_out_reserve(c, 6)) != 0)
            for (i = 0; i < 3; i++)
                put_i16le(p + 2 * i, (int16_t)epk_acc(c, i));
        break;
    case 'A':
        if ((p = epk_out_reserve(c, 12)) != 0) {
            epk_acc_spheric(c, sph);
            for (i = 0; i < 3; i++)
                float_le(p + 4 * i, sph[i]);
        }
        break;
    case 'D':
        epk_motors_set_speed(c, arg16(c, 0), arg16(c, 2));
        break;
    case 'E':
        if ((p = epk_out_reserve(c, 4)) != 0) {
            put_i16le(p, c->motor[0].commanded);
            put_i16le(p + 2, c->motor[1].commanded);
        }
        break;
    case 'I':
        epk_cam_capture(c);
        break;
    case 'L':
        if (c->bin_args[0] == 8)
            epk_led_set(c, 8, c->bin_args[1]);
        else if (c->bin_args[0] == 9)
            epk_led_set(c, 9, c->bin_args[1]);
        else if (c->bin_args[0] <= 7)
            epk_led_set(c, c->bin_args[0], c->bin_args[1]);
        else
            epk_led_ring(c, c->bin_args[1]);
        break;
    case 'M':
    case 'u':
        zeros(c, 6);
        break;
    case 'N':
        sensors8(c, 0);
        break;
    case 'O':
        sensors8(c, 1);
        break;
    case 'P':
        epk_motors_set_steps(c, arg16(c, 0), arg16(c, 2));
        break;
    case 'Q':
        if ((p = epk_out_reserve(c, 4)) != 0) {
            put_i16le(p, epk_motors_steps(c, 0));
            put_i16le(p + 2, epk_motors_steps(c, 1));
        }
        break;
    case 'W':
        break;                  /* no I2C extension fitted: arguments consumed */
    case 'x':
        epk_wd_set(c, (uint16_t)arg16(c, 0));
        break;
    case 's':
        if (c->bin_need == 2u && (c->bin_args[1] & EPK_ST_F_PACE)) {
            c->bin_need = 3u;           /* the budget byte follows (serial.md 9) */
            c->pstate = EPK_P_BIN_ARGS;
            return;
        }
        epk_stream_command(c, c->bin_args[0], c->bin_args[1],
                           c->bin_need == 3u ? c->bin_args[2] : 0xffu);
        break;
    case 'y':
        if ((p = epk_out_reserve(c, 6)) != 0) {
            put_i16le(p, (int16_t)c->wd_timeout_ms);
            put_u32le(p + 2, c->wd_trips);
        }
        break;
    default:
        return;
    }
    epk_wd_kick(c);
}
