// End to end: the real station binary, the real simulator over the real robot
// link, a real SQLite file, and real HTTP/WebSocket clients on loopback.
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "common/geo/local_frame.h"
#include "common/geo/mgrs.h"
#include "common/time.h"
#include "sim/geometry.h"
#include "sim/scenario.h"
#include "tests/support/station_process.h"

namespace canary {
namespace {

using Json = nlohmann::json;
using testing::HttpGet;
using testing::StationProcess;
using testing::WsClient;

// Decodes base64 (the tiles' encoding) for checking the map.
std::vector<uint8_t> Base64Decode(const std::string& in) {
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  std::vector<uint8_t> out;
  uint32_t acc = 0;
  int bits = 0;
  for (char c : in) {
    const int v = value(c);
    if (v < 0) continue;
    acc = (acc << 6) | static_cast<uint32_t>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<uint8_t>((acc >> bits) & 0xff));
    }
  }
  return out;
}

// The occupancy grid as a dashboard receives it over /live.
struct LiveMap {
  double resolution_m = 0;
  int tile_cells = 0;
  std::map<std::pair<int64_t, int64_t>, std::vector<uint8_t>> tiles;
  Json snapshot;

  // Occupancy percent at (x, y), or 255 when unknown.
  int At(double x, double y) const {
    const auto cx = static_cast<int64_t>(std::floor(x / resolution_m));
    const auto cy = static_cast<int64_t>(std::floor(y / resolution_m));
    auto fdiv = [](int64_t a, int64_t b) {
      return a >= 0 ? a / b : -((-a + b - 1) / b);
    };
    const int64_t tx = fdiv(cx, tile_cells), ty = fdiv(cy, tile_cells);
    auto it = tiles.find({tx, ty});
    if (it == tiles.end()) return 255;
    return it->second[static_cast<std::size_t>(
        (cy - ty * tile_cells) * tile_cells + (cx - tx * tile_cells))];
  }
};

LiveMap ReadLiveMap(unsigned short port) {
  WsClient live(port, "/live");
  LiveMap map;
  auto hello = live.Read(5);
  EXPECT_TRUE(hello.has_value());
  const Json h = Json::parse(*hello);
  EXPECT_EQ(h["type"], "hello");
  map.resolution_m = h["grid"]["resolution_m"];
  map.tile_cells = h["grid"]["tile_cells"];
  auto snap = live.Read(5);
  EXPECT_TRUE(snap.has_value());
  map.snapshot = Json::parse(*snap);
  EXPECT_EQ(map.snapshot["type"], "snapshot");
  // The snapshot's tiles follow at once; stop at the first quiet second.
  while (auto frame = live.Read(1.0)) {
    const Json j = Json::parse(*frame);
    if (j["type"] != "tiles") continue;
    for (const auto& t : j["tiles"]) {
      map.tiles[{t["tx"].get<int64_t>(), t["ty"].get<int64_t>()}] =
          Base64Decode(t["data"].get<std::string>());
    }
  }
  return map;
}

class MissionTest : public ::testing::Test {
 protected:
  // One simulated mission for all checks in this suite: the whole route of
  // the mine scenario (about 365 simulated seconds) at 10 times real time.
  // The station maps it with laser SLAM. With 15 particles the filter keeps
  // up with 10 times real time on two cores shared with the simulator and
  // other tests; when it cannot, it drops scans (as it must for a live
  // robot), and the map gets worse: at 20x under load, a third of the
  // occupied cells ended up over 0.5 m off the walls.
  static void SetUpTestSuite() {
    const std::string config = ::testing::TempDir() + "/mission_slam.json";
    std::ofstream(config) << R"({"slam": {"particles": 15}})";
    station_ = new StationProcess({"--config", config});
    sim_status_ =
        station_->RunSim({"--scenario", "mine", "--robots", "ugv1",
                          "--duration", "380", "--speed", "10", "--seed", "7"},
                         120);
  }
  static void TearDownTestSuite() {
    delete station_;
    station_ = nullptr;
  }
  static StationProcess* station_;
  static int sim_status_;
};
StationProcess* MissionTest::station_ = nullptr;
int MissionTest::sim_status_ = -1;

TEST_F(MissionTest, SimulatorDeliversEverything) {
  EXPECT_EQ(sim_status_, 0) << station_->log();
}

TEST_F(MissionTest, AlarmsAreRaisedNearTheSourcesOfTheirGas) {
  const auto res = HttpGet(station_->port(), "/api/alarms?limit=1000");
  ASSERT_EQ(res.status, 200);
  EXPECT_NE(res.content_type.find("application/json"), std::string::npos);
  const Json body = Json::parse(res.body);
  const auto& alarms = body["alarms"];
  ASSERT_GE(alarms.size(), 2u) << res.body;
  EXPECT_EQ(body["total"], alarms.size());
  const sim::Scenario scenario = sim::MineScenario();
  std::map<std::string, int> per_gas;
  for (const auto& a : alarms) {
    per_gas[a["gas"]]++;
    double nearest = 1e9;
    for (const auto& s : scenario.gas_sources) {
      if (s.gas != a["gas"]) continue;
      nearest = std::min(nearest, std::hypot(a["x_m"].get<double>() - s.x_m,
                                             a["y_m"].get<double>() - s.y_m));
    }
    // The sensor lags (tau 3-5 s) and odometry drifts, so allow a few metres;
    // the sources are 20 m apart, so this still tells them apart.
    EXPECT_LT(nearest, 8.0) << a.dump();
    EXPECT_TRUE(a["level"] == "A1" || a["level"] == "A2" ||
                a["level"] == "IDLH")
        << a.dump();
  }
  EXPECT_GE(per_gas["CH4"], 1);
  EXPECT_GE(per_gas["H2S"], 1);
  EXPECT_EQ(per_gas["O2"], 0);  // O2 stays above 19.5 %vol in this scenario.
  // Newest first, in the order they were raised. (Not by "time": the
  // simulator's clock runs 10 times fast, and alarms raised before the first
  // clock exchange keep the robot's own stamp.)
  for (std::size_t i = 1; i < alarms.size(); ++i)
    EXPECT_GT(alarms[i - 1]["id"].get<int64_t>(),
              alarms[i]["id"].get<int64_t>());
}

// The station's gas maps (Kernel DM+V over the readings at their SLAM
// positions) put each gas's suspected source near its true source.
TEST_F(MissionTest, GasMapsPutTheSuspectedSourcesAtTheSources) {
  const Json list = Json::parse(HttpGet(station_->port(), "/api/gasmaps").body);
  std::map<std::string, int> readings;
  for (const Json& g : list["gases"]) readings[g["gas"]] = g["readings"];
  EXPECT_GT(readings["CH4"], 100) << list.dump();
  EXPECT_GT(readings["H2S"], 100);
  EXPECT_GT(readings["O2"], 100);
  const sim::Scenario scenario = sim::MineScenario();
  for (const auto& source : scenario.gas_sources) {
    SCOPED_TRACE(source.gas);
    const auto res = HttpGet(station_->port(), "/api/gasmaps/" + source.gas);
    ASSERT_EQ(res.status, 200) << res.body.substr(0, 200);
    const Json map = Json::parse(res.body);
    EXPECT_EQ(map["mean"].size(), map["width"].get<std::size_t>() *
                                      map["height"].get<std::size_t>());
    const Json& spots = map["suspected_sources"]["mean"];
    ASSERT_GE(spots.size(), 1u) << source.label;
    const double d = std::hypot(spots[0]["x_m"].get<double>() - source.x_m,
                                spots[0]["y_m"].get<double>() - source.y_m);
    // The sensors lag and SLAM positions carry their own error; the
    // distance is printed for docs/BENCHMARKS.md.
    std::printf("gas map: %s suspected source %.2f m from the %s\n",
                source.gas.c_str(), d, source.label.c_str());
    EXPECT_LT(d, 5.0) << spots.dump();
    EXPECT_GE(spots[0]["mgrs"].get<std::string>().size(), 15u);
  }
  // Oxygen's hazard is a low value: no "source" of it.
  const Json o2 =
      Json::parse(HttpGet(station_->port(), "/api/gasmaps/O2").body);
  EXPECT_TRUE(o2["suspected_sources"]["mean"].empty())
      << o2["suspected_sources"];
  EXPECT_EQ(HttpGet(station_->port(), "/api/gasmaps/NH3").status, 404);
  EXPECT_EQ(HttpGet(station_->port(), "/api/gasmaps/H2S;x").status, 400);
}

TEST_F(MissionTest, AlarmsAreInTheDatabaseWithTheirGeodeticPosition) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(station_->db_path().c_str(), &db,
                            SQLITE_OPEN_READONLY, nullptr),
            SQLITE_OK);
  sqlite3_stmt* stmt = nullptr;
  ASSERT_EQ(
      sqlite3_prepare_v2(
          db,
          "SELECT x_m, y_m, z_m, lat_deg, lon_deg, alt_m, gas, mgrs, state "
          "FROM alarms",
          -1, &stmt, nullptr),
      SQLITE_OK);
  auto frame = geo::LocalFrame::Create(
      {{50.9296, 13.3400, 400.0}, 0.0});  // Station default.
  ASSERT_TRUE(frame.has_value());
  int rows = 0;
  while (sqlite3_step(stmt) == SQLITE_ROW) {
    ++rows;
    const double x = sqlite3_column_double(stmt, 0),
                 y = sqlite3_column_double(stmt, 1),
                 z = sqlite3_column_double(stmt, 2);
    const double lat = sqlite3_column_double(stmt, 3),
                 lon = sqlite3_column_double(stmt, 4);
    // Within a kilometre of the site, and exactly where the site frame puts it.
    EXPECT_NEAR(lat, 50.9296, 0.01);
    EXPECT_NEAR(lon, 13.34, 0.015);
    const auto expected = frame->ToGeodetic(x, y, z);
    EXPECT_NEAR(lat, expected.lat_deg, 1e-7);
    EXPECT_NEAR(lon, expected.lon_deg, 1e-7);
    EXPECT_NEAR(sqlite3_column_double(stmt, 5), expected.alt_m, 1e-3);
    // And its MGRS grid reference at 1 m, stored with it.
    const std::string mgrs =
        reinterpret_cast<const char*>(sqlite3_column_text(stmt, 7));
    EXPECT_EQ(mgrs, geo::ToMgrs(lat, lon).value_or("?"));
    const std::string state =
        reinterpret_cast<const char*>(sqlite3_column_text(stmt, 8));
    EXPECT_TRUE(state == "active" || state == "cleared") << state;
  }
  sqlite3_finalize(stmt);
  sqlite3_close(db);
  const Json api =
      Json::parse(HttpGet(station_->port(), "/api/alarms?limit=1").body);
  EXPECT_EQ(api["total"].get<int>(), rows);
  EXPECT_GE(rows, 2);
}

TEST_F(MissionTest, MapShowsWallsWhereTheMineHasWalls) {
  const LiveMap map = ReadLiveMap(station_->port());
  ASSERT_GT(map.tiles.size(), 20u);
  const sim::Scenario scenario = sim::MineScenario();
  const auto walls = sim::WallSegments(scenario);
  // Of all cells the station believes occupied, nearly all must lie on a real
  // wall: most within 0.5 m, and all within 1.5 m. Measured (seed 7): 97 %
  // within 0.5 m and 41 % within 0.15 m with SLAM (87 % and 33 % before the
  // matcher's prior); 90 % and 54 % by dead reckoning, which in this
  // simulation (compass-fused, nearly drift free) is still sharper close to
  // the walls (see BENCHMARKS.md).
  int occupied = 0, sharp = 0, near_wall = 0, within_1_5 = 0;
  for (const auto& [key, bytes] : map.tiles) {
    for (int cy = 0; cy < map.tile_cells; ++cy) {
      for (int cx = 0; cx < map.tile_cells; ++cx) {
        const uint8_t v =
            bytes[static_cast<std::size_t>(cy * map.tile_cells + cx)];
        if (v == 255 || v < 65) continue;
        ++occupied;
        const double x =
            (key.first * map.tile_cells + cx + 0.5) * map.resolution_m;
        const double y =
            (key.second * map.tile_cells + cy + 0.5) * map.resolution_m;
        const double d = sim::DistanceToNearestWall(walls, {x, y});
        if (d < 0.15) ++sharp;
        if (d < 0.5) ++near_wall;
        if (d < 1.5) ++within_1_5;
      }
    }
  }
  ASSERT_GT(occupied, 500);
  std::printf(
      "map check: %d of %d occupied cells within 0.5 m of a wall, %d within "
      "0.15 m\n",
      near_wall, occupied, sharp);
  EXPECT_GT(static_cast<double>(within_1_5) / occupied, 0.99);
  EXPECT_GT(static_cast<double>(near_wall) / occupied, 0.8)
      << near_wall << " of " << occupied << " occupied cells near a wall";
  // Walls the robot saw early (little drift yet) are where the mine has them:
  // the west rib beside the portal and the first pillar's west face.
  auto occupied_near = [&](double x, double y, double r) {
    for (double dx = -r; dx <= r; dx += map.resolution_m) {
      for (double dy = -r; dy <= r; dy += map.resolution_m) {
        const int v = map.At(x + dx, y + dy);
        if (v != 255 && v >= 65) return true;
      }
    }
    return false;
  };
  EXPECT_TRUE(occupied_near(0.0, 22.0, 0.5));  // West rib north of the portal.
  EXPECT_TRUE(
      occupied_near(5.0, 9.0, 0.5));  // Pillar (5..13, 5..13), west face.
  // Open roadway is free, and the inside of a pillar was never seen.
  const int roadway = map.At(2.5, 15.5);
  EXPECT_TRUE(roadway != 255 && roadway < 35) << roadway;
  EXPECT_EQ(map.At(9.0, 9.0), 255);
  EXPECT_EQ(map.At(22.0, 22.0), 255);
}

// GET /api/maps/occupancy.pgm and .yaml: what ROS map_server loads, and the
// walls in it are where the mine has them.
TEST_F(MissionTest, MapDownloadsInTheMapServerFormat) {
  const auto map = testing::GetMapServerMap(station_->port());
  const auto& pgm = map.pgm;
  const auto& yaml = map.yaml;
  ASSERT_EQ(pgm.status, 200) << pgm.body;
  EXPECT_EQ(pgm.content_type, "image/x-portable-graymap");
  EXPECT_NE(pgm.headers.at("content-disposition").find("occupancy.pgm"),
            std::string::npos);
  ASSERT_EQ(yaml.status, 200) << yaml.body;
  EXPECT_NE(yaml.body.find("image: occupancy.pgm\n"), std::string::npos);
  EXPECT_NE(yaml.body.find("negate: 0\n"), std::string::npos);
  ASSERT_TRUE(map.parsed) << yaml.body;
  const double resolution = map.resolution_m;
  EXPECT_DOUBLE_EQ(resolution, 0.05);
  ASSERT_EQ(map.maxval, 255);
  ASSERT_EQ(
      pgm.body.size(),
      map.header_bytes + static_cast<std::size_t>(map.width) * map.height);
  auto pixel = [&](double x, double y) { return map.Pixel(x, y); };
  auto wall_near = [&](double x, double y, double r) {
    for (double dx = -r; dx <= r; dx += resolution)
      for (double dy = -r; dy <= r; dy += resolution)
        if (pixel(x + dx, y + dy) == 0) return true;
    return false;
  };
  EXPECT_TRUE(wall_near(0.0, 22.0, 0.3));  // West rib north of the portal.
  EXPECT_TRUE(wall_near(5.0, 9.0, 0.3));   // A pillar's west face.
  EXPECT_EQ(pixel(2.5, 15.5), 254);        // Open roadway.
  EXPECT_EQ(pixel(9.0, 9.0), 205);         // Inside the pillar: never seen.
}

// GET /api/robots/ugv1/trajectory.tum: the SLAM trajectory, one line per
// processed scan, every pose in open roadway (never inside a wall or pillar).
TEST_F(MissionTest, TrajectoryDownloadsInTheTumFormat) {
  const auto res = HttpGet(station_->port(), "/api/robots/ugv1/trajectory.tum");
  ASSERT_EQ(res.status, 200) << res.body;
  EXPECT_NE(res.content_type.find("text/plain"), std::string::npos);
  const auto walls = sim::WallSegments(sim::MineScenario());
  std::istringstream in(res.body);
  std::string line;
  int poses = 0, in_wall = 0;
  double last_t = 0, x = 0, y = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    double t, z, qx, qy, qz, qw;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf %lf %lf %lf %lf %lf %lf %lf", &t,
                          &x, &y, &z, &qx, &qy, &qz, &qw),
              8)
        << line;
    EXPECT_GT(t, last_t) << line;
    last_t = t;
    EXPECT_NEAR(qz * qz + qw * qw, 1.0, 1e-4) << line;
    EXPECT_EQ(qx, 0);
    EXPECT_EQ(qy, 0);
    ++poses;
    // The robot is 0.5 m wide: its centre stays 0.25 m off any wall.
    if (sim::DistanceToNearestWall(walls, {x, y}) < 0.2) ++in_wall;
  }
  EXPECT_GT(poses, 300);
  EXPECT_EQ(in_wall, 0);
  EXPECT_LT(std::hypot(x + 3.0, y - 15.5), 1.0);  // Back at the portal.
  EXPECT_EQ(
      HttpGet(station_->port(), "/api/robots/nobody/trajectory.tum").status,
      404);
}

// SLAM revises the robot's past as the mission goes on (another particle
// becomes the best, a loop closes); the alarms move with it, so each lies
// where the final trajectory says the robot was when its reading was taken.
TEST_F(MissionTest, AlarmsLieOnTheFinalSlamTrajectory) {
  const auto tum = HttpGet(station_->port(), "/api/robots/ugv1/trajectory.tum");
  ASSERT_EQ(tum.status, 200);
  std::vector<std::array<double, 3>> nodes;  // t, x, y.
  std::istringstream in(tum.body);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    double t, x, y;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf %lf %lf", &t, &x, &y), 3);
    nodes.push_back({t, x, y});
  }
  ASSERT_GT(nodes.size(), 100u);
  const Json alarms = Json::parse(
      HttpGet(station_->port(), "/api/alarms?limit=200&source=station").body);
  int checked = 0;
  for (const auto& a : alarms["alarms"]) {
    const auto stamp = ParseIso8601(a["robot_time"].get<std::string>());
    ASSERT_TRUE(stamp.has_value()) << a;
    const double t = ToUnixSeconds(*stamp);
    if (t < nodes.front()[0] || t > nodes.back()[0]) continue;
    std::size_t i = 1;
    while (i + 1 < nodes.size() && nodes[i][0] < t) ++i;
    const auto& p = nodes[i - 1];
    const auto& q = nodes[i];
    const double f = q[0] > p[0] ? (t - p[0]) / (q[0] - p[0]) : 0;
    const double x = p[1] + f * (q[1] - p[1]), y = p[2] + f * (q[2] - p[2]);
    // Alarms move when SLAM moves them over 0.25 m; the TUM file rounds.
    EXPECT_LT(
        std::hypot(a["x_m"].get<double>() - x, a["y_m"].get<double>() - y), 0.3)
        << a;
    ++checked;
  }
  EXPECT_GE(checked, 2);
  const Json health =
      Json::parse(HttpGet(station_->port(), "/api/health").body);
  std::cout << "SLAM corrections moved " << health["gas_readings_moved"]
            << " gas-map readings and " << health["alarms_moved"]
            << " alarms\n";
}

TEST_F(MissionTest, DashboardSnapshotHasTheRobotAndItsTrajectory) {
  const LiveMap map = ReadLiveMap(station_->port());
  const Json& robots = map.snapshot["robots"];
  ASSERT_EQ(robots.size(), 1u);
  EXPECT_EQ(robots[0]["id"], "ugv1");
  EXPECT_EQ(robots[0]["connected"], false);  // The mission is over.
  ASSERT_FALSE(robots[0]["pose"].is_null());
  // Back at the portal where the route ends (dead reckoning alone ended up
  // to 4 m away).
  EXPECT_LT(std::hypot(robots[0]["pose"]["x_m"].get<double>() + 3.0,
                       robots[0]["pose"]["y_m"].get<double>() - 15.5),
            1.0);
  // The trajectory is the SLAM filter's: one pose per processed scan, each
  // 0.5 m of the 173 m route.
  const Json& trajectory = map.snapshot["trajectories"]["ugv1"];
  EXPECT_GT(trajectory.size(), 300u);
  EXPECT_LT(trajectory.size(), 400u);
  const Json& slam = robots[0]["slam"];
  ASSERT_TRUE(slam.is_object()) << robots[0].dump();
  EXPECT_EQ(slam["particles"], 15);
  EXPECT_EQ(slam["processed_scans"].get<std::size_t>(), trajectory.size());
  EXPECT_FALSE(map.snapshot["alarms"].empty());
  const Json robots_api =
      Json::parse(HttpGet(station_->port(), "/api/robots").body);
  ASSERT_EQ(robots_api["robots"].size(), 1u);
  EXPECT_EQ(robots_api["robots"][0]["kind"], "ugv");
  EXPECT_FALSE(robots_api["robots"][0]["last_seen"].get<std::string>().empty());
  const Json health =
      Json::parse(HttpGet(station_->port(), "/api/health").body);
  EXPECT_EQ(health["status"], "ok");
  EXPECT_EQ(health["messages_rejected"], 0) << health.dump();
  EXPECT_GT(health["messages_accepted"].get<int>(), 10000);
  EXPECT_EQ(health["version"], CANARY_EXPECTED_VERSION);
  const Json& slam_health = health["slam"];
  ASSERT_TRUE(slam_health.is_object()) << health.dump();
  std::printf("slam: %s\n", slam_health.dump().c_str());
  EXPECT_EQ(slam_health["scans_rejected"], 0);
  EXPECT_EQ(slam_health["scans_submitted"], health["scans_inserted"]);
  EXPECT_EQ(slam_health["updates"].get<std::size_t>(),
            slam["processed_scans"].get<std::size_t>());
}

}  // namespace
}  // namespace canary
