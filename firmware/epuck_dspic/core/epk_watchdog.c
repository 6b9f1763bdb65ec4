/* epk_watchdog.c: the command watchdog extension (serial.md §5.3): stop the motors when no
 * valid command arrived for the configured time, and count it. */
#include "epk_internal.h"

void epk_wd_reset(epk_ctx *c)
{
    c->wd_trips = 0;
    c->wd_ticks = 0;
    c->wd_kick = 0;
    c->wd_fire = 0;
    epk_wd_set(c, EPK_WD_DEFAULT_MS);
}

void epk_wd_kick(epk_ctx *c)
{
    c->wd_kick = 1;
}

void epk_wd_set(epk_ctx *c, uint16_t ms)
{
    c->wd_timeout_ms = ms;
    hal_irq_disable(c->port);   /* 32-bit values shared with the ISR */
    c->wd_limit = (uint32_t)ms * 10u;
    c->wd_ticks = 0;
    hal_irq_enable(c->port);
}

/* ISR context, every tick. */
void epk_wd_isr(epk_ctx *c)
{
    if (c->wd_kick) {
        c->wd_kick = 0;
        c->wd_ticks = 0;
        return;
    }
    if (c->wd_limit == 0 || c->wd_ticks >= c->wd_limit)
        return;
    if (++c->wd_ticks >= c->wd_limit)
        c->wd_fire = 1;
}

void epk_wd_poll(epk_ctx *c)
{
    if (!c->wd_fire)
        return;
    c->wd_fire = 0;
    if (c->motor[0].speed != 0 || c->motor[1].speed != 0) {
        epk_motors_set_speed(c, 0, 0);
        c->wd_trips++;
    }
}
