/* dspic_sensor.c: camera identification and set-up for the three sensors fitted to the
 * e-puck 1 (facts: shared/reference/epuck-camera.md). The sensor sub-samples by 1, 2 or 4
 * (VGA, QVGA, QQVGA); zoom 8 is sub-sampling 4 plus every other pixel and line skipped by
 * the capture. The sensor's X window starts at the wanted column, so a kept line begins with
 * the first wanted pixel; the rows are counted by the capture (only the PO3030K has a Y
 * window we set).
 *
 * Values that the reference does not give, and that must be checked on a robot, are marked
 * GUESS: the bank numbers, the PO3030K/PO6030K array origins, the PO8030D scale codes and
 * what the clock registers do to the pixel clock. CAM_BYTE_TCY is the byte period these
 * clock settings are meant to give; the capture loop needs at least that much time a byte. */
#include "dspic_port.h"

#define REG_BANK 0x03u
#define BANK_A 0x00u                   /* GUESS: bank A = 0, bank B = 1 */
#define BANK_B 0x01u
#define FLAT 0xFFu                     /* PO3030K: no banks */

typedef struct {
    int16_t origin_x, origin_y;        /* register coordinates of the array's first pixel */
} origin;

static const origin origins[4] = {
    {0, 0},
    {0, 0},                            /* PO3030K: GUESS */
    {0, 0},                            /* PO6030K: GUESS */
    {68, 4},                           /* PO8030D: stock library ARRAY_ORIGINE_X/Y */
};

static uint8_t bank_now;
static uint8_t write_ok;

static void wr(uint8_t bank, uint8_t reg, uint8_t val)
{
    if (bank != FLAT && bank != bank_now) {
        write_ok = (uint8_t)(write_ok & dspic_i2c_write(CAM_I2C_ADDR, REG_BANK, bank));
        bank_now = bank;
    }
    write_ok = (uint8_t)(write_ok & dspic_i2c_write(CAM_I2C_ADDR, reg, val));
}

static void wr16(uint8_t bank, uint8_t reg_hi, uint16_t v)
{
    wr(bank, reg_hi, (uint8_t)(v >> 8));
    wr(bank, (uint8_t)(reg_hi + 1u), (uint8_t)(v & 0xFFu));
}

uint8_t dspic_sensor_identify(uint16_t *id)
{
    uint8_t hi = 0, lo = 0;
    *id = 0;
    if (!dspic_i2c_read(CAM_I2C_ADDR, 0x00u, &hi) || !dspic_i2c_read(CAM_I2C_ADDR, 0x01u, &lo))
        return CAM_NONE;
    *id = (uint16_t)((uint16_t)hi << 8 | lo);
    switch (*id) {
    case 0x3030u: return CAM_PO3030K;
    case 0x6030u: return CAM_PO6030K;
    case 0x8030u: return CAM_PO8030D;
    default: return CAM_NONE;
    }
}

/* Sub-sampling code per sensor, index 0 = VGA (1), 1 = QVGA (2), 2 = QQVGA (4). */
static const uint8_t po3030k_sub[3] = {0x44u, 0x11u, 0x33u};
static const uint8_t po6030k_scale[3] = {0x20u, 0x40u, 0x80u};
static const uint8_t po8030d_scale[3] = {0x20u, 0x40u, 0x80u};   /* GUESS: as the PO6030K */

uint8_t dspic_sensor_configure(uint8_t sensor, const epk_cam_window *w, dspic_capture *cap)
{
    uint16_t sub = w->zoom >= 4u ? 4u : w->zoom;          /* the sensor's part of the zoom */
    uint8_t si = (uint8_t)(sub == 1u ? 0u : (sub == 2u ? 1u : 2u));
    uint16_t k = (uint16_t)(w->zoom / sub);               /* the capture's part: 1 or 2 */
    uint8_t rgb = (uint8_t)(w->mode != 0u);
    const origin *o = &origins[sensor < 4u ? sensor : 0u];
    uint16_t x = (uint16_t)(w->x0 + o->origin_x);
    uint16_t y = (uint16_t)(w->y0 + o->origin_y);
    uint16_t span_x = (uint16_t)(w->width * w->zoom), span_y = (uint16_t)(w->height * w->zoom);

    cap->bpp = (uint8_t)(rgb ? 2u : 1u);
    cap->skip_px = (uint8_t)(k - 1u);
    cap->line_bytes = (uint16_t)(w->width * k * cap->bpp);
    cap->line_step = k;
    /* Without a Y window the frame starts at register row 0: skip to the window (rounded
     * down to the sub-sampling grid). */
    cap->first_line = (uint16_t)(sensor == CAM_PO3030K ? 1u : y / sub + 1u);
    bank_now = 0xFEu;                                     /* unknown: select before writing */
    write_ok = 1;
    switch (sensor) {
    case CAM_PO3030K:
        wr16(FLAT, 0x08u, x);                             /* X1 */
        wr16(FLAT, 0x0Au, y);                             /* Y1 */
        wr16(FLAT, 0x0Cu, (uint16_t)(x + span_x));        /* X2 */
        wr16(FLAT, 0x0Eu, (uint16_t)(y + span_y));        /* Y2 */
        wr(FLAT, 0x20u, po3030k_sub[si]);
        wr(FLAT, 0x4Eu, rgb ? 0x08u : 0x0Cu);             /* RGB565 / grey */
        wr(FLAT, 0x1Du, 11u);                             /* speed: GUESS for CAM_BYTE_TCY */
        break;
    case CAM_PO6030K:
        wr(BANK_A, 0x91u, 0x50u);                         /* speed: GUESS for CAM_BYTE_TCY */
        wr16(BANK_B, 0x50u, x);                           /* X start */
        wr(BANK_B, 0x80u, po6030k_scale[si]);             /* scale X */
        wr(BANK_B, 0x81u, po6030k_scale[si]);             /* scale Y */
        wr(BANK_B, 0x38u, rgb ? 0x08u : 0x0Du);           /* RGB565 / grey */
        wr(BANK_B, 0x68u, 5u);                            /* pixel-clock divider: GUESS */
        break;
    case CAM_PO8030D:
        wr16(BANK_A, 0x08u, x);                           /* X start */
        wr16(BANK_A, 0x0Cu, (uint16_t)(x + span_x));      /* X stop */
        wr(BANK_A, 0x6Au, 1u);                            /* clock divider: GUESS */
        wr(BANK_B, 0x93u, po8030d_scale[si]);             /* scale X */
        wr(BANK_B, 0x94u, po8030d_scale[si]);             /* scale Y */
        wr(BANK_B, 0x4Eu, rgb ? 0x30u : 0x43u);           /* RGB565 / grey */
        wr(BANK_B, 0xB7u, 5u);                            /* pixel-clock divider: GUESS */
        break;
    default:
        return 0;
    }
    return write_ok;
}
