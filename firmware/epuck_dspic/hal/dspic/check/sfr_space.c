/* sfr_space.c: for `make dspic-check` only: the stand-in SFR array, so the host can also link
 * the port with the core and prove every hal.h function is implemented. */
#include <stdint.h>

volatile uint16_t epk_sfr_space[0x0800u / 2u];
