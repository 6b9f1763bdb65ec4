// Configuration files: a good file, unknown keys, bad types, out-of-range values and syntax
// errors are reported with the file, line and key name.
#include <gtest/gtest.h>

#include "config.hpp"
#include "config_testing.hpp"

using namespace agent_host::app;
using config_testing::joined;

TEST(Config, GoodFileSetsEveryKindOfValue) {
  AgentConfig c;
  const auto errors = load_toml(c, R"(
[robot]
id = 3
device = "/dev/rfcomm3"
[bus]
connect = ["tcp/10.0.0.1:7447", "tcp/10.0.0.2:7447"]
[planner]
mu1 = 2          # an integer is accepted for a float
distance_exponent = 1.5
[charge]
curve = "quadratic"
[avoidance]
thresholds = [300, 300, 250, 250, 250, 250, 300, 300]
[heading]
mode = "proportional"
tolerance_deg = 2.0
[camera]
enabled = false
)", "good.toml");
  ASSERT_TRUE(errors.empty()) << joined(errors);
  EXPECT_EQ(c.robot_id, 3);
  EXPECT_EQ(c.device, "/dev/rfcomm3");
  EXPECT_EQ(c.connect.size(), 2u);
  EXPECT_DOUBLE_EQ(c.controller.planner.mu1, 2.0);
  EXPECT_DOUBLE_EQ(c.controller.planner.distance_exponent, 1.5);
  EXPECT_EQ(c.controller.planner.charge.curve, agent_host::control::ChargeCurve::kQuadratic);
  EXPECT_EQ(c.controller.avoidance.thresholds[2], 250);
  EXPECT_EQ(c.controller.heading.mode, agent_host::control::HeadingMode::kProportional);
  EXPECT_NEAR(c.controller.heading.tolerance, 2.0 * 3.14159265358979 / 180, 1e-12);
  EXPECT_FALSE(c.camera);
  EXPECT_TRUE(validate(c).empty()) << joined(validate(c));
}

TEST(Config, UnknownKeysAreRejectedByName) {
  AgentConfig c;
  const auto e = joined(load_toml(c, "speed = 3\n[planner]\nmu4 = 1.0\n[robto]\nid = 2\n", "typo.toml"));
  EXPECT_NE(e.find("typo.toml:1: unknown key 'speed'"), std::string::npos) << e;
  EXPECT_NE(e.find("typo.toml:3: unknown key 'planner.mu4'"), std::string::npos) << e;
  EXPECT_NE(e.find("typo.toml:5: unknown key 'robto.id'"), std::string::npos) << e;
}

TEST(Config, BadTypesAndOutOfRangeValuesNameTheKey) {
  AgentConfig c;
  const auto e = joined(load_toml(c, R"(
[robot]
id = "three"
[planner]
distance_exponent = 9.0
[avoidance]
thresholds = [300, 300]
weights_left = [1, 1, 1, 1, 1, 1, 1, "x"]
[camera]
enabled = 1
[heading]
mode = "bangbang"
)", "bad.toml"));
  EXPECT_NE(e.find("bad.toml:3: robot.id: expected an integer, got a string"), std::string::npos) << e;
  EXPECT_NE(e.find("planner.distance_exponent: value 9.0 is out of range [0.0, 8.0]"), std::string::npos) << e;
  EXPECT_NE(e.find("avoidance.thresholds: expected 8 values, got 2"), std::string::npos) << e;
  EXPECT_NE(e.find("avoidance.weights_left: element 7: expected a number, got a string"), std::string::npos) << e;
  EXPECT_NE(e.find("camera.enabled: expected true or false, got an integer"), std::string::npos) << e;
  EXPECT_NE(e.find("heading.mode: expected one of bang_bang|proportional"), std::string::npos) << e;
  EXPECT_EQ(c.robot_id, 1);  // rejected values leave the default in place
}

TEST(Config, SyntaxErrorsGiveTheLine) {
  AgentConfig c;
  const auto e = joined(load_toml(c, "[robot]\nid = = 3\n", "broken.toml"));
  EXPECT_NE(e.find("broken.toml:2: TOML syntax error"), std::string::npos) << e;
}

TEST(Config, AWatchdogShorterThanTwoControlPeriodsIsRefused) {
  // At control.rate_hz 1 the default 500 ms watchdog stopped the robot half of every step.
  AgentConfig c;
  c.device = "/dev/rfcomm1";
  c.rate_hz = 1.0;
  const auto e = joined(validate(c));
  EXPECT_NE(e.find("link.watchdog_ms (500) is under two control periods (2000 ms"), std::string::npos) << e;
  c.watchdog_ms = 0;  // off: nothing to feed
  EXPECT_TRUE(validate(c).empty()) << joined(validate(c));
  c.watchdog_ms = 2000;
  EXPECT_TRUE(validate(c).empty()) << joined(validate(c));
}
