#include "server/views/mission_views.h"

#include <gtest/gtest.h>

namespace canary::server {
namespace {

using Json = nlohmann::json;

TEST(MissionViewsTest, AMissionShowsWhatIsKnownAndNullForTheRest) {
  Mission m;
  m.robot = "ugv1";
  m.mode = MissionMode::kGoal;
  m.state = MissionState::kDriving;
  m.goal = mapping::Point2D{1.23456, 2};
  m.path = {{0, 0}, {1.23456, 2}};
  m.length_m = 2.35049;
  m.progress_pct = 42.26;
  m.started = FromUnixSeconds(1.8e9);
  Json j = MissionJson(m);
  EXPECT_EQ(j["mode"], "goal");
  EXPECT_EQ(j["state"], "driving");
  EXPECT_DOUBLE_EQ(j["goal"]["x_m"].get<double>(), 1.235);
  EXPECT_EQ(j["path"].size(), 2u);
  EXPECT_DOUBLE_EQ(j["length_m"].get<double>(), 2.35);
  EXPECT_DOUBLE_EQ(j["progress_pct"].get<double>(), 42.3);
  EXPECT_TRUE(j["eta_s"].is_null());
  EXPECT_TRUE(j["command_id"].is_null());
  EXPECT_TRUE(j["frontiers"].is_null());
  EXPECT_TRUE(j["bounds"].is_null());
  EXPECT_TRUE(j["avoid_gas"].is_null());
  EXPECT_EQ(j["started"], FormatIso8601(FromUnixSeconds(1.8e9)));

  m.eta_s = 61.6;
  m.command_id = 7;
  m.avoid_gas = GasAvoidanceRequest{"CH4", 1.0, 2.0};
  m.avoid_gas_cells_forbidden = 35;
  j = MissionJson(m);
  EXPECT_EQ(j["eta_s"], 62);
  EXPECT_EQ(j["command_id"], 7);
  EXPECT_EQ(j["avoid_gas"]["gas"], "CH4");
  EXPECT_EQ(j["avoid_gas"]["sigmas"], 2.0);
  EXPECT_EQ(j["avoid_gas"]["cells_forbidden"], 35);
}

TEST(MissionViewsTest, APlanHasItsEtaAtTheDefaultPaceAndItsLifetime) {
  StoredPlan p;
  p.id = 4;
  p.robot = "ugv1";
  p.outcome.path.points = {{0, 0}, {10, 0}};
  p.outcome.path.length_m = 10;
  p.outcome.gas_cells_forbidden = 3;
  p.avoid_gas = GasAvoidanceRequest{"H2S", 10, std::nullopt};
  const Json j = PlanJson(p, /*default_speed_mps=*/0.4,
                          /*plan_lifetime_s=*/120);
  EXPECT_EQ(j["id"], 4);
  EXPECT_EQ(j["eta_s"], 25);
  EXPECT_EQ(j["expires_in_s"], 120);
  EXPECT_EQ(j["avoid_gas"]["cells_forbidden"], 3);
  EXPECT_FALSE(j["avoid_gas"].contains("sigmas"));
}

// Waypoints say what they come from: a ring round one shape, a passage
// between two, a ridge of free space; a first map's objects are "first".
TEST(MissionViewsTest, ThePlanningMapNamesItsWaypointsAndChanges) {
  mapping::PlanningMap map;
  map.version = 9;
  map.objects.resize(1);
  map.objects[0].shape.kind = mapping::ObjectShape::Kind::kEllipse;
  map.graph.nodes = {{0, 0}, {1, 1}, {2.004, 2}};
  map.graph.node_shapes = {{0, -1}, {0, 1}, {-1, -1}};
  map.graph.edges = {{0, 1}, {1, 2}};
  Json j = PlanningMapJsonOf(map, 0.12345);
  EXPECT_EQ(j["version"], 9);
  EXPECT_DOUBLE_EQ(j["build_s"].get<double>(), 0.123);
  EXPECT_EQ(j["waypoint_kinds"], Json::array({"ring", "passage", "ridge"}));
  EXPECT_DOUBLE_EQ(j["waypoints"][2][0].get<double>(), 2.0);
  EXPECT_EQ(j["edges"].size(), 2u);
  EXPECT_EQ(j["objects"][0]["change"], "first");
  EXPECT_EQ(j["objects"][0]["shape"]["kind"], "ellipse");
  map.changes.push_back({mapping::ObjectChange::Kind::kMoved, 0, 0.5});
  j = PlanningMapJsonOf(map, 0);
  EXPECT_EQ(j["objects"][0]["change"], "moved");
  EXPECT_DOUBLE_EQ(j["objects"][0]["shift_m"].get<double>(), 0.5);
}

}  // namespace
}  // namespace canary::server
