/* dsim.h: helpers for the tests that run the dsPIC port on the simulated registers. */
#ifndef DSIM_H
#define DSIM_H

#include <stddef.h>
#include <stdint.h>
#include "sim.h"
#include "dspic_port.h"

#define MS_TCY SIM_US(1000)

/* Fresh robot with `sensor` on the bus, booted, banner read and dropped. */
void d_boot(int sensor);
/* Sends `s`, runs up to `ms`, returns what the robot sent (static buffer, NUL-terminated). */
const uint8_t *d_exchange(const void *req, size_t n, uint32_t ms, size_t *got);
const char *d_ascii(const char *line, uint32_t ms);

/* The test scene: distinct values everywhere, so a shifted or skipped pixel shows. */
uint16_t d_scene_rgb(int x, int y);
uint8_t d_scene_grey(int x, int y);
/* Compares a captured window with the scene; returns the first bad byte index or -1. */
long d_frame_mismatch(const uint8_t *img, const epk_cam_window *w);

/* Keeps the camera busy: starts a capture into an internal buffer whenever the last one is
 * done, and checks each finished frame against the scene. */
typedef struct {
    uint8_t buf[EPK_IMG_MAX];
    uint32_t frames, bad;
    int running;
} d_camera_load;
void d_load_step(d_camera_load *l);   /* call between sim_run slices */

#endif
