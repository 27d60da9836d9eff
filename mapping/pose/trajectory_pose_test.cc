#include "mapping/pose/trajectory_pose.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace canary::mapping {
namespace {

TEST(PoseOnTrajectoryTest, InterpolatesBetweenNodesAndNotAcrossGaps) {
  const std::vector<StampedPose> t = {
      {10, {0, 0, 0}}, {11, {1, 0, 0}}, {20, {2, 0, 0}}};
  EXPECT_NEAR(PoseOnTrajectory(t, 10.5)->x_m, 0.5, 1e-12);
  EXPECT_NEAR(PoseOnTrajectory(t, 10)->x_m, 0, 1e-12);  // A node itself.
  EXPECT_NEAR(PoseOnTrajectory(t, 20)->x_m, 2, 1e-12);
  EXPECT_FALSE(PoseOnTrajectory(t, 9.9));
  EXPECT_FALSE(PoseOnTrajectory(t, 20.1));
  EXPECT_TRUE(PoseOnTrajectory(t, 15));
  EXPECT_FALSE(PoseOnTrajectory(t, 15, 2.0));  // 9 s between its nodes.
  EXPECT_TRUE(PoseOnTrajectory(t, 10.5, 2.0));
  EXPECT_FALSE(PoseOnTrajectory({}, 10));
  EXPECT_FALSE(PoseOnTrajectory(t, std::numeric_limits<double>::quiet_NaN()));
}

// The heading takes the short way round, as the robot turned.
TEST(PoseOnTrajectoryTest, TheHeadingTurnsTheShortWayAcrossPi) {
  const std::vector<StampedPose> t = {{0, {0, 0, 3.0}}, {1, {0, 0, -3.0}}};
  const auto p = PoseOnTrajectory(t, 0.5);
  ASSERT_TRUE(p);
  EXPECT_NEAR(std::abs(p->yaw_rad), M_PI, 0.01);
}

}  // namespace
}  // namespace canary::mapping
