// RobotRegistry over real sessions on loopback (server/net/testing): robots
// made at their hello, one live link each, the newer winning.
#include "server/link/robot_registry.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace canary::server
