// End to end: an agent host whose device path does not exist yet (a pty hung up when the tool
// restarted it, an rfcomm bind not made yet) stays up, says on the bus that it is there without
// its robot, and drives once the path appears; one whose device never comes gives up after
// link.device_wait_s of mission time with a clear error.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>

#include "e2e_fake_server.hpp"
#include "pty_robot.hpp"

namespace bus = mas::bus;
using agent::link::testing::PtyRobot;
using namespace agent_host::e2e;

TEST(AgentHostE2E, WaitsForADeviceThatAppearsLaterAndThenDrives) {
  PtyRobot robot;
  FakeServer server("e2ewait" + std::to_string(::getpid()), 1);
  const std::string path = ::testing::TempDir() + "late_robot_" + std::to_string(::getpid());
  ::unlink(path.c_str());
  const std::string log = ::testing::TempDir() + "agent_host_e2e_wait.log";
  const pid_t pid = spawn({"--robot-id", "1", "--device", path, "--connect", server.endpoint(), "--prefix",
                           "e2ewait" + std::to_string(::getpid()), "--link.backoff_max_ms", "500"}, log, server.env());
  Reaper reap{pid};
  EXPECT_TRUE(wait_for([&] { return slurp(log).find("agent_host 1 waiting for its device " + path) != std::string::npos; },
                       10s)) << slurp(log);
  // Alive without its robot: heartbeat "starting", telemetry with the link down.
  EXPECT_TRUE(wait_for([&] {
    const auto h = server.heartbeat_states();
    return std::count(h.begin(), h.end(), bus::STATE_STARTING) >= 2;
  }, 10s)) << slurp(log);
  EXPECT_TRUE(running(pid)) << slurp(log);
  EXPECT_EQ(server.last_telemetry().link, bus::LINK_DOWN);
  EXPECT_EQ(server.last_telemetry().mode, bus::MODE_SAFETY_STOP);
  EXPECT_EQ(server.last_telemetry().stop_reason & bus::STOP_LINK_DOWN, bus::STOP_LINK_DOWN);

  ASSERT_EQ(::symlink(robot.device().c_str(), path.c_str()), 0);
  EXPECT_TRUE(wait_for([&] { return server.last_telemetry().mode == bus::MODE_PLANNER; }, 15s)) << slurp(log);
  EXPECT_TRUE(wait_for([&] { return robot.motor_speed(0) != 0; }, 2s)) << slurp(log);
  EXPECT_EQ(server.last_telemetry().link, bus::LINK_UP);

  ::kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid, 10s), 0) << slurp(log);
  ::unlink(path.c_str());
  EXPECT_EQ(robot.motor_speed(0), 0);
  const std::string text = slurp(log);
  EXPECT_NE(text.find("is there after"), std::string::npos) << text;
  EXPECT_NE(text.find("agent_host 1 ready"), std::string::npos) << text;
}

TEST(AgentHostE2E, ASignalWhileWaitingForTheDeviceIsACleanStop) {
  FakeServer server("e2ewaitstop" + std::to_string(::getpid()), 4);
  const std::string log = ::testing::TempDir() + "agent_host_e2e_waitstop.log";
  const pid_t pid = spawn({"--robot-id", "4", "--device", ::testing::TempDir() + "no_robot_here", "--connect",
                           server.endpoint(), "--prefix", "e2ewaitstop" + std::to_string(::getpid())}, log, server.env());
  Reaper reap{pid};
  ASSERT_TRUE(wait_for([&] { return !server.heartbeat_states().empty(); }, 10s)) << slurp(log);
  ::kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid, 10s), 0) << slurp(log);
  EXPECT_NE(slurp(log).find("stopping: still waiting for the device"), std::string::npos) << slurp(log);
}

TEST(AgentHostE2E, GivesUpOnADeviceThatNeverAppearsAfterTheBoundInMissionTime) {
  constexpr double kScale = 4.0, kBoundS = 8.0;  // mission s: 2 wall s
  FakeServer server("e2enever" + std::to_string(::getpid()), 2, kScale);
  const std::string path = ::testing::TempDir() + "never_robot_" + std::to_string(::getpid());
  ::unlink(path.c_str());
  const std::string log = ::testing::TempDir() + "agent_host_e2e_never.log";
  const double t0 = server.mission_now();
  const pid_t pid = spawn({"--robot-id", "2", "--device", path, "--connect", server.endpoint(), "--prefix",
                           "e2enever" + std::to_string(::getpid()), "--link.device_wait_s", std::to_string(kBoundS)},
                          log, server.env());
  Reaper reap{pid};
  const int rc = wait_exit(pid, 60s);
  const double waited = server.mission_now() - t0;
  const std::string text = slurp(log);
  EXPECT_EQ(rc, 1) << text;
  EXPECT_GE(waited, kBoundS) << "gave up before link.device_wait_s of mission time";
  EXPECT_LT(waited, kBoundS * kScale) << "the bound is mission time, not wall time";
  EXPECT_NE(text.find("giving up: device " + path + " did not appear within 8 s of mission time (link.device_wait_s)"),
            std::string::npos) << text;
  EXPECT_EQ(text.find(" ready:"), std::string::npos) << text;
  const auto h = server.heartbeat_states();
  EXPECT_GE(std::count(h.begin(), h.end(), bus::STATE_STARTING), 2) << "alive on the bus while it waited";
}
