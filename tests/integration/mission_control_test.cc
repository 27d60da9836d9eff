// Mission control end to end: the real station and simulator on loopback.
// A goal is planned, previewed, confirmed and driven; then "explore" maps
// the simulated mine on its own. Real time at 10x, so Release tree only.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "sim/geometry.h"
#include "sim/scenario.h"
#include "storage/sensor_store.h"
#include "tests/support/idle_robot_suite.h"

namespace canary::testing {
namespace {

using Json = nlohmann::json;

Json JsonOf(const HttpResult& r) { return Json::parse(r.body, nullptr, false); }

// Polls GET /api/missions until the robot's mission leaves 'states' or
// the timeout passes; the last mission seen.
Json WaitForMission(unsigned short port, const std::string& robot,
                    const std::vector<std::string>& states, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() +
                   std::chrono::duration<double>(timeout_s);
  Json last;
  while (std::chrono::steady_clock::now() < end) {
    const Json list = JsonOf(HttpGet(port, "/api/missions"));
    if (list.is_object()) {
      for (const auto& m : list["missions"]) {
        if (m["robot"] == robot) last = m;
      }
    }
    if (last.is_object() &&
        std::find(states.begin(), states.end(), last["state"]) == states.end())
      return last;
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
  return last;
}

class MissionControlTest : public IdleRobotSuite<MissionControlTest> {
 protected:
  // One station for the suite: the tests run in order (goal first, then
  // explore). 15 particles keep up at 10 times real time.
  static void SetUpTestSuite() {
    const std::string config = ::testing::TempDir() + "/mission_control.json";
    std::ofstream(config) << R"({"slam": {"particles": 15},
                                 "missions": {"explore_bounds": "0,0,45,31"}})";
    StartSuite({"--config", config}, "10", "3");
  }
};

TEST_F(MissionControlTest, AConfirmedGoalIsDrivenAndAPreviewMovesNothing) {
  const HttpResult map = HttpGet(port(), "/api/planning/map");
  ASSERT_EQ(map.status, 200) << station_->log();
  const Json layers = JsonOf(map);
  EXPECT_FALSE(layers["objects"].empty());  // The highwall, the portal.
  EXPECT_FALSE(layers["waypoints"].empty());

  // Preview: a plan, nothing sent to the robot.
  const HttpResult preview =
      HttpPost(port(), "/api/robots/ugv1/goal", R"({"x_m":-2,"y_m":10})");
  ASSERT_EQ(preview.status, 200) << preview.body;
  const Json plan = JsonOf(preview)["plan"];
  EXPECT_EQ(plan["robot"], "ugv1");
  EXPECT_EQ(plan["planner"], "ellipse");
  EXPECT_GT(plan["length_m"].get<double>(), 9.0);
  EXPECT_GE(plan["min_clearance_m"].get<double>(), 0.55 - 1e-3);
  EXPECT_GT(plan["eta_s"].get<double>(), 0);
  EXPECT_TRUE(JsonOf(HttpGet(port(), "/api/commands"))["commands"].empty());

  // Every leg keeps the robot's radius from the true walls and crosses no
  // cell the station's map has occupied.
  const sim::Scenario mine = sim::MineScenario();
  const auto walls = sim::WallSegments(mine);
  const MapServerMap occupancy = GetMapServerMap(port());
  ASSERT_TRUE(occupancy.parsed);
  const Json& path = plan["path"];
  ASSERT_GE(path.size(), 2u);
  for (std::size_t i = 1; i < path.size(); ++i) {
    const sim::Point2 a{path[i - 1][0].get<double>(),
                        path[i - 1][1].get<double>()};
    const sim::Point2 b{path[i][0].get<double>(), path[i][1].get<double>()};
    EXPECT_GE(sim::SegmentClearance(walls, {a, b}), 0.3) << "leg " << i;
    const int steps = static_cast<int>(sim::Distance(a, b) / 0.025) + 1;
    for (int s = 0; s <= steps; ++s) {
      const double t = static_cast<double>(s) / steps;
      EXPECT_NE(occupancy.Pixel(a.x_m + t * (b.x_m - a.x_m),
                                a.y_m + t * (b.y_m - a.y_m)),
                0)
          << "leg " << i << " at " << t;
    }
  }

  // Confirmed: driven to the goal, with progress on the way.
  const HttpResult go =
      HttpPost(port(), "/api/robots/ugv1/goal",
               R"({"plan_id":)" + std::to_string(plan["id"].get<int64_t>()) +
                   R"(,"confirm":true})");
  ASSERT_EQ(go.status, 202) << go.body;
  EXPECT_EQ(JsonOf(go)["mission"]["state"], "driving");
  const Json done = WaitForMission(port(), "ugv1", {"driving", "planning"}, 60);
  ASSERT_TRUE(done.is_object());
  EXPECT_EQ(done["state"], "done") << done.dump();
  EXPECT_DOUBLE_EQ(done["progress_pct"].get<double>(), 100);
  const Json robot = JsonOf(HttpGet(port(), "/api/robots"))["robots"][0];
  EXPECT_LT(std::hypot(robot["pose"]["x_m"].get<double>() + 2,
                       robot["pose"]["y_m"].get<double>() - 10),
            0.6)
      << robot["pose"].dump();
  // The robot's reports: a follow_path in its odometry frame, done, with
  // progress on the way.
  const Json commands = JsonOf(HttpGet(port(), "/api/commands"))["commands"];
  ASSERT_EQ(commands.size(), 1u);
  EXPECT_EQ(commands[0]["command"], "follow_path");
  EXPECT_EQ(commands[0]["args"]["frame"], "odometry");
  EXPECT_EQ(commands[0]["state"], "done");
  EXPECT_EQ(commands[0]["progress_pct"], 100.0);
  // The plan was used up.
  const HttpResult again =
      HttpPost(port(), "/api/robots/ugv1/goal",
               R"({"plan_id":)" + std::to_string(plan["id"].get<int64_t>()) +
                   R"(,"confirm":true})");
  EXPECT_EQ(again.status, 404);
  EXPECT_EQ(JsonOf(again)["error"], "unknown_plan");
}

// The papers' "exploration at exact intervals": frontier goals, planned
// and sent by the station until no frontier is left in the mine; the map
// then covers the mine's floor.
TEST_F(MissionControlTest, ExploreMapsTheMineWithoutHelp) {
  // The station may have run other tests' missions before this one.
  const Json before = JsonOf(HttpGet(port(), "/api/health"))["missions"];
  ASSERT_TRUE(before.is_object() && before["done"].is_number() &&
              before["failed"].is_number())
      << before.dump();
  const auto StartsOnRecord = [&]() -> std::size_t {
    auto store = storage::SensorStore::Open(station_->db_path());
    if (!store) {
      ADD_FAILURE() << "database: " << store.error().message;
      return 0;
    }
    auto starts = store->RecentMissionStarts(1000);
    if (!starts) {
      ADD_FAILURE() << "mission starts: " << starts.error().message;
      return 0;
    }
    return starts->size();
  };
  const std::size_t starts_before = StartsOnRecord();
  const HttpResult start =
      HttpPost(port(), "/api/robots/ugv1/explore", R"({"confirm":true})");
  ASSERT_EQ(start.status, 202) << start.body;
  const Json mission = JsonOf(start)["mission"];
  EXPECT_EQ(mission["mode"], "explore");
  EXPECT_DOUBLE_EQ(mission["bounds"]["max_x_m"].get<double>(), 45);
  const Json end =
      WaitForMission(port(), "ugv1", {"driving", "planning", "waiting"}, 240);
  ASSERT_TRUE(end.is_object());
  EXPECT_EQ(end["state"], "done") << end.dump() << station_->log();
  EXPECT_GE(end["goals_reached"].get<int>(), 5);
  // The floor of the mine, 0.3 m clear of every rib and pillar, every
  // 0.25 m: known free on the station's map.
  const sim::Scenario mine = sim::MineScenario();
  const auto walls = sim::WallSegments(mine);
  const MapServerMap occupancy = GetMapServerMap(port());
  ASSERT_TRUE(occupancy.parsed);
  int floor = 0, seen = 0;
  for (double x = 0.125; x < 45; x += 0.25) {
    for (double y = 0.125; y < 31; y += 0.25) {
      const sim::Point2 p{x, y};
      if (sim::InsideObstacle(mine, p) ||
          sim::DistanceToNearestWall(walls, p) < 0.3) {
        continue;
      }
      ++floor;
      if (occupancy.Pixel(x, y) == 254) ++seen;
    }
  }
  const double covered = static_cast<double>(seen) / floor;
  // Routes the robot refused (its own check against the true walls): the
  // station's map and pose are a little off, so a few are expected.
  const Json commands =
      JsonOf(HttpGet(port(), "/api/commands?limit=1000"))["commands"];
  ASSERT_TRUE(commands.is_array());
  int sent = 0, refused = 0;
  for (const Json& c : commands) {
    if (c["command"] != "follow_path") continue;
    ++sent;
    if (c["state"] == "rejected") {
      ++refused;
      std::cout << "refused: " << c["message"].dump() << "\n";
    }
  }
  std::cout << "explore: " << end["goals_reached"] << " goals, "
            << end["replans"] << " replans, " << refused << " of " << sent
            << " routes refused, " << seen << " of " << floor
            << " floor samples known free (" << 100 * covered << " %)\n";
  // Cells crossed by only a few beams stay between free and unknown on the
  // map_server image (p over 0.196) though the planner takes them as seen:
  // 88.7-97.8 % in five runs.
  EXPECT_GT(covered, 0.85);
  const Json health = JsonOf(HttpGet(port(), "/api/health"));
  EXPECT_EQ(health["missions"]["done"].get<int>(),
            before["done"].get<int>() + 1);
  EXPECT_EQ(health["missions"]["failed"].get<int>(),
            before["failed"].get<int>());
  // Its start is on record (a bump test covers one mission, across a
  // station restart too).
  EXPECT_EQ(StartsOnRecord(), starts_before + 1);
}

}  // namespace
}  // namespace canary::testing
