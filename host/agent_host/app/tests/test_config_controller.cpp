// Named controller configurations: control.controller is applied before the other keys wherever
// it stands, --controller wins over the file's, and unknown names are errors naming the choices.
#include <gtest/gtest.h>

#include "cli.hpp"
#include "config.hpp"
#include "config_testing.hpp"

#include <array>
#include <cstdio>
#include <fstream>

using namespace agent_host::app;
using config_testing::joined;

TEST(ConfigController, DefaultEscapesThesisIsAppendixC) {
  AgentConfig c;
  EXPECT_EQ(c.controller_name, "default");
  EXPECT_TRUE(c.controller.stuck.enabled);
  EXPECT_GT(c.controller.escape_turn_speed, 0);
  ASSERT_TRUE(load_toml(c, "[control]\ncontroller = \"thesis\"\n", "t.toml").empty());
  EXPECT_FALSE(c.controller.stuck.enabled);
  EXPECT_EQ(c.controller.escape_turn_speed, 0);
  EXPECT_FALSE(c.controller.planner.charge.visit_gating);
  EXPECT_NE(to_toml(c).find("controller = \"thesis\""), std::string::npos);
}

TEST(ConfigController, OtherKeysModifyTheNamedConfigurationWhateverTheirOrder) {
  AgentConfig c;
  const auto e = load_toml(c, "[charge]\nq_max = 0.4\n[stuck]\nenabled = true\n[control]\ncontroller = \"thesis\"\n", "o.toml");
  ASSERT_TRUE(e.empty()) << joined(e);
  EXPECT_EQ(c.controller_name, "thesis");
  EXPECT_DOUBLE_EQ(c.controller.planner.charge.q_max, 0.4);
  EXPECT_TRUE(c.controller.stuck.enabled);
  EXPECT_FALSE(c.controller.planner.charge.visit_gating);
}

TEST(ConfigController, UnknownNameIsAnErrorListingTheChoices) {
  AgentConfig c;
  const auto e = joined(load_toml(c, "[control]\ncontroller = \"thesys\"\n", "u.toml"));
  EXPECT_NE(e.find("u.toml:2: control.controller: unknown controller 'thesys' (one of default, thesis)"),
            std::string::npos) << e;
  auto cli = parse_command_line(3, std::array<const char*, 3>{"agent_host", "--controller", "x"}.data());
  EXPECT_EQ(cli.exit_code, 2);
  EXPECT_NE(joined(cli.errors).find("--controller: unknown controller 'x'"), std::string::npos) << joined(cli.errors);
}

TEST(ConfigController, CommandLineNameWinsOverTheFileAndKeepsTheFilesKeys) {
  const std::string path = ::testing::TempDir() + "agent_controller_test.toml";
  {
    std::ofstream f(path);
    f << "[control]\ncontroller = \"default\"\n[escape]\nmax_duration_s = 33.0\n";
  }
  const char* argv[] = {"agent_host", "--device", "/dev/null", "--config", path.c_str(), "--controller", "thesis",
                        "--stuck.window_s", "45"};
  auto cli = parse_command_line(9, argv);
  std::remove(path.c_str());
  ASSERT_TRUE(cli.errors.empty()) << joined(cli.errors);
  EXPECT_EQ(cli.config.controller_name, "thesis");
  EXPECT_FALSE(cli.config.controller.stuck.enabled);
  EXPECT_DOUBLE_EQ(cli.config.controller.escape.max_duration_s, 33.0);
  EXPECT_DOUBLE_EQ(cli.config.controller.stuck.window_s, 45.0);
}

TEST(ConfigController, GeodesicGoalAndSpinKeysLoadAndUnknownOnesAreRejected) {
  AgentConfig c;
  const auto e = load_toml(c,
                           "[geodesic]\nenabled = true\nmin_fill = 0.3\nfill_radius = 2\ngoal_force = 80.0\n"
                           "sum_weight = 0.5\ngoal_min_charge = 0.25\ngoal_turn_cm = 5.0\ngoal_spread_cm = 30.0\n"
                           "switch_cm = 15.0\nhold_s = 2.5\nrelease_cm = 30.0\ngive_up_s = 25.0\ngive_up_radius_cm = 15.0\n"
                           "ban_s = 90.0\nno_goal_sum = true\n[heading]\nspin_above_deg = 90.0\nspin_speed = 300\n",
                           "g.toml");
  ASSERT_TRUE(e.empty()) << joined(e);
  const auto& g = c.controller.planner.geodesic;
  EXPECT_TRUE(g.enabled);
  EXPECT_DOUBLE_EQ(g.min_fill, 0.3);
  EXPECT_EQ(g.fill_radius, 2);
  EXPECT_DOUBLE_EQ(g.goal_force, 80.0);
  EXPECT_DOUBLE_EQ(g.sum_weight, 0.5);
  EXPECT_DOUBLE_EQ(g.goal_min_charge, 0.25);
  EXPECT_DOUBLE_EQ(g.goal_turn_cm, 5.0);
  EXPECT_DOUBLE_EQ(g.goal_spread_cm, 30.0);
  EXPECT_DOUBLE_EQ(g.switch_cm, 15.0);
  EXPECT_DOUBLE_EQ(g.hold_s, 2.5);
  EXPECT_DOUBLE_EQ(g.release_cm, 30.0);
  EXPECT_DOUBLE_EQ(g.give_up_s, 25.0);
  EXPECT_DOUBLE_EQ(g.give_up_radius_cm, 15.0);
  EXPECT_DOUBLE_EQ(g.ban_s, 90.0);
  EXPECT_TRUE(g.no_goal_sum);
  EXPECT_NEAR(c.controller.heading.spin_above, 3.14159265358979 / 2, 1e-9);
  EXPECT_EQ(c.controller.heading.spin_speed, 300);
  // The round trip keeps them.
  AgentConfig back;
  ASSERT_TRUE(load_toml(back, to_toml(c), "back.toml").empty());
  EXPECT_DOUBLE_EQ(back.controller.planner.geodesic.goal_force, 80.0);
  EXPECT_DOUBLE_EQ(back.controller.planner.geodesic.hold_s, 2.5);
  EXPECT_DOUBLE_EQ(back.controller.planner.geodesic.release_cm, 30.0);
  EXPECT_DOUBLE_EQ(back.controller.planner.geodesic.give_up_s, 25.0);
  EXPECT_TRUE(back.controller.planner.geodesic.no_goal_sum);
  EXPECT_NEAR(back.controller.heading.spin_above, c.controller.heading.spin_above, 1e-9);
  // Unknown keys and values out of range are errors naming the key.
  AgentConfig d;
  EXPECT_NE(joined(load_toml(d, "[geodesic]\ngoal_forse = 1.0\n", "u.toml")).find("goal_forse"), std::string::npos);
  EXPECT_NE(joined(load_toml(d, "[geodesic]\ngoal_min_charge = 2.0\n", "r.toml")).find("goal_min_charge"), std::string::npos);
  EXPECT_NE(joined(load_toml(d, "[heading]\nspin_above_deg = 0.0\n", "s.toml")).find("spin_above_deg"), std::string::npos);
  EXPECT_NE(joined(load_toml(d, "[geodesic]\nhold_s = -1.0\n", "h.toml")).find("hold_s"), std::string::npos);
  // release_cm below switch_cm would leave the goal before it entered it: the controller check names it.
  AgentConfig rc;
  ASSERT_TRUE(load_toml(rc, "[geodesic]\nswitch_cm = 20.0\nrelease_cm = 10.0\n", "rc.toml").empty());
  EXPECT_NE(joined(validate(rc)).find("release_cm"), std::string::npos) << joined(validate(rc));
  // The thesis configuration has none of the geodesic terms.
  AgentConfig t;
  ASSERT_TRUE(load_toml(t, "[control]\ncontroller = \"thesis\"\n", "t.toml").empty());
  EXPECT_FALSE(t.controller.planner.geodesic.enabled);
  EXPECT_EQ(t.controller.planner.geodesic.goal_force, 0.0);
}
