// LiveDisplay over a real dashboard session on loopback: each core event
// arrives as its /live frame, in the order shown.
#include "server/live/live_display.h"

#include <gtest/gtest.h>

#include <chrono>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "server/net/testing/websocket_pair.h"

namespace canary::server {
namespace {

using namespace std::chrono_literals;
using Json = nlohmann::json;
using testing::Eventually;
using testing::RecordingHandler;
using testing::WebSocketPair;

TEST(LiveDisplayTest, EachEventIsItsFrameToEveryDashboard) {
  auto handler = std::make_shared<RecordingHandler>();
  WebSocketPair dashboard(ChannelKind::kLive, handler, WebSocketLimits{});
  ASSERT_TRUE(Eventually([&] { return handler->opened() == 1; }));
  LiveFeed feed;
  feed.Add(dashboard.session());
  LiveDisplay display(&feed);

  storage::AlarmRecord alarm;
  alarm.robot = "ugv1";
  alarm.gas = "CH4";
  alarm.level = "A2";
  display.ShowAlarm(alarm, AlarmBook::Shown::kRaised, false, true);
  alarm.id = 7;
  display.ShowAlarm(alarm, AlarmBook::Shown::kUpdated, true, false);
  display.ShowAlarmMoved(alarm);
  display.ShowAlarmAcknowledged(alarm);
  GasShown gas;
  gas.robot = "ugv1";
  gas.gas = "CO";
  display.ShowGas(gas);
  storage::CommandRecord command;
  command.id = 3;
  command.robot = "ugv1";
  command.command = "stop";
  display.ShowCommand(command);
  Mission mission;
  mission.robot = "ugv1";
  display.ShowMission(mission);
  display.ShowPlanningMap(mapping::PlanningMap{});
  display.ShowAllAgain();  // No publisher yet: nothing.

  std::vector<Json> frames;
  for (int i = 0; i < 8; ++i) {
    const auto read = dashboard.Read(5s);
    ASSERT_FALSE(read.error) << read.error.message();
    frames.push_back(Json::parse(read.message));
  }
  std::vector<std::string> types;
  for (const Json& f : frames) types.push_back(f["type"]);
  EXPECT_EQ(types, (std::vector<std::string>{
                       "alarm", "alarm_update", "alarm_update", "alarm_ack",
                       "gas", "command", "mission", "planning"}));
  EXPECT_EQ(frames[0]["alarm"]["stored"], false);  // Refused: flagged.
  EXPECT_EQ(frames[1]["alarm"]["stored"], true);
  EXPECT_EQ(frames[2]["alarm"]["id"], 7);
  EXPECT_FALSE(frames[3]["alarm"].contains("stored"));
  EXPECT_EQ(frames[5]["command"]["command"], "stop");
  EXPECT_EQ(dashboard.Read(300ms).error, boost::asio::error::timed_out);
}

// Behind a dashboard that stopped reading, the droppable events are shed
// and the must-deliver ones all arrive.
TEST(LiveDisplayTest, ALaggingDashboardLosesReadingsButNoAcknowledgement) {
  auto handler = std::make_shared<RecordingHandler>();
  WebSocketLimits small;
  small.max_queued_frames = 16;
  WebSocketPair slow(ChannelKind::kLive, handler, small);
  ASSERT_TRUE(Eventually([&] { return handler->opened() == 1; }));
  LiveFeed feed;
  feed.Add(slow.session());
  LiveDisplay display(&feed);
  // Fill the socket and the queue: the client reads nothing yet.
  const std::string tile(256 << 10, 't');
  for (int i = 0; i < 160; ++i) feed.Broadcast(tile, false);
  ASSERT_TRUE(Eventually([&] { return feed.dropped_frames() > 0; }));

  storage::AlarmRecord alarm;
  alarm.id = 7;
  alarm.robot = "ugv1";
  alarm.gas = "CH4";
  GasShown gas;
  gas.robot = "ugv1";
  gas.gas = "CH4";
  for (int i = 0; i < 20; ++i) {
    display.ShowGas(gas);
    display.ShowAlarmMoved(alarm);
    display.ShowPlanningMap(mapping::PlanningMap{});
    // Newer droppable frames behind them: the queue stays full.
    for (int j = 0; j < 4; ++j) feed.Broadcast(tile, false);
  }
  display.ShowAlarmAcknowledged(alarm);
  storage::CommandRecord command;
  command.id = 3;
  display.ShowCommand(command);
  Mission mission;
  mission.robot = "ugv1";
  display.ShowMission(mission);
  display.ShowAlarm(alarm, AlarmBook::Shown::kRaised, true, true);

  std::map<std::string, int> got;
  while (true) {
    const auto read = slow.Read(1s);
    if (read.error) break;
    if (read.message.size() == tile.size()) continue;
    ++got[Json::parse(read.message)["type"].get<std::string>()];
  }
  EXPECT_EQ(got["alarm_ack"], 1);
  EXPECT_EQ(got["command"], 1);
  EXPECT_EQ(got["mission"], 1);
  EXPECT_EQ(got["alarm"], 1);
  EXPECT_LT(got["gas"], 20);
  EXPECT_LT(got["alarm_update"], 20);
  EXPECT_LT(got["planning"], 20);
}

}  // namespace
}  // namespace canary::server
