// End to end in 3D: the real station and simulator with a ground robot and
// a UAV in the mine. The station builds an OctoMap of both robots' depth
// clouds, a 3D gas map of the readings at height, and 3D tracks of both
// robots in one site frame; the dashboard's 3D view reads these routes.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "mapping/occupancy3d/octree_map.h"
#include "sim/scenario.h"
#include "tests/support/station_process.h"

namespace canary {
namespace {

using Json = nlohmann::json;
using testing::HttpGet;
using testing::StationProcess;

class Site3dMissionTest : public ::testing::Test {
 protected:
  // 150 simulated seconds at 5x: the UAV flies into the mine past the
  // rubble at the east end while the ground robot drives its loop, its
  // stereo camera sending a pair every 1.5 s (0.75 m of travel; at twice
  // that spacing a third of the views found too few landmarks again).
  static void SetUpTestSuite() {
    station_ = new StationProcess();
    sim_status_ = station_->RunSim(
        {"--scenario", "mine", "--robots", "ugv1,uav1", "--duration", "150",
         "--speed", "5", "--seed", "3", "--stereo-period", "1.5"},
        90);
  }
  static void TearDownTestSuite() {
    delete station_;
    station_ = nullptr;
  }
  static StationProcess* station_;
  static int sim_status_;
};
StationProcess* Site3dMissionTest::station_ = nullptr;
int Site3dMissionTest::sim_status_ = -1;

TEST_F(Site3dMissionTest, BothRobotsHave3dTracksInOneSiteFrame) {
  ASSERT_EQ(sim_status_, 0) << station_->log();
  const auto res = HttpGet(station_->port(), "/api/scene3d");
  ASSERT_EQ(res.status, 200);
  const Json scene = Json::parse(res.body);
  ASSERT_TRUE(scene["tracks"].contains("uav1")) << res.body.substr(0, 500);
  ASSERT_TRUE(scene["tracks"].contains("ugv1"));
  EXPECT_EQ(scene["tracks"]["uav1"]["kind"], "uav");
  const auto& uav = scene["tracks"]["uav1"]["points"];
  const auto& ugv = scene["tracks"]["ugv1"]["points"];
  ASSERT_GT(uav.size(), 3u * 50);
  ASSERT_GT(ugv.size(), 3u * 50);
  double uav_max_z = 0, ugv_max_z = 0, uav_max_x = -1e9;
  for (size_t i = 0; i < uav.size(); i += 3) {
    uav_max_z = std::max(uav_max_z, uav[i + 2].get<double>());
    uav_max_x = std::max(uav_max_x, uav[i].get<double>());
  }
  for (size_t i = 0; i < ugv.size(); i += 3) {
    ugv_max_z = std::max(ugv_max_z, std::abs(ugv[i + 2].get<double>()));
  }
  EXPECT_NEAR(uav_max_z, 1.8, 0.1);  // Its cruise altitude.
  EXPECT_LT(ugv_max_z, 0.01);        // On the floor.
  EXPECT_GT(uav_max_x, 30);          // Deep into the workings.
}

// The voxels lie on the mine's floor, roof and walls: none in the open
// middle of an entry, none below the floor or above the roof.
TEST_F(Site3dMissionTest, TheOctomapShowsTheMineAndDownloadsAsBt) {
  const auto res = HttpGet(station_->port(), "/api/map3d/voxels");
  ASSERT_EQ(res.status, 200);
  const Json j = Json::parse(res.body);
  const auto& v = j["voxels"];
  ASSERT_GT(j["count"].get<size_t>(), 5000u);
  EXPECT_FALSE(j["truncated"].get<bool>());
  const sim::Scenario mine = sim::MineScenario();
  const auto walls = sim::WallSegments(mine);
  size_t total = 0, placed = 0;
  for (size_t i = 0; i < v.size(); i += 5) {
    const double x = v[i].get<double>(), y = v[i + 1].get<double>(),
                 z = v[i + 2].get<double>();
    ++total;
    EXPECT_GT(z, -0.6);
    EXPECT_LT(z, mine.roof_height_m + 0.6);
    const double to_wall = sim::DistanceToNearestWall(walls, {x, y});
    // Floor (z near 0) or near a wall (odometry drifts a little).
    if (std::abs(z) < 0.4 || to_wall < 0.8) ++placed;
  }
  EXPECT_GT(placed, total * 9 / 10) << placed << " of " << total;

  const auto bt = HttpGet(station_->port(), "/api/map3d/octomap.bt");
  ASSERT_EQ(bt.status, 200);
  std::istringstream in(bt.body);
  const auto map = mapping::OctreeMap::ReadBinary(in);
  ASSERT_TRUE(map) << map.error().message;
  EXPECT_DOUBLE_EQ(map->resolution_m(), 0.2);
  EXPECT_GT(map->OccupiedVoxels(1 << 22).size(), 5000u);

  const Json health =
      Json::parse(HttpGet(station_->port(), "/api/health").body);
  EXPECT_GT(health["site3d"]["clouds_inserted"].get<uint64_t>(), 100u);
  EXPECT_EQ(health["site3d"]["clouds_refused"].get<uint64_t>(), 0u);
  EXPECT_GT(health["gas_readings_at_height"].get<uint64_t>(), 100u);
}

// The UAV measures methane under the roof near the rubble; the 3D map puts
// a suspected source there, above the ground robot's.
TEST_F(Site3dMissionTest, The3dGasMapHasMethaneAtHeightNearTheSource) {
  const auto res = HttpGet(station_->port(), "/api/gasmaps3d/CH4");
  ASSERT_EQ(res.status, 200) << res.body;
  const Json j = Json::parse(res.body);
  EXPECT_EQ(j["unit"], "%vol");
  ASSERT_GT(j["cells"].size(), 0u);
  ASSERT_FALSE(j["hot_spots"].empty()) << res.body.substr(0, 800);
  const auto& top = j["hot_spots"][0];
  // The CH4 feeder at the rubble, (42.9, 21.5).
  EXPECT_LT(std::hypot(top["x_m"].get<double>() - 42.9,
                       top["y_m"].get<double>() - 21.5),
            5.0)
      << top.dump();
  EXPECT_EQ(HttpGet(station_->port(), "/api/gasmaps3d/XYZ").status, 404);
}

// The ground robot's stereo pairs become SURF landmarks on the mine's true
// surfaces, and its newest view relocalises it where SLAM has it.
TEST_F(Site3dMissionTest, StereoFramesBuildAVisualMapThatRelocalises) {
  const unsigned short port = station_->port();
  const Json health = Json::parse(HttpGet(port, "/api/health").body);
  const Json& vision = health["vision"];
  EXPECT_GT(vision["frames_processed"].get<uint64_t>(), 20u) << vision.dump();
  EXPECT_EQ(vision["frames_refused"].get<uint64_t>(), 0u);
  EXPECT_GT(vision["landmarks"].get<uint64_t>(), 2000u);
  EXPECT_EQ(health["stereo_unknown_calibration"].get<uint64_t>(), 0u);

  const Json scene = Json::parse(HttpGet(port, "/api/scene3d").body);
  const auto& points = scene["landmarks"]["points"];
  ASSERT_GT(points.size(), 3u * 1000);
  const sim::Scenario mine = sim::MineScenario();
  const auto walls = sim::WallSegments(mine);
  size_t on_surface = 0;
  for (size_t i = 0; i < points.size(); i += 3) {
    const double x = points[i].get<double>(), y = points[i + 1].get<double>(),
                 z = points[i + 2].get<double>();
    if (sim::DistanceToNearestWall(walls, {x, y}) < 0.4 || std::abs(z) < 0.2 ||
        std::abs(z - mine.roof_height_m) < 0.2) {
      ++on_surface;
    }
  }
  EXPECT_GT(on_surface, points.size() / 3 * 8 / 10)
      << on_surface << " of " << points.size() / 3;

  const auto ply = HttpGet(port, "/api/featuremap.ply");
  ASSERT_EQ(ply.status, 200);
  EXPECT_NE(ply.body.find("element vertex " +
                          std::to_string(vision["landmarks"].get<uint64_t>())),
            std::string::npos);
  EXPECT_EQ(HttpGet(port, "/api/featuremap.pcd").status, 200);

  const auto r = testing::HttpPost(port, "/api/robots/ugv1/relocalize", "{}");
  ASSERT_EQ(r.status, 200) << r.body;
  const Json located = Json::parse(r.body);
  EXPECT_LT(located["difference_m"].get<double>(), 0.3) << r.body;
  EXPECT_LT(located["difference_deg"].get<double>(), 3.0) << r.body;
  EXPECT_GE(located["inliers"].get<int>(), 20) << r.body;
  EXPECT_GT(located["confidence"].get<double>(), 0.3) << r.body;
  EXPECT_EQ(located["applied"], "not asked");
  // Applied: the robot's laser SLAM restarts in its map at the visual pose.
  const auto applied = testing::HttpPost(port, "/api/robots/ugv1/relocalize",
                                         R"({"apply": true})");
  ASSERT_EQ(applied.status, 200) << applied.body;
  EXPECT_EQ(Json::parse(applied.body)["applied"], "applied") << applied.body;
  EXPECT_EQ(testing::HttpPost(port, "/api/robots/ugv1/relocalize",
                              R"({"apply": "yes"})")
                .status,
            400);
  // The UAV has no stereo camera: nothing to localise, said so.
  EXPECT_EQ(testing::HttpPost(port, "/api/robots/uav1/relocalize", "{}").status,
            409);
  EXPECT_EQ(
      testing::HttpPost(port, "/api/robots/nobody/relocalize", "{}").status,
      404);
}

}  // namespace
}  // namespace canary
