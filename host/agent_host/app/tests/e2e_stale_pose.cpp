// End to end: the pose stream stops while the robot drives. The wheels must get zero speeds
// within safety.max_pose_age_s plus one control period of mission time after the last pose's
// stamp (the soak saw 0.54 s against the 0.3 s bound): the speeds decided on a pose that was
// fresh used to go out with the next step's poll and stay on the robot until the step after.
// A slow control rate (1 Hz) makes that one-period lag plain; the poses coming back resume.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <regex>

#include "e2e_fake_server.hpp"
#include "pty_robot.hpp"

namespace bus = mas::bus;
using agent::link::testing::PtyRobot;
using namespace agent_host::e2e;

TEST(AgentHostE2E, StopsWithinThePoseAgeBoundWhenThePosesStop) {
  constexpr double kScale = 2.0, kMaxAgeS = 0.3, kPeriodS = 1.0;  // mission s
  PtyRobot robot(kScale);
  const std::string prefix = "e2estale" + std::to_string(::getpid());
  FakeServer server(prefix, 1, kScale);
  const std::string log = ::testing::TempDir() + "agent_host_e2e_stale.log";
  const pid_t pid = spawn({"--robot-id", "1", "--device", robot.device(), "--connect", server.endpoint(), "--prefix",
                           prefix, "--control.rate_hz", std::to_string(1.0 / kPeriodS), "--safety.max_pose_age_s",
                           std::to_string(kMaxAgeS), "--link.max_prox_gap_ms", "2000", "--link.watchdog_ms", "3000"}, log,
                          server.env());
  Reaper reap{pid};
  auto driving = [&] { return robot.motor_speed(0) != 0 || robot.motor_speed(1) != 0; };
  ASSERT_TRUE(wait_for([&] { return server.last_telemetry().mode == bus::MODE_PLANNER; }, 20s)) << slurp(log);
  ASSERT_TRUE(wait_for(driving, 5s)) << slurp(log);
  std::this_thread::sleep_for(700ms);  // (any phase of the control step)
  ASSERT_TRUE(driving());

  server.set_posing(false);
  const double last = server.last_pose_stamp();
  // Watch the wheels for two control periods past the bound: the last moment they turned.
  // (The proximity bound and the firmware's watchdog are relaxed above, so that the link's and
  // the robot's own stops, which the next poll would undo, do not hide this one.)
  double driving_at = last;
  while (server.mission_now() < last + kMaxAgeS + 2 * kPeriodS + 0.5) {
    if (driving()) driving_at = server.mission_now();
    std::this_thread::sleep_for(1ms);
  }
  const double drove = driving_at - last;
  EXPECT_LE(drove, kMaxAgeS + kPeriodS) << "drove " << drove << " mission s on a stale pose (robot stalls "
                                        << robot.stalls() << ")\n" << slurp(log);
  RecordProperty("stale_drive_mission_s", std::to_string(drove));
  EXPECT_TRUE(wait_for([&] { return (server.last_telemetry().stop_reason & bus::STOP_POSE_STALE) != 0; }, 5s));
  EXPECT_FALSE(driving()) << "stays stopped while no pose comes";

  server.set_posing(true);
  EXPECT_TRUE(wait_for(driving, 10s)) << "drives again on fresh poses\n" << slurp(log);
  ::kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid, 10s), 0) << slurp(log);
  EXPECT_FALSE(driving());
  // The agent's own account (its status lines, which the soak benchmark reads): the oldest pose
  // it let the robot drive on, by its mission clock. At least the bound (it drove until then),
  // at most the bound plus a period, and no less than the wheels showed.
  const std::string text = slurp(log);
  std::smatch m;
  double said = -1;
  for (auto it = text.cbegin(); std::regex_search(it, text.cend(), m, std::regex(R"(oldest pose driven on ([0-9.]+)s)"));
       it = m.suffix().first)
    said = std::stod(m[1]);
  ASSERT_GE(said, 0) << "no 'oldest pose driven on' in the status lines\n" << text;
  EXPECT_GE(said, kMaxAgeS - 0.01);
  EXPECT_LE(said, kMaxAgeS + kPeriodS);
  EXPECT_GE(said, drove - 0.1) << "the wheels drove " << drove << " mission s after the last pose";
}

// The agent host itself stalls (SIGSTOP: a descheduled process on a loaded machine, a laptop
// that sleeps) while the robot drives on fresh poses. Nothing on the host can stop the robot
// then; the lease its last speeds carried (link.speed_lease: the watchdog set to the time that
// pose had left) must, within safety.max_pose_age_s of the newest pose the agent could have
// had. Without the lease the robot drives on until the 3 s watchdog.
static double drive_while_frozen(bool lease, double* bound_out) {
  constexpr double kScale = 2.0, kMaxAgeS = 0.3;
  PtyRobot robot(kScale);
  const std::string prefix = "e2elease" + std::to_string(::getpid()) + (lease ? "a" : "b");
  FakeServer server(prefix, 1, kScale);
  const std::string log = ::testing::TempDir() + "agent_host_e2e_lease.log";
  const pid_t pid = spawn({"--robot-id", "1", "--device", robot.device(), "--connect", server.endpoint(), "--prefix",
                           prefix, "--safety.max_pose_age_s", std::to_string(kMaxAgeS), "--link.watchdog_ms", "3000",
                           "--link.speed_lease", lease ? "true" : "false"}, log, server.env());
  Reaper reap{pid};
  auto driving = [&] { return robot.motor_speed(0) != 0 || robot.motor_speed(1) != 0; };
  EXPECT_TRUE(wait_for([&] { return server.last_telemetry().mode == bus::MODE_PLANNER; }, 20s)) << slurp(log);
  EXPECT_TRUE(wait_for(driving, 5s)) << slurp(log);
  std::this_thread::sleep_for(730ms);  // (any phase of the control step)
  ::kill(pid, SIGSTOP);
  const double newest = server.last_pose_stamp();  // the newest pose the agent could have had
  double driving_at = newest;
  while (server.mission_now() < newest + 4.0) {
    if (driving()) driving_at = server.mission_now();
    std::this_thread::sleep_for(1ms);
  }
  ::kill(pid, SIGCONT);
  if (lease) {
    EXPECT_TRUE(wait_for(driving, 10s)) << "drives again once the host runs\n" << slurp(log);
  }
  ::kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid, 10s), 0) << slurp(log);
  // (A robot thread that stalled stretches robot time against the mission clock.)
  *bound_out = kMaxAgeS + 0.05 + 0.015 * kScale * robot.stalls();
  return driving_at - newest;
}

TEST(AgentHostE2E, TheRobotStopsByItselfWhenTheAgentHostStallsOnFreshPoses) {
  double bound = 0;
  const double drove = drive_while_frozen(true, &bound);
  RecordProperty("frozen_drive_mission_s", std::to_string(drove));
  EXPECT_LE(drove, bound) << "the robot drove " << drove << " mission s past the newest pose with its host stopped";
  EXPECT_GT(drove, 0.0);
}

TEST(AgentHostE2E, WithoutTheLeaseOnlyTheWatchdogStopsAStalledAgentHostsRobot) {
  double bound = 0;
  const double drove = drive_while_frozen(false, &bound);
  EXPECT_GT(drove, 2.0) << "(the 3 s watchdog, robot time) this test's frozen host is not what stops the robot";
}
