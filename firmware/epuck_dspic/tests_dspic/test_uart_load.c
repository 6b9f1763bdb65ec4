/* test_uart_load.c: the UART at 115200 loses no byte while the camera captures frame after
 * frame (the line interrupt is the one long interrupt; the receive FIFO must bridge it), and
 * the harness does see losses when a line is too long for the FIFO. */
#include <stdio.h>
#include <string.h>
#include "t.h"
#include "dsim.h"

#define N_CMDS 400

/* Streams N_CMDS speed commands back to back while `load` keeps the camera busy; returns
 * the number of "d\r\n" replies. */
static int stream_with_camera(d_camera_load *load)
{
    static uint8_t got[16384];
    char cmd[32];
    size_t n = 0, i;
    int k, replies = 0;
    for (k = 0; k < N_CMDS; k++) {
        int len = snprintf(cmd, sizeof cmd, "D,%d,%d\r", 100 + k % 50, -(k % 70));
        sim_uart_send(cmd, (size_t)len);
    }
    while (sim_uart_queued() || n == 0) {
        d_load_step(load);
        sim_run(SIM_US(100));
        n += sim_uart_take(got + n, sizeof got - n);
    }
    for (i = 0; i < 200; i++) {             /* the last replies */
        d_load_step(load);
        sim_run(SIM_US(100));
        n += sim_uart_take(got + n, sizeof got - n);
    }
    for (i = 0; i + 2 < n; i += 3)
        if (memcmp(got + i, "d\r\n", 3) == 0)
            replies++;
    return replies;
}

TEST(uart_at_115200_loses_no_byte_while_frames_are_captured)
{
    static d_camera_load load;
    int replies;
    d_boot(SIM_PO6030K);
    replies = stream_with_camera(&load);
    CHECK_INT(sim_uart_rx_lost(), 0);
    CHECK_INT(g_port.uart_overruns, 0);
    CHECK_INT(g_epk.err.rx_overflow, 0);
    CHECK_INT(g_epk.err.unknown, 0);
    CHECK_INT(replies, N_CMDS);
    CHECK(load.frames >= 3);                /* the camera really ran meanwhile */
    CHECK_INT(load.bad, 0);
    CHECK_INT(g_port.cam_sync_errors, 0);
}

TEST(uart_loses_no_byte_with_po3030k_and_po8030d_capturing)
{
    int k;
    for (k = SIM_PO3030K; k <= SIM_PO8030D; k += 2) {
        static d_camera_load load;
        memset(&load, 0, sizeof load);
        d_boot(k);
        CHECK_INT(stream_with_camera(&load), N_CMDS);
        CHECK_INT(sim_uart_rx_lost(), 0);
        CHECK(load.frames >= 3);
        CHECK_INT(load.bad, 0);
    }
}

TEST(a_line_longer_than_the_receive_fifo_can_bridge_loses_bytes_and_counts_them)
{
    static d_camera_load load;
    d_boot(SIM_PO6030K);
    CHECK(strcmp(d_ascii("J,0,640,5,1\r", 40), "j\r\n") == 0);  /* 640 bytes a line */
    (void)stream_with_camera(&load);
    CHECK(sim_uart_rx_lost() > 0);
    CHECK(g_port.uart_overruns > 0);        /* the port saw it too */
}
