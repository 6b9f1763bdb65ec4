// End to end: the agent_host executable against the firmware core behind a pty and a real
// Zenoh session on a free loopback port. It must get the map as a late joiner, drive on poses,
// report observations and telemetry, survive malformed payloads, and stop the robot on SIGTERM.
#include <gtest/gtest.h>

#include <atomic>
#include <mutex>
#include <thread>

#include "agent_host/bus/bus.hpp"
#include "e2e_helpers.hpp"
#include "mas_protocol/bus.hpp"
#include "pty_robot.hpp"

namespace bus = mas::bus;
namespace zb = agent::bus;
using agent::link::testing::PtyRobot;
using namespace std::chrono_literals;
using namespace agent_host::e2e;

TEST(AgentHostE2E, LateJoinerDrivesReportsAndStopsOnSigterm) {
  PtyRobot robot;
  const std::string ep = free_endpoint(), prefix = "e2e" + std::to_string(::getpid());
  zb::Session server = zb::Session::listen_on(ep);
  bus::MapMsg map;  // all unknown: every cell attracts
  map.seq = 7;
  map.rows = 120;
  map.cols = 240;
  map.occupancy.assign(120 * 240, 127);
  const auto map_payload = bus::encode(map);
  auto queryable = server.declare_queryable(bus::key_map_current(prefix), [&](const zb::Query& q) { q.reply(zb::Bytes(map_payload)); });
  std::mutex mu;
  std::vector<bus::Telemetry> telemetry;
  std::vector<bus::Observation> observations;
  std::atomic<int> heartbeats{0};
  auto tsub = server.declare_subscriber(bus::key_telemetry(prefix, 1), [&](const zb::Sample& s) {
    auto d = bus::decode_as<bus::Telemetry>(s.payload.data, s.payload.size);
    std::lock_guard<std::mutex> l(mu);
    if (d.ok()) telemetry.push_back(d.value);
  });
  auto osub = server.declare_subscriber(bus::key_obs(prefix, 1), [&](const zb::Sample& s) {
    auto d = bus::decode_as<bus::Observation>(s.payload.data, s.payload.size);
    std::lock_guard<std::mutex> l(mu);
    if (d.ok()) observations.push_back(d.value);
  });
  auto hsub = server.declare_subscriber(bus::key_heartbeat(prefix, "agent", 1), [&](const zb::Sample&) { ++heartbeats; });
  std::atomic<bool> posing{true};
  std::thread poser([&] {  // the tracking bridge: robot 1 in the arena, robot 2 nearby; and the
                           // state server's maps (an agent holds its robot without them)
    auto pub = server.declare_publisher(bus::key_pose(prefix, uint16_t{1}), zb::qos::pose());
    auto pub2 = server.declare_publisher(bus::key_pose(prefix, uint16_t{2}), zb::qos::pose());
    for (uint32_t seq = 0; posing; ++seq) {
      if (seq % 5 == 0) {
        bus::MapMsg m = map;
        m.seq = 8 + seq / 5;
        server.put(bus::key_map(prefix), zb::Bytes(bus::encode(m)));
      }
      bus::Pose p;
      p.robot_id = 1, p.seq = seq, p.stamp = unix_now(), p.x = 60, p.z = 120, p.tracking_valid = true;
      pub.put(zb::Bytes(bus::encode(p)));
      p.robot_id = 2, p.x = 80;
      pub2.put(zb::Bytes(bus::encode(p)));
      std::this_thread::sleep_for(20ms);
    }
  });
  const std::string log = ::testing::TempDir() + "agent_host_e2e.log";
  const pid_t pid = spawn({"--robot-id", "1", "--device", robot.device(), "--connect", ep, "--prefix", prefix,
                           "--control.status_period_s", "0.5"}, log);
  Reaper reap{pid};
  auto last = [&] { std::lock_guard<std::mutex> l(mu); return telemetry.empty() ? bus::Telemetry{} : telemetry.back(); };
  EXPECT_TRUE(wait_for([&] { return last().mode == bus::MODE_PLANNER; }, 8s)) << slurp(log);
  EXPECT_EQ(last().link, bus::LINK_UP);
  // The planner's speeds reach the firmware with the next step's poll.
  EXPECT_TRUE(wait_for([&] { return robot.motor_speed(0) != 0; }, 1s));

  // An obstacle in front: Braitenberg avoidance and a proximity observation.
  robot.with([](epuck_host* h) { epuck_host_set_ir(h, 0, 2000, 1500); epuck_host_set_ir(h, 7, 2000, 1500); return 0; });
  EXPECT_TRUE(wait_for([&] { return last().mode == bus::MODE_AVOID; }, 3s)) << slurp(log);
  EXPECT_TRUE(wait_for([&] { std::lock_guard<std::mutex> l(mu); return !observations.empty(); }, 3s));
  {
    std::lock_guard<std::mutex> l(mu);
    ASSERT_FALSE(observations.empty());
    EXPECT_EQ(observations[0].entries.at(0).sensor, bus::SENSOR_PROX);
  }
  // Malformed payloads on its subscriptions are counted, not fatal.
  const std::vector<uint8_t> junk{'P', 2, 1, 0, 9, 9};  // layout 2, cut inside the header
  server.put(bus::key_pose(prefix, uint16_t{1}), zb::Bytes(junk));
  server.put(bus::key_map(prefix), zb::Bytes(junk));
  const auto steps_before = last().steps;
  EXPECT_TRUE(wait_for([&] { return last().steps > steps_before + 5; }, 3s));
  EXPECT_GE(heartbeats.load(), 1);
  EXPECT_TRUE(wait_for([&] { return last().images >= 2; }, 3s)) << "images stream beside the polls";

  ::kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid, 5s), 0) << slurp(log);
  posing = false;
  poser.join();
  EXPECT_EQ(robot.motor_speed(0), 0);
  EXPECT_EQ(robot.motor_speed(1), 0);
  const std::string text = slurp(log);
  EXPECT_NE(text.find("agent_host 1 ready"), std::string::npos) << text;
  EXPECT_NE(text.find("rejected input: bad_size"), std::string::npos) << text;
  EXPECT_NE(text.find("status t="), std::string::npos) << text;
  EXPECT_NE(text.find("robot stopped"), std::string::npos) << text;
}

TEST(AgentHostE2E, ACameraThatCannotRunIsSaidOnTheBus) {
  // Polling (no streaming) with a proximity bound no image strip fits in: the camera goes off,
  // and the agent says why in a camera-off event (protocol/bus.md event 6), not only its log.
  PtyRobot robot;
  const std::string ep = free_endpoint(), prefix = "e2ecam" + std::to_string(::getpid());
  zb::Session server = zb::Session::listen_on(ep);
  std::mutex mu;
  std::vector<bus::Event> events;
  auto esub = server.declare_subscriber(bus::key_event_agent(prefix, 3), [&](const zb::Sample& s) {
    auto d = bus::decode_as<bus::Event>(s.payload.data, s.payload.size);
    std::lock_guard<std::mutex> l(mu);
    if (d.ok()) events.push_back(d.value);
  });
  const std::string log = ::testing::TempDir() + "agent_host_e2e_camera.log";
  const pid_t pid = spawn({"--robot-id", "3", "--device", robot.device(), "--connect", ep, "--prefix", prefix,
                           "--link.stream_rate_hz", "0", "--link.max_prox_gap_ms", "20"}, log);
  Reaper reap{pid};
  const bool got = wait_for([&] {
    std::lock_guard<std::mutex> l(mu);
    for (const auto& e : events)
      if (e.event == bus::EVENT_CAMERA_OFF) return true;
    return false;
  }, 15s);
  ::kill(pid, SIGTERM);
  wait_exit(pid, 5s);
  ASSERT_TRUE(got) << slurp(log);
  std::lock_guard<std::mutex> l(mu);
  for (const auto& e : events)
    if (e.event == bus::EVENT_CAMERA_OFF) {
      EXPECT_EQ(e.robot_id, 3);
      EXPECT_EQ(e.reason.rfind("camera off: ", 0), 0u) << e.reason;
    }
}

TEST(AgentHostE2E, ClearFailuresForAMissingDeviceAndABadConfig) {
  const std::string log = ::testing::TempDir() + "agent_host_e2e_fail.log";
  // (link.device_wait_s 0: no waiting for the path to appear, e2e_device_wait.cpp)
  EXPECT_EQ(wait_exit(spawn({"--device", "/dev/no-such-rfcomm", "--connect", free_endpoint(), "--link.device_wait_s", "0"},
                            log), 5s), 1);
  EXPECT_NE(slurp(log).find("cannot open /dev/no-such-rfcomm"), std::string::npos) << slurp(log);
  EXPECT_EQ(wait_exit(spawn({"--device", "/dev/null", "--planner.mu4", "1"}, log), 5s), 2);
  EXPECT_NE(slurp(log).find("mu4"), std::string::npos) << slurp(log);
}
