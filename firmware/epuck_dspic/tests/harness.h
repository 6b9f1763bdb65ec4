/* harness.h: drives one simulated robot (host port) for the tests: boot, send, run, read. */
#ifndef HARNESS_H
#define HARNESS_H

#include <stddef.h>
#include <stdint.h>
#include "epuck_host.h"

#define MS 10u                  /* ticks per millisecond */

epuck_host *r_boot(void);       /* new robot, powered on, banner drained */
void r_send(epuck_host *h, const void *data, size_t n);
void r_sends(epuck_host *h, const char *s);
/* Run `ticks`, return everything sent meanwhile (static buffer, NUL-terminated too). */
const uint8_t *r_run_read(epuck_host *h, uint32_t ticks, size_t *n);
/* Send, run 20 ms, compare all output with `want`; reports a hex diff on mismatch. */
int r_exchange(epuck_host *h, const void *req, size_t req_n, const void *want, size_t want_n);
int r_ascii(epuck_host *h, const char *req, const char *want);
int r_bytes_equal(const uint8_t *got, size_t got_n, const uint8_t *want, size_t want_n,
                  const char *what);

/* Fails and returns from the test when the exchange does not give exactly `want`. */
#define CHECK_ASCII(h, req, want)                                                    \
    do {                                                                             \
        if (!r_ascii(h, req, want)) {                                                \
            t_fail(__FILE__, __LINE__, "reply to %s", #req);                         \
            return;                                                                  \
        }                                                                            \
    } while (0)
#define CHECK_BIN(h, req, want)                                                      \
    do {                                                                             \
        if (!r_exchange(h, req, sizeof(req), want, sizeof(want))) {                  \
            t_fail(__FILE__, __LINE__, "reply to %s", #req);                         \
            return;                                                                  \
        }                                                                            \
    } while (0)

#endif
