// RobotRegistry over real sessions on loopback (server/net/testing): robots
// made at their hello, one live link each, the newer winning.
#include "server/link/robot_registry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "server/net/testing/websocket_pair.h"

namespace canary::server {
namespace {

using testing::RecordingHandler;
using testing::WebSocketPair;

std::unique_ptr<WebSocketPair> RobotLink(std::shared_ptr<RecordingHandler> h) {
  return std::make_unique<WebSocketPair>(ChannelKind::kRobot, std::move(h),
                                         WebSocketLimits{}, "/robot");
}

TEST(RobotRegistryTest, ARobotIsMadeAtItsHelloAndFoundByItsLink) {
  RobotRegistry robots;
  auto handler = std::make_shared<RecordingHandler>();
  auto link = RobotLink(handler);
  EXPECT_EQ(robots.Find("ugv1"), nullptr);
  RobotState* ugv1 = robots.FindOrAdd("ugv1");
  ASSERT_NE(ugv1, nullptr);
  EXPECT_EQ(ugv1->view.id, "ugv1");
  EXPECT_FALSE(ugv1->connected());
  EXPECT_EQ(robots.OfSession(link->session()->id()), nullptr);  // No hello.
  EXPECT_EQ(robots.Bind(*ugv1, link->session()), nullptr);
  EXPECT_TRUE(ugv1->connected());
  EXPECT_TRUE(ugv1->view.connected);
  EXPECT_EQ(robots.OfSession(link->session()->id()), ugv1);
  EXPECT_EQ(robots.FindOrAdd("ugv1"), ugv1);  // The same state, kept.
  EXPECT_TRUE(robots.contains("ugv1"));

  ugv1->dirty = false;
  EXPECT_EQ(robots.Unbind(link->session()->id()), ugv1);
  EXPECT_EQ(ugv1->session_id, 0u);
  EXPECT_FALSE(ugv1->view.connected);
  EXPECT_TRUE(ugv1->dirty);  // The dashboards are told.
  EXPECT_EQ(robots.OfSession(link->session()->id()), nullptr);
  EXPECT_EQ(robots.Unbind(link->session()->id()), nullptr);  // Once only.
  EXPECT_EQ(robots.Find("ugv1"), ugv1);  // Its state outlives its link.
}

// A robot that lost its link reconnects before the old TCP connection
// times out: the newer link wins, the old one is handed back to close, and
// its closing later disconnects nothing.
TEST(RobotRegistryTest, TheNewerLinkWinsAndTheOldOnesCloseChangesNothing) {
  RobotRegistry robots;
  auto handler = std::make_shared<RecordingHandler>();
  auto old_link = RobotLink(handler), new_link = RobotLink(handler);
  RobotState& robot = *robots.FindOrAdd("ugv1");
  robots.Bind(robot, old_link->session());
  const auto replaced = robots.Bind(robot, new_link->session());
  EXPECT_EQ(replaced, old_link->session());
  EXPECT_EQ(robot.session_id, new_link->session()->id());
  EXPECT_EQ(robots.OfSession(old_link->session()->id()), nullptr);
  EXPECT_EQ(robots.Unbind(old_link->session()->id()), nullptr);
  EXPECT_TRUE(robot.connected());
  // The same link saying hello again replaces nothing.
  EXPECT_EQ(robots.Bind(robot, new_link->session()), nullptr);
  EXPECT_EQ(robots.OfSession(new_link->session()->id()), &robot);
}

TEST(RobotRegistryTest, AtMostMaxRobotsAreTracked) {
  RobotRegistry robots(2);
  ASSERT_NE(robots.FindOrAdd("a"), nullptr);
  ASSERT_NE(robots.FindOrAdd("b"), nullptr);
  EXPECT_EQ(robots.FindOrAdd("c"), nullptr);
  EXPECT_NE(robots.FindOrAdd("a"), nullptr);  // Known robots still are.
  EXPECT_EQ(robots.size(), 2u);
  std::vector<std::string> ids;
  for (const auto& [id, r] : robots) ids.push_back(r.view.id);
  EXPECT_EQ(ids, (std::vector<std::string>{"a", "b"}));
}

// Routes go out in the robot's odometry frame: mission control gets where
// that frame sits in the site frame.
TEST(RobotRegistryTest, MissionControlSeesTheRobotsLinkPoseAndOdometryFrame) {
  RobotState robot;
  MissionRobot seen = MissionRobotOf(robot);
  EXPECT_FALSE(seen.linked || seen.connected);
  EXPECT_FALSE(seen.pose || seen.odometry_from_site);

  robot.view.pose = Pose3{10, 5, 0, M_PI / 2};
  seen = MissionRobotOf(robot);
  ASSERT_TRUE(seen.pose);
  EXPECT_DOUBLE_EQ(seen.pose->y_m, 5);
  EXPECT_FALSE(seen.odometry_from_site);  // No odometry yet.

  // Odometry says (1, 0, 0); the site says (10, 5, 90 deg).
  robot.last_raw_odometry = RawOdometry{{}, 1, 0, 0};
  robot.session_id = 3;  // Linked, but its session has gone.
  seen = MissionRobotOf(robot);
  EXPECT_TRUE(seen.linked);
  EXPECT_FALSE(seen.connected);
  ASSERT_TRUE(seen.odometry_from_site);
  const mapping::Pose2D back =
      mapping::Compose(*seen.odometry_from_site, *seen.pose);
  EXPECT_NEAR(back.x_m, 1, 1e-9);
  EXPECT_NEAR(back.y_m, 0, 1e-9);
  EXPECT_NEAR(back.yaw_rad, 0, 1e-9);
}

TEST(RobotRegistryTest, ReadsRobotsByIdForTheApi) {
  RobotRegistry robots;
  EXPECT_TRUE(robots.Views().empty());
  EXPECT_FALSE(robots.SlamTrajectory("ugv2"));
  EXPECT_FALSE(robots.MissionRobotOf("ugv2"));
  RobotState* b = robots.FindOrAdd("uav1");
  RobotState* a = robots.FindOrAdd("ugv2");
  a->slam_trajectory.push_back({12.5, {1, 2, 0.5}});
  b->view.pose = Pose3{3, 4, 1, 0};

  const std::vector<RobotView> views = robots.Views();
  ASSERT_EQ(views.size(), 2u);
  EXPECT_EQ(views[0].id, "uav1");  // In id order.
  EXPECT_EQ(views[1].id, "ugv2");
  const auto trajectory = robots.SlamTrajectory("ugv2");
  ASSERT_TRUE(trajectory);
  ASSERT_EQ(trajectory->size(), 1u);
  EXPECT_DOUBLE_EQ((*trajectory)[0].t_s, 12.5);
  EXPECT_DOUBLE_EQ((*trajectory)[0].pose.y_m, 2);
  ASSERT_TRUE(robots.SlamTrajectory("uav1"));
  EXPECT_TRUE(robots.SlamTrajectory("uav1")->empty());  // No SLAM yet.
  a->slam_trajectory.push_back({13.5, {3, 2, 0.5}});
  const auto between = robots.SlamPoseAt("ugv2", 13.0);
  ASSERT_TRUE(between);
  EXPECT_NEAR(between->x_m, 2, 1e-9);             // Interpolated.
  EXPECT_FALSE(robots.SlamPoseAt("uav1", 13.0));  // No SLAM yet.
  EXPECT_FALSE(robots.SlamPoseAt("ugv3", 13.0));
  const auto seen = robots.MissionRobotOf("uav1");
  ASSERT_TRUE(seen && seen->pose);
  EXPECT_DOUBLE_EQ(seen->pose->x_m, 3);
  EXPECT_FALSE(seen->connected);
}

}  // namespace
}  // namespace canary::server
