// 3D occupancy of the site from depth clouds: an OctoMap (Hornung et al.,
// Autonomous Robots 2013) behind a small interface, so OctoMap's headers
// stay in one .cc file. Each cloud is ray-cast from its sensor: cells along
// a ray get a miss, the cell of its end a hit (log-odds, clamped); points
// beyond max_range_m only clear space up to that range.
// Frames: the site frame (x east, y north, z up), metres.
// I/O through streams: OctoMap's own compact binary form (.bt, the maximum
// likelihood tree), which octovis and ROS's octomap_server read.
#ifndef CANARY_MAPPING_OCCUPANCY3D_OCTREE_MAP_H_
#define CANARY_MAPPING_OCCUPANCY3D_OCTREE_MAP_H_

#include <Eigen/Core>
#include <cstdint>
#include <istream>
#include <memory>
#include <optional>
#include <ostream>
#include <span>
#include <vector>

#include "common/result.h"

namespace canary::mapping {

struct OctreeMapOptions {
  double resolution_m = 0.1;
  double max_range_m = 8.0;
  // OctoMap's defaults.
  double hit_probability = 0.7;
  double miss_probability = 0.4;
  double clamp_min_probability = 0.1192;
  double clamp_max_probability = 0.971;
  double occupied_probability = 0.5;  // At or above: occupied.
  // Larger clouds are refused; points farther than this from the origin
  // are dropped (a bad pose or a corrupt cloud). Never more than OctoMap's
  // keys reach: 32 000 cells less the range (6.4 km at 0.2 m).
  size_t max_points_per_cloud = 400'000;
  double max_coordinate_m = 10'000;
};

struct CloudInsertResult {
  size_t points_used = 0;
  size_t points_dropped = 0;  // Not finite or out of bounds.
};

struct OccupiedVoxel {
  Eigen::Vector3f centre_m;
  float size_m = 0;
  float probability = 0;
};

struct OctreeBounds {
  Eigen::Vector3d min_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d max_m = Eigen::Vector3d::Zero();
};

class OctreeMap {
 public:
  explicit OctreeMap(OctreeMapOptions options = {});
  ~OctreeMap();
  OctreeMap(OctreeMap&&) noexcept;
  OctreeMap& operator=(OctreeMap&&) noexcept;
  OctreeMap(const OctreeMap&) = delete;
  OctreeMap& operator=(const OctreeMap&) = delete;

  // Points in the site frame, seen from sensor_origin_m. Fails
  // (bad_cloud) for a non-finite origin or a cloud over the size limit;
  // bad points are dropped and counted. Cost O(points x range /
  // resolution).
  Result<CloudInsertResult> InsertCloud(
      const Eigen::Vector3d& sensor_origin_m,
      std::span<const Eigen::Vector3f> points_m);

  // The occupied leaves (pruned: a uniform block is one larger voxel),
  // at most max_voxels of them (then `truncated`). Cost O(leaves).
  std::vector<OccupiedVoxel> OccupiedVoxels(size_t max_voxels,
                                            bool* truncated = nullptr) const;

  // Occupancy probability at a point: nullopt where nothing was seen.
  std::optional<double> Probability(const Eigen::Vector3d& p_m) const;

  size_t leaf_count() const;
  size_t memory_bytes() const;
  double resolution_m() const;
  // Of the known space; zeros for an empty map.
  OctreeBounds bounds() const;
  // Rises with every inserted cloud.
  uint64_t version() const { return version_; }

  // The .bt form. Fails only when the stream fails.
  Status WriteBinary(std::ostream& out) const;
  // Reads a .bt (its resolution replaces options.resolution_m); fails
  // (bad_octree) on anything else.
  static Result<OctreeMap> ReadBinary(std::istream& in,
                                      OctreeMapOptions options = {});

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  OctreeMapOptions options_;
  uint64_t version_ = 0;
};

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_OCCUPANCY3D_OCTREE_MAP_H_
