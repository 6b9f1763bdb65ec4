/* footprint_main.c: links the portable core for a 16-bit-int target (avr-gcc) with an empty
 * HAL, so `make footprint` can measure the core's static RAM and code. Never run. */
#include "epk.h"

_Static_assert(sizeof(int) == 2, "the footprint build must have a 16-bit int, as the dsPIC");

struct epk_port {
    uint8_t unused;
};

static struct epk_port port;
static epk_ctx ctx;
static volatile uint16_t sink;

uint16_t hal_uart_tx_space(epk_port *p) { (void)p; return 4; }
void hal_uart_tx_write(epk_port *p, const uint8_t *d, uint16_t n) { (void)p; sink = (uint16_t)(d[0] + n); }
uint8_t hal_uart_tx_busy(epk_port *p) { (void)p; return 0; }
void hal_motor_phase(epk_port *p, uint8_t side, uint8_t pattern) { (void)p; sink = (uint16_t)(side + pattern); }
void hal_ir_led(epk_port *p, uint8_t pair, uint8_t on) { (void)p; sink = (uint16_t)(pair + on); }
uint16_t hal_adc_read(epk_port *p, uint8_t channel) { (void)p; return (uint16_t)(sink + channel); }
void hal_leds(epk_port *p, uint16_t mask) { (void)p; sink = mask; }
uint8_t hal_selector(epk_port *p) { (void)p; return 3; }
uint16_t hal_hw_version(epk_port *p) { (void)p; return 0xffffu; }
void hal_cam_configure(epk_port *p, const epk_cam_window *w) { (void)p; sink = w->size; }
void hal_cam_capture_start(epk_port *p, uint8_t *dst, uint16_t len) { (void)p; dst[0] = (uint8_t)len; }
uint8_t hal_cam_capture_done(epk_port *p) { (void)p; return 1; }
uint8_t hal_camera_orientation(epk_port *p) { (void)p; return 0; }
void hal_reset(epk_port *p) { (void)p; }
void hal_irq_disable(epk_port *p) { (void)p; }
void hal_irq_enable(epk_port *p) { (void)p; }

int main(void)
{
    epk_init(&ctx, &port);
    epk_power_on(&ctx);
    for (;;) {
        (void)epk_isr_uart_rx(&ctx, (uint8_t)sink);
        epk_isr_tick(&ctx);
        epk_poll(&ctx);
    }
}
