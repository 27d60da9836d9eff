#include "mapping/occupancy3d/octree_map.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <sstream>
#include <tuple>

namespace canary::mapping {
namespace {

// A wall at x = 4 m, 4 m wide and 2 m high, seen from (0, 0, 1).
std::vector<Eigen::Vector3f> WallCloud() {
  std::vector<Eigen::Vector3f> points;
  for (float y = -2; y <= 2; y += 0.03f) {
    for (float z = 0; z <= 2; z += 0.03f) points.emplace_back(4.f, y, z);
  }
  return points;
}

TEST(OctreeMapTest, RaysClearFreeSpaceAndMarkTheWall) {
  OctreeMap map;
  const auto result = map.InsertCloud({0, 0, 1}, WallCloud());
  ASSERT_TRUE(result);
  EXPECT_EQ(result->points_dropped, 0u);
  EXPECT_EQ(map.version(), 1u);
  const auto wall = map.Probability({4.02, 0.3, 1.0});
  ASSERT_TRUE(wall);
  EXPECT_GT(*wall, 0.5);
  const auto free_space = map.Probability({2.0, 0.1, 1.0});
  ASSERT_TRUE(free_space);
  EXPECT_LT(*free_space, 0.5);
  EXPECT_FALSE(map.Probability({-3, 0, 1}));  // Behind the sensor: unseen.
  bool truncated = true;
  const auto voxels = map.OccupiedVoxels(100000, &truncated);
  EXPECT_FALSE(truncated);
  ASSERT_GT(voxels.size(), 100u);
  for (const OccupiedVoxel& v : voxels) {
    EXPECT_NEAR(v.centre_m.x(), 4.0, 0.1);
    EXPECT_GE(v.probability, 0.5f);
  }
  EXPECT_EQ(map.OccupiedVoxels(10, &truncated).size(), 10u);
  EXPECT_TRUE(truncated);
  const OctreeBounds b = map.bounds();
  EXPECT_LT(b.min_m.x(), 0.1);
  EXPECT_GT(b.max_m.x(), 3.9);
}

TEST(OctreeMapTest, BadCloudsAreRefusedAndBadPointsDropped) {
  OctreeMap map;
  std::vector<Eigen::Vector3f> points = WallCloud();
  points.push_back({std::nanf(""), 0, 0});
  points.push_back({1e9f, 0, 0});
  const auto result = map.InsertCloud({0, 0, 1}, points);
  ASSERT_TRUE(result);
  EXPECT_EQ(result->points_dropped, 2u);
  EXPECT_EQ(map.InsertCloud({std::nan(""), 0, 0}, points).error().code,
            "bad_cloud");
  // Beyond what OctoMap's keys reach at 0.1 m (3.2 km), points are dropped,
  // not wrapped to the other side of the map.
  const std::vector<Eigen::Vector3f> far = {{4000.f, 0, 0}, {3.f, 0, 0}};
  const auto far_result = map.InsertCloud({0, 0, 1}, far);
  ASSERT_TRUE(far_result);
  EXPECT_EQ(far_result->points_dropped, 1u);
  OctreeMapOptions small;
  small.max_points_per_cloud = 10;
  OctreeMap limited(small);
  EXPECT_EQ(limited.InsertCloud({0, 0, 0}, points).error().code, "bad_cloud");
  EXPECT_EQ(limited.version(), 0u);
}

TEST(OctreeMapTest, RoundTripsThroughTheBinaryForm) {
  OctreeMapOptions options;
  options.resolution_m = 0.2;
  OctreeMap map(options);
  ASSERT_TRUE(map.InsertCloud({0, 0, 1}, WallCloud()));
  ASSERT_TRUE(map.InsertCloud({0, 1, 1.5}, WallCloud()));
  std::stringstream bt;
  ASSERT_TRUE(map.WriteBinary(bt));
  EXPECT_EQ(bt.str().rfind("# Octomap OcTree binary file", 0), 0u);
  const auto read = OctreeMap::ReadBinary(bt);
  ASSERT_TRUE(read) << read.error().message;
  EXPECT_DOUBLE_EQ(read->resolution_m(), 0.2);
  auto key_set = [](const OctreeMap& m) {
    std::set<std::tuple<int, int, int, int>> keys;
    for (const OccupiedVoxel& v : m.OccupiedVoxels(1 << 20)) {
      keys.insert({static_cast<int>(std::lround(v.centre_m.x() * 100)),
                   static_cast<int>(std::lround(v.centre_m.y() * 100)),
                   static_cast<int>(std::lround(v.centre_m.z() * 100)),
                   static_cast<int>(std::lround(v.size_m * 100))});
    }
    return keys;
  };
  EXPECT_EQ(key_set(*read), key_set(map));
  EXPECT_FALSE(key_set(map).empty());

  std::istringstream junk("not an octree at all\n");
  EXPECT_EQ(OctreeMap::ReadBinary(junk).error().code, "bad_octree");
  std::istringstream truncated(bt.str().substr(0, bt.str().size() / 2));
  EXPECT_FALSE(OctreeMap::ReadBinary(truncated));
}

}  // namespace
}  // namespace canary::mapping
