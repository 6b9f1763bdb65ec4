/* test_ir.c: IR sampling (ambient and lit per pair, about 64 Hz per sensor) and the K
 * calibration that subtracts a per-sensor mean, clamped at zero. */
#include "t.h"
#include "harness.h"

TEST(ir_prox_is_ambient_minus_lit)
{
    epuck_host *h = r_boot();
    epuck_host_set_ir(h, 0, 3000, 700);
    epuck_host_set_ir(h, 5, 100, 400);           /* lit reading floors at 0: prox 100 */
    epuck_host_run(h, 20 * MS);
    CHECK_ASCII(h, "N\r", "n,700,0,0,0,0,100,0,0\r\n");
    CHECK_ASCII(h, "O\r", "o,3000,0,0,0,0,100,0,0\r\n");
    epuck_host_free(h);
}

TEST(ir_sampling_rate_about_64_hz)
{
    epuck_host *h = r_boot();
    static const uint8_t req[2] = { 0xb2, 0 };
    int i, changes = 0, last = -1;
    /* the reflection changes every tick; each new lit sample shows up as a new N value */
    for (i = 0; i < 10000; i++) {
        epuck_host_set_ir(h, 2, 4000, (uint16_t)(1 + i % 3000));
        if (i % 10 == 0) {
            uint8_t out[32];
            int v;
            r_send(h, req, 2);
            epuck_host_run(h, 1);
            if (epuck_host_uart_out(h, out, sizeof out) != 16) {
                t_fail(__FILE__, __LINE__, "no N reply");
                return;
            }
            v = out[4] | (out[5] << 8);
            if (v != last)
                changes++;
            last = v;
        } else {
            epuck_host_run(h, 1);
        }
    }
    if (changes < 62 || changes > 66) {
        t_fail(__FILE__, __LINE__, "%d new samples of sensor 2 in 1 s, want about 64", changes);
        return;
    }
    epuck_host_free(h);
}

TEST(ir_calibration_subtracts_mean)
{
    epuck_host *h = r_boot();
    unsigned i;
    size_t n;
    const uint8_t *got;
    for (i = 0; i < 8; i++)
        epuck_host_set_ir(h, i, 2000, (uint16_t)(50 + 10 * i));
    epuck_host_run(h, 20 * MS);
    r_sends(h, "K\r");
    got = r_run_read(h, 20 * MS, &n);
    CHECK(r_bytes_equal(got, n,
          (const uint8_t *)"k, Starting calibration - Remove any object in sensors range\r\n",
          62, "K line 1"));
    r_sends(h, "N\r");                           /* waits until calibration is done */
    got = r_run_read(h, 1100 * MS, &n);
    CHECK(r_bytes_equal(got, n, (const uint8_t *)"k, Calibration finished\r\nn,0,0,0,0,0,0,0,0\r\n",
          44, "K line 2 + N"));
    epuck_host_set_ir(h, 0, 2000, 300);          /* 300 - 50 */
    epuck_host_set_ir(h, 1, 2000, 10);           /* below the mean: clamped */
    epuck_host_run(h, 20 * MS);
    CHECK_ASCII(h, "N\r", "n,250,0,0,0,0,0,0,0\r\n");
    epuck_host_free(h);
}
