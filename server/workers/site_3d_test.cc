#include "server/workers/site_3d.h"

#include <gtest/gtest.h>

#include <chrono>
#include <sstream>
#include <thread>

namespace canary::server {
namespace {

std::vector<Eigen::Vector3f> Wall(float x) {
  std::vector<Eigen::Vector3f> points;
  for (float y = -2; y <= 2; y += 0.05f) {
    for (float z = 0; z <= 3; z += 0.05f) points.emplace_back(x, y, z);
  }
  return points;
}

bool WaitFor(const std::function<bool()>& done) {
  for (int i = 0; i < 500 && !done(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return done();
}

TEST(Site3dTest, CloudsBecomeVoxelsAndAnOctomapFile) {
  Site3d site;
  EXPECT_EQ(site.OctomapBinary().error().code, "empty_map");
  ASSERT_TRUE(site.SubmitCloud("uav1", {0, 0, 1.5}, Wall(4)));
  ASSERT_TRUE(WaitFor([&] { return site.counters().clouds_inserted == 1; }));
  const auto voxels = site.Voxels(100000);
  EXPECT_DOUBLE_EQ(voxels.resolution_m, 0.2);
  ASSERT_GT(voxels.voxels.size(), 50u);
  EXPECT_FALSE(voxels.truncated);
  for (const auto& v : voxels.voxels) EXPECT_NEAR(v.centre_m.x(), 4.0, 0.2);
  const auto bt = site.OctomapBinary();
  ASSERT_TRUE(bt);
  std::istringstream in(*bt);
  const auto read = mapping::OctreeMap::ReadBinary(in);
  ASSERT_TRUE(read) << read.error().message;
  EXPECT_EQ(read->OccupiedVoxels(1 << 20).size(), voxels.voxels.size());
  // A cloud from a non-finite origin is refused and counted.
  ASSERT_TRUE(site.SubmitCloud("uav1", {std::nan(""), 0, 0}, Wall(4)));
  ASSERT_TRUE(WaitFor([&] { return site.counters().clouds_refused == 1; }));
}

TEST(Site3dTest, TracksAndGasReadingsIn3d) {
  Site3d site;
  for (int i = 0; i < 50; ++i) {
    site.AddPose("uav1", "uav", 0.1 * i, 0, 1.8, i);
    site.AddPose("ugv1", "ugv", 0.1 * i, 1, 0, i);
    ASSERT_TRUE(
        site.AddGas("uav1", "CH4", "%vol", 0.1 * i, 0, 1.8, 0.2 + 0.01 * i, i));
  }
  EXPECT_FALSE(site.AddGas("uav1", "CH4", "ppm", 0, 0, 1.8, 3, 60));
  EXPECT_FALSE(site.AddGas("uav1", "CH4", "%vol", std::nan(""), 0, 1, 3, 60));
  // A bad first reading of a new gas takes no slot and fixes no unit.
  EXPECT_FALSE(site.AddGas("uav1", "H2S", "ppm", 0, 1e9, 1, 3, 60));
  EXPECT_TRUE(site.AddGas("uav1", "H2S", "ppb", 0, 1, 1, 3, 60));
  const auto scene = site.Scene();
  // A point per 0.2 m of motion.
  const auto& uav = scene.tracks.at("uav1");
  EXPECT_EQ(uav.kind, "uav");
  const size_t track_points = uav.points.size();
  EXPECT_GE(track_points, 16u);  // 4.9 m in steps of 0.2-0.3 m.
  EXPECT_LE(track_points, 26u);
  EXPECT_NEAR(uav.points[0][2], 1.8, 1e-6);
  ASSERT_EQ(scene.gas_readings.size(), 2u);  // CH4, then H2S.
  EXPECT_EQ(scene.gas_readings[0].gas, "CH4");
  EXPECT_EQ(scene.gas_readings[0].readings.size(), 50u);
  EXPECT_EQ(scene.gas_maps[0].readings, 50u);
  const auto map = site.GasMap("CH4");
  ASSERT_TRUE(map) << map.error().message;
  EXPECT_GT((*map)->cells.size(), 0u);
  // The confident cells sit around the readings' height.
  double weight = 0, weighted_z = 0;
  for (const auto& c : (*map)->cells) {
    weight += c[4];
    weighted_z += c[4] * c[2];
  }
  EXPECT_NEAR(weighted_z / weight, 1.8, 0.3);  // 0.5 m cells.
  EXPECT_EQ(site.GasMap("SO2").error().code, "unknown_gas");
}

// One accepted reading 40 km off (a bad fix) used to make the whole
// gas's box too large to draw, for good.
TEST(Site3dTest, AFarOffReadingLeavesTheGasMapDrawable) {
  Site3dOptions options;
  options.gas_render_interval_s = 0;
  Site3d site(options);
  for (int i = 0; i < 40; ++i) {
    ASSERT_TRUE(
        site.AddGas("uav1", "CH4", "%vol", 0.2 * i, 0, 1.8, 0.2 + 0.02 * i, i));
  }
  ASSERT_TRUE(site.AddGas("uav1", "CH4", "%vol", 40000, 40000, 1.8, 3, 41));
  const auto map = site.GasMap("CH4");
  ASSERT_TRUE(map) << map.error().message;
  EXPECT_EQ((*map)->regions, 2u);
  EXPECT_EQ((*map)->skipped_regions, 0u);
  EXPECT_EQ((*map)->readings, 41u);
  bool near_site = false, far_off = false;
  for (const auto& c : (*map)->cells) {
    near_site = near_site || c[0] < 10;
    far_off = far_off || c[0] > 39990;
  }
  EXPECT_TRUE(near_site);
  EXPECT_TRUE(far_off);
}

// Requests in quick succession get the same drawing; new readings after
// the interval get a new one.
TEST(Site3dTest, GasMapsAreRedrawnOnlyWhenReadingsCame) {
  Site3dOptions options;
  options.gas_render_interval_s = 3600;
  Site3d site(options);
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(site.AddGas("uav1", "CH4", "%vol", 0.2 * i, 0, 1.8, 1, i));
  }
  const auto first = site.GasMap("CH4");
  ASSERT_TRUE(first);
  EXPECT_EQ((*first)->readings, 20u);
  ASSERT_TRUE(site.AddGas("uav1", "CH4", "%vol", 5, 0, 1.8, 4, 21));
  const auto again = site.GasMap("CH4");
  EXPECT_EQ((*again)->readings, 20u);  // Within the hour.
  EXPECT_EQ(*again, *first);           // The same drawing, shared.
  // Another confidence threshold is another drawing.
  EXPECT_EQ((*site.GasMap("CH4", 0.1))->readings, 21u);

  Site3dOptions eager = options;
  eager.gas_render_interval_s = 0;
  Site3d fresh(eager);
  ASSERT_TRUE(fresh.AddGas("uav1", "CH4", "%vol", 0, 0, 1.8, 1, 0));
  EXPECT_EQ((*fresh.GasMap("CH4"))->readings, 1u);
  ASSERT_TRUE(fresh.AddGas("uav1", "CH4", "%vol", 1, 0, 1.8, 2, 1));
  EXPECT_EQ((*fresh.GasMap("CH4"))->readings, 2u);
}

// Beyond its memory cap the OctoMap takes no more clouds, and says so.
TEST(Site3dTest, TheOctomapStopsAtItsMemoryCap) {
  Site3dOptions options;
  options.max_octree_bytes = 1;  // Full after the first cloud.
  Site3d site(options);
  ASSERT_TRUE(site.SubmitCloud("uav1", {0, 0, 1.5}, Wall(4)));
  ASSERT_TRUE(WaitFor([&] { return site.counters().clouds_inserted == 1; }));
  const size_t voxels = site.Voxels(100000).voxels.size();
  ASSERT_TRUE(site.SubmitCloud("uav1", {0, 0, 1.5}, Wall(-4)));
  ASSERT_TRUE(WaitFor([&] { return site.counters().octree_full == 1; }));
  EXPECT_EQ(site.Voxels(100000).voxels.size(), voxels);
  EXPECT_EQ(site.Health().octree_full, 1u);
  EXPECT_GT(site.Health().octree_bytes, 0u);
}

TEST(Site3dTest, AFullQueueDropsCloudsAndCountsThem) {
  Site3dOptions options;
  options.max_queued_clouds = 1;
  Site3d site(options);
  int accepted = 0;
  for (int i = 0; i < 20; ++i)
    accepted += site.SubmitCloud("u", {0, 0, 1}, Wall(3));
  EXPECT_LT(accepted, 20);
  EXPECT_EQ(site.counters().clouds_dropped,
            static_cast<uint64_t>(20 - accepted));
  site.Stop();
  EXPECT_FALSE(site.SubmitCloud("u", {0, 0, 1}, Wall(3)));
}

}  // namespace
}  // namespace canary::server
