/* test_camera.c: J window limits and fall-back, the -'I' header and pixel packing (row-major,
 * big-endian RGB565), and the frame request the camera sees. */
#include <string.h>
#include "t.h"
#include "harness.h"

static epuck_host_cam_req last_req;

/* A gradient: pixel (x, y) has red = x, green = y, blue = x + y (5/6/5 bits). */
static void gradient(void *user, const epuck_host_cam_req *r, uint8_t *d, size_t n)
{
    unsigned x, y;
    (void)user;
    last_req = *r;
    for (y = 0; y < r->height; y++)
        for (x = 0; x < r->width; x++) {
            size_t i = (size_t)y * r->width + x;
            if (r->mode) {
                unsigned v = ((x & 31u) << 11) | ((y & 63u) << 5) | ((x + y) & 31u);
                if (2 * i + 1 < n) {
                    d[2 * i] = (uint8_t)(v >> 8);
                    d[2 * i + 1] = (uint8_t)v;
                }
            } else if (i < n) {
                d[i] = (uint8_t)(x + 16 * y);
            }
        }
}

static const uint8_t *grab(epuck_host *h, size_t *n)
{
    r_send(h, "\xb7\x00", 2);
    return r_run_read(h, 20 * MS, n);
}

TEST(camera_rgb565_packing_and_order)
{
    epuck_host *h = r_boot();
    size_t n;
    const uint8_t *img;
    unsigned x = 5, y = 3, v;
    epuck_host_set_camera(h, gradient, 0);
    CHECK_ASCII(h, "J,1,8,6,4\r", "j\r\n");
    img = grab(h, &n);
    CHECK_INT(n, 3 + 8 * 6 * 2);
    CHECK(img[0] == 1 && img[1] == 8 && img[2] == 6);
    v = (unsigned)(img[3 + 2 * (y * 8 + x)] << 8) | img[3 + 2 * (y * 8 + x) + 1];
    CHECK_INT(v >> 11, x);                   /* RRRRRGGG GGGBBBBB, big-endian */
    CHECK_INT((v >> 5) & 63u, y);
    CHECK_INT(v & 31u, x + y);
    CHECK_INT(last_req.zoom, 4);
    CHECK_INT(last_req.x0, (640 - 32) / 2);
    CHECK_INT(last_req.y0, (480 - 24) / 2);
    epuck_host_free(h);
}

TEST(camera_grey_and_origin)
{
    epuck_host *h = r_boot();
    size_t n;
    const uint8_t *img;
    epuck_host_set_camera(h, gradient, 0);
    CHECK_ASCII(h, "J,0,16,4,2,600,472\r", "j\r\n");   /* touches the far corner */
    img = grab(h, &n);
    CHECK_INT(n, 3 + 64);
    CHECK(img[0] == 0 && img[1] == 16 && img[2] == 4);
    CHECK_INT(img[3 + 2 * 16 + 7], 7 + 32);
    CHECK_INT(last_req.x0, 600);
    CHECK_INT(last_req.y0, 472);
    epuck_host_free(h);
}

TEST(camera_limits_fall_back_to_default)
{
    static const char *const bad[] = {
        "J,1,48,37,8\r",        /* 3552 bytes > 3456 */
        "J,0,60,60,1\r",        /* 3600 > 3456 */
        "J,2,10,10,1\r",        /* mode */
        "J,0,10,10,3\r",        /* zoom */
        "J,0,0,10,1\r",         /* width */
        "J,0,100,70,8\r",       /* 800 x 560 outside the array */
        "J,0,10,10,1,631,0\r",  /* origin pushes it outside */
        "J,0,10,10,1,0,-5\r",
        "J\r",
    };
    unsigned i;
    for (i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        epuck_host *h = r_boot();
        CHECK_ASCII(h, "J,0,10,10,1\r", "j\r\n");
        CHECK_ASCII(h, bad[i], "j\r\n");
        CHECK_ASCII(h, "I\r", "i,1,40,40,8,3200\r\n");
        epuck_host_free(h);
    }
}

TEST(camera_largest_window_accepted)
{
    epuck_host *h = r_boot();
    size_t n;
    CHECK_ASCII(h, "J,1,48,36,8\r", "j\r\n");
    CHECK_ASCII(h, "I\r", "i,1,48,36,8,3456\r\n");
    (void)grab(h, &n);
    CHECK_INT(n, 3459);
    CHECK_ASCII(h, "J,0,640,5,1\r", "j\r\n");           /* wide grey: header width & 0xff */
    CHECK_ASCII(h, "I\r", "i,0,640,5,1,3200\r\n");
    epuck_host_free(h);
}

TEST(camera_default_pattern_mid_grey)
{
    epuck_host *h = r_boot();
    size_t n;
    const uint8_t *img = grab(h, &n);
    CHECK_INT(n, 3203);
    CHECK(img[3] == 0x84 && img[4] == 0x10 && img[3201] == 0x84 && img[3202] == 0x10);
    epuck_host_free(h);
}
