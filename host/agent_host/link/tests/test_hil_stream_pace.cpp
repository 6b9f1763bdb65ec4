// The stream's byte budget against the real firmware core behind a pty with a radio that drains
// slower than the UART (protocol/serial.md 9): the client finds the radio backing up from the
// sensor packets' robot clock and paces the robot below it, so proximity is not delayed behind
// image chunks in the radio's buffer; on the bare wire it keeps the wire's pace.
#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "agent_host/link/link.hpp"
#include "hil_steps.hpp"
#include "pty_robot.hpp"

using namespace agent::link;
using agent::link::testing::PtyRobot;
using agent::link::testing::opts;
using agent::link::testing::run_steps;

namespace {

double ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

// The stream's first 4 robot seconds behind the radio: the steps that ran late and the largest
// sensor-packet delay the client read off the robot's clock (the radio's peak from here on).
struct StartRun {
  unsigned late = 0;
  double worst_ms = 0;
};

StartRun run_start(PtyRobot& robot, Link& link) {
  robot.reset_radio_peak();
  StartRun r;
  r.late = run_steps(link, 100ms, 4s, [&](const StepResult&) {
    r.worst_ms = std::max(r.worst_ms, ms(link.client().stream_excess()));
  });
  return r;
}

}  // namespace

TEST(HilStreamPace, BehindASlowRadioTheRobotIsPacedAndProximityStaysFresh) {
  PtyRobot robot(1.0, 15ms);
  robot.set_radio(8000, 1024);  // the HIL's bluetooth profile
  Link link(opts(robot.device(), true, true));
  ASSERT_TRUE(link.start()) << link.last_error();
  ASSERT_TRUE(link.streaming());
  EXPECT_TRUE(link.client().stream_paced());
  const auto t0 = Clock::now();  // found within a second of robot time, drained within 0.5 s
  std::vector<double> late_ms;
  unsigned images = 0;
  const unsigned late = run_steps(link, 100ms, 9s, [&](const StepResult& r) {
    if (Clock::now() - t0 < 4s) return;  // paced by then
    if (late_ms.empty()) robot.reset_radio_peak();
    late_ms.push_back(ms(link.client().stream_excess()));
    images += r.image ? 1 : 0;
  });
  EXPECT_GE(link.client().budget_changes(), 1u);
  EXPECT_LT(link.client().stream_budget(), 8000.0) << link.client().budget_reason();
  EXPECT_GT(link.client().stream_budget(), 0.0);
  // 95 % of the 8000 B/s that arrived, give or take a radio packet in the measured 2 s. A robot
  // thread that is often not scheduled (a loaded machine) delivers less than the radio for
  // real, and the client follows it down: forgiven then.
  if (robot.stalls() <= 2) {
    EXPECT_EQ(link.client().budget_changes(), 1u) << link.client().budget_reason();
    EXPECT_GE(link.client().stream_budget(), 7000.0) << link.client().budget_reason();
  }
  ASSERT_TRUE(link.client().stream_info().budget.has_value());
  EXPECT_EQ(*link.client().stream_info().budget * 100.0, link.client().stream_budget());
  // Unpaced, sensor packets wait behind the radio's 1024 bytes and the port's 512: ~190 ms.
  // Paced, the radio's buffer stays all but empty (measured in the radio itself)...
  EXPECT_LT(robot.radio_peak(), 300.0);
  // ... and the client reads no delay off the robot's clock (a robot thread that stalls loses
  // robot time, which reads as late for up to 4 s: not checked then).
  ASSERT_FALSE(late_ms.empty());
  std::sort(late_ms.begin(), late_ms.end());
  if (robot.stalls() == 0 && late == 0) {
    EXPECT_LT(late_ms.back(), 50.0);
    EXPECT_LT(late_ms[late_ms.size() / 2], 30.0);
  }
  // (7600 - 440) / 3259 = 2.2 frames/s in the last 5 s; generous for a loaded machine
  EXPECT_GE(images + 2 * late + 2 * robot.stalls(), 8u) << "late " << late << " stalls " << robot.stalls();
  EXPECT_EQ(link.counters().heals, 0u) << link.client().heal_reason();
}

// The start: the client ramps up from stream_start_budget_bps (6400 B/s, under the radio) and
// finds the 8000 B/s radio by its arrival rate within half a second of the step past it, before
// its buffer holds much; starting at the wire's pace filled the radio's 1024 bytes and delayed
// proximity by about 200 ms, a start at 9200 B/s ended by lateness alone about 130 ms.
TEST(HilStreamPace, FromTheStartProximityIsNotDelayedBehindTheRadio) {
  PtyRobot robot(1.0, 15ms);
  robot.set_radio(8000, 1024);
  Link link(opts(robot.device(), true, true));
  ASSERT_TRUE(link.start()) << link.last_error();
  ASSERT_TRUE(link.client().stream_paced());
  EXPECT_TRUE(link.client().budget_ramping());
  EXPECT_EQ(link.client().stream_budget(), 6400.0);
  const auto [late, worst_ms] = run_start(robot, link);
  EXPECT_FALSE(link.client().budget_ramping()) << link.client().budget_reason();
  EXPECT_EQ(link.client().budget_changes(), 1u) << link.client().budget_reason();
  EXPECT_LT(link.client().stream_budget(), 8000.0) << link.client().budget_reason();
  EXPECT_GE(link.client().stream_budget(), 7000.0) << link.client().budget_reason();
  // Budgets sent while an earlier one's info packet was still behind a frame are no garbage.
  EXPECT_EQ(link.counters().garbage_streams, 0u) << link.client().heal_reason();
  // A robot thread or test process that is not scheduled (a loaded machine) reads as late for
  // real: the bounds hold on a machine that ran both on time.
  if (robot.stalls() == 0 && late == 0) {
    EXPECT_LT(robot.radio_peak(), 600.0) << link.client().budget_reason();  // bytes; unpaced the radio fills (1024)
    EXPECT_LT(worst_ms, 75.0) << link.client().budget_reason();
  }
}

// A radio slower than the start (5000 B/s, under every figure the thesis gives): the first half
// second's arrival rate ends the ramp before the radio's buffer delays proximity by 100 ms.
TEST(HilStreamPace, ARadioSlowerThanTheStartIsFoundInHalfASecond) {
  PtyRobot robot(1.0, 15ms);
  robot.set_radio(5000, 1024);
  Link link(opts(robot.device(), true, true));
  ASSERT_TRUE(link.start()) << link.last_error();
  EXPECT_EQ(link.client().stream_budget(), 6400.0);
  const auto [late, worst_ms] = run_start(robot, link);
  EXPECT_FALSE(link.client().budget_ramping()) << link.client().budget_reason();
  EXPECT_EQ(link.client().budget_raises(), 0u) << link.client().budget_reason();
  EXPECT_LT(link.client().stream_budget(), 5000.0) << link.client().budget_reason();
  EXPECT_GE(link.client().stream_budget(), 4200.0) << link.client().budget_reason();
  EXPECT_EQ(link.counters().garbage_streams, 0u) << link.client().heal_reason();
  if (robot.stalls() == 0 && late == 0) {
    EXPECT_LT(robot.radio_peak(), 600.0) << link.client().budget_reason();
    EXPECT_LT(worst_ms, 100.0) << link.client().budget_reason();
  }
}

// On the bare wire the ramp reaches the wire's pace within about three robot seconds.
TEST(HilStreamPace, OnTheBareWireTheStartRampsToTheWire) {
  PtyRobot robot;
  Link link(opts(robot.device(), true, true));
  ASSERT_TRUE(link.start()) << link.last_error();
  EXPECT_EQ(link.client().stream_budget(), 6400.0);
  const unsigned late = run_steps(link, 100ms, 4500ms, [](const StepResult&) {});
  if (late + robot.stalls() == 0) {
    EXPECT_FALSE(link.client().budget_ramping());
    EXPECT_EQ(link.client().budget_raises(), 6u);  // 6400, 7100, 7900, 8800, 9800, 10900, then the wire
    EXPECT_EQ(link.client().stream_budget(), 0.0) << link.client().budget_reason();
    ASSERT_TRUE(link.client().stream_info().budget.has_value());
    EXPECT_EQ(*link.client().stream_info().budget, 0);
  }
}

TEST(HilStreamPace, OnTheBareWireTheRobotKeepsTheWiresPace) {
  PtyRobot robot;
  Link link(opts(robot.device(), true, true));
  ASSERT_TRUE(link.start()) << link.last_error();
  const unsigned late = run_steps(link, 100ms, 4s, [](const StepResult&) {});
  EXPECT_TRUE(link.client().stream_paced());
  // A robot thread that is not scheduled for long (a loaded machine) delivers less than the
  // wire for real: forgiven then.
  if (late + robot.stalls() == 0) {
    EXPECT_EQ(link.client().budget_changes(), 0u) << link.client().budget_reason();
    EXPECT_EQ(link.client().stream_budget(), 0.0);  // the wire
  } else if (robot.stalls() <= 2) {
    EXPECT_GE(link.client().stream_budget() == 0.0 ? 11520.0 : link.client().stream_budget(), 9000.0)
        << link.client().budget_reason();
  }
}

TEST(HilStreamPace, AGivenBudgetIsSentAndKept) {
  PtyRobot robot(1.0, 15ms);
  robot.set_radio(8000, 1024);
  LinkOptions o = opts(robot.device(), true, true);
  o.client.stream_budget_bps = 6000;
  Link link(o);
  ASSERT_TRUE(link.start()) << link.last_error();
  run_steps(link, 100ms, 3s, [](const StepResult&) {});
  ASSERT_TRUE(link.client().stream_info().budget.has_value());
  EXPECT_EQ(*link.client().stream_info().budget, 60);
  EXPECT_EQ(link.client().budget_changes(), 0u);
  EXPECT_EQ(link.client().stream_budget(), 6000.0);
}

