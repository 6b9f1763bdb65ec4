/* test_capture.c: a frame the dsPIC port captures by its VSYNC / HREF interrupts equals the
 * simulated sensor's pixels, through the protocol (-'I'), for each sensor and the sensors'
 * sub-sampling modes with and without the capture's own skipping (zoom 8). */
#include <string.h>
#include "t.h"
#include "dsim.h"

static const uint8_t req_image[] = {0xB7, 0x00};

/* -'I' and compare the reply with the scene; `j` (may be NULL) sets the window first. */
static int image_matches(int sensor, const char *j)
{
    size_t n;
    const uint8_t *r;
    const epk_cam_window *w = &g_port.cam_win;
    long bad;
    d_boot(sensor);
    if (j && strcmp(d_ascii(j, 30), "j\r\n") != 0) {
        t_fail(__FILE__, __LINE__, "%s not accepted", j);
        return 0;
    }
    r = d_exchange(req_image, sizeof req_image, 600, &n);
    if (n != 3u + w->size) {
        t_fail(__FILE__, __LINE__, "reply %zu bytes, want %u", n, 3u + w->size);
        return 0;
    }
    if (r[0] != w->mode || r[1] != (w->width & 0xFF) || r[2] != (w->height & 0xFF)) {
        t_fail(__FILE__, __LINE__, "header %u %u %u", r[0], r[1], r[2]);
        return 0;
    }
    bad = d_frame_mismatch(r + 3, w);
    if (bad >= 0) {
        t_fail(__FILE__, __LINE__, "pixel byte %ld differs (row %ld)", bad,
               bad / (long)(w->width * (w->mode ? 2 : 1)));
        return 0;
    }
    if (g_port.cam_sync_errors != 0) {
        t_fail(__FILE__, __LINE__, "%u sync errors", (unsigned)g_port.cam_sync_errors);
        return 0;
    }
    return 1;
}

TEST(po3030k_default_rgb_zoom8_frame_equals_sensor_pixels) { CHECK(image_matches(SIM_PO3030K, NULL)); }
TEST(po3030k_grey_zoom2_frame_equals_sensor_pixels) { CHECK(image_matches(SIM_PO3030K, "J,0,20,10,2\r")); }
TEST(po3030k_rgb_zoom1_off_centre_frame_equals_sensor_pixels) { CHECK(image_matches(SIM_PO3030K, "J,1,24,20,1,13,301\r")); }
TEST(po6030k_default_rgb_zoom8_frame_equals_sensor_pixels) { CHECK(image_matches(SIM_PO6030K, NULL)); }
TEST(po6030k_grey_zoom1_frame_equals_sensor_pixels) { CHECK(image_matches(SIM_PO6030K, "J,0,32,24,1\r")); }
TEST(po6030k_grey_zoom8_frame_equals_sensor_pixels) { CHECK(image_matches(SIM_PO6030K, "J,0,40,30,8\r")); }
TEST(po8030d_default_rgb_zoom8_frame_equals_sensor_pixels) { CHECK(image_matches(SIM_PO8030D, NULL)); }
TEST(po8030d_grey_zoom4_frame_equals_sensor_pixels) { CHECK(image_matches(SIM_PO8030D, "J,0,80,40,4\r")); }
TEST(po8030d_rgb_zoom2_frame_equals_sensor_pixels) { CHECK(image_matches(SIM_PO8030D, "J,1,30,20,2\r")); }

TEST(without_a_sensor_the_image_is_black_and_the_link_goes_on)
{
    size_t n, i;
    const uint8_t *r;
    d_boot(SIM_CAM_NONE);
    r = d_exchange(req_image, sizeof req_image, 400, &n);
    CHECK_INT(n, 3 + 3200);
    for (i = 3; i < n; i++)
        CHECK_INT(r[i], 0);
    CHECK(strcmp(d_ascii("V\r", 30), "") != 0);
}

TEST(camera_line_interrupt_is_one_line_long_and_the_frame_interrupt_is_short)
{
    size_t n;
    d_boot(SIM_PO6030K);
    (void)d_exchange(req_image, sizeof req_image, 600, &n);
    CHECK_INT(sim_stats()->count[SIM_IRQ_T4], 40);
    CHECK_INT(sim_stats()->count[SIM_IRQ_T5], 1);
    /* 40 px x 2 bytes x 2 (zoom 8 skips every other pixel) x 24 Tcy, plus entry and exit */
    CHECK(sim_stats()->max_tcy[SIM_IRQ_T4] <= 160u * 24u + 100u);
    CHECK(sim_stats()->max_tcy[SIM_IRQ_T5] <= 100u);
}
