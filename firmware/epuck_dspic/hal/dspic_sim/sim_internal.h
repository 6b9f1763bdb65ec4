/* sim_internal.h: what sim.c and sim_camera.c share (not for tests). */
#ifndef SIM_INTERNAL_H
#define SIM_INTERNAL_H

#include "sim.h"

#define SIM_NSFR (0x0800u / 2u)
extern volatile uint16_t sim_sfr[SIM_NSFR];
extern uint16_t sim_shadow[SIM_NSFR];
extern uint64_t sim_t;                 /* now, Tcy */

#define R(addr) sim_sfr[(addr) / 2u]
/* The simulation's own writes keep the shadow equal, so only the port's writes differ. */
static inline void sim_set(uint16_t addr, uint16_t v)
{
    sim_sfr[addr / 2u] = v;
    sim_shadow[addr / 2u] = v;
}

/* sim_camera.c */
void cam_reset_state(void);
void cam_sync(void);                   /* the port's writes to I2C / LATC */
uint64_t cam_i2c_next(void);           /* next I2C completion, UINT64_MAX if none */
void cam_i2c_event(void);
uint64_t cam_edge_next(uint64_t after, int *is_vsync);   /* next VSYNC / HREF rising edge */
uint16_t cam_portc_pins(void);         /* VSYNC, HREF, PCLK levels now */
uint8_t cam_data(void);                /* RD8..RD15 now */

#endif
