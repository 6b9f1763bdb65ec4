// Per-robot settings: the host's IR calibration ([ir]), wheel factors, camera mounting; and the
// start-up log line that shows which settings differ from the defaults (how a per-robot
// override is seen in a run's log).
#include <gtest/gtest.h>

#include "config.hpp"
#include "config_testing.hpp"

using namespace agent_host::app;
using config_testing::joined;

TEST(ConfigRobot, IrWheelAndCameraKeysAreRead) {
  AgentConfig c;
  const auto errors = load_toml(c, R"(
[ir]
calibrate = false
offsets = [10, 0, 3, 0, 0, 0, 0, 40]
samples = 4
calibration_file = "run/agent-2-calibration.json"
[wheel]
factors = [1.0, 1.05]
[camera]
orientation = 1
[avoidance]
thresholds = [300, 300, 300, 300, 300, 300, 300, 300]
)", "robot.toml");
  ASSERT_TRUE(errors.empty()) << joined(errors);
  EXPECT_FALSE(c.ir_calibrate);
  EXPECT_EQ(c.ir_offsets[0], 10);
  EXPECT_EQ(c.ir_offsets[7], 40);
  EXPECT_EQ(c.ir_samples, 4);
  EXPECT_EQ(c.ir_calibration_file, "run/agent-2-calibration.json");
  EXPECT_DOUBLE_EQ(c.wheel_factors[1], 1.05);
  EXPECT_EQ(c.camera_orientation, 1);
}

TEST(ConfigRobot, DefaultsCalibrateAtStartAndKeepTheWebotsThreshold) {
  AgentConfig c;
  EXPECT_TRUE(c.ir_calibrate);
  EXPECT_EQ(c.camera_orientation, -1);  // as the firmware reports
  for (int t : c.controller.avoidance.thresholds) EXPECT_EQ(t, 235);
  EXPECT_DOUBLE_EQ(c.wheel_factors[0], 1.0);
}

TEST(ConfigRobot, BadValuesNameTheKey) {
  AgentConfig c;
  auto e = joined(load_toml(c, "[ir]\noffsets = [1, 2, 3]\n", "a.toml"));
  EXPECT_NE(e.find("ir.offsets: expected 8 values"), std::string::npos) << e;
  e = joined(load_toml(c, "[ir]\noffsets = [0, 0, 0, 0, 0, 0, 0, -1]\n", "a.toml"));
  EXPECT_NE(e.find("ir.offsets: element 7"), std::string::npos) << e;
  e = joined(load_toml(c, "[wheel]\nfactors = [1.0, 3.0]\n", "a.toml"));
  EXPECT_NE(e.find("wheel.factors: element 1"), std::string::npos) << e;
  e = joined(load_toml(c, "[camera]\norientation = 4\n", "a.toml"));
  EXPECT_NE(e.find("camera.orientation"), std::string::npos) << e;
  e = joined(load_toml(c, "[ir]\ncalibrate_ir = false\n", "a.toml"));
  EXPECT_NE(e.find("unknown key 'ir.calibrate_ir'"), std::string::npos) << e;
}

TEST(ConfigRobot, ChangedSettingsListOnlyWhatDiffers) {
  AgentConfig c;
  EXPECT_EQ(changed_settings(c), "");
  ASSERT_TRUE(load_toml(c, "[planner]\nmu1 = 0.5\n[ir]\ncalibrate = false\n", "o.toml").empty());
  EXPECT_EQ(changed_settings(c), "ir.calibrate = false, planner.mu1 = 0.5");
  // Against the named controller's own values, not the default one's.
  AgentConfig t;
  ASSERT_TRUE(apply_controller_preset(t, "thesis").empty());
  EXPECT_EQ(changed_settings(t), "");
  ASSERT_TRUE(set_key(t, "planner.mu2", "3").empty());
  EXPECT_EQ(changed_settings(t), "planner.mu2 = 3.0");
}
