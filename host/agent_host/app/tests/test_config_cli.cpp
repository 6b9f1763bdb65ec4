// Command line and environment over the configuration file; --help covers every key;
// --print-config round-trips; the example file is complete and valid.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "cli.hpp"
#include "config.hpp"
#include "config_testing.hpp"

using namespace agent_host::app;
using config_testing::joined;

namespace {

CommandLine run(std::vector<const char*> args) {
  args.insert(args.begin(), "agent_host");
  return parse_command_line(static_cast<int>(args.size()), args.data());
}

}  // namespace

TEST(Config, CommandLineOverridesTheFileAndValidates) {
  const std::string path = ::testing::TempDir() + "agent_cli_test.toml";
  std::ofstream(path) << "[robot]\nid = 4\ndevice = \"/dev/pts/9\"\n[planner]\nmu2 = 3.0\n";
  auto cl = run({"--config", path.c_str(), "--robot-id", "5", "--planner.mu2", "0.5", "--cell-charge", "0.2",
                 "--no-camera", "--connect", "tcp/127.0.0.1:1234"});
  ASSERT_TRUE(cl.errors.empty()) << joined(cl.errors);
  EXPECT_FALSE(cl.exit_now);
  EXPECT_EQ(cl.config.robot_id, 5);
  EXPECT_EQ(cl.config.device, "/dev/pts/9");
  EXPECT_DOUBLE_EQ(cl.config.controller.planner.mu2, 0.5);
  EXPECT_DOUBLE_EQ(cl.config.controller.planner.charge.q_max, 0.1);
  EXPECT_FALSE(cl.config.camera);
  EXPECT_EQ(cl.config.connect, std::vector<std::string>{"tcp/127.0.0.1:1234"});

  auto bad = run({"--device", "/dev/x", "--planner.mu1", "-1"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(joined(bad.errors).find("--planner.mu1: planner.mu1: value -1.0 is out of range"), std::string::npos)
      << joined(bad.errors);
  auto missing = run({});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(joined(missing.errors).find("robot.device"), std::string::npos);
  EXPECT_EQ(run({"--no-such-flag"}).exit_code, 2);
}

TEST(Config, TimeScaleComesFromTheEnvironmentUnlessGivenOnTheCommandLine) {
  ::setenv("MAS_TIME_SCALE", "4", 1);
  ::setenv("MAS_TIME_ORIGIN", "1700000000.5", 1);
  auto env = run({"--device", "/dev/x"});
  auto cli = run({"--device", "/dev/x", "--time-scale", "2"});
  ::unsetenv("MAS_TIME_SCALE");
  ::unsetenv("MAS_TIME_ORIGIN");
  EXPECT_DOUBLE_EQ(env.config.time_scale, 4.0);
  EXPECT_DOUBLE_EQ(env.config.time_origin.value_or(0), 1700000000.5);
  EXPECT_DOUBLE_EQ(cli.config.time_scale, 2.0);
}

TEST(Config, HelpExplainsEveryKeyAndPrintConfigRoundTrips) {
  auto help = run({"--help"});
  EXPECT_TRUE(help.exit_now);
  EXPECT_EQ(help.exit_code, 0);
  AgentConfig d;
  for (const auto& k : config_keys(d)) EXPECT_NE(help.output.find("--" + k.path), std::string::npos) << k.path;
  auto printed = run({"--print-config", "--mu3", "7"});
  ASSERT_TRUE(printed.errors.empty()) << joined(printed.errors);
  AgentConfig back;
  ASSERT_TRUE(load_toml(back, printed.output, "printed").empty());
  EXPECT_DOUBLE_EQ(back.controller.planner.mu3, 7.0);
  EXPECT_EQ(to_toml(back), printed.output);
}

TEST(Config, ExampleFileIsCompleteAndValid) {
  std::ifstream f(AGENT_EXAMPLE_CONFIG);
  ASSERT_TRUE(f) << AGENT_EXAMPLE_CONFIG;
  std::stringstream ss;
  ss << f.rdbuf();
  AgentConfig c;
  const auto e = load_toml(c, ss.str(), "agent.example.toml");
  ASSERT_TRUE(e.empty()) << joined(e);
  EXPECT_TRUE(validate(c).empty()) << joined(validate(c));
  // The example shows the defaults: apart from the device it prints like a fresh config.
  AgentConfig d;
  d.device = c.device;
  EXPECT_EQ(to_toml(c), to_toml(d));
  for (const auto& k : config_keys(d)) {
    const std::string name = k.path.substr(k.path.find('.') + 1);
    EXPECT_NE(ss.str().find("\n" + name + " = "), std::string::npos) << "example lacks " << k.path;
  }
}
