/* test_vectors.c: replays every exchange of protocol/vectors/serial.vec through the core
 * (procedure in that file's header) and compares replies byte for byte; a deliberately
 * altered vector must fail. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "t.h"
#include "harness.h"
#include "vecfile.h"

static vec_t *vecs;
static int nvec;

static int load(void)
{
    if (!vecs)
        nvec = vec_load(EPK_VECTORS, &vecs);
    return nvec;
}

static void fill_frame(void *user, const epuck_host_cam_req *r, uint8_t *d, size_t n)
{
    int fill = *(const int *)user;
    size_t i;
    (void)r;
    for (i = 0; i < n; i++)
        d[i] = (uint8_t)(fill < 0 ? i & 0xffu : (unsigned)fill);
}

static uint32_t ms_field(const vec_t *v, const char *key, uint32_t dflt)
{
    long x;
    return vec_ints(v, key, &x, 1) ? (uint32_t)x : dflt;
}

static void set_ir(epuck_host *h, const vec_t *v, const char *key)
{
    long ir[16];
    int i;
    if (vec_ints(v, key, ir, 16) == 16)
        for (i = 0; i < 8; i++)
            epuck_host_set_ir(h, (unsigned)i, (uint16_t)ir[2 * i], (uint16_t)ir[2 * i + 1]);
}

/* One exchange; returns 1 when the output equals want. */
static int run_exchange(const vec_t *req, const uint8_t *want, size_t want_n, int quiet)
{
    static int fill;
    epuck_host *h = r_boot();
    char buf[1024], *tok;
    long x[3];
    size_t n;
    const uint8_t *got;
    int ok;
    if (vec_ints(req, "x_sel", x, 1))
        epuck_host_set_selector(h, (uint8_t)x[0]);
    if (vec_ints(req, "x_acc", x, 3) == 3)
        epuck_host_set_acc(h, (int16_t)x[0], (int16_t)x[1], (int16_t)x[2]);
    set_ir(h, req, "x_ir");
    if (vec_field(req, "x_cam", buf, sizeof buf)) {
        fill = strncmp(buf, "fill:", 5) == 0 ? (int)strtol(buf + 5, NULL, 16) : -1;
        epuck_host_set_camera(h, fill_frame, &fill);
    }
    epuck_host_run(h, 100 * MS);
    if (vec_field(req, "x_setup", buf, sizeof buf))
        for (tok = strtok(buf, ","); tok; tok = strtok(NULL, ",")) {
            const vec_t *s = vec_find(vecs, nvec, tok);
            if (!s) {
                fprintf(stderr, "  %s: unknown x_setup %s\n", req->name, tok);
                epuck_host_free(h);
                return 0;
            }
            r_send(h, s->data, s->n);
            (void)r_run_read(h, ms_field(s, "x_wait_ms", 20) * MS, &n);
        }
    set_ir(h, req, "x_ir2");
    epuck_host_run(h, ms_field(req, "x_run_ms", 0) * MS);
    while (epuck_host_uart_out(h, (uint8_t *)buf, sizeof buf))
        ;
    r_send(h, req->data, req->n);
    got = r_run_read(h, ms_field(req, "x_wait_ms", 20) * MS, &n);
    ok = n == want_n && memcmp(got, want, n) == 0;
    if (!ok && !quiet)
        (void)r_bytes_equal(got, n, want, want_n, req->name);
    epuck_host_free(h);
    return ok;
}

static int is_request(const vec_t *v)
{
    size_t l = strlen(v->message);
    return l > 4 && strcmp(v->message + l - 4, ".req") == 0;
}

static const vec_t *reply_for(const vec_t *req)
{
    char buf[64];
    int i;
    for (i = 0; i < nvec; i++)
        if (vec_field(&vecs[i], "x_req", buf, sizeof buf) && strcmp(buf, req->name) == 0)
            return &vecs[i];
    return NULL;
}

TEST(vectors_every_exchange_byte_exact)
{
    int i, exchanges = 0, bad = 0;
    CHECK(load() > 100);
    for (i = 0; i < nvec; i++) {
        const vec_t *rep;
        if (!is_request(&vecs[i]))
            continue;
        rep = reply_for(&vecs[i]);
        if (!rep) {
            fprintf(stderr, "  %s (line %d): no reply vector\n", vecs[i].name, vecs[i].line);
            bad++;
            continue;
        }
        exchanges++;
        if (!run_exchange(&vecs[i], rep->data, rep->n, 0))
            bad++;
    }
    CHECK_INT(bad, 0);
    CHECK(exchanges > 90);
}

TEST(vectors_altered_vector_fails)
{
    const vec_t *req, *rep;
    uint8_t *alt;
    vec_t changed;
    CHECK(load() > 0);
    req = vec_find(vecs, nvec, "ascii_q_motion_wrap");
    CHECK(req != NULL);
    rep = reply_for(req);
    CHECK(rep != NULL && rep->n > 4);
    CHECK(run_exchange(req, rep->data, rep->n, 1));
    alt = malloc(rep->n);
    memcpy(alt, rep->data, rep->n);
    alt[3] ^= 0x01;                                  /* one digit of the reply */
    CHECK(!run_exchange(req, alt, rep->n, 1));
    CHECK(!run_exchange(req, rep->data, rep->n - 1, 1));
    changed = *req;
    changed.data = alt;
    memcpy(alt, "C\r", 2);                           /* another request */
    changed.n = 2;
    CHECK(!run_exchange(&changed, rep->data, rep->n, 1));
    free(alt);
}
