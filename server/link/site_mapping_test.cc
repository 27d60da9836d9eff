// SiteMapping over the real services it feeds: the grid, the alarm book on
// a real database, the gas pipeline, the 3D and vision workers.
#include "server/link/site_mapping.h"

#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <vector>

#include "server/core/testing/quiet_services.h"
#include "server/core/testing/temp_store.h"
#include "server/link/testing/robot_messages.h"
#include "server/net/testing/websocket_pair.h"

namespace canary::server {
namespace {

using ::canary::server::testing::Eventually;

constexpr double kT0 = 1.8e9;

class SiteMappingTest : public ::testing::Test {
 protected:
  void SetUp() override {
    mapping_.emplace(
        SiteMappingOptions{},
        SiteMapping::Deps{
            &robots_, &motion_, &site3d_, &vision_, &pipeline_, &book_,
            &db_.store(), &health_, &site_frame_,
            [this](const storage::AlarmRecord& a) { moved_.push_back(a); }});
    robot_ = robots_.FindOrAdd("ugv1");
    robot_->view.kind = robot_link::RobotKind::kUgv;
    robot_->boot_id = "boot-A";
  }
  static Time At(double s) { return FromUnixSeconds(kT0 + s); }
  void Odometry(RobotState& robot, double t_s, double x_m) {
    robot_link::Envelope env;
    env.stamp = At(t_s);
    robot_link::Odometry o;
    o.x_m = x_m;
    motion_.AddOdometry(robot, env, o);
  }
  static robot_link::LaserScanMessage Scan(double t_s, double range_m) {
    return ::canary::server::testing::WallScan(range_m, At(t_s));
  }
  static mapping::StampedPose Node(double t_s, double x_m, double y_m) {
    return {kT0 + t_s, {x_m, y_m, 0}};
  }
  SlamUpdate Update(std::vector<mapping::StampedPose> trajectory) {
    SlamUpdate u;
    u.robot = "ugv1";
    u.pose_in_map = trajectory.back().pose;
    u.trajectory = std::move(trajectory);
    u.particles = 30;
    return u;
  }

  ::canary::server::testing::TempStore db_;
  ManualClock clock_;
  StorageHealth health_{"station.db", &clock_};
  GasSensors sensors_;
  GasMaps maps_;
  AlarmBook book_{AlarmBookOptions{}, &db_.store(), &health_,
                  AlarmBook::Hooks{nullptr, nullptr}};
  GasAlarms rules_{mapping::DefaultGasThresholds(), &book_, &db_.store(),
                   &health_};
  ReadingsRecorder recorder_{ReadingsRecorderOptions{}, &db_.store(), &health_};
  GasPipeline pipeline_{
      GasPipelineOptions{}, &sensors_,           &maps_, &rules_, &book_,
      &recorder_,           GasPipeline::Hooks{}};
  SiteFrameService site_frame_{
      SiteFrameOptions{}, ::canary::server::testing::TestSiteFrame(),
      &db_.store(), &clock_, ::canary::server::testing::NoSiteFrameHooks()};
  RobotRegistry robots_;
  RobotMotion motion_{RobotMotionOptions{},
                      RobotMotion::Deps{&recorder_, &site_frame_, nullptr}};
  Site3d site3d_;
  VisionWorker vision_;
  std::optional<SiteMapping> mapping_;
  RobotState* robot_ = nullptr;
  std::vector<storage::AlarmRecord> moved_;
};

TEST_F(SiteMappingTest, WithoutSlamAScanGoesIntoTheGridAtTheRobotsPose) {
  Odometry(*robot_, 0, 0);
  Odometry(*robot_, 1, 1);
  mapping_->AddScan(*robot_, Scan(0.5, 2.0), false);
  EXPECT_EQ(mapping_->counters().scans_inserted, 1u);
  // Interpolated to x = 0.5: the wall at 2.5, free space before it.
  const auto wall = mapping_->grid().ProbabilityAt(2.5, 0);
  const auto free = mapping_->grid().ProbabilityAt(1.5, 0);
  ASSERT_TRUE(wall && free);
  EXPECT_GT(*wall, 0.5);
  EXPECT_LT(*free, 0.5);
  EXPECT_FALSE(mapping_->grid().TakeDirtyTiles().empty());
}

TEST_F(SiteMappingTest, ScansThatCannotBePlacedOrAreShedAreCounted) {
  mapping_->AddScan(*robot_, Scan(0, 2.0), false);  // No pose at all yet.
  EXPECT_EQ(mapping_->counters().scans_without_pose, 1u);
  Odometry(*robot_, 0, 0);
  mapping_->AddScan(*robot_, Scan(0, 2.0), true);
  EXPECT_EQ(mapping_->counters().scans_shed, 1u);
  EXPECT_EQ(mapping_->counters().scans_inserted, 0u);
  EXPECT_EQ(mapping_->grid().tile_count(), 0u);
}

// With SLAM on, a ground robot's scans go to its filter with the raw
// odometry pose; a UAV's into the odometry map, summed into the site map.
TEST_F(SiteMappingTest, WithSlamGroundRobotsScansGoToTheFilterUavsToTheGrid) {
  SlamWorker slam(SlamWorkerOptions{}, [](SlamUpdate) {});
  mapping_->set_slam(&slam);
  mapping_->AddScan(*robot_, Scan(0, 2.0), false);
  EXPECT_EQ(mapping_->counters().scans_without_pose, 1u);  // No odometry.
  Odometry(*robot_, 0, 0);
  mapping_->AddScan(*robot_, Scan(0, 2.0), false);
  EXPECT_EQ(slam.counters().scans_submitted, 1u);
  EXPECT_EQ(mapping_->grid().tile_count(), 0u);

  RobotState* uav = robots_.FindOrAdd("uav1");
  uav->view.kind = robot_link::RobotKind::kUav;
  Odometry(*uav, 0, 5);
  mapping_->AddScan(*uav, Scan(0, 2.0), false);
  EXPECT_EQ(mapping_->counters().scans_inserted, 2u);
  const auto wall = mapping_->grid().ProbabilityAt(7.0, 0);
  ASSERT_TRUE(wall);
  EXPECT_GT(*wall, 0.5);
  slam.Stop();
}

// A loop closure moves the past: the trail is redrawn, and an alarm raised
// on the way moves (stored, shown) to where the robot now was.
TEST_F(SiteMappingTest, ASlamUpdateThatMovesThePastRedrawsTheTrailAndAlarms) {
  storage::AlarmRecord a;
  a.robot = "ugv1";
  a.boot_id = "boot-A";
  a.seq = 5;
  a.gas = "CH4";
  a.value = 1.2;
  a.unit = "%vol";
  a.level = "A1";
  a.time = a.robot_time = a.peak_time = At(1);
  a.x_m = a.peak_x_m = 1;
  const auto id = book_.Commit(a);
  ASSERT_TRUE(id && *id > 0);

  mapping_->ApplySlamUpdate(
      Update({Node(0, 0, 0), Node(1, 1, 0), Node(2, 2, 0)}));
  EXPECT_TRUE(robot_->trail_reset);  // The first trail.
  EXPECT_EQ(robot_->trajectory.size(), 3u);
  ASSERT_TRUE(robot_->view.slam);
  EXPECT_EQ(robot_->view.slam->particles, 30);
  robot_->trail_reset = false;
  robot_->trail_pending.clear();
  EXPECT_TRUE(moved_.empty());  // The alarm lies on this trajectory.

  // The past bent 1 m sideways from the second node on.
  mapping_->ApplySlamUpdate(
      Update({Node(0, 0, 0), Node(1, 1, 1), Node(2, 2, 1), Node(3, 3, 1)}));
  EXPECT_TRUE(robot_->trail_reset);
  EXPECT_EQ(robot_->trail_pending.size(), 4u);
  ASSERT_EQ(moved_.size(), 1u);
  EXPECT_DOUBLE_EQ(moved_[0].y_m, 1);
  EXPECT_DOUBLE_EQ(moved_[0].peak_y_m, 1);
  EXPECT_EQ(mapping_->counters().alarms_moved, 1u);
  auto stored = db_->ListAlarms(10, 0);
  ASSERT_TRUE(stored);
  ASSERT_EQ(stored->size(), 1u);
  EXPECT_DOUBLE_EQ((*stored)[0].y_m, 1);
  EXPECT_NE((*stored)[0].lat_deg, 0);  // Placed in WGS84 again.

  // Extended without moving the past: no redraw, the new node appended.
  robot_->trail_reset = false;
  robot_->trail_pending.clear();
  mapping_->ApplySlamUpdate(Update({Node(0, 0, 0), Node(1, 1, 1), Node(2, 2, 1),
                                    Node(3, 3, 1), Node(4, 4, 1)}));
  EXPECT_FALSE(robot_->trail_reset);
  EXPECT_EQ(robot_->trail_pending.size(), 1u);
  EXPECT_EQ(moved_.size(), 1u);
}

TEST_F(SiteMappingTest, ASlamMapPatchIsSummedIntoTheSiteMap) {
  mapping::OccupancyGrid patch(SiteMappingOptions{}.grid);
  patch.InsertScan({10, 0, 0}, Scan(0, 2.0).scan);
  SlamUpdate u = Update({Node(0, 10, 0)});
  u.map_patch = std::move(patch);
  mapping_->ApplySlamUpdate(std::move(u));
  const auto wall = mapping_->grid().ProbabilityAt(12.0, 0);
  ASSERT_TRUE(wall);
  EXPECT_GT(*wall, 0.5);
  ASSERT_TRUE(robot_->slam_map);
}

TEST_F(SiteMappingTest, CloudsGoTo3dAtTheRobotsPoseUnknownRigsAreCounted) {
  robot_link::Envelope env;
  env.stamp = At(0);
  robot_link::PointCloud cloud;
  cloud.values = {1, 0, 0.5, 1.5, 0, 0.5};
  mapping_->AddCloud(*robot_, env, cloud);
  EXPECT_EQ(mapping_->counters().clouds_without_pose, 1u);
  Odometry(*robot_, 0, 3);
  mapping_->AddCloud(*robot_, env, cloud);
  EXPECT_TRUE(Eventually([&] { return site3d_.Voxels(100).version > 0; }));

  robot_link::StereoFrame frame;
  frame.calibration = "no-such-rig";
  mapping_->AddStereoFrame(*robot_, env, frame);
  mapping_->AddStereoFrame(*robot_, env, frame);
  EXPECT_EQ(mapping_->counters().stereo_unknown_calibration, 2u);
}

TEST_F(SiteMappingTest, AVisualPoseIsAppliedOnlyToARobotWithLaserSlam) {
  EXPECT_EQ(mapping_->ApplyVisualPose("ugv1", {1, 2, 0}, kT0),
            "refused: the robot has no laser SLAM to correct");
  SlamWorker slam(SlamWorkerOptions{}, [](SlamUpdate) {});
  mapping_->set_slam(&slam);
  EXPECT_EQ(mapping_->ApplyVisualPose("ugv1", {1, 2, 0}, kT0),
            "refused: the robot has no laser SLAM to correct");  // No odometry.
  Odometry(*robot_, 0, 0);
  Odometry(*robot_, 1, 1);
  EXPECT_EQ(mapping_->ApplyVisualPose("ugv1", {1, 2, 0}, kT0 + 0.5), "applied");
  EXPECT_EQ(mapping_->ApplyVisualPose("ghost", {1, 2, 0}, kT0),
            "refused: the robot has no laser SLAM to correct");
  slam.Stop();
}

}  // namespace
}  // namespace canary::server
