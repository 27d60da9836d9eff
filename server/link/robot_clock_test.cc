#include "server/link/robot_clock.h"

#include <gtest/gtest.h>

namespace canary::server {
namespace {

using namespace std::chrono_literals;

// A reply from a robot whose clock runs 'offset_s' behind the station's,
// to a request sent at station time t1 and answered 'rtt_s' later.
robot_link::TimeReply Reply(double t1, double offset_s, double rtt_s) {
  const double t2 = t1 + rtt_s / 2 - offset_s;
  return {t1, t2, t2};
}

TEST(RobotClockTest, StampsOfAClockBehindAreMovedToStationTime) {
  RobotClock clock;
  const double t0 = 1.8e9;
  // No estimate yet: the robot's stamp as it is.
  EXPECT_EQ(clock.ToStation(FromUnixSeconds(t0)), FromUnixSeconds(t0));
  EXPECT_FALSE(clock.has_estimate());
  EXPECT_TRUE(
      clock.AddReply(Reply(t0, 120.0, 0.02), FromUnixSeconds(t0 + 0.02)));
  EXPECT_TRUE(clock.has_estimate());
  EXPECT_TRUE(
      clock.AddReply(Reply(t0 + 5, 120.0, 0.02), FromUnixSeconds(t0 + 5.02)));
  const Time robot_stamp = FromUnixSeconds(t0 + 10 - 120.0);
  EXPECT_NEAR(ToUnixSeconds(clock.ToStation(robot_stamp)), t0 + 10, 1e-3);
  ASSERT_TRUE(clock.OffsetAt(FromUnixSeconds(t0 + 10)));
  EXPECT_NEAR(*clock.OffsetAt(FromUnixSeconds(t0 + 10)), 120.0, 1e-3);
  ASSERT_TRUE(clock.rtt_s());
  EXPECT_NEAR(*clock.rtt_s(), 0.02, 1e-6);
  // A new boot forgets it.
  clock.Reset();
  EXPECT_FALSE(clock.has_estimate());
  EXPECT_EQ(clock.ToStation(robot_stamp), robot_stamp);
}

TEST(RobotClockTest, RepliesToNoRecentRequestDoNotCount) {
  RobotClock clock;
  const double t0 = 1.8e9;
  // Naming a request from the future, or one 31 s old.
  EXPECT_FALSE(clock.AddReply(Reply(t0 + 1, 50, 0.01), FromUnixSeconds(t0)));
  EXPECT_FALSE(clock.AddReply(Reply(t0 - 31, 50, 0.01), FromUnixSeconds(t0)));
  EXPECT_FALSE(clock.has_estimate());
  EXPECT_FALSE(clock.OffsetAt(FromUnixSeconds(t0)));
}

TEST(RobotClockTest, AWildEstimateNeverDatesAStampOutsideReason) {
  const double t0 = 1.8e9;
  // A robot clock set to 2191: a stamp of the real present maps to before
  // 1970 and stays the robot's own.
  RobotClock ahead;
  ASSERT_TRUE(
      ahead.AddReply(Reply(t0, t0 - 7.0e9, 0.01), FromUnixSeconds(t0 + 0.01)));
  EXPECT_EQ(ahead.ToStation(FromUnixSeconds(t0)), FromUnixSeconds(t0));
  // One set to 1973: a stamp of 2065 would map past 2100.
  RobotClock behind;
  ASSERT_TRUE(
      behind.AddReply(Reply(t0, t0 - 1.0e8, 0.01), FromUnixSeconds(t0 + 0.01)));
  EXPECT_EQ(behind.ToStation(FromUnixSeconds(3.0e9)), FromUnixSeconds(3.0e9));
  EXPECT_NEAR(ToUnixSeconds(behind.ToStation(FromUnixSeconds(1.0e8 + 5))),
              t0 + 5, 1e-3);
}

TEST(RobotClockTest, OneTimeSyncPerPeriod) {
  RobotClock clock;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(clock.SyncDue(t0, 5s));
  clock.Sent(t0);
  EXPECT_FALSE(clock.SyncDue(t0 + 4s, 5s));
  EXPECT_TRUE(clock.SyncDue(t0 + 5s, 5s));
}

}  // namespace
}  // namespace canary::server
