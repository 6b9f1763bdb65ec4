/* epk_core.c: boot, the interrupt entry points, the command loop, LEDs and reset. */
#include "epk_internal.h"

static const char banner[] =
    "\f\aWELCOME to the SerCom protocol on e-Puck\r\n"
    "the EPFL education robot type \"H\" for help\r\n";

void epk_init(epk_ctx *c, epk_port *p)
{
    uint8_t *b = (uint8_t *)c;
    uint16_t i;
    for (i = 0; i < sizeof *c; i++)
        b[i] = 0;
    c->port = p;
    c->halted = 1;
    c->st.tx_cap = hal_uart_tx_space(p);    /* nothing is queued yet: the port's whole queue */
}

void epk_power_on(epk_ctx *c)
{
    hal_irq_disable(c->port);
    c->halted = 1;              /* the ISR entry points do nothing while we re-initialise */
    hal_irq_enable(c->port);
    c->rx_head = c->rx_tail = 0;
    c->pstate = EPK_P_IDLE;
    c->line_len = 0;
    c->out_len = c->out_pos = 0;
    c->out_sending = 0;
    c->err.rx_overflow = c->err.line_too_long = 0;
    c->err.unknown = c->err.reply_overflow = 0;
    c->reset_pending = 0;
    epk_motors_reset(c);
    epk_sensors_reset(c);
    epk_cam_reset(c);
    epk_wd_reset(c);
    epk_stream_reset(c);
    c->leds = 0;
    hal_leds(c->port, 0);
    epk_out_str(c, banner);
    epk_out_commit(c);
    hal_irq_disable(c->port);
    c->halted = 0;
    hal_irq_enable(c->port);
}

uint8_t epk_isr_uart_rx(epk_ctx *c, uint8_t byte)
{
    uint8_t head = c->rx_head;
    if (c->halted)
        return 1;               /* nobody listens (bootloader or reset): the byte is lost */
    if ((uint8_t)(head - c->rx_tail) >= EPK_RX_SIZE) {
        c->err.rx_overflow++;
        return 0;
    }
    c->rx[head & (EPK_RX_SIZE - 1u)] = byte;
    c->rx_head = (uint8_t)(head + 1u);
    return 1;
}

uint8_t epk_rx_space(const epk_ctx *c)
{
    if (c->halted)
        return (uint8_t)EPK_RX_SIZE;
    return (uint8_t)(EPK_RX_SIZE - (uint8_t)(c->rx_head - c->rx_tail));
}

void epk_isr_tick(epk_ctx *c)
{
    if (c->halted)
        return;
    epk_motors_isr(c);
    epk_sensors_isr(c);
    epk_wd_isr(c);
    c->st.now = (uint16_t)(c->st.now + 1u);
}

void epk_request_reset(epk_ctx *c)
{
    c->reset_pending = 1;
}

/* Busy states in which no new request byte is read (serial.md §2, §9). */
static uint8_t stalled(epk_ctx *c)
{
    return (uint8_t)(c->out_sending || c->cam_busy || c->cal_active || c->reset_pending ||
                     epk_stream_start_held(c));
}

void epk_poll(epk_ctx *c)
{
    if (c->halted)
        return;
    epk_wd_poll(c);
    epk_cam_poll(c);
    epk_cal_poll(c);
    epk_out_drain(c);
    if (c->reset_pending && !c->out_sending && !c->st.active && !hal_uart_tx_busy(c->port)) {
        epk_motors_set_speed(c, 0, 0);
        hal_motor_phase(c->port, 0, 0);
        hal_motor_phase(c->port, 1, 0);
        c->halted = 1;
        hal_reset(c->port);
        return;
    }
    while (!stalled(c) && c->rx_tail != c->rx_head) {
        uint8_t b = c->rx[c->rx_tail & (EPK_RX_SIZE - 1u)];
        c->rx_tail = (uint8_t)(c->rx_tail + 1u);
        epk_parse_byte(c, b);
    }
    epk_stream_poll(c);
    epk_out_drain(c);
}

static void led_write(epk_ctx *c, uint8_t led, int32_t state)
{
    uint16_t bit = (uint16_t)(1u << led);
    if (state == 0)
        c->leds = (uint16_t)(c->leds & ~bit);
    else if (state == 1)
        c->leds = (uint16_t)(c->leds | bit);
    else
        c->leds = (uint16_t)(c->leds ^ bit);
}

void epk_led_set(epk_ctx *c, uint8_t led, int32_t state)
{
    if (led > 9)
        return;
    led_write(c, led, state);
    hal_leds(c->port, c->leds);
}

void epk_led_ring(epk_ctx *c, int32_t state)
{
    uint8_t i;
    for (i = 0; i < 8; i++)
        led_write(c, i, state);
    hal_leds(c->port, c->leds);
}
