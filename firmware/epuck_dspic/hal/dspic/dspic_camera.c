/* dspic_camera.c: the camera (PO3030K/PO6030K on I2C 0xDC, 8-bit parallel bus on RD8-15):
 * presence check by its id registers, and a polled capture that takes the window and the
 * subsampling from the sensor's full-array stream (VSYNC frames, HREF lines, PCLK bytes). */
#include "dspic_port.h"

#define I2C_GUARD 5000u
#define FRAME_GUARD 2000000UL

static epk_cam_window win;

static uint8_t i2c_wait(uint16_t bits)
{
    uint16_t guard = I2C_GUARD;
    while ((I2CCON & bits) && --guard)
        ;
    return (uint8_t)(guard != 0);
}

static uint8_t i2c_send(uint8_t b)
{
    uint16_t guard = I2C_GUARD;
    I2CTRN = b;
    while ((I2CSTAT & I2CSTAT_TRSTAT) && --guard)
        ;
    return (uint8_t)(guard && !(I2CSTAT & I2CSTAT_ACKSTAT));
}

/* One register read; 0 on a missing or silent device. */
static uint8_t cam_read(uint8_t reg, uint8_t *val)
{
    uint8_t ok;
    I2CCON |= I2CCON_SEN;
    ok = i2c_wait(I2CCON_SEN) && i2c_send(CAM_I2C_ADDR) && i2c_send(reg);
    I2CCON |= I2CCON_RSEN;
    ok = (uint8_t)(ok && i2c_wait(I2CCON_RSEN) && i2c_send(CAM_I2C_ADDR | 1u));
    if (ok) {
        I2CCON |= I2CCON_RCEN;
        ok = i2c_wait(I2CCON_RCEN);
        *val = (uint8_t)I2CRCV;
        I2CCON |= I2CCON_ACKDT | I2CCON_ACKEN;     /* NACK: last byte */
        ok = (uint8_t)(ok && i2c_wait(I2CCON_ACKEN));
    }
    I2CCON |= I2CCON_PEN;
    (void)i2c_wait(I2CCON_PEN);
    return ok;
}

void dspic_camera_init(void)
{
    uint8_t hi = 0, lo = 0;
    uint32_t d;
    LATC &= (uint16_t)~CAM_RESET_BIT;                 /* reset pulse */
    for (d = 0; d < 1000u; d++)
        __asm__ volatile("" ::: "memory");
    LATC |= CAM_RESET_BIT;
    I2CBRG = (uint16_t)(FCY / 100000UL - FCY / 1111111UL - 1u);   /* 100 kHz */
    I2CCON = I2CCON_I2CEN;
    g_port.cam_present = (uint8_t)(cam_read(0, &hi) && cam_read(1, &lo) &&
                                   (hi == 0x30u || hi == 0x60u || hi == 0x80u) && lo == 0x30u);
}

void hal_cam_configure(epk_port *p, const epk_cam_window *w)
{
    (void)p;
    win = *w;
}

static uint8_t wait_level(uint16_t bit, uint8_t high)
{
    uint32_t guard = FRAME_GUARD;
    while ((uint8_t)((PORTC & bit) != 0) != high)
        if (--guard == 0)
            return 0;
    return 1;
}

/* Blocking capture of one frame (the command loop waits for it anyway; interrupts go on). */
void hal_cam_capture_start(epk_port *p, uint8_t *dst, uint16_t len)
{
    uint16_t bpp = win.mode ? 2u : 1u;
    uint16_t line, col, out = 0;
    uint16_t y_end = (uint16_t)(win.y0 + win.height * win.zoom);
    uint16_t x_end = (uint16_t)(win.x0 + win.width * win.zoom);
    p->cam_done = 0;
    if (!p->cam_present || !wait_level(CAM_VSYNC_BIT, 1) || !wait_level(CAM_VSYNC_BIT, 0))
        goto blank;
    for (line = 0; line < y_end; line++) {
        uint8_t keep = (uint8_t)(line >= (uint16_t)win.y0 &&
                                 (line - (uint16_t)win.y0) % win.zoom == 0);
        if (!wait_level(CAM_HREF_BIT, 1))
            goto blank;
        for (col = 0; col < x_end; col++) {
            uint16_t b;
            uint8_t take = (uint8_t)(keep && col >= (uint16_t)win.x0 &&
                                     (col - (uint16_t)win.x0) % win.zoom == 0);
            for (b = 0; b < bpp; b++) {
                if (!wait_level(CAM_PCLK_BIT, 1))
                    goto blank;
                if (take && out < len)
                    dst[out++] = (uint8_t)(PORTD >> 8);
                if (!wait_level(CAM_PCLK_BIT, 0))
                    goto blank;
            }
        }
        if (!wait_level(CAM_HREF_BIT, 0))
            goto blank;
    }
blank:
    while (out < len)
        dst[out++] = 0;                 /* no camera or lost sync: a black frame */
    p->cam_done = 1;
}

uint8_t hal_cam_capture_done(epk_port *p)
{
    return p->cam_done;
}
