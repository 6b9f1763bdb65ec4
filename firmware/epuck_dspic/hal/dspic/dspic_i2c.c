/* dspic_i2c.c: the I2C master that talks to the camera (SCCB-like: one register per
 * transaction). Command-loop context only; every wait is bounded, so a missing or stuck
 * device gives a failed transfer, never a hang. */
#include "dspic_port.h"

#define I2C_GUARD 20000u               /* polls; one byte at 100 kHz is about 90 us */

void dspic_i2c_init(void)
{
    I2CCON = 0;
    I2CBRG = (uint16_t)(FCY / 100000UL - FCY / 1111111UL - 1u);   /* 100 kHz: 133 */
    I2CCON = I2CCON_I2CEN;
}

static uint8_t wait_clear(uint16_t bits)
{
    uint16_t guard = I2C_GUARD;
    while ((I2CCON & bits) && --guard)
        ;
    return (uint8_t)(guard != 0);
}

/* Sends one byte; 1 when the device acknowledged it. */
static uint8_t send(uint8_t b)
{
    uint16_t guard = I2C_GUARD;
    I2CTRN = b;
    while ((I2CSTAT & I2CSTAT_TRSTAT) && --guard)
        ;
    return (uint8_t)(guard && !(I2CSTAT & I2CSTAT_ACKSTAT));
}

static uint8_t start(uint16_t bit)
{
    I2CCON |= bit;
    return wait_clear(bit);
}

static void stop(void)
{
    I2CCON |= I2CCON_PEN;
    (void)wait_clear(I2CCON_PEN);
}

uint8_t dspic_i2c_write(uint8_t addr, uint8_t reg, uint8_t val)
{
    uint8_t ok = (uint8_t)(start(I2CCON_SEN) && send(addr) && send(reg) && send(val));
    stop();
    return ok;
}

uint8_t dspic_i2c_read(uint8_t addr, uint8_t reg, uint8_t *val)
{
    uint8_t ok = (uint8_t)(start(I2CCON_SEN) && send(addr) && send(reg) &&
                           start(I2CCON_RSEN) && send((uint8_t)(addr | 1u)));
    if (ok) {
        I2CCON |= I2CCON_RCEN;
        ok = wait_clear(I2CCON_RCEN);
        *val = (uint8_t)I2CRCV;
        I2CCON |= I2CCON_ACKDT | I2CCON_ACKEN;     /* NACK: the only byte */
        ok = (uint8_t)(ok && wait_clear(I2CCON_ACKEN));
    }
    stop();
    return ok;
}
