// RobotMotion on a real database (the corrections it records) and a real
// site frame service: where a robot is, was, and where its messages were
// taken.
#include "server/link/robot_motion.h"

#include <gtest/gtest.h>

#include <chrono>
#include <vector>

#include "server/core/testing/quiet_services.h"
#include "server/core/testing/temp_store.h"

namespace canary::server {
namespace {

class RobotMotionTest : public ::testing::Test {
 protected:
  void SetUp() override { Make(RobotMotionOptions{}); }
  void Make(RobotMotionOptions options) {
    motion_.emplace(options,
                    RobotMotion::Deps{&readings_, &site_frame_,
                                      [this](const RobotState&, const Pose3& p,
                                             Time) { moved_.push_back(p); }});
    robot_.view.id = "ugv1";
    robot_.view.kind = robot_link::RobotKind::kUgv;
    robot_.boot_id = "boot-A";
    robot_.session_id = 7;
  }
  Time At(double s) const {
    return t0_ + std::chrono::duration_cast<std::chrono::nanoseconds>(
                     std::chrono::duration<double>(s));
  }
  void Odometry(double t_s, double x_m, double y_m = 0, double yaw_rad = 0) {
    robot_link::Envelope env;
    env.stamp = At(t_s);
    robot_link::Odometry o;
    o.x_m = x_m;
    o.y_m = y_m;
    o.yaw_rad = yaw_rad;
    motion_->AddOdometry(robot_, env, o);
  }

  ::canary::server::testing::TempStore db_;
  ManualClock clock_;
  StorageHealth health_{"station.db", &clock_};
  ReadingsRecorder readings_{ReadingsRecorderOptions{}, &db_.store(), &health_};
  SiteFrameService site_frame_{
      SiteFrameOptions{}, ::canary::server::testing::TestSiteFrame(),
      &db_.store(), &clock_, ::canary::server::testing::NoSiteFrameHooks()};
  const Time t0_ = FromUnixSeconds(1.8e9);
  std::optional<RobotMotion> motion_;
  RobotState robot_;
  std::vector<Pose3> moved_;
};

TEST_F(RobotMotionTest, OdometryMovesTheRobotAndDrawsItsTrailInSteps) {
  Odometry(0.0, 0.0);
  Odometry(1.0, 1.0);
  Odometry(1.1, 1.01);  // 1 cm: under the trail's 5 cm step.
  ASSERT_TRUE(robot_.view.pose);
  EXPECT_DOUBLE_EQ(robot_.view.pose->x_m, 1.01);
  EXPECT_TRUE(robot_.dirty);
  EXPECT_EQ(moved_.size(), 3u);
  ASSERT_EQ(robot_.trajectory.size(), 2u);
  EXPECT_DOUBLE_EQ(robot_.trajectory[1][0], 1.0);
  EXPECT_EQ(robot_.trail_pending.size(), 2u);
  ASSERT_TRUE(robot_.last_raw_odometry);
  EXPECT_EQ(robot_.last_raw_odometry->stamp, At(1.1));

  // Between messages: interpolated.
  const auto half = motion_->PoseAt(robot_, At(0.5));
  ASSERT_TRUE(half);
  EXPECT_NEAR(half->x_m, 0.5, 1e-9);
  // SLAM's correction moves the site pose, not the odometry pose.
  robot_.track.set_map_from_odometry({10.0, 0.0, 0.0});
  EXPECT_NEAR(motion_->PoseAt(robot_, At(0.5))->x_m, 10.5, 1e-9);
  EXPECT_NEAR(motion_->OdometryPoseAt(robot_, At(0.5))->x_m, 0.5, 1e-9);
}

TEST_F(RobotMotionTest, AStampBeforeTheHistoryIsNotPlacedAndIsCounted) {
  for (int i = 0; i <= 20; ++i) Odometry(i, 0.1 * i);
  EXPECT_FALSE(motion_->PoseAt(robot_, At(-30)));
  EXPECT_EQ(motion_->counters().stamps_before_history, 1u);
  EXPECT_TRUE(motion_->PoseAt(robot_, At(19.5)));
  EXPECT_EQ(motion_->counters().stamps_before_history, 1u);
}

// The correction from raw odometry to the site frame goes to the database
// as it changes: after a restart it places the robot's own poses.
TEST_F(RobotMotionTest, ACorrectionThatChangesIsRecorded) {
  Odometry(0.0, 0.0);
  readings_.Flush();
  const uint64_t first = readings_.counters().corrections_stored;
  robot_.track.set_map_from_odometry({3.0, -2.0, 0.5});
  Odometry(1.0, 1.0);
  readings_.Flush();
  EXPECT_GT(readings_.counters().corrections_stored, first);
  auto stored = db_->LoadOdometryCorrections("ugv1", "boot-A", 100);
  ASSERT_TRUE(stored);
  ASSERT_FALSE(stored->empty());
  EXPECT_NEAR(stored->back().x_m, 3.0, 1e-9);
  EXPECT_NEAR(stored->back().yaw_rad, 0.5, 1e-9);
}

TEST_F(RobotMotionTest, AFixIsShownKeptAndPairedOnlyWhenTheFitIsOn) {
  Odometry(0.0, 0.0);
  robot_link::Envelope env;
  env.stamp = At(0.0);
  robot_link::GpsFix fix;
  fix.status = robot_link::GpsStatus::kFix;
  fix.lat_deg = 50.9296;
  fix.lon_deg = 13.34;
  fix.alt_m = 400;
  motion_->AddFix(robot_, env, fix);
  ASSERT_TRUE(robot_.view.gps);
  EXPECT_EQ(site_frame_.counters().fixes_paired, 1u);

  RobotMotionOptions no_fit;
  no_fit.fit_site_frame = false;
  Make(no_fit);
  motion_->AddFix(robot_, env, fix);
  EXPECT_EQ(site_frame_.counters().fixes_paired, 1u);
  // A no-fix message is shown but places nothing.
  robot_link::GpsFix lost;
  lost.status = robot_link::GpsStatus::kNoFix;
  motion_->AddFix(robot_, env, lost);
  EXPECT_EQ(robot_.view.gps->status, robot_link::GpsStatus::kNoFix);
}

TEST_F(RobotMotionTest, AReadingIsPlacedByTheRobotsPoseOrNowhere) {
  // Nothing known of the robot yet: nowhere, never a made-up position.
  Placement p = motion_->Place(robot_, At(0.0), std::nullopt);
  EXPECT_FALSE(p.where);
  EXPECT_EQ(p.how, "unknown");

  Odometry(0.0, 0.0);
  Odometry(1.0, 1.0);
  robot_link::ReportedPose reported;
  reported.x_m = 0.25;
  p = motion_->Place(robot_, At(0.25), reported);
  ASSERT_TRUE(p.where);
  EXPECT_EQ(p.how, "robot_pose");
  EXPECT_NEAR(p.where->x_m, 0.25, 1e-6);
  EXPECT_TRUE(p.tracked);  // A ground robot's, under SLAM: SLAM may move it.

  RobotMotionOptions no_slam;
  no_slam.slam_tracks_ugvs = false;
  Make(no_slam);
  EXPECT_FALSE(motion_->Place(robot_, At(0.25), reported).tracked);
}

TEST(DecimateTest, KeepsEveryNthPointAndTheLast) {
  std::vector<std::array<double, 2>> points;
  for (int i = 0; i < 100; ++i) points.push_back({double(i), 0});
  const auto thin = Decimate(points, 10);
  ASSERT_EQ(thin.size(), 11u);
  EXPECT_DOUBLE_EQ(thin[1][0], 10);
  EXPECT_DOUBLE_EQ(thin.back()[0], 99);
  EXPECT_EQ(Decimate(thin, 20).size(), thin.size());
}

}  // namespace
}  // namespace canary::server
