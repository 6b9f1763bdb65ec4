/* test_adc_orientation.c: the IR and accelerometer readings come from the scanning ADC
 * without any interrupt waiting for a conversion; the camera mounting is read from the
 * data-EEPROM word at 0x7FFFFE. */
#include <stdio.h>
#include <string.h>
#include "t.h"
#include "dsim.h"

TEST(ir_readings_reach_the_client_from_the_scanning_adc)
{
    int i;
    const char *r;
    char want[128];
    d_boot(SIM_PO3030K);
    for (i = 0; i < 8; i++)
        sim_ir(i, (uint16_t)(3000 + i), (uint16_t)(100 * (i + 1)));
    sim_run(100u * MS_TCY);
    r = d_ascii("N\r", 20);
    CHECK(strcmp(r, "n,100,200,300,400,500,600,700,800\r\n") == 0);
    r = d_ascii("O\r", 20);
    snprintf(want, sizeof want, "o,3000,3001,3002,3003,3004,3005,3006,3007\r\n");
    CHECK(strcmp(r, want) == 0);
}

TEST(accelerometer_readings_reach_the_client)
{
    d_boot(SIM_PO3030K);
    sim_acc(2100, 1900, 2900);
    sim_run(50u * MS_TCY);
    CHECK(strcmp(d_ascii("a\r", 20), "a,2100,1900,2900\r\n") == 0);
}

TEST(no_interrupt_waits_for_the_adc)
{
    d_boot(SIM_PO6030K);
    sim_ir(0, 2000, 500);
    sim_run(200u * MS_TCY);
    CHECK(sim_stats()->count[SIM_IRQ_AD] > 1000);
    CHECK_INT(sim_adc_waits(), 0);
    /* the tick interrupt stays short: no 11 us conversions inside it */
    CHECK(sim_stats()->max_tcy[SIM_IRQ_T1] < 400u);
}

TEST(lit_ir_readings_are_sampled_well_after_the_led_went_on)
{
    d_boot(SIM_PO6030K);
    sim_run(200u * MS_TCY);
    CHECK(sim_ir_min_lit_age() != UINT64_MAX);
    CHECK(sim_ir_min_lit_age() >= SIM_US(70));
}

TEST(camera_orientation_comes_from_bits_15_14_of_the_last_eeprom_word)
{
    static const struct { uint16_t word; uint8_t want; } cases[] = {
        {0xFFFF, EPK_CAM_UPRIGHT}, {0x7FFF, EPK_CAM_TURNED_90},
        {0xBFFF, EPK_CAM_TURNED_270}, {0x3FFF, EPK_CAM_UPRIGHT}, {0x4000, EPK_CAM_TURNED_90},
    };
    size_t i;
    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        sim_reset();
        sim_prog_word(0x7F, 0xFFFE, cases[i].word);
        CHECK_INT(hal_camera_orientation(&g_port), cases[i].want);
        CHECK_INT(hal_hw_version(&g_port), cases[i].word);
    }
}
