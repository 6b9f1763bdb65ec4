/* dspic_io.c: motor phase outputs, IR LED pulses, LEDs, selector, and the words of the data
 * EEPROM: hardware version and camera mounting. */
#include "dspic_port.h"

static const uint16_t ring_bit[8] = {
    1u << 6, 1u << 7, 1u << 9, 1u << 12, 1u << 10, 1u << 13, 1u << 14, 1u << 15
};

void dspic_io_init(void)
{
    LATA &= (uint16_t)~RING_LED_BITS;
    TRISA &= (uint16_t)~RING_LED_BITS;
    LATC &= (uint16_t)~(FRONT_LED_BIT | BODY_LED_BIT);
    TRISC &= (uint16_t)~(FRONT_LED_BIT | BODY_LED_BIT | CAM_RESET_BIT);
    TRISC |= CAM_HREF_BIT | CAM_VSYNC_BIT | CAM_PCLK_BIT;
    LATD &= 0xFF00u;                    /* coils off */
    TRISD = 0xFF00u;                    /* RD0-7 motor outputs, RD8-15 camera data in */
    LATF &= (uint16_t)~((1u << 7) | (1u << 8));
    TRISF &= (uint16_t)~((1u << 7) | (1u << 8));
    LATG &= (uint16_t)~3u;
    TRISG = (uint16_t)((TRISG & ~3u) | (0xFu << 6));
}

/* ISR context. */
void hal_motor_phase(epk_port *p, uint8_t side, uint8_t pattern)
{
    uint16_t shift = side ? 4u : 0u;
    (void)p;
    LATD = (uint16_t)((LATD & ~(0xFu << shift)) | ((uint16_t)(pattern & 0xFu) << shift));
}

/* ISR context. */
void hal_ir_led(epk_port *p, uint8_t pair, uint8_t on)
{
    (void)p;
    switch (pair) {
    case 0: LATF = on ? (uint16_t)(LATF | (1u << 7)) : (uint16_t)(LATF & ~(1u << 7)); break;
    case 1: LATF = on ? (uint16_t)(LATF | (1u << 8)) : (uint16_t)(LATF & ~(1u << 8)); break;
    case 2: LATG = on ? (uint16_t)(LATG | 1u) : (uint16_t)(LATG & ~1u); break;
    default: LATG = on ? (uint16_t)(LATG | 2u) : (uint16_t)(LATG & ~2u); break;
    }
}

void hal_leds(epk_port *p, uint16_t mask)
{
    uint16_t a = (uint16_t)(LATA & ~RING_LED_BITS), c;
    uint8_t i;
    (void)p;
    for (i = 0; i < 8; i++)
        if (mask & (1u << i))
            a |= ring_bit[i];
    LATA = a;
    c = (uint16_t)(LATC & ~(FRONT_LED_BIT | BODY_LED_BIT));
    if (mask & (1u << 8))
        c |= BODY_LED_BIT;
    if (mask & (1u << 9))
        c |= FRONT_LED_BIT;
    LATC = c;
}

uint8_t hal_selector(epk_port *p)
{
    (void)p;
    return (uint8_t)((PORTG >> 6) & 0xFu);
}

/* One word of program memory by table read (the data EEPROM sits at 0x7FF000-0x7FFFFE). */
static uint16_t prog_word(uint16_t page, uint16_t offset)
{
    uint16_t v = 0xFFFFu;
#ifdef __XC16__
    uint16_t saved = TBLPAG;
    TBLPAG = page;
    __asm__ volatile("tblrdl [%1], %0" : "=r"(v) : "r"(offset));
    TBLPAG = saved;
#elif defined(EPK_DSPIC_SIM)
    v = epk_sim_prog_word(page, offset);
#else
    (void)page;
    (void)offset;
#endif
    return v;
}

/* The last data-EEPROM word, program-space address 0x7FFFFE. */
uint16_t hal_hw_version(epk_port *p)
{
    (void)p;
    return prog_word(0x7Fu, 0xFFFEu);
}

/* Camera mounting: bits 15:14 of the word at 0x7FFFFE, as GCtronic's wiki documents them
 * (11 none, 01 turned 90 degrees, 10 turned -90 degrees). 00 is undocumented: read as upright.
 * The stock library reads the low two bits of the same word instead; see README. */
uint8_t hal_camera_orientation(epk_port *p)
{
    (void)p;
    switch ((prog_word(0x7Fu, 0xFFFEu) >> 14) & 3u) {
    case 1u: return EPK_CAM_TURNED_90;
    case 2u: return EPK_CAM_TURNED_270;
    default: return EPK_CAM_UPRIGHT;
    }
}
