/* epk_sensors.c: IR proximity and accelerometer sampling (ISR: one sensor pair per 256 Hz
 * slot, ambient then lit), calibration by K, and the spherical accelerometer reading. */
#include <math.h>
#include "epk_internal.h"

#define SLOT_STEP 256u     /* slots per second; accumulator wraps at 10000 ticks */
#define LIT_DELAY 3u       /* ticks between switching the IR LED on and the lit reading */
#define ACC_CENTRE 2048

void epk_sensors_reset(epk_ctx *c)
{
    uint8_t i;
    c->ir_slot_acc = 0;
    c->ir_pair = 0;
    c->ir_countdown = 0;
    for (i = 0; i < 8; i++) {
        c->ambient[i] = 0;
        c->prox_raw[i] = 0;
        c->cal_mean[i] = 0;
        c->cal_count[i] = 0;
        c->cal_sum[i] = 0;
    }
    for (i = 0; i < 4; i++) {
        c->ir_seq[i] = 0;
        c->cal_seen[i] = 0;
        hal_ir_led(c->port, i, 0);
    }
    for (i = 0; i < 3; i++)
        c->acc_raw[i] = (uint16_t)ACC_CENTRE;
    c->cal_active = 0;
}

/* ISR context, every tick. */
void epk_sensors_isr(epk_ctx *c)
{
    uint8_t p = c->ir_pair;
    c->ir_slot_acc = (uint16_t)(c->ir_slot_acc + SLOT_STEP);
    if (c->ir_countdown) {
        if (--c->ir_countdown == 0) {
            uint16_t lit0 = hal_adc_read(c->port, (uint8_t)(EPK_ADC_IR0 + p));
            uint16_t lit1 = hal_adc_read(c->port, (uint8_t)((unsigned)EPK_ADC_IR0 + p + 4u));
            hal_ir_led(c->port, p, 0);
            c->prox_raw[p] = (int16_t)((int16_t)c->ambient[p] - (int16_t)lit0);
            c->prox_raw[p + 4] = (int16_t)((int16_t)c->ambient[p + 4] - (int16_t)lit1);
            c->ir_seq[p]++;
            c->ir_pair = (uint8_t)((p + 1u) & 3u);
        }
        return;
    }
    if (c->ir_slot_acc < 10000u)
        return;
    c->ir_slot_acc = (uint16_t)(c->ir_slot_acc - 10000u);
    c->ambient[p] = hal_adc_read(c->port, (uint8_t)(EPK_ADC_IR0 + p));
    c->ambient[p + 4] = hal_adc_read(c->port, (uint8_t)((unsigned)EPK_ADC_IR0 + p + 4u));
    c->acc_raw[0] = hal_adc_read(c->port, EPK_ADC_ACC_X);
    c->acc_raw[1] = hal_adc_read(c->port, EPK_ADC_ACC_Y);
    c->acc_raw[2] = hal_adc_read(c->port, EPK_ADC_ACC_Z);
    hal_ir_led(c->port, p, 1);
    c->ir_countdown = LIT_DELAY;
}

int16_t epk_prox(const epk_ctx *c, uint8_t i)
{
    int16_t v = (int16_t)(c->prox_raw[i] - c->cal_mean[i]);
    return v < 0 ? 0 : v;
}

uint16_t epk_ambient(const epk_ctx *c, uint8_t i)
{
    return c->ambient[i];
}

uint16_t epk_acc(const epk_ctx *c, uint8_t axis)
{
    return c->acc_raw[axis];
}

void epk_cal_start(epk_ctx *c)
{
    uint8_t i;
    for (i = 0; i < 8; i++) {
        c->cal_sum[i] = 0;
        c->cal_count[i] = 0;
    }
    for (i = 0; i < 4; i++)
        c->cal_seen[i] = c->ir_seq[i];
    c->cal_active = 1;
}

/* Command loop: collect fresh readings while K runs; finish with its second line. */
void epk_cal_poll(epk_ctx *c)
{
    uint8_t p, done = 1;
    if (!c->cal_active)
        return;
    for (p = 0; p < 4; p++) {
        uint8_t seq = c->ir_seq[p];
        if (seq != c->cal_seen[p]) {
            c->cal_seen[p] = seq;
            if (c->cal_count[p] < EPK_CAL_SAMPLES) {
                c->cal_sum[p] += c->prox_raw[p];
                c->cal_sum[p + 4] += c->prox_raw[p + 4];
                c->cal_count[p]++;
                c->cal_count[p + 4]++;
            }
        }
        if (c->cal_count[p] < EPK_CAL_SAMPLES)
            done = 0;
    }
    if (!done)
        return;
    for (p = 0; p < 8; p++)
        c->cal_mean[p] = (int16_t)(c->cal_sum[p] / (int32_t)EPK_CAL_SAMPLES);
    c->cal_active = 0;
    epk_out_str(c, "k, Calibration finished\r\n");
    epk_out_commit(c);
}

void epk_acc_spheric(const epk_ctx *c, float out[3])
{
    const float deg = 57.2957795f;
    float x = (float)((int16_t)c->acc_raw[0] - ACC_CENTRE);
    float y = (float)((int16_t)c->acc_raw[1] - ACC_CENTRE);
    float z = (float)((int16_t)c->acc_raw[2] - ACC_CENTRE);
    float a = sqrtf(x * x + y * y + z * z);
    out[0] = a;
    if (a == 0.0f) {
        out[1] = 0.0f;
        out[2] = 0.0f;
        return;
    }
    out[1] = atan2f(x, y) * deg + 180.0f;
    out[2] = 90.0f - atan2f(z, sqrtf(x * x + y * y)) * deg;
}
