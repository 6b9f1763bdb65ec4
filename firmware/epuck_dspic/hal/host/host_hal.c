/* host_hal.c: the host port: hal.h implemented over fake hardware held per robot, plus the
 * epuck_host API that tests, the fuzzer and the HIL stub drive. */
#include <stdlib.h>
#include <string.h>
#include "epuck_host.h"
#include "../../core/epk.h"

#define TX_SIZE 4096u           /* host-side UART queue: one full binary reply fits */

struct epk_port {
    uint8_t tx[TX_SIZE];
    size_t tx_head, tx_count;
    uint16_t ir_ambient[8], ir_reflected[8];
    uint8_t ir_led[4];
    uint16_t acc[3];
    uint8_t selector;
    uint16_t leds;
    uint8_t phase[2], last_phase[2];
    int64_t steps[2];
    epuck_host_frame_fn cam_fn;
    void *cam_user;
    epk_cam_window cam;
    uint8_t cam_orientation;
    uint8_t reset_flag;
    int irq_depth;
};

struct epuck_host {
    epk_ctx ctx;
    struct epk_port port;
    uint64_t ticks;
};

static const uint8_t phase_seq[4] = EPK_PHASE_SEQ_INIT;

/* ---- hal.h ---- */
uint16_t hal_uart_tx_space(epk_port *p)
{
    size_t s = TX_SIZE - p->tx_count;
    return (uint16_t)(s > 0xffffu ? 0xffffu : s);
}

void hal_uart_tx_write(epk_port *p, const uint8_t *data, uint16_t n)
{
    uint16_t i;
    for (i = 0; i < n && p->tx_count < TX_SIZE; i++) {
        p->tx[(p->tx_head + p->tx_count) % TX_SIZE] = data[i];
        p->tx_count++;
    }
}

uint8_t hal_uart_tx_busy(epk_port *p)
{
    return (uint8_t)(p->tx_count != 0);
}

static int seq_index(uint8_t pattern)
{
    int i;
    for (i = 0; i < 4; i++)
        if (phase_seq[i] == pattern)
            return i;
    return -1;
}

/* Counts steps from coil patterns, as a rotor would follow them. */
void hal_motor_phase(epk_port *p, uint8_t side, uint8_t pattern)
{
    int from, to, d;
    p->phase[side] = pattern;
    if (pattern == 0)
        return;
    from = seq_index(p->last_phase[side]);
    to = seq_index(pattern);
    p->last_phase[side] = pattern;
    if (from < 0 || to < 0)
        return;
    d = (to - from + 4) % 4;
    if (d == 2)
        return;                 /* a skipped phase: the rotor does not know which way */
    if (d == 3)
        d = -1;
    p->steps[side] += side == 0 ? d : -d;
}

void hal_ir_led(epk_port *p, uint8_t pair, uint8_t on)
{
    if (pair < 4)
        p->ir_led[pair] = on;
}

uint16_t hal_adc_read(epk_port *p, uint8_t channel)
{
    if (channel < 8) {
        uint16_t a = p->ir_ambient[channel], r = p->ir_reflected[channel];
        if (!p->ir_led[channel & 3u])
            return a;
        return (uint16_t)(a > r ? a - r : 0);
    }
    if (channel >= EPK_ADC_ACC_X && channel <= EPK_ADC_ACC_Z)
        return p->acc[channel - EPK_ADC_ACC_X];
    return 0;
}

void hal_leds(epk_port *p, uint16_t mask)
{
    p->leds = (uint16_t)(mask & 0x3ffu);
}

uint8_t hal_selector(epk_port *p)
{
    return p->selector;
}

uint16_t hal_hw_version(epk_port *p)
{
    (void)p;
    return 0xffffu;
}

void hal_cam_configure(epk_port *p, const epk_cam_window *w)
{
    p->cam = *w;
}

void hal_cam_capture_start(epk_port *p, uint8_t *dst, uint16_t len)
{
    epuck_host_cam_req req;
    uint16_t i;
    if (p->cam_fn) {
        req.mode = p->cam.mode;
        req.width = p->cam.width;
        req.height = p->cam.height;
        req.zoom = p->cam.zoom;
        req.x0 = p->cam.x0;
        req.y0 = p->cam.y0;
        memset(dst, 0, len);
        p->cam_fn(p->cam_user, &req, dst, len);
        return;
    }
    for (i = 0; i < len; i++)   /* mid grey: 0x80, or RGB565 0x8410 big-endian */
        dst[i] = p->cam.mode ? (uint8_t)((i & 1u) ? 0x10u : 0x84u) : 0x80u;
}

uint8_t hal_cam_capture_done(epk_port *p)
{
    (void)p;
    return 1;                   /* the frame source fills the buffer synchronously */
}

uint8_t hal_camera_orientation(epk_port *p)
{
    return p->cam_orientation;
}

void hal_reset(epk_port *p)
{
    p->reset_flag = 1;
}

void hal_irq_disable(epk_port *p)
{
    p->irq_depth++;
}

void hal_irq_enable(epk_port *p)
{
    p->irq_depth--;
}

/* ---- epuck_host API ---- */
epuck_host *epuck_host_new(void)
{
    epuck_host *h = calloc(1, sizeof *h);
    if (!h)
        return NULL;
    h->port.acc[0] = 2048;
    h->port.acc[1] = 2048;
    h->port.acc[2] = 2848;
    h->port.last_phase[0] = h->port.last_phase[1] = phase_seq[0];   /* rotor at rest */
    epk_init(&h->ctx, &h->port);
    return h;
}

void epuck_host_free(epuck_host *h)
{
    free(h);
}

void epuck_host_power_on(epuck_host *h)
{
    h->port.reset_flag = 0;
    epk_power_on(&h->ctx);
}

size_t epuck_host_rx_space(const epuck_host *h)
{
    return epk_rx_space(&h->ctx);
}

size_t epuck_host_uart_in(epuck_host *h, const uint8_t *data, size_t n)
{
    size_t i, accepted = 0;
    for (i = 0; i < n; i++)
        accepted += epk_isr_uart_rx(&h->ctx, data[i]);
    return accepted;
}

size_t epuck_host_uart_out(epuck_host *h, uint8_t *buf, size_t max)
{
    struct epk_port *p = &h->port;
    size_t n = 0;
    while (n < max && p->tx_count) {
        buf[n++] = p->tx[p->tx_head];
        p->tx_head = (p->tx_head + 1) % TX_SIZE;
        p->tx_count--;
    }
    return n;
}

size_t epuck_host_tx_pending(const epuck_host *h)
{
    return h->port.tx_count;
}

void epuck_host_run(epuck_host *h, uint32_t ticks)
{
    uint32_t i;
    for (i = 0; i < ticks; i++) {
        h->ticks++;
        epk_isr_tick(&h->ctx);
        epk_poll(&h->ctx);
    }
}

uint64_t epuck_host_time_ticks(const epuck_host *h)
{
    return h->ticks;
}

void epuck_host_set_ir(epuck_host *h, unsigned sensor, uint16_t ambient_adc, uint16_t reflected)
{
    if (sensor >= 8)
        return;
    h->port.ir_ambient[sensor] = ambient_adc > 4095 ? 4095 : ambient_adc;
    h->port.ir_reflected[sensor] = reflected > 4095 ? 4095 : reflected;
}

void epuck_host_set_selector(epuck_host *h, uint8_t pos)
{
    h->port.selector = (uint8_t)(pos & 0x0fu);
}

static uint16_t adc12(int16_t v)
{
    return (uint16_t)(v < 0 ? 0 : (v > 4095 ? 4095 : v));
}

void epuck_host_set_acc(epuck_host *h, int16_t x, int16_t y, int16_t z)
{
    h->port.acc[0] = adc12(x);
    h->port.acc[1] = adc12(y);
    h->port.acc[2] = adc12(z);
}

void epuck_host_set_camera(epuck_host *h, epuck_host_frame_fn fn, void *user)
{
    h->port.cam_fn = fn;
    h->port.cam_user = user;
}

int epuck_host_set_camera_orientation(epuck_host *h, uint8_t orientation)
{
    if (orientation > EPK_CAM_TURNED_180)
        return -1;
    h->port.cam_orientation = orientation;
    return 0;
}

int64_t epuck_host_motor_steps(const epuck_host *h, int side)
{
    return (side == 0 || side == 1) ? h->port.steps[side] : 0;
}

uint8_t epuck_host_motor_phase(const epuck_host *h, int side)
{
    return (side == 0 || side == 1) ? h->port.phase[side] : 0;
}

int16_t epuck_host_motor_speed(const epuck_host *h, int side)
{
    return (side == 0 || side == 1) ? h->ctx.motor[side].speed : 0;
}

uint16_t epuck_host_leds(const epuck_host *h)
{
    return h->port.leds;
}

int epuck_host_reset_requested(epuck_host *h)
{
    int r = h->port.reset_flag;
    h->port.reset_flag = 0;
    return r;
}

uint32_t epuck_host_watchdog_trips(const epuck_host *h)
{
    return h->ctx.wd_trips;
}

uint16_t epuck_host_watchdog_ms(const epuck_host *h)
{
    return h->ctx.wd_timeout_ms;
}

unsigned epuck_host_stream_rate(const epuck_host *h)
{
    return h->ctx.st.active ? h->ctx.st.rate : 0u;
}
