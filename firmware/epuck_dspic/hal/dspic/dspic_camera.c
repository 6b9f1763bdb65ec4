/* dspic_camera.c: frame capture by interrupts. Timer5 counts VSYNC (T5CK) and interrupts on
 * the next frame start; it then arms Timer4, which counts HREF (T4CK) and interrupts on the
 * first kept line and on every kept line after it. The line interrupt reads the line's bytes
 * from RD8..RD15, one per PCLK rising edge, keeps the wanted ones and returns: its length is
 * one line's window (the widest default, 40 px RGB at zoom 8, is 160 bytes x CAM_BYTE_TCY =
 * 260 us). No DMA exists on the dsPIC30F, so that line is the one long interrupt; it runs at
 * IPL_CAMERA so nothing delays its start. */
#include "dspic_port.h"

#define PCLK_GUARD 64u                 /* polls of PCLK before a line counts as lost */
#define FRAME_TIMEOUT_TICKS 5000u      /* 0.5 s: a sensor that stopped gives a black frame */

static uint8_t cam_configured;
static volatile uint8_t cap_failed;

void dspic_camera_init(void)
{
    uint16_t d;
    T4CON = 0;
    T5CON = 0;
    IEC1 &= (uint16_t)~(IRQ1_T4 | IRQ1_T5);
    IPC5 = (uint16_t)((IPC5 & ~((7u << IPC5_T4IP_SHIFT) | (7u << IPC5_T5IP_SHIFT))) |
                      (IPL_CAMERA << IPC5_T4IP_SHIFT) | (IPL_CAMERA << IPC5_T5IP_SHIFT));
    LATC &= (uint16_t)~CAM_RESET_BIT;                 /* reset pulse */
    for (d = 0; d < 1000u; d++)
        __asm__ volatile("" ::: "memory");
    LATC |= CAM_RESET_BIT;
    dspic_i2c_init();
    g_port.cam_sensor = dspic_sensor_identify(&g_port.cam_id);
    g_port.cam_done = 1;
}

/* Command loop (the core never reconfigures while a frame is being captured). */
void hal_cam_configure(epk_port *p, const epk_cam_window *w)
{
    p->cam_win = *w;
    cam_configured = (uint8_t)(p->cam_sensor != CAM_NONE &&
                               dspic_sensor_configure(p->cam_sensor, w, &p->cap));
}

static void stop_capture(void)
{
    IEC1 &= (uint16_t)~(IRQ1_T4 | IRQ1_T5);
    T4CON = 0;
    T5CON = 0;
    IFS1 &= (uint16_t)~(IRQ1_T4 | IRQ1_T5);
}

void hal_cam_capture_start(epk_port *p, uint8_t *dst, uint16_t len)
{
    dspic_capture *c = &p->cap;
    stop_capture();
    c->dst = dst;
    c->len = len;
    c->pos = 0;
    c->rows_left = p->cam_win.height;
    c->started_tick = p->ticks;
    cap_failed = 0;
    p->cam_done = 0;
    if (!cam_configured) {
        cap_failed = 1;                 /* no camera: a black frame */
        p->cam_done = 1;
        return;
    }
    TMR5 = 0;
    PR5 = 0;                            /* interrupt on the next VSYNC edge */
    IEC1 |= IRQ1_T5;
    T5CON = (uint16_t)(TCON_TON | TCON_TCS);
}

/* ISR context, frame start: hand over to the line counter. */
EPK_ISR(_T5Interrupt)
{
    dspic_capture *c = &g_port.cap;
    T5CON = 0;
    IEC1 &= (uint16_t)~IRQ1_T5;
    IFS1 &= (uint16_t)~IRQ1_T5;
    TMR4 = 0;
    PR4 = (uint16_t)(c->first_line - 1u);
    IFS1 &= (uint16_t)~IRQ1_T4;
    IEC1 |= IRQ1_T4;
    T4CON = (uint16_t)(TCON_TON | TCON_TCS);
}

/* ISR context, a kept line has started: read it first, book-keeping after. */
EPK_ISR(_T4Interrupt)
{
    dspic_capture *c = &g_port.cap;
    uint8_t *d = c->dst + c->pos;
    uint16_t n = c->line_bytes;
    uint8_t bpp = c->bpp, group = (uint8_t)(c->bpp * (1u + c->skip_px)), g = 0;
    uint8_t lost = 0;
    while (n--) {
        uint16_t pins, guard = PCLK_GUARD;
        while (!((pins = PORTC) & CAM_PCLK_BIT))
            if (!--guard)
                break;
        if (!guard || !(pins & CAM_HREF_BIT)) {
            lost = 1;                   /* no pixel clock, or the line ended early */
            break;
        }
        if (g < bpp)
            *d++ = (uint8_t)(PORTD >> 8);
        if (++g == group)
            g = 0;
        guard = PCLK_GUARD;
        while ((PORTC & CAM_PCLK_BIT) && --guard)
            ;
    }
    IFS1 &= (uint16_t)~IRQ1_T4;
    PR4 = (uint16_t)(c->line_step - 1u);
    c->pos = (uint16_t)(d - c->dst);
    if (lost || --c->rows_left == 0 || c->pos >= c->len) {
        IEC1 &= (uint16_t)~IRQ1_T4;
        T4CON = 0;
        cap_failed = lost;
        g_port.cam_done = 1;
    }
}

/* Command loop: finishes a frame (black where nothing arrived) or gives up on a silent
 * sensor after FRAME_TIMEOUT_TICKS. */
uint8_t hal_cam_capture_done(epk_port *p)
{
    dspic_capture *c = &p->cap;
    if (!p->cam_done) {
        uint32_t waited;
        hal_irq_disable(p);
        waited = p->ticks - c->started_tick;
        hal_irq_enable(p);
        if (waited < FRAME_TIMEOUT_TICKS)
            return 0;
        stop_capture();
        cap_failed = 1;
        p->cam_done = 1;
    }
    if (cap_failed) {
        if (cam_configured)
            p->cam_sync_errors++;
        while (c->pos < c->len)
            c->dst[c->pos++] = 0;
        cap_failed = 0;
    }
    return 1;
}

