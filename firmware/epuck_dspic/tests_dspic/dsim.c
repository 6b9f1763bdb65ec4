/* dsim.c: test helpers over the simulated dsPIC (see dsim.h). */
#include <string.h>
#include "dsim.h"

static uint8_t out[8192];

uint16_t d_scene_rgb(int x, int y)
{
    return (uint16_t)((x * 37 + y * 101) ^ (y << 7) ^ (x >> 3));
}

uint8_t d_scene_grey(int x, int y)
{
    return (uint8_t)(x * 3 + y * 7 + (x >> 5));
}

void d_boot(int sensor)
{
    size_t n;
    sim_reset();
    sim_sensor(sensor);
    sim_scene(d_scene_rgb, d_scene_grey);
    sim_boot();
    sim_run(40u * MS_TCY);
    n = sim_uart_take(out, sizeof out);
    (void)n;
}

const uint8_t *d_exchange(const void *req, size_t n, uint32_t ms, size_t *got)
{
    size_t k = 0;
    uint32_t i;
    sim_uart_send(req, n);
    for (i = 0; i < ms; i++) {
        sim_run(MS_TCY);
        k += sim_uart_take(out + k, sizeof out - 1 - k);
    }
    out[k] = 0;
    *got = k;
    return out;
}

const char *d_ascii(const char *line, uint32_t ms)
{
    size_t n;
    return (const char *)d_exchange(line, strlen(line), ms, &n);
}

long d_frame_mismatch(const uint8_t *img, const epk_cam_window *w)
{
    uint16_t r, c;
    long i = 0;
    for (r = 0; r < w->height; r++)
        for (c = 0; c < w->width; c++) {
            int x = w->x0 + c * w->zoom, y = w->y0 + r * w->zoom;
            if (w->mode) {
                uint16_t v = d_scene_rgb(x, y);
                if (img[i] != (uint8_t)(v >> 8) || img[i + 1] != (uint8_t)(v & 0xFF))
                    return i;
                i += 2;
            } else {
                if (img[i] != d_scene_grey(x, y))
                    return i;
                i++;
            }
        }
    return -1;
}

void d_load_step(d_camera_load *l)
{
    if (l->running && !hal_cam_capture_done(&g_port))
        return;
    if (l->running) {
        l->frames++;
        if (d_frame_mismatch(l->buf, &g_port.cam_win) >= 0)
            l->bad++;
    }
    hal_cam_capture_start(&g_port, l->buf, g_port.cam_win.size);
    l->running = 1;
}
