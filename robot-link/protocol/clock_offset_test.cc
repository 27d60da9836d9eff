#include "robot-link/protocol/clock_offset.h"

#include <gtest/gtest.h>

#include <cmath>

namespace canary::robot_link {
namespace {

// One exchange with a robot whose clock reads robot(t) at station time t,
// one-way delays 'up_s' and 'down_s' and 1 ms on the robot.
template <typename RobotClock>
void Exchange(ClockOffsetEstimator& e, double t1, RobotClock robot, double up_s,
              double down_s) {
  const double t2 = robot(t1 + up_s);
  const double t3 = robot(t1 + up_s + 0.001);
  e.AddExchange(t1, t2, t3, t1 + up_s + 0.001 + down_s);
}

TEST(ClockOffsetTest, AConstantOffsetIsFoundAndQueueingIsIgnored) {
  ClockOffsetEstimator e;
  EXPECT_FALSE(e.has_estimate());
  EXPECT_FALSE(e.ToStation(5).has_value());
  auto behind = [](double t) { return t - 100; };
  Exchange(e, 1000, behind, 0.002, 0.002);
  EXPECT_NEAR(*e.OffsetAt(1000), 100, 1e-9);
  // A sample stuck 3 s in one direction (a queue) would say 101.5.
  Exchange(e, 1005, behind, 3.0, 0.002);
  EXPECT_NEAR(*e.OffsetAt(1005), 100, 1e-9);
  EXPECT_NEAR(*e.rtt_s(), 0.004, 1e-9);
  EXPECT_NEAR(*e.ToStation(900), 1000, 1e-9);
}

TEST(ClockOffsetTest, AClockRunningFastIsFollowed) {
  // A simulator at 10x real time: robot(t) = r0 + 10 (t - t0).
  ClockOffsetEstimator e;
  auto fast = [](double t) { return 5000 + 10 * (t - 1000); };
  for (int i = 0; i < 8; ++i) Exchange(e, 1000 + 5 * i, fast, 0.001, 0.001);
  EXPECT_NEAR(e.rate(), -9, 1e-6);
  // A robot stamp maps to the station time it was taken, also between and
  // after the exchanges.
  for (double t : {1002.5, 1030.0, 1060.0})
    EXPECT_NEAR(*e.ToStation(fast(t)), t, 1e-3) << t;
}

TEST(ClockOffsetTest, NonsenseIsIgnored) {
  ClockOffsetEstimator e;
  e.AddExchange(10, 5, 5, 9);  // Reply before request.
  e.AddExchange(10, std::nan(""), 5, 11);
  EXPECT_FALSE(e.has_estimate());
}

}  // namespace
}  // namespace canary::robot_link
