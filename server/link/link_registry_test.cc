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

std::unique_ptr<WebSocketPair> Robot(std::shared_ptr<RecordingHandler> h,
                                     const std::string& from = "127.0.0.1") {
  return std::make_unique<WebSocketPair>(ChannelKind::kRobot, std::move(h),
                                         WebSocketLimits{}, "/robot", from);
}
std::unique_ptr<WebSocketPair> Dashboard(
    std::shared_ptr<RecordingHandler> h,
    const std::string& from = "127.0.0.1") {
  return std::make_unique<WebSocketPair>(ChannelKind::kLive, std::move(h),
                                         WebSocketLimits{}, "/live", from);
}

// Issue 26, defect 1: 32 silent upgrades, reopened as they were dropped,
// kept every robot out. Now a full pool makes room: the busiest address
// loses its oldest waiting link, and the newcomer from elsewhere gets in.
TEST(LinkRegistryTest, AFullWaitingPoolDisplacesTheBusiestAddressNotANewcomer) {
  LinkLimits limits;
  limits.max_waiting_robot_links = 4;
  limits.max_waiting_robot_links_per_address = 3;
  LinkRegistry links(limits);
  auto handler = std::make_shared<RecordingHandler>();
  auto t = std::chrono::steady_clock::now();
  std::vector<std::unique_ptr<WebSocketPair>> attacker;
  for (int i = 0; i < 3; ++i) {
    ASSERT_EQ(links.Refusal("127.0.0.2", ChannelKind::kRobot, t), "");
    attacker.push_back(Robot(handler, "127.0.0.2"));
    EXPECT_TRUE(links.Opened(attacker.back()->session(), t += 1ms).empty());
  }
  // The attacker's address has its share of waiting links.
  EXPECT_EQ(links.Refusal("127.0.0.2", ChannelKind::kRobot, t),
            "too many robot links from 127.0.0.2 waiting for their hello (3)");
  auto other = Robot(handler, "127.0.0.3");
  EXPECT_TRUE(links.Opened(other->session(), t += 1ms).empty());
  // The pool is full, yet a robot from a third address is let in...
  ASSERT_EQ(links.Refusal("127.0.0.4", ChannelKind::kRobot, t), "");
  auto robot = Robot(handler, "127.0.0.4");
  auto displaced = links.Opened(robot->session(), t += 1ms);
  // ...in place of the busiest address's oldest link.
  ASSERT_EQ(displaced.size(), 1u);
  EXPECT_EQ(displaced[0]->id(), attacker[0]->session()->id());
  // The attacker reopens as fast as it likes: it only displaces itself.
  for (int round = 0; round < 5; ++round) {
    ASSERT_EQ(links.Refusal("127.0.0.2", ChannelKind::kRobot, t), "");
    attacker.push_back(Robot(handler, "127.0.0.2"));
    displaced = links.Opened(attacker.back()->session(), t += 1ms);
    ASSERT_EQ(displaced.size(), 1u);
    EXPECT_NE(displaced[0]->id(), robot->session()->id());
    EXPECT_NE(displaced[0]->id(), other->session()->id());
  }
  // The robot says hello in time and is welcomed; nobody waits for it.
  links.Welcomed(robot->session()->id());
  EXPECT_EQ(links.counters().waiting_displaced, 6u);
  EXPECT_EQ(links.counters().upgrades_refused, 1u);
  // Displaced links are the caller's to close; they have no deadline.
  for (const auto& s : links.TakeSilent(t + 60s))
    EXPECT_NE(s->id(), attacker[0]->session()->id());
}

TEST(LinkRegistryTest, AHelloDeadlineIsShorterWhileHalfThePoolWaits) {
  LinkLimits limits;
  limits.max_waiting_robot_links = 4;
  LinkRegistry links(limits);  // 10 s, or 2 s under pressure.
  auto handler = std::make_shared<RecordingHandler>();
  const auto t0 = std::chrono::steady_clock::now();
  auto a = Robot(handler), b = Robot(handler), c = Robot(handler);
  links.Opened(a->session(), t0);
  links.Opened(b->session(), t0);
  links.Opened(c->session(), t0);  // Two were waiting: half the pool.
  const auto due = links.TakeSilent(t0 + 2s);
  ASSERT_EQ(due.size(), 1u);
  EXPECT_EQ(due[0]->id(), c->session()->id());
  EXPECT_EQ(links.TakeSilent(t0 + 10s).size(), 2u);
}

// Issue 26, defect 3: fifty robots behind one gateway, and the operators'
// dashboards behind it too.
TEST(LinkRegistryTest, RobotsAndDashboardsFromOneAddressAreCappedApart) {
  LinkLimits limits;
  limits.max_robot_links_per_address = 2;
  limits.max_dashboards_per_address = 2;
  LinkRegistry links(limits);
  auto handler = std::make_shared<RecordingHandler>();
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::unique_ptr<WebSocketPair>> open;
  open.push_back(Robot(handler));
  open.push_back(Robot(handler));
  for (const auto& p : open) links.Opened(p->session(), t0);
  for (const auto& p : open) links.Welcomed(p->session()->id());
  EXPECT_EQ(links.Refusal("127.0.0.1", ChannelKind::kRobot, t0),
            "too many robot links from 127.0.0.1 (2)");
  EXPECT_EQ(links.Refusal("127.0.0.1", ChannelKind::kLive, t0), "");
  open.push_back(Dashboard(handler));
  open.push_back(Dashboard(handler));
  links.Opened(open[2]->session(), t0);
  links.Opened(open[3]->session(), t0);
  EXPECT_EQ(links.Refusal("127.0.0.1", ChannelKind::kLive, t0),
            "too many dashboards from 127.0.0.1 (2)");
  // Another address, or one the stream could not name, is not held to it.
  EXPECT_EQ(links.Refusal("127.0.0.2", ChannelKind::kLive, t0), "");
  EXPECT_EQ(links.Refusal("", ChannelKind::kRobot, t0), "");
  // The whole address is compared, not a prefix of it.
  EXPECT_EQ(links.Refusal("127.0.0", ChannelKind::kLive, t0), "");
  // A session that ended without a Closed (its handler missed it) no
  // longer counts.
  open.back()->ReleaseSession();
  open.pop_back();
  EXPECT_EQ(links.Refusal("127.0.0.1", ChannelKind::kLive, t0), "");
  links.Closed(open[0]->session()->id());
  EXPECT_EQ(links.Refusal("127.0.0.1", ChannelKind::kRobot, t0), "");
  EXPECT_EQ(links.open(), 2u);
  EXPECT_EQ(links.Open().size(), 2u);
}

// Defect 10: token guessing is slowed per address, and logged in summary.
TEST(LinkRegistryTest, RefusedHellosSpendTheirAddresssBudget) {
  LinkLimits limits;
  limits.hello_failure_budget = 3;
  limits.hello_failure_refill = 6s;
  LinkRegistry links(limits);
  auto handler = std::make_shared<RecordingHandler>();
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::unique_ptr<WebSocketPair>> tries;
  std::vector<LinkRegistry::RefusalNote> notes;
  for (int i = 0; i < 3; ++i) {
    ASSERT_EQ(links.Refusal("127.0.0.5", ChannelKind::kRobot, t0), "");
    tries.push_back(Robot(handler, "127.0.0.5"));
    links.Opened(tries.back()->session(), t0);
    notes.push_back(links.Refused(tries.back()->session()->id(), t0));
    links.Closed(tries.back()->session()->id());
  }
  EXPECT_EQ(links.Refusal("127.0.0.5", ChannelKind::kRobot, t0),
            "too many refused hellos from 127.0.0.5; retry in 6 s");
  // Only robot upgrades from that address wait.
  EXPECT_EQ(links.Refusal("127.0.0.5", ChannelKind::kLive, t0), "");
  EXPECT_EQ(links.Refusal("127.0.0.6", ChannelKind::kRobot, t0), "");
  // One more try every 6 s.
  EXPECT_NE(links.Refusal("127.0.0.5", ChannelKind::kRobot, t0 + 5s), "");
  EXPECT_EQ(links.Refusal("127.0.0.5", ChannelKind::kRobot, t0 + 6s), "");
  // One log line for the first, the rest counted for the next.
  EXPECT_TRUE(notes[0].log);
  EXPECT_FALSE(notes[1].log);
  EXPECT_FALSE(notes[2].log);
  tries.push_back(Robot(handler, "127.0.0.5"));
  links.Opened(tries.back()->session(), t0 + 61s);
  const auto later = links.Refused(tries.back()->session()->id(), t0 + 61s);
  EXPECT_TRUE(later.log);
  EXPECT_EQ(later.unlogged_before, 2u);
  EXPECT_EQ(links.counters().hellos_refused, 4u);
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
  links.Refused(refused->session()->id(), t0);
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
