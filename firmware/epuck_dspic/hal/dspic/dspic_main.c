/* dspic_main.c: the robot's entry point: one firmware context, peripheral set-up, the
 * 10 kHz tick interrupt and the command loop. Configuration words are not set here: the
 * e-puck bootloader keeps its own (XT_PLL8, watchdog off) and the uploader drops ours. */
#include "dspic_port.h"

epk_ctx g_epk;
struct epk_port g_port;

/* Timer1 interrupts every TICK_TCY; Timer2 runs free at Fcy as the tick's time base, so a
 * tick interrupt delayed by the camera's line interrupt runs the ticks it owes (step counts
 * stay exact; steps are late by at most the delay). */
void dspic_timer_init(void)
{
    T2CON = 0;
    TMR2 = 0;
    PR2 = 0xFFFFu;
    T1CON = 0;
    TMR1 = 0;
    PR1 = (uint16_t)(TICK_TCY - 1u);
    IPC0 = (uint16_t)((IPC0 & ~(7u << IPC0_T1IP_SHIFT)) | (IPL_TICK << IPC0_T1IP_SHIFT));
    IFS0 &= (uint16_t)~IRQ0_T1;
    IEC0 |= IRQ0_T1;
    g_port.tick_due = TICK_TCY;
    T2CON = TCON_TON;                        /* internal clock, prescaler 1 */
    T1CON = TCON_TON;                        /* started together: TMR1 = TMR2 (+1) */
}

/* ISR context: every tick that is due (motors, IR/accelerometer from the ADC cache, the
 * watchdog timer). No ADC conversion is waited for here: see dspic_adc.c. */
EPK_ISR(_T1Interrupt)
{
    uint16_t now, n = 0;
    IFS0 &= (uint16_t)~IRQ0_T1;
    now = TMR2;
    while ((int16_t)(now - g_port.tick_due) >= 0) {
        if (n == TICK_CATCH_UP_MAX) {        /* a very long stall: resynchronise */
            g_port.ticks_dropped += (uint16_t)(now - g_port.tick_due) / TICK_TCY + 1u;
            g_port.tick_due = (uint16_t)(now + TICK_TCY);
            break;
        }
        g_port.tick_due = (uint16_t)(g_port.tick_due + TICK_TCY);
        g_port.ticks++;
        epk_isr_tick(&g_epk);
        n++;
    }
}

/* Masks the interrupts that share state with the core (tick, UART, ADC), not the camera's:
 * its latency must stay fixed, and it touches only the capture buffer and g_port.cap. */
void hal_irq_disable(epk_port *p)
{
    uint16_t sr = SR;
    p->saved_ipl = (uint16_t)(sr & SR_IPL_MASK);
    if (p->saved_ipl < (IPL_MASKED << 5))
        SR = (uint16_t)((sr & ~SR_IPL_MASK) | (IPL_MASKED << 5));
}

void hal_irq_enable(epk_port *p)
{
    SR = (uint16_t)((SR & ~SR_IPL_MASK) | p->saved_ipl);
}

void hal_reset(epk_port *p)
{
    (void)p;
#ifdef __XC16__
    __asm__ volatile("reset");
#elif defined(EPK_DSPIC_SIM)
    epk_sim_cpu_reset();                     /* the harness restarts the port */
    return;
#endif
    for (;;) {
    }
}

void dspic_boot(void)
{
    dspic_io_init();
    dspic_adc_init();
    dspic_uart_init();
    dspic_camera_init();
    epk_init(&g_epk, &g_port);
    epk_power_on(&g_epk);
    dspic_timer_init();
}

#ifndef EPK_DSPIC_SIM
int main(void)
{
    if (RCON & RCON_POR) {                   /* one extra reset after power-on, as stock */
        RCON &= (uint16_t)~RCON_POR;
        hal_reset(&g_port);
    }
    dspic_boot();
    for (;;)
        epk_poll(&g_epk);
}
#endif
