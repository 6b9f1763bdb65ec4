/* sim.c: the simulated dsPIC30F6014A: SFR access hook, clock and event loop, interrupt
 * controller, Timer1/2/4/5, UART1, the scanning ADC and program-memory reads. Register
 * addresses and bits are written here from the datasheet's memory map, independently of the
 * port's p30f6014a.h, so a wrong address in the port shows up as a peripheral that never
 * reacts. The camera sensor and the I2C bus are in sim_camera.c. */
#include <stdlib.h>
#include <string.h>
#include "sim_internal.h"
#include "dspic_port.h"

/* addresses (datasheet memory map) */
enum {
    A_SR = 0x0042, A_IFS0 = 0x0084, A_IFS1 = 0x0086, A_IEC0 = 0x008C, A_IEC1 = 0x008E,
    A_IPC0 = 0x0094, A_IPC2 = 0x0098, A_IPC5 = 0x009E,
    A_TMR1 = 0x0100, A_PR1 = 0x0102, A_T1CON = 0x0104, A_TMR2 = 0x0106, A_PR2 = 0x010C,
    A_T2CON = 0x0110, A_TMR4 = 0x0114, A_TMR5 = 0x0118, A_PR4 = 0x011A, A_PR5 = 0x011C,
    A_T4CON = 0x011E, A_T5CON = 0x0120,
    A_I2CTRN = 0x0202, A_U1MODE = 0x020C, A_U1STA = 0x020E, A_U1TXREG = 0x0210,
    A_U1RXREG = 0x0212, A_U1BRG = 0x0214,
    A_ADCBUF0 = 0x0280, A_ADCON1 = 0x02A0, A_ADCON2 = 0x02A2, A_ADCON3 = 0x02A4,
    A_ADCHS = 0x02A6, A_ADCSSL = 0x02AA,
    A_TRISA = 0x02C0, A_PORTC = 0x02CE, A_PORTD = 0x02D4, A_LATD = 0x02D6, A_LATF = 0x02E2,
    A_PORTG = 0x02E6, A_LATG = 0x02E8, A_I2CCON = 0x0206
};
#define TON 0x8000u
#define TCS 0x0002u

volatile uint16_t sim_sfr[SIM_NSFR];
uint16_t sim_shadow[SIM_NSFR];
uint64_t sim_t;

/* ---- interrupt sources, in natural (vector) order ---- */
typedef struct {
    uint16_t ifs, iec, bit, ipc, shift;
    void (*isr)(void);
    uint16_t body_tcy;                 /* cost of the C body beyond its SFR accesses */
} irq_src;

static const irq_src irqs[6] = {
    {A_IFS0, A_IEC0, 1u << 3, A_IPC0, 12, _T1Interrupt, 150},
    {A_IFS0, A_IEC0, 1u << 9, A_IPC2, 4, _U1RXInterrupt, 30},
    {A_IFS0, A_IEC0, 1u << 10, A_IPC2, 8, _U1TXInterrupt, 30},
    {A_IFS0, A_IEC0, 1u << 11, A_IPC2, 12, _ADCInterrupt, 40},
    {A_IFS1, A_IEC1, 1u << 5, A_IPC5, 4, _T4Interrupt, 10},
    {A_IFS1, A_IEC1, 1u << 6, A_IPC5, 8, _T5Interrupt, 10},
};

static sim_irq_stats stats;
static int in_isr;                     /* nesting depth */
static int adc_isr_now;                /* an interrupt is running (for the ADC-wait check) */
static uint32_t adc_waits, cpu_resets;

/* ---- timers ---- */
static uint64_t t1_next, t2_base;
static uint16_t t2_seen;

/* ---- UART ---- */
#define WIRE_MAX 65536u
static uint8_t rxq[WIRE_MAX];          /* host -> robot, not yet on the wire */
static size_t rxq_head, rxq_n;
static uint64_t rx_done;               /* when the byte on the wire completes */
static uint8_t rx_fifo[4];
static int rx_fifo_n, rx_oerr;
static uint32_t rx_lost;
static uint8_t tx_fifo[4];
static int tx_fifo_n, tx_shift_busy;
static uint8_t tx_shift;
static uint64_t tx_done;
static uint8_t txq[WIRE_MAX];          /* robot -> host */
static size_t txq_head, txq_n;

/* ---- ADC ---- */
static uint64_t adc_next;              /* completion of the conversion in progress */
static int adc_on, adc_slot, adc_scan_i;
static uint16_t ir_amb[8], ir_ref[8], acc[3] = {2048, 2048, 2848};
static uint64_t led_on_since[4];       /* 0 = off */
static uint64_t slot_conv_t[16], slot_led[16], cache_conv_t[16], cache_led[16];
static uint64_t ir_min_age = UINT64_MAX;
static uint32_t ir_lit_reads, ir_lit_young;

/* ---- motors, program memory ---- */
static sim_phase_event *phases;
static size_t phases_n, phases_cap;
static struct { uint16_t page, off, v; } prog[8];
static int prog_n;

static uint16_t bit_tcy(void)
{
    return (uint16_t)(16u * (R(A_U1BRG) + 1u));
}

/* ---- event loop ---- */
static void dispatch(void);

static uint64_t next_event(void)
{
    uint64_t t = UINT64_MAX, c;
    int vs;
    if ((R(A_T1CON) & TON) && t1_next < t)
        t = t1_next;
    if (rxq_n && rx_done < t)
        t = rx_done;
    if (tx_shift_busy && tx_done < t)
        t = tx_done;
    if (adc_on && adc_next < t)
        t = adc_next;
    if ((c = cam_i2c_next()) < t)
        t = c;
    if (((R(A_T4CON) & (TON | TCS)) == (TON | TCS) || (R(A_T5CON) & (TON | TCS)) == (TON | TCS)) &&
        (c = cam_edge_next(sim_t, &vs)) < t)
        t = c;
    return t;
}

static void count_edge(uint16_t con, uint16_t tmr, uint16_t pr, uint16_t ifs, uint16_t bit)
{
    if ((R(con) & (TON | TCS)) != (TON | TCS))
        return;
    if (R(tmr) == R(pr)) {
        sim_set(tmr, 0);
        sim_set(ifs, (uint16_t)(R(ifs) | bit));
    } else {
        sim_set(tmr, (uint16_t)(R(tmr) + 1u));
    }
}

static void tx_load(void)
{
    if (tx_shift_busy || !tx_fifo_n)
        return;
    tx_shift = tx_fifo[0];
    memmove(tx_fifo, tx_fifo + 1, 3);
    tx_fifo_n--;
    tx_shift_busy = 1;
    tx_done = sim_t + 10u * bit_tcy();
    sim_set(A_IFS0, (uint16_t)(R(A_IFS0) | (1u << 10)));   /* a FIFO slot freed */
}

static uint16_t adc_channel_value(int an)
{
    if (an >= 5 && an <= 7)
        return acc[an - 5];
    if (an >= 8 && an <= 15) {
        int i = an - 8;
        if (!led_on_since[i & 3])
            return ir_amb[i];
        return (uint16_t)(ir_amb[i] > ir_ref[i] ? ir_amb[i] - ir_ref[i] : 0);
    }
    return 0;
}

static int adc_scan_channel(int i)
{
    uint16_t ssl = R(A_ADCSSL);
    int an, k = 0;
    if (!(R(A_ADCON2) & (1u << 10)))
        return R(A_ADCHS) & 0xF;
    for (an = 0; an < 16; an++)
        if (ssl & (1u << an)) {
            if (k == i)
                return an;
            k++;
        }
    return 0;
}

static int adc_scan_len(void)
{
    int n = 0, an;
    if (!(R(A_ADCON2) & (1u << 10)))
        return 1;
    for (an = 0; an < 16; an++)
        n += (R(A_ADCSSL) >> an) & 1;
    return n ? n : 1;
}

static uint64_t adc_conv_tcy(void)
{
    uint16_t c3 = R(A_ADCON3);
    uint64_t tad = ((c3 & 0x3Fu) + 1u) / 2u;
    uint64_t samc = (c3 >> 8) & 0x1Fu;
    return (samc + 14u) * (tad ? tad : 1u);
}

static void adc_event(void)
{
    int an = adc_scan_channel(adc_scan_i);
    uint16_t smpi = (uint16_t)((R(A_ADCON2) >> 2) & 0xFu);
    sim_set((uint16_t)(A_ADCBUF0 + 2u * adc_slot), adc_channel_value(an));
    slot_conv_t[adc_slot] = sim_t;
    slot_led[adc_slot] = an >= 8 ? led_on_since[(an - 8) & 3] : 0;
    adc_scan_i = (adc_scan_i + 1) % adc_scan_len();
    if (++adc_slot > smpi) {
        adc_slot = 0;
        sim_set(A_IFS0, (uint16_t)(R(A_IFS0) | (1u << 11)));
    }
    if (R(A_ADCON1) & (1u << 2))
        adc_next = sim_t + adc_conv_tcy();
    else
        adc_on = 0;
}

static void handle(uint64_t t)
{
    int vs;
    sim_t = t;
    if ((R(A_T1CON) & TON) && t1_next == t) {
        t1_next += (uint64_t)R(A_PR1) + 1u;
        sim_set(A_IFS0, (uint16_t)(R(A_IFS0) | (1u << 3)));
    }
    if (rxq_n && rx_done == t) {
        uint8_t b = rxq[rxq_head];
        rxq_head = (rxq_head + 1) % WIRE_MAX;
        rxq_n--;
        if (rx_oerr || rx_fifo_n == 4) {
            rx_oerr = 1;                /* the byte in the shift register is lost */
            rx_lost++;
        } else {
            rx_fifo[rx_fifo_n++] = b;
            sim_set(A_IFS0, (uint16_t)(R(A_IFS0) | (1u << 9)));
        }
        if (rxq_n)
            rx_done = t + 10u * bit_tcy();
    }
    if (tx_shift_busy && tx_done == t) {
        if (txq_n < WIRE_MAX) {
            txq[(txq_head + txq_n) % WIRE_MAX] = tx_shift;
            txq_n++;
        }
        tx_shift_busy = 0;
        tx_load();
    }
    if (adc_on && adc_next == t)
        adc_event();
    if (cam_i2c_next() == t)
        cam_i2c_event();
    if (cam_edge_next(t - 1u, &vs) == t) {
        if (vs)
            count_edge(A_T5CON, A_TMR5, A_PR5, A_IFS1, 1u << 6);
        else
            count_edge(A_T4CON, A_TMR4, A_PR4, A_IFS1, 1u << 5);
    }
}

/* Advances the clock to `to`, handling events in order and taking interrupts as they come. */
static void advance_to(uint64_t to)
{
    for (;;) {
        uint64_t t = next_event();
        if (t > to)
            break;
        handle(t);
        dispatch();
    }
    if (sim_t < to)
        sim_t = to;
    dispatch();
}

/* ---- the port's writes ---- */
static void sync_writes(void)
{
    uint16_t v, old;
    /* timers */
    v = R(A_T1CON);
    if ((v & TON) && !(sim_shadow[A_T1CON / 2] & TON))
        t1_next = sim_t + (uint64_t)R(A_PR1) + 1u;
    sim_shadow[A_T1CON / 2] = v;
    v = R(A_T2CON);
    if ((v & TON) && !(sim_shadow[A_T2CON / 2] & TON))
        t2_base = sim_t - R(A_TMR2);
    sim_shadow[A_T2CON / 2] = v;
    if (R(A_TMR2) != t2_seen) {        /* the port wrote TMR2 */
        t2_base = sim_t - R(A_TMR2);
        t2_seen = R(A_TMR2);
    }
    /* UART */
    if (R(A_U1TXREG) != 0xFFFFu) {
        if (tx_fifo_n < 4)
            tx_fifo[tx_fifo_n++] = (uint8_t)R(A_U1TXREG);
        sim_set(A_U1TXREG, 0xFFFFu);
        tx_load();
    }
    old = sim_shadow[A_U1STA / 2];
    v = R(A_U1STA);
    if ((old & USTA_OERR) && !(v & USTA_OERR))
        rx_oerr = 0;
    sim_shadow[A_U1STA / 2] = v;
    /* ADC */
    v = R(A_ADCON1);
    if ((v & 0x8000u) && (v & (1u << 2)) && !adc_on) {   /* ADON and ASAM */
        adc_on = 1;
        adc_slot = adc_scan_i = 0;
        adc_next = sim_t + adc_conv_tcy();
    }
    if (!(v & 0x8000u))
        adc_on = 0;
    sim_shadow[A_ADCON1 / 2] = v;
    /* motors */
    v = R(A_LATD);
    if ((v & 0xFFu) != (sim_shadow[A_LATD / 2] & 0xFFu)) {
        if (phases_n == phases_cap) {
            phases_cap = phases_cap ? 2 * phases_cap : 1024;
            phases = realloc(phases, phases_cap * sizeof *phases);
            if (!phases)
                abort();
        }
        phases[phases_n].t = sim_t;
        phases[phases_n].left = (uint8_t)(v & 0xFu);
        phases[phases_n].right = (uint8_t)((v >> 4) & 0xFu);
        phases_n++;
    }
    sim_shadow[A_LATD / 2] = v;
    /* IR LEDs: pair 0 RF7, 1 RF8, 2 RG0, 3 RG1 */
    {
        uint16_t f = R(A_LATF), g = R(A_LATG);
        int on[4], p;
        on[0] = (f >> 7) & 1;
        on[1] = (f >> 8) & 1;
        on[2] = g & 1;
        on[3] = (g >> 1) & 1;
        for (p = 0; p < 4; p++) {
            if (on[p] && !led_on_since[p]) {
                led_on_since[p] = sim_t;
            } else if (!on[p] && led_on_since[p]) {
                int k;                  /* the tick just used its lit readings */
                for (k = 0; k < 2; k++) {
                    int slot = 3 + p + 4 * k;
                    uint64_t age = cache_led[slot] == led_on_since[p]
                                       ? cache_conv_t[slot] - led_on_since[p] : 0;
                    if (age < ir_min_age)
                        ir_min_age = age;
                    ir_lit_reads++;
                    ir_lit_young += age < SIM_US(70);
                }
                led_on_since[p] = 0;
            }
        }
        sim_shadow[A_LATF / 2] = f;
        sim_shadow[A_LATG / 2] = g;
    }
    cam_sync();
}

/* Values the peripherals drive, refreshed before the port reads them. */
static void refresh(uint16_t addr)
{
    switch (addr) {
    case A_TMR2:
        t2_seen = (uint16_t)(sim_t - t2_base);
        if (R(A_T2CON) & TON)
            sim_set(A_TMR2, t2_seen);
        else
            t2_seen = R(A_TMR2);
        break;
    case A_TMR1:
        if (R(A_T1CON) & TON)
            sim_set(A_TMR1, (uint16_t)((uint64_t)R(A_PR1) + 1u - (t1_next - sim_t)));
        break;
    case A_U1STA: {
        uint16_t v = (uint16_t)(R(A_U1STA) & ~(USTA_URXDA | USTA_OERR | USTA_UTXBF | USTA_TRMT));
        if (rx_fifo_n)
            v |= USTA_URXDA;
        if (rx_oerr)
            v |= USTA_OERR;
        if (tx_fifo_n == 4)
            v |= USTA_UTXBF;
        if (!tx_fifo_n && !tx_shift_busy)
            v |= USTA_TRMT;
        sim_set(A_U1STA, v);
        break;
    }
    case A_U1RXREG:
        if (rx_fifo_n) {
            sim_set(A_U1RXREG, rx_fifo[0]);
            memmove(rx_fifo, rx_fifo + 1, 3);
            rx_fifo_n--;
        }
        break;
    case A_ADCON1:
        if (adc_isr_now)
            adc_waits++;                /* an interrupt looking at the ADC's state */
        break;
    case A_PORTC:
        sim_set(A_PORTC, (uint16_t)((R(A_PORTC) & ~(CAM_HREF_BIT | CAM_VSYNC_BIT | CAM_PCLK_BIT)) |
                                    cam_portc_pins()));
        break;
    case A_PORTD:
        sim_set(A_PORTD, (uint16_t)((uint16_t)cam_data() << 8 | (R(A_LATD) & 0xFFu)));
        break;
    default:
        if (addr >= A_ADCBUF0 && addr < A_ADCBUF0 + 32u) {
            int slot = (addr - A_ADCBUF0) / 2;
            cache_conv_t[slot] = slot_conv_t[slot];
            cache_led[slot] = slot_led[slot];
        }
        break;
    }
}

/* ---- interrupts ---- */
static unsigned cpu_ipl(void)
{
    return (R(A_SR) >> 5) & 7u;
}

static void dispatch(void)
{
    for (;;) {
        int i, best = -1;
        unsigned best_p = cpu_ipl();
        uint16_t sr;
        uint64_t t0;
        for (i = 0; i < 6; i++) {
            const irq_src *s = &irqs[i];
            unsigned p = (R(s->ipc) >> s->shift) & 7u;
            if ((R(s->ifs) & s->bit) && (R(s->iec) & s->bit) && p > best_p) {
                best = i;
                best_p = p;
            }
        }
        if (best < 0)
            return;
        sr = R(A_SR);
        sim_set(A_SR, (uint16_t)((sr & ~0xE0u) | (best_p << 5)));
        t0 = sim_t;
        in_isr++;
        adc_isr_now = 1;
        advance_to(sim_t + SIM_ENTRY_TCY);
        irqs[best].isr();
        sync_writes();
        advance_to(sim_t + irqs[best].body_tcy);
        in_isr--;
        adc_isr_now = in_isr > 0;
        sim_set(A_SR, (uint16_t)((R(A_SR) & ~0xE0u) | (sr & 0xE0u)));
        stats.count[best]++;
        if (sim_t - t0 > stats.max_tcy[best])
            stats.max_tcy[best] = sim_t - t0;
    }
}

/* ---- the hook the port's SFR16() calls ---- */
volatile uint16_t *epk_sim_sfr(uint16_t addr)
{
    if (addr >= 0x0800u)
        abort();                        /* outside the SFR space: a bad address in the port */
    sync_writes();
    advance_to(sim_t + SIM_SFR_TCY);
    refresh(addr);
    return &sim_sfr[addr / 2u];
}

uint16_t epk_sim_prog_word(uint16_t page, uint16_t offset)
{
    int i;
    for (i = 0; i < prog_n; i++)
        if (prog[i].page == page && prog[i].off == offset)
            return prog[i].v;
    return 0xFFFFu;                     /* erased */
}

void epk_sim_cpu_reset(void)
{
    cpu_resets++;
}

/* ---- API ---- */
void sim_reset(void)
{
    memset((void *)sim_sfr, 0, sizeof sim_sfr);
    sim_t = 0;
    sim_sfr[A_U1TXREG / 2] = 0xFFFFu;
    sim_sfr[A_I2CTRN / 2] = 0xFFFFu;
    sim_sfr[A_PR1 / 2] = sim_sfr[A_PR2 / 2] = sim_sfr[A_PR4 / 2] = sim_sfr[A_PR5 / 2] = 0xFFFFu;
    {
        uint16_t a;
        for (a = A_TRISA; a <= A_LATG; a = (uint16_t)(a + 6u))
            sim_sfr[a / 2] = 0xFFFFu;   /* TRISx: all inputs */
    }
    memcpy(sim_shadow, (const void *)sim_sfr, sizeof sim_shadow);
    memset(&stats, 0, sizeof stats);
    rxq_n = rxq_head = 0;
    txq_n = txq_head = 0;
    rx_fifo_n = rx_oerr = 0;
    rx_lost = 0;
    tx_fifo_n = tx_shift_busy = 0;
    adc_on = 0;
    memset(led_on_since, 0, sizeof led_on_since);
    ir_min_age = UINT64_MAX;
    ir_lit_reads = ir_lit_young = 0;
    phases_n = 0;
    prog_n = 0;
    adc_waits = cpu_resets = 0;
    in_isr = adc_isr_now = 0;
    t2_seen = 0;
    cam_reset_state();
}

void sim_prog_word(uint16_t page, uint16_t offset, uint16_t value)
{
    if (prog_n < 8) {
        prog[prog_n].page = page;
        prog[prog_n].off = offset;
        prog[prog_n].v = value;
        prog_n++;
    }
}

void sim_ir(int sensor, uint16_t ambient, uint16_t reflected)
{
    if (sensor >= 0 && sensor < 8) {
        ir_amb[sensor] = ambient;
        ir_ref[sensor] = reflected;
    }
}

void sim_acc(uint16_t x, uint16_t y, uint16_t z)
{
    acc[0] = x;
    acc[1] = y;
    acc[2] = z;
}

void sim_boot(void)
{
    dspic_boot();
    sync_writes();
}

void sim_run(uint64_t tcy)
{
    uint64_t end = sim_t + tcy;
    while (sim_t < end) {
        epk_poll(&g_epk);
        sync_writes();
        advance_to(sim_t + SIM_LOOP_TCY);
    }
}

uint64_t sim_now(void)
{
    return sim_t;
}

void sim_uart_send(const void *data, size_t n)
{
    const uint8_t *b = data;
    size_t i;
    for (i = 0; i < n && rxq_n < WIRE_MAX; i++) {
        if (!rxq_n)
            rx_done = sim_t + 10u * bit_tcy();
        rxq[(rxq_head + rxq_n) % WIRE_MAX] = b[i];
        rxq_n++;
    }
}

size_t sim_uart_queued(void)
{
    return rxq_n;
}

size_t sim_uart_take(uint8_t *buf, size_t max)
{
    size_t n = 0;
    while (n < max && txq_n) {
        buf[n++] = txq[txq_head];
        txq_head = (txq_head + 1) % WIRE_MAX;
        txq_n--;
    }
    return n;
}

uint32_t sim_uart_rx_lost(void)
{
    return rx_lost;
}

const sim_phase_event *sim_phases(size_t *n)
{
    *n = phases_n;
    return phases;
}

const sim_irq_stats *sim_stats(void)
{
    return &stats;
}

uint32_t sim_adc_waits(void)
{
    return adc_waits;
}

uint32_t sim_cpu_resets(void)
{
    return cpu_resets;
}

uint64_t sim_ir_min_lit_age(void)
{
    return ir_min_age;
}

void sim_ir_lit_counts(uint32_t *reads, uint32_t *young)
{
    *reads = ir_lit_reads;
    *young = ir_lit_young;
}
