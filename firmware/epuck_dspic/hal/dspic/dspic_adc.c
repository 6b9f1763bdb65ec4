/* dspic_adc.c: the 12-bit ADC scans AN5..AN15 (accelerometer, then the eight IR sensors) on
 * its own, back to back; its interrupt copies each completed scan into g_port.adc and
 * hal_adc_read returns the newest conversion of a channel. Nothing waits for a conversion.
 *
 * Timing: TAD = 10 Tcy (678 ns), 1 TAD sampling + 14 TAD conversion = 10.2 us a channel,
 * 112 us a scan. A value is at most two scans (224 us) old when the tick reads it; the core
 * reads an IR sensor lit 300 us after switching its LED on, so the lit reading was sampled
 * at least 76 us after the LED went on, and the ambient one before. A camera line that delays
 * the tick which switches the LED on shortens that (README: figures). */
#include "dspic_port.h"

#define SCAN_FIRST_AN 5u

void dspic_adc_init(void)
{
    uint8_t i;
    for (i = 0; i < ADC_CHANNELS; i++)
        g_port.adc[i] = 0;
    ADCON1 = 0;
    ADPCFG = 0x0003u;                   /* AN2-AN15 analog (mics, accelerometer, IR) */
    ADCSSL = (uint16_t)(0x07FFu << SCAN_FIRST_AN);                /* AN5..AN15 */
    ADCON2 = (uint16_t)(ADCON2_CSCNA | ((ADC_CHANNELS - 1u) << ADCON2_SMPI_SHIFT));
    ADCON3 = (uint16_t)((1u << 8) | 19u);  /* SAMC 1 TAD; ADCS 19: TAD = 10 Tcy */
    IPC2 = (uint16_t)((IPC2 & ~(7u << IPC2_ADIP_SHIFT)) | (IPL_ADC << IPC2_ADIP_SHIFT));
    IFS0 &= (uint16_t)~IRQ0_AD;
    IEC0 |= IRQ0_AD;
    /* integer results, auto-convert after sampling, sampling restarts by itself */
    ADCON1 = (uint16_t)(ADCON1_ADON | ADCON1_SSRC_AUTO | ADCON1_ASAM);
}

/* ISR context: eleven word copies. The next scan's first result lands in ADCBUF0 10 us
 * after this interrupt is raised; if the camera delays us past that, ADCBUF0 already holds
 * a newer conversion of the same channel, which is as good. */
EPK_ISR(_ADCInterrupt)
{
    uint8_t i;
    IFS0 &= (uint16_t)~IRQ0_AD;
    for (i = 0; i < ADC_CHANNELS; i++)
        g_port.adc[i] = (uint16_t)(ADCBUF(i) & 0x0FFFu);
    g_port.adc_scans++;
}

/* ISR context (the tick): a cached value, no conversion. */
uint16_t hal_adc_read(epk_port *p, uint8_t channel)
{
    if (channel < 8u)
        return p->adc[3u + channel];        /* IR i = AN(8 + i), scan slot 3 + i */
    if (channel >= EPK_ADC_ACC_X && channel <= EPK_ADC_ACC_Z)
        return p->adc[channel - EPK_ADC_ACC_X];
    return 0;
}
