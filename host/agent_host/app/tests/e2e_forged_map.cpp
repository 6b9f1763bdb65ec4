// End to end: a forged map with a fresh epoch, published on the bus while the state server
// keeps publishing, is refused and counted (it used to be taken for a restarted server); a real
// restart (the old epoch falls silent, a new one comes) is taken within the takeover window.
#include <gtest/gtest.h>
#include <unistd.h>

#include "e2e_fake_server.hpp"
#include "pty_robot.hpp"

namespace bus = mas::bus;
using agent::link::testing::PtyRobot;
using namespace agent_host::e2e;

TEST(AgentHostE2E, AForgedFreshEpochMapIsRefusedAndARealServerRestartIsTaken) {
  PtyRobot robot;
  const std::string prefix = "e2eforge" + std::to_string(::getpid());
  FakeServer server(prefix, 1);
  const std::string log = ::testing::TempDir() + "agent_host_e2e_forge.log";
  const pid_t pid = spawn({"--robot-id", "1", "--device", robot.device(), "--connect", server.endpoint(), "--prefix",
                           prefix}, log, server.env());
  Reaper reap{pid};
  ASSERT_TRUE(wait_for([&] { return server.last_telemetry().mode == bus::MODE_PLANNER; }, 20s)) << slurp(log);

  for (uint32_t i = 0; i < 3; ++i) {  // a hostile peer's maps between the server's
    server.put_map(5000 + i, 0xF0F0F0F0u);
    std::this_thread::sleep_for(50ms);
  }
  EXPECT_TRUE(wait_for([&] { return slurp(log).find("rejected input: epoch_conflict") != std::string::npos; }, 5s))
      << slurp(log);
  EXPECT_EQ(slurp(log).find("the state server restarted"), std::string::npos) << slurp(log);

  // The server restarts: 0.3 s without maps, then a new epoch. Its first maps come within the
  // old epoch's takeover window (1 mission s) and wait; then they are taken.
  server.set_mapping(false);
  std::this_thread::sleep_for(300ms);
  server.set_mapping(true, 0xB0B0B0B0u);
  EXPECT_TRUE(wait_for([&] { return slurp(log).find("the state server restarted") != std::string::npos; }, 10s))
      << slurp(log);
  EXPECT_EQ(slurp(log).find("holding the robot"), std::string::npos) << "maps came back within the silence bound";
  EXPECT_TRUE(wait_for([&] { return server.last_telemetry().mode == bus::MODE_PLANNER; }, 5s));

  ::kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid, 10s), 0) << slurp(log);
}
