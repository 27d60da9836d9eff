// LivePublisher over a real dashboard session on loopback, a real database
// and the real mission control: what a dashboard is sent, in what order,
// and that only what changed goes out again.
#include "server/live/live_publisher.h"

#include <gtest/gtest.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "server/core/testing/mission_harness.h"
#include "server/core/testing/quiet_services.h"
#include "server/core/testing/temp_store.h"
#include "server/net/testing/websocket_pair.h"

namespace canary::server {
namespace {

using namespace std::chrono_literals;
using Json = nlohmann::json;

class LivePublisherTest : public ::testing::Test {
 protected:
  void SetUp() override {
    publisher_.emplace(
        LivePublisherOptions{},
        LivePublisher::Deps{&feed_, &robots_, &grid_, &book_, &db_.store(),
                            &health_, &*harness_.missions, &site_frame_,
                            &clock_, "9.9.9", mapping::OccupancyGridOptions{},
                            mapping::DefaultGasThresholds(),
                            [this](const RobotState&) {
                              panels_asked_++;
                              return std::vector<SensorPanel>{};
                            }});
    feed_.Add(dashboard_.session());
    RobotState* robot = robots_.FindOrAdd("ugv1");
    robot->trajectory = {{0, 0}, {1, 0}, {2, 0}};
  }
  // A wall 3 m ahead of the origin, into the site map.
  void Scan() {
    mapping::LaserScan scan;
    scan.angle_min_rad = -0.3;
    scan.angle_max_rad = 0.3;
    scan.angle_increment_rad = 0.03;
    scan.range_max_m = 8;
    scan.ranges_m.assign(21, 3.0f);
    grid_.InsertScan({0, 0, 0}, scan);
  }
  // The "type" of each frame the dashboard reads until none comes for
  // 'quiet'.
  std::vector<std::string> Read(std::chrono::milliseconds quiet = 300ms) {
    std::vector<std::string> types;
    while (true) {
      const auto read = dashboard_.Read(quiet);
      if (read.error) break;
      const Json j = Json::parse(read.message, nullptr, false);
      types.push_back(j.value("type", std::string("?")));
      last_[types.back()] = j;
    }
    return types;
  }

  ::canary::server::testing::TempStore db_;
  ManualClock clock_;
  StorageHealth health_{"station.db", &clock_};
  AlarmBook book_{AlarmBookOptions{}, &db_.store(), &health_,
                  AlarmBook::Hooks{nullptr, nullptr}};
  SiteFrameService site_frame_{
      SiteFrameOptions{}, ::canary::server::testing::TestSiteFrame(),
      &db_.store(), &clock_, ::canary::server::testing::NoSiteFrameHooks()};
  ::canary::server::testing::MissionHarness harness_;
  LiveFeed feed_;
  RobotRegistry robots_;
  mapping::OccupancyGrid grid_{mapping::OccupancyGridOptions{}};
  std::shared_ptr<::canary::server::testing::RecordingHandler> handler_ =
      std::make_shared<::canary::server::testing::RecordingHandler>();
  ::canary::server::testing::WebSocketPair dashboard_{
      ChannelKind::kLive, handler_, WebSocketLimits{}};
  std::optional<LivePublisher> publisher_;
  std::map<std::string, Json> last_;
  int panels_asked_ = 0;
};

TEST_F(LivePublisherTest, ASnapshotIsTheWholeStateInOrder) {
  Scan();
  publisher_->SendSnapshot(dashboard_.session());
  const auto types = Read();
  ASSERT_GE(types.size(), 3u);
  EXPECT_EQ(types[0], "hello");
  EXPECT_EQ(types[1], "snapshot");
  for (std::size_t i = 2; i < types.size(); ++i) EXPECT_EQ(types[i], "tiles");
  EXPECT_EQ(last_["hello"]["version"], "9.9.9");
  const Json& robots = last_["snapshot"]["robots"];
  ASSERT_EQ(robots.size(), 1u);
  EXPECT_EQ(robots[0]["id"], "ugv1");
  EXPECT_EQ(panels_asked_, 1);
}

TEST_F(LivePublisherTest, OnlyWhatChangedGoesOutAgain) {
  publisher_->FlushRobots();
  EXPECT_TRUE(Read().empty());  // Nothing changed.

  RobotState& robot = *robots_.Find("ugv1");
  robot.dirty = true;
  robot.trail_pending = {{2, 0}, {2.5, 0}};
  publisher_->FlushRobots();
  EXPECT_EQ(Read(), std::vector<std::string>{"robot"});
  EXPECT_FALSE(robot.dirty);
  EXPECT_TRUE(robot.trail_pending.empty());
  publisher_->FlushRobots();
  EXPECT_TRUE(Read().empty());

  EXPECT_FALSE(publisher_->FlushTiles());
  Scan();
  EXPECT_TRUE(publisher_->FlushTiles());
  const auto types = Read();
  ASSERT_FALSE(types.empty());
  EXPECT_EQ(types[0], "tiles");
  EXPECT_FALSE(publisher_->FlushTiles());  // Taken.

  publisher_->BroadcastStats({{"status", "ok"}});
  EXPECT_EQ(Read(), std::vector<std::string>{"stats"});
}

// Issue 26: when the machine cannot keep up with every dashboard, robot
// updates slow down in the open (health says how often they go), and
// speed up again once the dashboards keep up; one slow dashboard among
// quick ones slows nobody.
TEST_F(LivePublisherTest, RobotUpdatesSlowWhileMostDashboardsLoseFrames) {
  RobotState& robot = *robots_.Find("ugv1");
  auto lose_frames = [&] {
    // The dashboard does not read: more than its queue and socket take.
    const std::string big =
        R"({"type":"tiles","pad":")" + std::string(256 << 10, 't') + R"("})";
    const uint64_t before = feed_.dropped_frames();
    for (int i = 0; i < 128; ++i) feed_.Broadcast(big, false);
    ASSERT_TRUE(::canary::server::testing::Eventually(
        [&] { return feed_.dropped_frames() > before; }));
  };
  EXPECT_EQ(publisher_->robot_tick_divisor(), 1);
  publisher_->AdaptRobotRate();  // Nothing lost yet.
  EXPECT_EQ(publisher_->robot_tick_divisor(), 1);
  std::vector<int> divisors;
  for (int i = 0; i < 4; ++i) {
    lose_frames();
    publisher_->AdaptRobotRate();
    divisors.push_back(publisher_->robot_tick_divisor());
  }
  EXPECT_EQ(divisors, (std::vector<int>{2, 4, 5, 5}));
  // Robot frames now every 5th tick.
  Read(1000ms);                  // Drain: what was still being shed is now.
  publisher_->AdaptRobotRate();  // Late drops or none: 5 either way.
  EXPECT_EQ(publisher_->robot_tick_divisor(), 5);
  int sent = 0;
  for (int tick = 0; tick < 10; ++tick) {
    robot.dirty = true;
    publisher_->RobotTick();
    for (const auto& type : Read(50ms)) sent += type == "robot";
  }
  for (const auto& type : Read(300ms)) sent += type == "robot";
  EXPECT_EQ(sent, 2);
  // Quiet again: one step back per five quiet stats ticks.
  for (int i = 0; i < 5; ++i) publisher_->AdaptRobotRate();
  EXPECT_EQ(publisher_->robot_tick_divisor(), 2);
  for (int i = 0; i < 5; ++i) publisher_->AdaptRobotRate();
  EXPECT_EQ(publisher_->robot_tick_divisor(), 1);
}

TEST_F(LivePublisherTest, OneSlowDashboardAmongQuickOnesSlowsNobody) {
  ::canary::server::testing::WebSocketPair quick1{ChannelKind::kLive, handler_,
                                                  WebSocketLimits{}};
  ::canary::server::testing::WebSocketPair quick2{ChannelKind::kLive, handler_,
                                                  WebSocketLimits{}};
  feed_.Add(quick1.session());
  feed_.Add(quick2.session());
  const std::string big(256 << 10, 't');
  for (int i = 0; i < 128; ++i) {
    feed_.Broadcast(big, false);
    ASSERT_FALSE(quick1.Read(5s).error);
    ASSERT_FALSE(quick2.Read(5s).error);
  }
  ASSERT_TRUE(::canary::server::testing::Eventually(
      [&] { return dashboard_.session()->dropped_frames() > 0; }));
  publisher_->AdaptRobotRate();
  EXPECT_EQ(publisher_->robot_tick_divisor(), 1);
}

}  // namespace
}  // namespace canary::server
