#include "server/live/frames.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace canary::server {
namespace {

using Json = nlohmann::json;

Json Parse(const std::string& frame) {
  Json j = Json::parse(frame, nullptr, false);
  EXPECT_FALSE(j.is_discarded()) << frame;
  return j;
}

storage::AlarmRecord Alarm(int64_t id) {
  storage::AlarmRecord a;
  a.id = id;
  a.robot = "ugv1";
  a.gas = "CH4";
  a.level = "A2";
  a.value = 1.7;
  a.unit = "%vol";
  return a;
}

// An alarm the database refused is shown, flagged, with no id; an
// acknowledgement says nothing of storage (it is of a stored alarm).
TEST(LiveFramesTest, AlarmFramesSayWhetherTheAlarmIsStored) {
  Json j = Parse(AlarmFrame(Alarm(12), AlarmShown::kRaised, true));
  EXPECT_EQ(j["type"], "alarm");
  EXPECT_EQ(j["alarm"]["id"], 12);
  EXPECT_TRUE(j["alarm"]["stored"].get<bool>());
  j = Parse(AlarmFrame(Alarm(12), AlarmShown::kUpdated, false));
  EXPECT_EQ(j["type"], "alarm_update");
  EXPECT_TRUE(j["alarm"]["id"].is_null());
  EXPECT_FALSE(j["alarm"]["stored"].get<bool>());
  j = Parse(AlarmFrame(Alarm(12), AlarmShown::kAcknowledged, std::nullopt));
  EXPECT_EQ(j["type"], "alarm_ack");
  EXPECT_EQ(j["alarm"]["id"], 12);
  EXPECT_FALSE(j["alarm"].contains("stored"));
}

TEST(LiveFramesTest, AGasReadingOfUnknownPositionHasNullCoordinates) {
  GasShown g;
  g.robot = "ugv1";
  g.gas = "H2S";
  g.value = 12.5;
  g.unit = "ppm";
  g.seq = 9;
  g.placement = "unknown";
  Json j = Parse(GasFrame(g));
  EXPECT_EQ(j["type"], "gas");
  EXPECT_TRUE(j["x_m"].is_null());
  EXPECT_TRUE(j["z_m"].is_null());
  EXPECT_EQ(j["placement"], "unknown");
  g.where = Pose3{1.23456, -2.0004, 0.4, 0};
  g.placement = "odometry";
  j = Parse(GasFrame(g));
  EXPECT_DOUBLE_EQ(j["x_m"].get<double>(), 1.235);  // Millimetres.
  EXPECT_DOUBLE_EQ(j["y_m"].get<double>(), -2.0);
  EXPECT_EQ(j["seq"], 9);
}

TEST(LiveFramesTest, ARobotFrameResetsTheTrailOnlyWhenTold) {
  RobotView r;
  r.id = "ugv1";
  Json j = Parse(RobotFrame(r, {}, {{1.0, 2.0}, {1.5, 2.0}}, false));
  EXPECT_EQ(j["type"], "robot");
  EXPECT_EQ(j["robot"]["id"], "ugv1");
  EXPECT_EQ(j["robot"]["sensors"], Json::array());
  EXPECT_EQ(j["trail"].size(), 2u);
  EXPECT_FALSE(j.contains("trail_reset"));
  j = Parse(RobotFrame(r, {}, {}, true));
  EXPECT_TRUE(j["trail_reset"].get<bool>());
}

// The snapshot a dashboard starts from: every robot with its trail, the
// held alarms flagged as the database has them, no planning map yet.
TEST(LiveFramesTest, TheSnapshotHasEveryRobotTrailAndHeldAlarm) {
  RobotView a, b;
  a.id = "ugv1";
  b.id = "uav1";
  b.kind = robot_link::RobotKind::kUav;
  Mission m;
  m.robot = "ugv1";
  const Json j =
      Parse(SnapshotFrame({{&a, {}, {{0, 0}, {1, 1}}}, {&b, {}, {}}}, {&m},
                          std::nullopt, {Alarm(3), Alarm(0)}, {}));
  EXPECT_EQ(j["type"], "snapshot");
  ASSERT_EQ(j["robots"].size(), 2u);
  EXPECT_EQ(j["robots"][1]["kind"], "uav");
  EXPECT_EQ(j["trajectories"]["ugv1"].size(), 2u);
  EXPECT_EQ(j["trajectories"]["uav1"], Json::array());
  ASSERT_EQ(j["alarms"].size(), 2u);
  EXPECT_TRUE(j["alarms"][0]["stored"].get<bool>());
  EXPECT_FALSE(j["alarms"][1]["stored"].get<bool>());
  EXPECT_TRUE(j["alarms"][1]["id"].is_null());
  EXPECT_TRUE(j["planning_version"].is_null());
  ASSERT_EQ(j["missions"].size(), 1u);
  EXPECT_EQ(j["missions"][0]["robot"], "ugv1");
  EXPECT_EQ(j["commands"], Json::array());
}

TEST(LiveFramesTest, TheHelloCarriesGridSiteAndThresholds) {
  HelloInfo hello;
  hello.version = "9.9.9";
  hello.grid.resolution_m = 0.05;
  hello.site.site = {{50.9296, 13.34, 400}, 0.3};
  hello.site.source = "configured";
  hello.thresholds = mapping::DefaultGasThresholds();
  hello.server_time = FromUnixSeconds(1.8e9);
  const Json j = Parse(HelloFrame(hello));
  EXPECT_EQ(j["type"], "hello");
  EXPECT_EQ(j["version"], "9.9.9");
  EXPECT_DOUBLE_EQ(j["grid"]["resolution_m"].get<double>(), 0.05);
  EXPECT_EQ(j["site"]["source"], "configured");
  EXPECT_EQ(j["server_time"], FormatIso8601(FromUnixSeconds(1.8e9)));
  bool oxygen = false;
  for (const auto& t : j["thresholds"]) {
    if (t["gas"] == "O2") {
      oxygen = true;
      EXPECT_EQ(t["direction"], "o2");
    } else {
      EXPECT_EQ(t["direction"], "rising");
    }
  }
  EXPECT_TRUE(oxygen);
  const Json stats = Parse(StatsFrame({{"status", "ok"}}, hello.server_time));
  EXPECT_EQ(stats["type"], "stats");
  EXPECT_EQ(stats["status"], "ok");
}

}  // namespace
}  // namespace canary::server
