#include "server/core/pose_track.h"

#include <gtest/gtest.h>

#include <cmath>

namespace canary::server {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;

// Robot clock: seconds after an arbitrary epoch (in whole nanoseconds: a
// double of Unix seconds has only some 0.2 us).
Time At(double t_s) {
  return FromUnixSeconds(1.8e9) +
         std::chrono::nanoseconds(std::llround(t_s * 1e9));
}

// Drives along x at 0.5 m/s, one odometry message every 'period_s'.
void DriveAlongX(PoseTrack& track, double from_s, double to_s, double period_s,
                 uint64_t link) {
  for (double t = from_s; t <= to_s + 1e-9; t += period_s) {
    track.AddOdometry(At(t), {0.5 * t, 0, 0, 0}, link);
  }
}

geo::LocalFrame Frame() {
  return geo::LocalFrame::Create({{47.0, 8.0, 400.0}, 0.0}).value();
}

TEST(PoseTrackTest, OdometryIsInterpolatedAtAStampBetweenMessages) {
  PoseTrack track;
  track.AddOdometry(At(0), {0, 0, 1, 0}, 1);
  track.AddOdometry(At(0.2), {1, 2, 3, 0.4}, 1);
  const auto p = track.OdometryPoseAt(At(0.05));
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(p->x_m, 0.25, 1e-9);
  EXPECT_NEAR(p->y_m, 0.5, 1e-9);
  EXPECT_NEAR(p->z_m, 1.5, 1e-9);
  EXPECT_NEAR(p->yaw_rad, 0.1, 1e-9);
  // Outside the history: held from its ends...
  EXPECT_NEAR(track.OdometryPoseAt(At(5))->x_m, 1, 1e-9);
  EXPECT_NEAR(track.OdometryPoseAt(At(-0.5))->x_m, 0, 1e-9);
  // ...except more than a second before it: no pose, and it says why.
  bool before = false;
  EXPECT_FALSE(track.OdometryPoseAt(At(-1.5), &before).has_value());
  EXPECT_TRUE(before);
}

TEST(PoseTrackTest, HeadingIsInterpolatedTheShortWayRoundPi) {
  PoseTrack track;
  track.AddOdometry(At(0), {0, 0, 0, M_PI - 0.1}, 1);
  track.AddOdometry(At(1), {0, 0, 0, -M_PI + 0.1}, 1);
  const double yaw = track.OdometryPoseAt(At(0.5))->yaw_rad;
  EXPECT_NEAR(std::abs(yaw), M_PI, 1e-9);  // Not 0: the long way round.
}

TEST(PoseTrackTest, AClockThatJumpsBackStartsTheHistoryOver) {
  PoseTrack track;
  DriveAlongX(track, 0, 5, 0.1, 1);
  track.AddOdometry(At(2), {10, 10, 0, 0}, 1);  // Back in time.
  // Only the new message is left: every stamp is held from it.
  EXPECT_NEAR(track.OdometryPoseAt(At(4))->x_m, 10, 1e-9);
  EXPECT_NEAR(track.latest_odometry().y_m, 10, 1e-9);
}

TEST(PoseTrackTest, TheHistoryKeepsTenSecondsAndAThousandMessages) {
  PoseTrack track;
  DriveAlongX(track, 0, 30, 0.1, 1);
  // Odometry from 20 s on is kept: 19 s is within a second before it...
  EXPECT_TRUE(track.OdometryPoseAt(At(19.5)).has_value());
  bool before = false;
  EXPECT_FALSE(track.OdometryPoseAt(At(18.5), &before).has_value());
  EXPECT_TRUE(before);
  PoseTrack fast;
  DriveAlongX(fast, 0, 5, 0.001, 1);  // 5000 messages in 5 s.
  before = false;
  EXPECT_FALSE(fast.OdometryPoseAt(At(2.5), &before).has_value());
  EXPECT_TRUE(before);  // Only the last thousand (one second) are kept.
  EXPECT_TRUE(fast.OdometryPoseAt(At(4.5)).has_value());
}

TEST(PoseTrackTest, HonestOdometryBridgesNoGapTheRobotMovedThrough) {
  PoseTrack track;
  DriveAlongX(track, 11, 14, 0.1, 1);
  // A cut of 4 s, driving on; the robot is back on link 2.
  DriveAlongX(track, 18, 20, 0.1, 2);
  // Between messages 0.1 s apart: interpolated.
  const auto between = track.HonestOdometryPoseAt(At(12.05), 2);
  ASSERT_TRUE(between.has_value());
  EXPECT_NEAR(between->x_m, 6.025, 1e-6);
  // In the gap, far from both ends: nothing (a line across it would be up
  // to a metre off).
  EXPECT_FALSE(track.HonestOdometryPoseAt(At(16), 2).has_value());
  // Close to the message after the gap, which came on this link: held.
  EXPECT_NEAR(track.HonestOdometryPoseAt(At(17.7), 2)->x_m, 9.0, 1e-6);
  // Close to the message before it, which came on the old link: not held
  // (after a cut the robot moved unseen).
  EXPECT_FALSE(track.HonestOdometryPoseAt(At(14.3), 2).has_value());
  // The newest message holds a little past itself, on its own link only.
  EXPECT_NEAR(track.HonestOdometryPoseAt(At(20.4), 2)->x_m, 10.0, 1e-6);
  EXPECT_FALSE(track.HonestOdometryPoseAt(At(20.6), 2).has_value());
  EXPECT_FALSE(track.HonestOdometryPoseAt(At(20.4), 3).has_value());
}

TEST(PoseTrackTest, HonestOdometryBridgesAGapWhereTheRobotStoodStill) {
  PoseTrack track;
  track.AddOdometry(At(0), {3, 4, 0, 1.0}, 1);
  track.AddOdometry(At(30), {3.02, 4.01, 0, 1.03}, 1);  // 30 s, 2 cm.
  const auto p = track.HonestOdometryPoseAt(At(15), 1);
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(p->x_m, 3.01, 1e-9);
  // The same gap with a turn of 0.1 rad: not standing still.
  PoseTrack turned;
  turned.AddOdometry(At(0), {3, 4, 0, 1.0}, 1);
  turned.AddOdometry(At(30), {3, 4, 0, 1.1}, 1);
  EXPECT_FALSE(turned.HonestOdometryPoseAt(At(15), 1).has_value());
}

TEST(PoseTrackTest, ThePoseIsCorrectedIntoTheSiteFrame) {
  PoseTrack track;
  track.AddOdometry(At(0), {1, 0, 0.5, 0}, 1);
  // SLAM says the odometry frame is turned a quarter and moved (10, 0).
  track.set_map_from_odometry({10, 0, M_PI / 2});
  const Pose3 p = track.Corrected(track.latest_odometry());
  EXPECT_NEAR(p.x_m, 10, 1e-9);
  EXPECT_NEAR(p.y_m, 1, 1e-9);
  EXPECT_NEAR(p.z_m, 0.5, 1e-9);
  EXPECT_NEAR(p.yaw_rad, M_PI / 2, 1e-9);
}

TEST(PoseTrackTest, AReportedPoseIsPlacedByTheCorrectionOfItsMoment) {
  PoseTrack track;
  const geo::LocalFrame frame = Frame();
  // The correction was (0, 0) until 15 s, then SLAM moved it by 2 m in y
  // (recorded with each odometry message, as the station does).
  for (double t = 6; t < 14.95; t += 0.1) {
    track.corrections().Record(ToUnixSeconds(At(t)), {0, 0, 0});
  }
  track.corrections().Record(ToUnixSeconds(At(15)), {0, 2, 0});
  track.set_map_from_odometry({0, 2, 0});
  DriveAlongX(track, 6, 20, 0.1, 1);
  const robot_link::ReportedPose at12{6, 0, 0.3, 0.0, std::nullopt};
  const Placement p = track.Place(At(12), at12, 1, true, frame);
  EXPECT_EQ(p.how, "robot_pose");
  ASSERT_TRUE(p.where.has_value());
  EXPECT_NEAR(p.where->x_m, 6, 1e-6);
  // The correction of 12 s, not today's: y 0, not 2.
  EXPECT_NEAR(p.where->y_m, 0, 1e-6);
  EXPECT_NEAR(p.where->z_m, 0.3, 1e-9);
  EXPECT_TRUE(p.tracked);
  EXPECT_FALSE(p.strict);  // The history covers 12 s.
  // After the correction moved: today's.
  const robot_link::ReportedPose at17{8.5, 0, 0, 0.0, std::nullopt};
  EXPECT_NEAR(track.Place(At(17), at17, 1, true, frame).where->y_m, 2, 1e-6);
  // Stamped in a gap of the history (a cut): placed, but strict.
  const Placement late = track.Place(At(40), at12, 1, true, frame);
  EXPECT_EQ(late.how, "robot_pose");
  EXPECT_TRUE(late.strict);
}

TEST(PoseTrackTest, WithoutAPoseTheHistoryThenAFixThenNothingPlacesIt) {
  PoseTrack track;
  const geo::LocalFrame frame = Frame();
  DriveAlongX(track, 0, 10, 0.1, 1);
  track.set_map_from_odometry({100, 0, 0});
  Placement p = track.Place(At(5), std::nullopt, 1, false, frame);
  EXPECT_EQ(p.how, "odometry");
  EXPECT_NEAR(p.where->x_m, 102.5, 1e-6);  // Corrected.
  EXPECT_FALSE(p.tracked);                 // No SLAM for this robot.
  // Long after the history, a fix 0.4 s from the stamp on this link.
  robot_link::GpsFix fix;
  fix.status = robot_link::GpsStatus::kFix;
  fix.lat_deg = 47.0 + 20.0 / 111'200.0;  // About 20 m north of the origin.
  fix.lon_deg = 8.0;
  fix.alt_m = 400.0;
  track.AddFix(At(60.4), fix, 1);
  p = track.Place(At(60), std::nullopt, 1, true, frame);
  EXPECT_EQ(p.how, "gps");
  ASSERT_TRUE(p.where.has_value());
  EXPECT_NEAR(p.where->y_m, 20, 0.2);
  EXPECT_NEAR(p.where->x_m, 0, 0.01);
  EXPECT_FALSE(p.tracked);
  // A fix 1.5 s away, or from an earlier link, places nothing.
  EXPECT_EQ(track.Place(At(61.9), std::nullopt, 1, true, frame).how, "unknown");
  EXPECT_EQ(track.Place(At(60), std::nullopt, 2, true, frame).how, "unknown");
  EXPECT_FALSE(
      track.Place(At(60), std::nullopt, 2, true, frame).where.has_value());
}

TEST(PoseTrackTest, LostCorrectionsPlaceOnlyWhatCameAfterThem) {
  PoseTrack track;
  const geo::LocalFrame frame = Frame();
  track.MarkCorrectionsLost();
  const robot_link::ReportedPose pose{1, 1, 0, 0.0, std::nullopt};
  EXPECT_FALSE(track.CorrectionKnown(ToUnixSeconds(At(5))));
  EXPECT_EQ(track.Place(At(5), pose, 1, true, frame).how, "unknown");
  track.corrections().Record(ToUnixSeconds(At(10)), {0, 0, 0});
  EXPECT_FALSE(track.CorrectionKnown(ToUnixSeconds(At(5))));
  EXPECT_TRUE(track.CorrectionKnown(ToUnixSeconds(At(10))));
  EXPECT_EQ(track.Place(At(12), pose, 1, true, frame).how, "robot_pose");
  // A new boot forgets the loss with everything else.
  track.Reset();
  EXPECT_TRUE(track.CorrectionKnown(ToUnixSeconds(At(5))));
  EXPECT_FALSE(track.has_odometry());
}

}  // namespace
}  // namespace canary::server
