/* epk_camera.c: the camera window (J, I: stock size limit with fall-back to the boot default,
 * window checks) and -'I' capture into the reply buffer behind its 3-byte header. */
#include "epk_internal.h"

#define ARRAY_W 640
#define ARRAY_H 480

static void apply(epk_ctx *c, uint8_t mode, uint16_t w, uint16_t h, uint16_t zoom,
                  int16_t x0, int16_t y0)
{
    c->cam.mode = mode;
    c->cam.width = w;
    c->cam.height = h;
    c->cam.zoom = zoom;
    c->cam.x0 = x0;
    c->cam.y0 = y0;
    c->cam.size = (uint16_t)((uint32_t)w * h * (mode ? 2u : 1u));
    hal_cam_configure(c->port, &c->cam);
    epk_stream_camera_changed(c);
}

static void boot_default(epk_ctx *c)
{
    apply(c, 1, 40, 40, 8, (ARRAY_W - 40 * 8) / 2, (ARRAY_H - 40 * 8) / 2);
}

void epk_cam_reset(epk_ctx *c)
{
    c->cam_busy = 0;
    boot_default(c);
}

/* Origin on one axis: -1 centres; otherwise the window must lie inside the array.
 * Returns -2 when it does not. */
static int32_t origin(int32_t o, int32_t span, int32_t array)
{
    if (o == -1)
        return (array - span) / 2;
    if (o < 0 || o + span > array)
        return -2;
    return o;
}

void epk_cam_set(epk_ctx *c, int32_t mode, int32_t w, int32_t h, int32_t zoom,
                 int32_t x1, int32_t y1)
{
    int32_t x0, y0;
    uint32_t size;
    if ((mode != 0 && mode != 1) || (zoom != 1 && zoom != 2 && zoom != 4 && zoom != 8) ||
        w < 1 || h < 1 || w * zoom > ARRAY_W || h * zoom > ARRAY_H) {
        boot_default(c);
        return;
    }
    size = (uint32_t)w * (uint32_t)h * (mode ? 2u : 1u);
    x0 = origin(x1, w * zoom, ARRAY_W);
    y0 = origin(y1, h * zoom, ARRAY_H);
    if (size > EPK_IMG_MAX || x0 < 0 || y0 < 0) {
        boot_default(c);        /* stock falls back on the size; we also on a bad window */
        return;
    }
    apply(c, (uint8_t)mode, (uint16_t)w, (uint16_t)h, (uint16_t)zoom, (int16_t)x0,
          (int16_t)y0);
}

void epk_cam_capture(epk_ctx *c)
{
    uint8_t *p;
    if (c->st.active) {
        c->err.unknown++;       /* the stream carries the frames (serial.md 9) */
        return;
    }
    p = epk_out_reserve(c, (uint16_t)(3u + c->cam.size));
    if (!p)
        return;
    p[0] = c->cam.mode;
    p[1] = (uint8_t)(c->cam.width & 0xffu);
    p[2] = (uint8_t)(c->cam.height & 0xffu);
    c->cam_busy = 1;            /* the parser waits for the frame */
    hal_cam_capture_start(c->port, p + 3, c->cam.size);
    epk_cam_poll(c);
}

void epk_cam_poll(epk_ctx *c)
{
    if (c->cam_busy && hal_cam_capture_done(c->port))
        c->cam_busy = 0;
}
