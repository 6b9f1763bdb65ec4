/* sim.h: runs the dsPIC port's own C files on the host against simulated registers. Every
 * SFR access of the port (p30f6014a.h with EPK_DSPIC_SIM) lands in sim.c, which keeps a
 * clock in instruction cycles (Tcy = 67.8 ns) and plays the peripherals the port uses:
 * Timer1/2/4/5, UART1 with its 4-byte FIFOs at the programmed baud rate, the scanning ADC,
 * the I2C master with a camera sensor on the bus (sim_camera.c), the sensor's VSYNC / HREF /
 * PCLK / data lines, and the interrupt controller with priorities and nesting.
 *
 * Time model: the port's C code takes no time except 2 Tcy per SFR access; each interrupt
 * costs SIM_ENTRY_TCY before its first statement plus a fixed body cost after it; each pass of
 * the command loop costs SIM_LOOP_TCY. Interrupts are taken at the exact event time when the
 * CPU is idle in the loop's cost, else at the next SFR access. This is a model of the chip,
 * not the chip: it cannot tell how long XC16's code really takes. One simulated robot per
 * process (the port has globals); the test runner forks per case. */
#ifndef SIM_H
#define SIM_H

#include <stddef.h>
#include <stdint.h>

#define SIM_FCY 14745600u
#define SIM_SFR_TCY 2u
#define SIM_ENTRY_TCY 6u               /* vector fetch + prologue (push.s) */
#define SIM_LOOP_TCY 200u
#define SIM_US(us) ((uint64_t)(us) * SIM_FCY / 1000000u)

enum { SIM_CAM_NONE = 0, SIM_PO3030K, SIM_PO6030K, SIM_PO8030D };

/* What the sensor shows, in visible-array coordinates 0..639 x 0..479. */
typedef uint16_t (*sim_rgb_fn)(int x, int y);   /* RGB565 */
typedef uint8_t (*sim_grey_fn)(int x, int y);

typedef struct {
    uint8_t bank, reg, val;            /* bank at the time of the write (0 on the PO3030K) */
} sim_i2c_write;

typedef struct {
    uint64_t t;
    uint8_t left, right;               /* coil patterns after the change */
} sim_phase_event;

typedef struct {
    uint64_t max_tcy[8];               /* longest run of each interrupt (see SIM_IRQ_*) */
    uint32_t count[8];
} sim_irq_stats;
enum { SIM_IRQ_T1, SIM_IRQ_U1RX, SIM_IRQ_U1TX, SIM_IRQ_AD, SIM_IRQ_T4, SIM_IRQ_T5 };

/* Set-up, before sim_boot. */
void sim_reset(void);                               /* power-on state, no sensor */
void sim_sensor(int kind);                          /* SIM_CAM_* on the I2C bus */
void sim_scene(sim_rgb_fn rgb, sim_grey_fn grey);
void sim_prog_word(uint16_t page, uint16_t offset, uint16_t value);
void sim_ir(int sensor, uint16_t ambient, uint16_t reflected);
void sim_acc(uint16_t x, uint16_t y, uint16_t z);

/* Runs the port's boot (dspic_boot), then the command loop for `tcy` cycles. */
void sim_boot(void);
void sim_run(uint64_t tcy);
uint64_t sim_now(void);

/* UART1 seen from the other end of the wire, at the baud rate the port programmed. */
void sim_uart_send(const void *data, size_t n);     /* queued, sent back to back */
size_t sim_uart_queued(void);                       /* not yet on the wire */
size_t sim_uart_take(uint8_t *buf, size_t max);     /* bytes the robot sent */
uint32_t sim_uart_rx_lost(void);                    /* bytes lost to a full receive FIFO */

/* Observations. */
const sim_i2c_write *sim_i2c_log(size_t *n);
void sim_i2c_log_clear(void);
const sim_phase_event *sim_phases(size_t *n);
const sim_irq_stats *sim_stats(void);
uint32_t sim_adc_waits(void);          /* ADC DONE polls made inside an interrupt */
uint32_t sim_cpu_resets(void);
/* IR timing: when an LED switches off (the tick has just read its lit sensors), how long
 * that LED had been on when the conversions the tick read were sampled (0: before it went
 * on). The shortest such age, and how many lit readings there were / were under 70 us. */
uint64_t sim_ir_min_lit_age(void);
void sim_ir_lit_counts(uint32_t *reads, uint32_t *young);

/* The port's pixel timing as the sensor model decodes it from the clock registers. */
uint32_t sim_sensor_byte_tcy(void);

#endif
