/* dspic_main.c: the robot's entry point: one firmware context, peripheral set-up, the
 * 10 kHz tick interrupt and the command loop. Configuration words are not set here: the
 * e-puck bootloader keeps its own (XT_PLL8, watchdog off) and the uploader drops ours. */
#include "dspic_port.h"

epk_ctx g_epk;
struct epk_port g_port;

void dspic_timer_init(void)
{
    T1CON = 0;
    TMR1 = 0;
    PR1 = (uint16_t)(FCY / TICK_HZ - 1u);   /* 1474: 9997 Hz, 0.03 % slow */
    IPC0 = (uint16_t)((IPC0 & ~(7u << IPC0_T1IP_SHIFT)) | (4u << IPC0_T1IP_SHIFT));
    IFS0 &= (uint16_t)~IRQ0_T1;
    IEC0 |= IRQ0_T1;
    T1CON = TCON_TON;                        /* internal clock, prescaler 1 */
}

/* ISR context: motors, IR/accelerometer sampling and the watchdog timer. */
EPK_ISR(_T1Interrupt)
{
    IFS0 &= (uint16_t)~IRQ0_T1;
    epk_isr_tick(&g_epk);
}

void hal_irq_disable(epk_port *p)
{
    p->saved_ipl = (uint16_t)(SR & SR_IPL_MASK);
    SR |= SR_IPL_MASK;                       /* IPL 7: every peripheral interrupt masked */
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
#endif
    for (;;) {
    }
}

int main(void)
{
    if (RCON & RCON_POR) {                   /* one extra reset after power-on, as stock */
        RCON &= (uint16_t)~RCON_POR;
        hal_reset(&g_port);
    }
    dspic_io_init();
    dspic_uart_init();
    dspic_camera_init();
    epk_init(&g_epk, &g_port);
    epk_power_on(&g_epk);
    dspic_timer_init();
    for (;;)
        epk_poll(&g_epk);
}
