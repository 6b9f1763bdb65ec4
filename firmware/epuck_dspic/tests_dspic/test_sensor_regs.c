/* test_sensor_regs.c: the register writes the dsPIC port makes on each sensor, checked
 * against the sensor tables of shared/reference/epuck-camera.md, at boot (default window:
 * RGB565 40 x 40, zoom 8, origin 160,80) and after a J. */
#include <string.h>
#include "t.h"
#include "dsim.h"

typedef struct {
    uint8_t bank, reg, val;
} w3;

static int same_writes(const w3 *want, size_t n)
{
    size_t got_n, i;
    const sim_i2c_write *got = sim_i2c_log(&got_n);
    for (i = 0; i < n || i < got_n; i++) {
        if (i >= n || i >= got_n || got[i].bank != want[i].bank || got[i].reg != want[i].reg ||
            got[i].val != want[i].val) {
            t_fail(__FILE__, __LINE__, "write %zu: got %s%02x:%02x=%02x, want %s%02x:%02x=%02x",
                   i, i < got_n ? "" : "(none) ", i < got_n ? got[i].bank : 0,
                   i < got_n ? got[i].reg : 0, i < got_n ? got[i].val : 0,
                   i < n ? "" : "(none) ", i < n ? want[i].bank : 0, i < n ? want[i].reg : 0,
                   i < n ? want[i].val : 0);
            return 0;
        }
    }
    return 1;
}

TEST(po3030k_boot_writes_window_subsampling_colour_and_speed)
{
    static const w3 want[] = {
        {0, 0x08, 0x00}, {0, 0x09, 0xA0},   /* X1 160 */
        {0, 0x0A, 0x00}, {0, 0x0B, 0x50},   /* Y1 80 */
        {0, 0x0C, 0x01}, {0, 0x0D, 0xE0},   /* X2 480 */
        {0, 0x0E, 0x01}, {0, 0x0F, 0x90},   /* Y2 400 */
        {0, 0x20, 0x33},                    /* QQVGA */
        {0, 0x4E, 0x08},                    /* RGB565 */
        {0, 0x1D, 11},                      /* speed */
    };
    d_boot(SIM_PO3030K);
    CHECK_INT(g_port.cam_sensor, CAM_PO3030K);
    CHECK_INT(g_port.cam_id, 0x3030);
    CHECK(same_writes(want, sizeof want / sizeof want[0]));
}

TEST(po3030k_j_grey_zoom2_writes_qvga_and_grey)
{
    static const w3 want[] = {
        {0, 0x08, 0x01}, {0, 0x09, 0x2C},   /* X1 300 */
        {0, 0x0A, 0x00}, {0, 0x0B, 0xE6},   /* Y1 230 */
        {0, 0x0C, 0x01}, {0, 0x0D, 0x54},   /* X2 340 */
        {0, 0x0E, 0x00}, {0, 0x0F, 0xFA},   /* Y2 250 */
        {0, 0x20, 0x11},                    /* QVGA */
        {0, 0x4E, 0x0C},                    /* grey */
        {0, 0x1D, 11},
    };
    d_boot(SIM_PO3030K);
    sim_i2c_log_clear();
    CHECK(strcmp(d_ascii("J,0,20,10,2\r", 30), "j\r\n") == 0);
    CHECK(same_writes(want, sizeof want / sizeof want[0]));
}

TEST(po6030k_boot_selects_banks_and_writes_x_start_scale_colour_clock)
{
    static const w3 want[] = {
        {0, 0x03, 0x00}, {0, 0x91, 0x50},   /* bank A; speed */
        {0, 0x03, 0x01},                    /* bank B */
        {1, 0x50, 0x00}, {1, 0x51, 0xA0},   /* X start 160 */
        {1, 0x80, 0x80}, {1, 0x81, 0x80},   /* scale X, Y: QQVGA */
        {1, 0x38, 0x08},                    /* RGB565 */
        {1, 0x68, 5},                       /* pixel-clock divider */
    };
    d_boot(SIM_PO6030K);
    CHECK_INT(g_port.cam_sensor, CAM_PO6030K);
    CHECK(same_writes(want, sizeof want / sizeof want[0]));
}

TEST(po6030k_j_grey_zoom1_writes_vga_and_grey)
{
    static const w3 want[] = {
        {1, 0x03, 0x00}, {0, 0x91, 0x50}, {0, 0x03, 0x01},   /* boot left bank B selected */
        {1, 0x50, 0x01}, {1, 0x51, 0x30},   /* X start 304 */
        {1, 0x80, 0x20}, {1, 0x81, 0x20},   /* VGA */
        {1, 0x38, 0x0D},                    /* grey */
        {1, 0x68, 5},
    };
    d_boot(SIM_PO6030K);
    sim_i2c_log_clear();
    CHECK(strcmp(d_ascii("J,0,32,24,1\r", 30), "j\r\n") == 0);
    CHECK(same_writes(want, sizeof want / sizeof want[0]));
}

TEST(po8030d_boot_writes_x_window_with_array_origin_scale_colour_clocks)
{
    static const w3 want[] = {
        {0, 0x03, 0x00},
        {0, 0x08, 0x00}, {0, 0x09, 0xE4},   /* X start 160 + 68 */
        {0, 0x0C, 0x02}, {0, 0x0D, 0x24},   /* X stop 548 */
        {0, 0x6A, 1},                       /* clock divider */
        {0, 0x03, 0x01},
        {1, 0x93, 0x80}, {1, 0x94, 0x80},   /* scale X, Y */
        {1, 0x4E, 0x30},                    /* RGB565 */
        {1, 0xB7, 5},                       /* pixel-clock divider */
    };
    d_boot(SIM_PO8030D);
    CHECK_INT(g_port.cam_sensor, CAM_PO8030D);
    CHECK_INT(g_port.cam_id, 0x8030);
    CHECK(same_writes(want, sizeof want / sizeof want[0]));
}

TEST(po8030d_j_grey_zoom4_writes_qqvga_and_grey)
{
    static const w3 want[] = {
        {1, 0x03, 0x00},                    /* boot left bank B selected */
        {0, 0x08, 0x00}, {0, 0x09, 0xE4},   /* X start (640 - 320) / 2 + 68 */
        {0, 0x0C, 0x02}, {0, 0x0D, 0x24},
        {0, 0x6A, 1},
        {0, 0x03, 0x01},
        {1, 0x93, 0x80}, {1, 0x94, 0x80},
        {1, 0x4E, 0x43},                    /* grey */
        {1, 0xB7, 5},
    };
    d_boot(SIM_PO8030D);
    sim_i2c_log_clear();
    CHECK(strcmp(d_ascii("J,0,80,40,4\r", 30), "j\r\n") == 0);
    CHECK(same_writes(want, sizeof want / sizeof want[0]));
}

TEST(no_sensor_is_identified_as_none_and_nothing_is_written)
{
    size_t n;
    d_boot(SIM_CAM_NONE);
    CHECK_INT(g_port.cam_sensor, CAM_NONE);
    CHECK_INT(g_port.cam_id, 0);
    (void)sim_i2c_log(&n);
    CHECK_INT(n, 0);
}

TEST(clock_settings_give_the_byte_period_the_capture_needs)
{
    int k;
    for (k = SIM_PO3030K; k <= SIM_PO8030D; k++) {
        d_boot(k);
        CHECK_INT(sim_sensor_byte_tcy(), 24);
    }
}
