/* epk_motors.c: stepper motors: speed clamp, the step agenda (one step every 10000/|speed|
 * ticks on average, remainder carried), the four-phase sequence and 16-bit step counters. */
#include "epk_internal.h"

static const uint8_t phase_seq[4] = EPK_PHASE_SEQ_INIT;

static int16_t clamp(int16_t v)
{
    return v > EPK_SPEED_MAX ? EPK_SPEED_MAX : (v < -EPK_SPEED_MAX ? -EPK_SPEED_MAX : v);
}

void epk_motors_reset(epk_ctx *c)
{
    uint8_t s;
    for (s = 0; s < 2; s++) {
        epk_motor *m = &c->motor[s];
        m->speed = 0;
        m->commanded = 0;
        m->acc = 0;
        m->phase &= 3u;         /* kept across reboots: the rotor stays where it is */
        m->energized = 0;
        m->steps = 0;
        hal_motor_phase(c->port, s, 0);
    }
}

void epk_motors_set_speed(epk_ctx *c, int16_t left, int16_t right)
{
    c->motor[0].commanded = left;
    c->motor[1].commanded = right;
    c->motor[0].speed = clamp(left);   /* 16-bit stores: atomic on the dsPIC */
    c->motor[1].speed = clamp(right);
}

void epk_motors_set_steps(epk_ctx *c, int16_t left, int16_t right)
{
    hal_irq_disable(c->port);          /* the ISR increments the counters */
    c->motor[0].steps = (uint16_t)left;
    c->motor[1].steps = (uint16_t)right;
    hal_irq_enable(c->port);
}

int16_t epk_motors_steps(epk_ctx *c, uint8_t side)
{
    return (int16_t)c->motor[side].steps;
}

/* ISR context, every tick. */
void epk_motors_isr(epk_ctx *c)
{
    uint8_t s;
    for (s = 0; s < 2; s++) {
        epk_motor *m = &c->motor[s];
        int16_t v = m->speed;
        uint8_t forward;
        if (v == 0) {
            if (m->energized) {        /* stopped: coils off, as the stock library */
                hal_motor_phase(c->port, s, 0);
                m->energized = 0;
            }
            m->acc = 0;
            continue;
        }
        m->acc = (uint16_t)(m->acc + (uint16_t)(v < 0 ? -v : v));
        if (m->acc < 10000u)
            continue;
        m->acc = (uint16_t)(m->acc - 10000u);
        forward = (uint8_t)(v > 0);
        /* left forward walks the sequence up, right forward walks it down */
        if (forward == (uint8_t)(s == 0))
            m->phase = (uint8_t)((m->phase + 1u) & 3u);
        else
            m->phase = (uint8_t)((m->phase + 3u) & 3u);
        m->steps = (uint16_t)(m->steps + (forward ? 1u : 0xffffu));
        m->energized = 1;
        hal_motor_phase(c->port, s, phase_seq[m->phase]);
    }
}
