// LinkRegistry over real sessions on loopback (server/net/testing): the
// limits before authentication and the hello deadline.
#include "server/link/link_registry.h"

#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <vector>

#include "server/net/testing/websocket_pair.h"

namespace canary::server {
namespace {

using namespace std::chrono_literals;
using testing::Eventually;
using testing::RecordingHandler;
using testing::WebSocketPair;

std::unique_ptr<WebSocketPair> Robot(std::shared_ptr<RecordingHandler> h) {
  return std::make_unique<WebSocketPair>(ChannelKind::kRobot, std::move(h),
                                         WebSocketLimits{}, "/robot");
}
std::unique_ptr<WebSocketPair> Dashboard(std::shared_ptr<RecordingHandler> h) {
  return std::make_unique<WebSocketPair>(ChannelKind::kLive, std::move(h),
                                         WebSocketLimits{});
}

TEST(LinkRegistryTest, RobotLinksWaitingForHelloAreCappedDashboardsAreNot) {
  LinkLimits limits;
  limits.max_unwelcomed_robot_links = 2;
  LinkRegistry links(limits);
  auto handler = std::make_shared<RecordingHandler>();
  const auto t0 = std::chrono::steady_clock::now();
  auto a = Robot(handler), b = Robot(handler);
  links.Opened(a->session(), t0);
  EXPECT_EQ(links.Refusal("127.0.0.1", ChannelKind::kRobot), "");
  links.Opened(b->session(), t0);
  EXPECT_EQ(links.Refusal("127.0.0.1", ChannelKind::kRobot),
            "too many robot links waiting for their hello (2)");
  EXPECT_EQ(links.Refusal("127.0.0.1", ChannelKind::kLive), "");
  // A refused hello still holds its place until the link has closed.
  links.Refused(b->session()->id());
  EXPECT_NE(links.Refusal("127.0.0.1", ChannelKind::kRobot), "");
  links.Closed(b->session()->id());
  EXPECT_EQ(links.Refusal("127.0.0.1", ChannelKind::kRobot), "");
  auto c = Robot(handler);
  links.Opened(c->session(), t0);
  EXPECT_NE(links.Refusal("127.0.0.1", ChannelKind::kRobot), "");
  // A welcomed robot no longer waits.
  links.Welcomed(a->session()->id());
  EXPECT_EQ(links.Refusal("127.0.0.1", ChannelKind::kRobot), "");
  EXPECT_EQ(links.open(), 2u);
}

TEST(LinkRegistryTest, OneAddressGetsAtMostItsShareOfBothKinds) {
  LinkLimits limits;
  limits.max_websockets_per_address = 3;
  LinkRegistry links(limits);
  auto handler = std::make_shared<RecordingHandler>();
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::unique_ptr<WebSocketPair>> open;
  open.push_back(Robot(handler));
  open.push_back(Dashboard(handler));
  open.push_back(Dashboard(handler));
  for (const auto& p : open) links.Opened(p->session(), t0);
  for (const auto& p : open) links.Welcomed(p->session()->id());
  EXPECT_EQ(links.Refusal("127.0.0.1", ChannelKind::kLive),
            "too many WebSockets from 127.0.0.1 (3)");
  EXPECT_NE(links.Refusal("127.0.0.1", ChannelKind::kRobot), "");
  // Another address, or one the stream could not name, is not held to it.
  EXPECT_EQ(links.Refusal("127.0.0.2", ChannelKind::kLive), "");
  EXPECT_EQ(links.Refusal("", ChannelKind::kRobot), "");
  // The whole address is compared, not a prefix of it.
  EXPECT_EQ(links.Refusal("127.0.0", ChannelKind::kLive), "");
  // A session that ended without a Closed (its handler missed it) no
  // longer counts.
  open.back()->ReleaseSession();
  open.pop_back();
  EXPECT_EQ(links.Refusal("127.0.0.1", ChannelKind::kLive), "");
  EXPECT_EQ(links.open(), 2u);
  EXPECT_EQ(links.Open().size(), 2u);
}

TEST(LinkRegistryTest, ALinkWithoutAHelloIsNamedOnceAtItsDeadline) {
  LinkRegistry links;  // 10 s.
  auto handler = std::make_shared<RecordingHandler>();
  const auto t0 = std::chrono::steady_clock::now();
  auto silent = Robot(handler), welcomed = Robot(handler),
       refused = Robot(handler), dashboard = Dashboard(handler);
  links.Opened(silent->session(), t0);
  links.Opened(welcomed->session(), t0);
  links.Opened(refused->session(), t0);
  links.Opened(dashboard->session(), t0);
  links.Welcomed(welcomed->session()->id());
  links.Refused(refused->session()->id());
  EXPECT_TRUE(links.TakeSilent(t0 + 9s).empty());
  const auto due = links.TakeSilent(t0 + 10s);
  ASSERT_EQ(due.size(), 1u);
  EXPECT_EQ(due[0]->id(), silent->session()->id());
  EXPECT_TRUE(links.TakeSilent(t0 + 60s).empty());
  // Closing it is the caller's; until then it still waits.
  EXPECT_EQ(links.open(), 4u);
}

}  // namespace
}  // namespace canary::server
