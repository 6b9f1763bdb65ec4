/* sim_camera.c: the simulated camera: an SCCB-like I2C slave at 0xDC/0xDD with the register
 * file of one of the three e-puck sensors, and its output lines (VSYNC on RC4, HREF on RC3,
 * PCLK on RC14, data on RD8..RD15) generated from those registers and a scene.
 *
 * Model (ours; the sensors' datasheets are not at hand): a frame is VBLANK_LINES blank line
 * slots (VSYNC high during the first) and then one slot per output row; in a row slot HREF is
 * high for the row's bytes, then low for HBLANK_BYTES; PCLK runs all the time, one period per
 * byte, rising mid-byte; data is valid for the whole byte. Sub-sampling picks every n-th pixel
 * (no averaging). RGB565 goes high byte first. Register changes apply from the next frame.
 * What the clock registers do is modelled as: byte period = 2 Tcy x the dividers below. */
#include <string.h>
#include "sim_internal.h"

#define VBLANK_LINES 4u
#define HBLANK_BYTES 32u
enum { A_I2CRCV = 0x0200, A_I2CTRN = 0x0202, A_I2CBRG = 0x0204, A_I2CCON = 0x0206,
       A_I2CSTAT = 0x0208, A_LATC = 0x02D0 };
enum { SEN = 1, RSEN = 2, PEN = 4, RCEN = 8, ACKEN = 16 };
#define I2CEN 0x8000u
#define TRSTAT 0x4000u
#define ACKSTAT 0x8000u

static int kind;
static uint8_t regs[4][256];
static uint8_t bank;
static int in_reset;
static sim_rgb_fn scene_rgb;
static sim_grey_fn scene_grey;

/* I2C */
enum { OP_NONE, OP_COND, OP_TX, OP_RX, OP_ACK };
static int op;
static uint16_t op_bit;                /* I2CCON bit to clear at completion */
static uint64_t op_done;
static uint8_t tx_byte;
static enum { S_IDLE, S_ADDR, S_REG, S_WDATA, S_RDATA } slave;
static uint8_t ptr;
static sim_i2c_write log_[512];
static size_t log_n;

typedef struct {
    uint64_t t0, len;
    uint32_t P, L;                     /* byte and line periods, Tcy */
    uint32_t line_bytes, rows, bpp;
    int xs, ys, subx, suby, ox, oy;
} frame;
static frame cur;
static int have_frame;

static uint16_t r16(int b, int a)
{
    return (uint16_t)(regs[b][a] << 8 | regs[b][a + 1]);
}

static int scale(uint8_t code)
{
    return code == 0x40 ? 2 : (code == 0x80 ? 4 : 1);
}

static int po3030k_sub(uint8_t code)
{
    return code == 0x11 ? 2 : (code == 0x33 ? 4 : 1);
}

static frame decode(uint64_t t0)
{
    frame f;
    int xe, ye;
    memset(&f, 0, sizeof f);
    f.t0 = t0;
    f.bpp = 2;
    switch (kind) {
    case SIM_PO3030K:
        f.xs = r16(0, 0x08);
        f.ys = r16(0, 0x0A);
        xe = r16(0, 0x0C);
        ye = r16(0, 0x0E);
        if (xe <= f.xs || ye <= f.ys) {
            f.xs = f.ys = 0;
            xe = 640;
            ye = 480;
        }
        f.subx = f.suby = po3030k_sub(regs[0][0x20]);
        f.bpp = regs[0][0x4E] == 0x0C ? 1 : 2;
        f.P = 2u * (regs[0][0x1D] + 1u);
        break;
    case SIM_PO6030K: {
        static const uint8_t spd[4] = {0x10, 0x50, 0x90, 0xB0};
        int m = 1, i;
        for (i = 0; i < 4; i++)
            if (regs[0][0x91] == spd[i])
                m = 1 << i;
        f.xs = r16(1, 0x50);
        f.ys = 0;
        xe = 640;
        ye = 480;
        f.subx = scale(regs[1][0x80]);
        f.suby = scale(regs[1][0x81]);
        f.bpp = regs[1][0x38] == 0x0D ? 1 : 2;
        f.P = 2u * (uint32_t)m * (regs[1][0x68] + 1u);
        break;
    }
    default: /* SIM_PO8030D */
        f.ox = 68;
        f.oy = 4;
        f.xs = r16(0, 0x08);
        xe = r16(0, 0x0C);
        if (xe <= f.xs || xe > 68 + 640)
            xe = 68 + 640;
        f.ys = 0;
        ye = 4 + 480;
        f.subx = scale(regs[1][0x93]);
        f.suby = scale(regs[1][0x94]);
        f.bpp = regs[1][0x4E] == 0x43 ? 1 : 2;
        f.P = 2u * (1u << (regs[0][0x6A] & 3u)) * (regs[1][0xB7] + 1u);
        break;
    }
    if (xe < f.xs)
        xe = f.xs;
    f.line_bytes = (uint32_t)((xe - f.xs) / f.subx) * f.bpp;
    f.rows = (uint32_t)((ye - f.ys) / f.suby);
    f.L = (f.line_bytes + HBLANK_BYTES) * f.P;
    f.len = (uint64_t)(VBLANK_LINES + f.rows) * f.L;
    return f;
}

static const frame *frame_at(uint64_t t)
{
    if (!have_frame) {
        cur = decode(0);
        have_frame = 1;
    }
    while (t >= cur.t0 + cur.len)
        cur = decode(cur.t0 + cur.len);
    return &cur;
}

void cam_reset_state(void)
{
    kind = SIM_CAM_NONE;
    memset(regs, 0, sizeof regs);
    bank = 0;
    in_reset = 0;
    op = OP_NONE;
    slave = S_IDLE;
    log_n = 0;
    have_frame = 0;
}

void sim_sensor(int k)
{
    kind = k;
}

void sim_scene(sim_rgb_fn rgb, sim_grey_fn grey)
{
    scene_rgb = rgb;
    scene_grey = grey;
}

const sim_i2c_write *sim_i2c_log(size_t *n)
{
    *n = log_n;
    return log_;
}

void sim_i2c_log_clear(void)
{
    log_n = 0;
}

uint32_t sim_sensor_byte_tcy(void)
{
    if (kind == SIM_CAM_NONE)
        return 0;
    return decode(0).P;
}

/* ---- I2C slave ---- */
static int present(void)
{
    return kind != SIM_CAM_NONE && !in_reset;
}

static uint8_t reg_read(uint8_t r)
{
    static const uint16_t ids[4] = {0, 0x3030, 0x6030, 0x8030};
    if (r == 0x00)
        return (uint8_t)(ids[kind] >> 8);
    if (r == 0x01)
        return (uint8_t)(ids[kind] & 0xFF);
    return regs[kind == SIM_PO3030K ? 0 : bank][r];
}

/* Returns 1 for ACK. */
static int slave_rx(uint8_t b)
{
    if (!present())
        return 0;
    switch (slave) {
    case S_ADDR:
        if (b == 0xDC) { slave = S_REG; return 1; }
        if (b == 0xDD) { slave = S_RDATA; return 1; }
        slave = S_IDLE;
        return 0;
    case S_REG:
        ptr = b;
        slave = S_WDATA;
        return 1;
    case S_WDATA:
        if (log_n < sizeof log_ / sizeof log_[0]) {
            log_[log_n].bank = kind == SIM_PO3030K ? 0 : bank;
            log_[log_n].reg = ptr;
            log_[log_n].val = b;
            log_n++;
        }
        if (kind != SIM_PO3030K && ptr == 0x03)
            bank = b & 3u;
        else
            regs[kind == SIM_PO3030K ? 0 : bank][ptr] = b;
        ptr++;
        return 1;
    default:
        return 0;
    }
}

static uint64_t bit_tcy(void)
{
    return (uint64_t)R(A_I2CBRG) + 1u + SIM_FCY / 1111111u;
}

static void begin(int o, uint16_t bit, uint64_t bits)
{
    op = o;
    op_bit = bit;
    op_done = sim_t + bits * bit_tcy();
}

void cam_sync(void)
{
    uint16_t con = R(A_I2CCON), old = sim_shadow[A_I2CCON / 2];
    uint16_t set = (uint16_t)(con & ~old);
    uint16_t latc = R(A_LATC);
    if (!(latc & (1u << 13)) && (sim_shadow[A_LATC / 2] & (1u << 13)))
        in_reset = 1;
    if ((latc & (1u << 13)) && in_reset) {
        in_reset = 0;                   /* out of reset: power-on registers */
        memset(regs, 0, sizeof regs);
        bank = 0;
        have_frame = 0;
    }
    sim_shadow[A_LATC / 2] = latc;
    sim_shadow[A_I2CCON / 2] = con;
    if (!(con & I2CEN) || op != OP_NONE)
        return;
    if (R(A_I2CTRN) != 0xFFFFu) {
        tx_byte = (uint8_t)R(A_I2CTRN);
        sim_set(A_I2CTRN, 0xFFFFu);
        sim_set(A_I2CSTAT, (uint16_t)(R(A_I2CSTAT) | TRSTAT));
        begin(OP_TX, 0, 9);
    } else if (set & (SEN | RSEN)) {
        begin(OP_COND, (uint16_t)(set & (SEN | RSEN)), 1);
    } else if (set & PEN) {
        begin(OP_COND, PEN, 1);
    } else if (set & RCEN) {
        begin(OP_RX, RCEN, 8);
    } else if (set & ACKEN) {
        begin(OP_ACK, ACKEN, 1);
    }
}

uint64_t cam_i2c_next(void)
{
    return op == OP_NONE ? UINT64_MAX : op_done;
}

void cam_i2c_event(void)
{
    int o = op;
    op = OP_NONE;
    if (o == OP_TX) {
        int ack = slave_rx(tx_byte);
        uint16_t st = (uint16_t)(R(A_I2CSTAT) & ~(TRSTAT | ACKSTAT));
        sim_set(A_I2CSTAT, (uint16_t)(st | (ack ? 0u : ACKSTAT)));
    } else {
        if (o == OP_COND)
            slave = op_bit == PEN ? S_IDLE : S_ADDR;
        if (o == OP_RX) {
            sim_set(A_I2CRCV, present() && slave == S_RDATA ? reg_read(ptr) : 0xFFu);
            ptr++;
        }
        sim_set(A_I2CCON, (uint16_t)(R(A_I2CCON) & ~op_bit));
    }
    cam_sync();                         /* an operation the port queued meanwhile */
}

/* ---- output lines ---- */
uint64_t cam_edge_next(uint64_t after, int *is_vsync)
{
    const frame *f;
    uint64_t dt, r;
    if (kind == SIM_CAM_NONE || in_reset) {
        *is_vsync = 0;
        return UINT64_MAX;
    }
    f = frame_at(after);
    if (after < f->t0) {
        *is_vsync = 1;
        return f->t0;
    }
    dt = after - f->t0;                 /* the edge must be > after */
    r = dt / f->L + 1u;                 /* first slot starting after `after` */
    if (r < VBLANK_LINES)
        r = VBLANK_LINES;
    if (r < VBLANK_LINES + f->rows) {
        *is_vsync = 0;
        return f->t0 + r * f->L;
    }
    *is_vsync = 1;
    return f->t0 + f->len;              /* next frame start */
}

static int href_byte(const frame *f, uint64_t *row, uint64_t *byte, uint64_t *dt_out)
{
    uint64_t dt = sim_t - f->t0, slot = dt / f->L, within = dt % f->L;
    *dt_out = dt;
    if (slot < VBLANK_LINES || slot >= VBLANK_LINES + f->rows || within >= (uint64_t)f->line_bytes * f->P)
        return 0;
    *row = slot - VBLANK_LINES;
    *byte = within / f->P;
    return 1;
}

uint16_t cam_portc_pins(void)
{
    const frame *f;
    uint64_t row, byte, dt;
    uint16_t pins = 0;
    if (kind == SIM_CAM_NONE || in_reset)
        return 0;
    f = frame_at(sim_t);
    if (href_byte(f, &row, &byte, &dt))
        pins |= 1u << 3;
    if (dt / f->L == 0)
        pins |= 1u << 4;
    if (dt % f->P >= f->P / 2u)
        pins |= 1u << 14;
    return pins;
}

uint8_t cam_data(void)
{
    const frame *f;
    uint64_t row, byte, dt;
    int x, y;
    if (kind == SIM_CAM_NONE || in_reset)
        return 0;
    f = frame_at(sim_t);
    if (!href_byte(f, &row, &byte, &dt))
        return 0;
    x = f->xs + (int)(byte / f->bpp) * f->subx - f->ox;
    y = f->ys + (int)row * f->suby - f->oy;
    if (x < 0 || x >= 640 || y < 0 || y >= 480)
        return 0;
    if (f->bpp == 1)
        return scene_grey ? scene_grey(x, y) : 0x80;
    {
        uint16_t v = scene_rgb ? scene_rgb(x, y) : 0x8410u;
        return (uint8_t)(byte % 2u == 0u ? v >> 8 : v & 0xFFu);
    }
}
