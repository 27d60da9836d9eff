// The 3D routes' JSON (docs/api.md): flat arrays of the named fields,
// rounded, the frame named.
#include "server/views/views_3d.h"

#include <gtest/gtest.h>

namespace canary::server {
namespace {

TEST(Views3dTest, VoxelsAreFlatRowsOfTheirFields) {
  Voxels3d v;
  v.resolution_m = 0.2;
  v.version = 7;
  v.truncated = true;
  v.voxels.push_back({{1.234f, -2.345f, 0.5f}, 0.2f, 0.876f});
  v.voxels.push_back({{3, 4, 5}, 0.4f, 0.6f});
  const auto j = VoxelsJson(v);
  EXPECT_EQ(j["frame"], "site");
  EXPECT_EQ(j["version"], 7);
  EXPECT_EQ(j["count"], 2);
  EXPECT_EQ(j["truncated"], true);
  EXPECT_EQ(j["fields"].size(), 5u);
  ASSERT_EQ(j["voxels"].size(), 10u);
  EXPECT_DOUBLE_EQ(j["voxels"][0].get<double>(), 1.23);
  EXPECT_DOUBLE_EQ(j["voxels"][1].get<double>(), -2.35);
  EXPECT_DOUBLE_EQ(j["voxels"][4].get<double>(), 0.88);
  EXPECT_DOUBLE_EQ(j["voxels"][8].get<double>(), 0.4);
}

TEST(Views3dTest, TheSceneHasTracksReadingsMapsAndBounds) {
  Scene3d s;
  s.tracks["uav1"] = {"uav", {{0.111f, 0.222f, 1.8f}, {0.3f, 0.2f, 1.8f}}};
  s.gas_readings.push_back({"CH4", "%vol", {{1, 2, 1.8f, 0.12345f}}});
  s.gas_maps.push_back({"CH4", "%vol", 1});
  s.bounds.min_m = {-1.004, -2, 0};
  s.bounds.max_m = {10, 6, 3.006};
  s.octomap_version = 3;
  const auto j = SceneJson(s);
  EXPECT_EQ(j["frame"], "site");
  EXPECT_EQ(j["octomap_version"], 3);
  EXPECT_EQ(j["tracks"]["uav1"]["kind"], "uav");
  ASSERT_EQ(j["tracks"]["uav1"]["points"].size(), 6u);
  EXPECT_DOUBLE_EQ(j["tracks"]["uav1"]["points"][1].get<double>(), 0.22);
  const auto& g = j["gas_readings"][0];
  EXPECT_EQ(g["gas"], "CH4");
  EXPECT_EQ(g["fields"].size(), 4u);
  ASSERT_EQ(g["readings"].size(), 4u);
  EXPECT_DOUBLE_EQ(g["readings"][3].get<double>(), 0.123);  // 1e-3.
  EXPECT_EQ(j["gas_maps"][0]["readings"], 1);
  EXPECT_DOUBLE_EQ(j["bounds"]["min"][0].get<double>(), -1.0);
  EXPECT_DOUBLE_EQ(j["bounds"]["max"][2].get<double>(), 3.01);
}

TEST(Views3dTest, AGasMapHasItsCellsAndHotSpots) {
  GasMap3dDrawing d;
  d.gas = "CH4";
  d.unit = "%vol";
  d.cell_m = 0.5;
  d.readings = 41;
  d.regions = 2;
  d.background_mean = 0.20049;
  d.cells.push_back({1.005, 2, 1.75, 0.45678, 0.912});
  d.hot_spots.push_back({1, 2, 1.75, 0.45678, 0.912});
  const auto j = GasMap3dJson(d);
  EXPECT_EQ(j["frame"], "site");
  EXPECT_EQ(j["readings"], 41);
  EXPECT_EQ(j["regions"], 2);
  EXPECT_EQ(j["skipped_regions"], 0);
  EXPECT_DOUBLE_EQ(j["background_mean"].get<double>(), 0.2);
  ASSERT_EQ(j["cells"].size(), 5u);
  EXPECT_DOUBLE_EQ(j["cells"][3].get<double>(), 0.457);
  EXPECT_DOUBLE_EQ(j["cells"][4].get<double>(), 0.91);
  ASSERT_EQ(j["hot_spots"].size(), 1u);
  EXPECT_DOUBLE_EQ(j["hot_spots"][0]["value"].get<double>(), 0.457);
}

TEST(Views3dTest, HealthNamesEveryCounter) {
  Site3dHealth s;
  s.octree_full = 1;
  s.last_insert_ms = 12.345;
  const auto j = Site3dHealthJson(s);
  EXPECT_EQ(j["octree_full"], 1);
  EXPECT_DOUBLE_EQ(j["last_insert_ms"].get<double>(), 12.3);
  EXPECT_EQ(j.size(), 11u);
  VisionHealth v;
  v.visual_vs_pose_median_m = 0.01234;
  v.visual_vs_pose_median_deg = 1.2345;
  const auto k = VisionHealthJson(v);
  EXPECT_DOUBLE_EQ(k["visual_vs_pose_median_m"].get<double>(), 0.012);
  EXPECT_DOUBLE_EQ(k["visual_vs_pose_median_deg"].get<double>(), 1.23);
  EXPECT_EQ(k.size(), 15u);
  Landmarks3d l;
  l.count = 10;
  l.points.push_back({1.005, 2, 3});
  const auto p = LandmarksJson(l);
  EXPECT_EQ(p["count"], 10);
  EXPECT_EQ(p["shown"], 1);
  ASSERT_EQ(p["points"].size(), 3u);
}

}  // namespace
}  // namespace canary::server
