#include "mapping/occupancy3d/octree_map.h"

#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace canary::mapping {

struct OctreeMap::Impl {
  explicit Impl(double resolution) : tree(resolution) {}
  octomap::OcTree tree;
};

namespace {

void Configure(octomap::OcTree* tree, const OctreeMapOptions& o) {
  tree->setProbHit(o.hit_probability);
  tree->setProbMiss(o.miss_probability);
  tree->setClampingThresMin(o.clamp_min_probability);
  tree->setClampingThresMax(o.clamp_max_probability);
  tree->setOccupancyThres(o.occupied_probability);
}

}  // namespace

OctreeMap::OctreeMap(OctreeMapOptions options)
    : impl_(std::make_unique<Impl>(
          options.resolution_m > 0 ? options.resolution_m : 0.1)),
      options_(options) {
  // OctoMap's 16-bit keys reach +-32768 cells from the origin; beyond that
  // a point would wrap to the other side of the map.
  options_.max_coordinate_m =
      std::min(options_.max_coordinate_m,
               32000 * impl_->tree.getResolution() - options_.max_range_m);
  Configure(&impl_->tree, options_);
}

OctreeMap::~OctreeMap() = default;
OctreeMap::OctreeMap(OctreeMap&&) noexcept = default;
OctreeMap& OctreeMap::operator=(OctreeMap&&) noexcept = default;

Result<CloudInsertResult> OctreeMap::InsertCloud(
    const Eigen::Vector3d& sensor_origin_m,
    std::span<const Eigen::Vector3f> points_m) {
  if (!sensor_origin_m.allFinite() ||
      sensor_origin_m.cwiseAbs().maxCoeff() > options_.max_coordinate_m) {
    return MakeError("bad_cloud",
                     "the sensor origin is not finite or is "
                     "off the site");
  }
  if (points_m.size() > options_.max_points_per_cloud) {
    return MakeError("bad_cloud",
                     "a cloud of " + std::to_string(points_m.size()) +
                         " points is over the limit of " +
                         std::to_string(options_.max_points_per_cloud));
  }
  CloudInsertResult result;
  octomap::Pointcloud cloud;
  cloud.reserve(points_m.size());
  for (const Eigen::Vector3f& p : points_m) {
    if (!p.allFinite() || p.cwiseAbs().maxCoeff() > options_.max_coordinate_m) {
      ++result.points_dropped;
      continue;
    }
    cloud.push_back(p.x(), p.y(), p.z());
    ++result.points_used;
  }
  const octomap::point3d origin(static_cast<float>(sensor_origin_m.x()),
                                static_cast<float>(sensor_origin_m.y()),
                                static_cast<float>(sensor_origin_m.z()));
  // Discretised: one ray per end cell, much faster for dense clouds.
  impl_->tree.insertPointCloud(cloud, origin, options_.max_range_m,
                               /*lazy_eval=*/false, /*discretize=*/true);
  ++version_;
  return result;
}

std::vector<OccupiedVoxel> OctreeMap::OccupiedVoxels(size_t max_voxels,
                                                     bool* truncated) const {
  std::vector<OccupiedVoxel> out;
  if (truncated) *truncated = false;
  for (auto it = impl_->tree.begin_leafs(), end = impl_->tree.end_leafs();
       it != end; ++it) {
    if (!impl_->tree.isNodeOccupied(*it)) continue;
    if (out.size() >= max_voxels) {
      if (truncated) *truncated = true;
      break;
    }
    const octomap::point3d c = it.getCoordinate();
    out.push_back({Eigen::Vector3f(c.x(), c.y(), c.z()),
                   static_cast<float>(it.getSize()),
                   static_cast<float>(it->getOccupancy())});
  }
  return out;
}

std::optional<double> OctreeMap::Probability(const Eigen::Vector3d& p) const {
  if (!p.allFinite()) return std::nullopt;
  const octomap::OcTreeNode* node = impl_->tree.search(p.x(), p.y(), p.z());
  if (!node) return std::nullopt;
  return node->getOccupancy();
}

size_t OctreeMap::leaf_count() const { return impl_->tree.getNumLeafNodes(); }
size_t OctreeMap::memory_bytes() const { return impl_->tree.memoryUsage(); }
double OctreeMap::resolution_m() const { return impl_->tree.getResolution(); }

OctreeBounds OctreeMap::bounds() const {
  OctreeBounds b;
  if (impl_->tree.size() == 0) return b;
  double x0, y0, z0, x1, y1, z1;
  impl_->tree.getMetricMin(x0, y0, z0);
  impl_->tree.getMetricMax(x1, y1, z1);
  b.min_m = {x0, y0, z0};
  b.max_m = {x1, y1, z1};
  return b;
}

Status OctreeMap::WriteBinary(std::ostream& out) const {
  if (!impl_->tree.writeBinaryConst(out) || !out) {
    return MakeError("write_failed", "could not write the octree");
  }
  return OkStatus();
}

Result<OctreeMap> OctreeMap::ReadBinary(std::istream& in,
                                        OctreeMapOptions options) {
  OctreeMap map(options);
  // OctoMap writes its errors to stderr and returns false.
  if (!map.impl_->tree.readBinary(in)) {
    return MakeError("bad_octree", "not an OctoMap binary (.bt) tree");
  }
  map.options_.resolution_m = map.impl_->tree.getResolution();
  Configure(&map.impl_->tree, map.options_);
  map.version_ = 1;
  return map;
}

}  // namespace canary::mapping
