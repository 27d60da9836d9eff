// The station's 3D picture of the site, for the dashboard's 3D view and for
// download: an OctoMap of every robot's depth clouds (the UAV's and the
// ground robots'), each robot's 3D track, the recent gas readings where they
// were taken, and a 3D Kernel DM+V map per gas (the UAV measures at
// height). Clouds are ray-cast on a worker thread from a bounded queue (a
// cloud takes 10-30 ms); the rest is cheap and done by the caller. All
// methods are thread-safe.
// Frames: the site frame (x east, y north, z up), metres.
#ifndef CANARY_SERVER_WORKERS_SITE_3D_H_
#define CANARY_SERVER_WORKERS_SITE_3D_H_

#include <Eigen/Core>
#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/mutex.h"
#include "common/result.h"
#include "mapping/gas/kernel_dmv_3d.h"
#include "mapping/occupancy3d/octree_map.h"
#include "server/workers/worker_thread.h"

namespace canary::server {

struct Site3dOptions {
  // 0.2 m voxels: a mine's walls at some 40 000 voxels, which a browser
  // draws smoothly; ray casting up to the depth cameras' 8 m.
  mapping::OctreeMapOptions octree = [] {
    mapping::OctreeMapOptions o;
    o.resolution_m = 0.2;
    o.max_range_m = 8.0;
    return o;
  }();
  mapping::KernelDmv3dOptions gas = [] {
    mapping::KernelDmv3dOptions o;
    o.kernel_width_m = 1.0;
    o.vertical_kernel_width_m = 0.5;
    o.cell_size_m = 0.5;
    return o;
  }();
  size_t max_queued_clouds = 8;         // Beyond: dropped and counted.
  double track_step_m = 0.2;            // A track point per this much motion.
  size_t max_track_points = 20'000;     // Per robot; older ones thinned.
  size_t max_gas_points = 20'000;       // Recent readings shown, all robots.
  size_t max_gas_readings = 2'000'000;  // Per gas in the 3D maps.
  size_t max_voxels = 400'000;          // Served at most.
  // The OctoMap stops taking clouds beyond this (a site far larger than
  // planned, or poses gone wild); counted as octree_full.
  size_t max_octree_bytes = size_t{1} << 30;
  // A 3D gas map draws at most this many voxels (about 80 bytes each while
  // drawn), and is drawn again at most this often; requests in between get
  // the last drawing.
  size_t max_gas_render_cells = 2'000'000;
  double gas_render_interval_s = 2.0;
};

struct Site3dCounters {
  std::atomic<uint64_t> clouds_inserted{0};
  std::atomic<uint64_t> clouds_dropped{0};  // The queue was full.
  std::atomic<uint64_t> clouds_refused{0};  // Bad clouds.
  std::atomic<uint64_t> octree_full{0};     // Refused: the memory cap.
  std::atomic<size_t> octree_bytes{0};      // As of the last insert.
  std::atomic<uint64_t> points_inserted{0};
  std::atomic<uint64_t> points_dropped{0};
  std::atomic<double> last_insert_ms{0};
  std::atomic<uint64_t> gas_readings{0};
  std::atomic<uint64_t> gas_refused{0};
};

// The OctoMap's occupied voxels, for drawing (Site3d::Voxels).
struct Voxels3d {
  double resolution_m = 0;
  uint64_t version = 0;    // Rises with every cloud inserted.
  bool truncated = false;  // More were occupied than asked for.
  std::vector<mapping::OccupiedVoxel> voxels;
};

// What the 3D view draws besides voxels (Site3d::Scene).
struct Scene3d {
  struct Track {
    std::string kind;  // "ugv" or "uav".
    std::vector<std::array<float, 3>> points;
  };
  struct GasReadings {
    std::string gas, unit;
    std::vector<std::array<float, 4>> readings;  // x, y, z, value.
  };
  struct GasMap {
    std::string gas, unit;
    size_t readings = 0;
  };
  std::map<std::string, Track> tracks;    // By robot.
  std::vector<GasReadings> gas_readings;  // By gas name.
  std::vector<GasMap> gas_maps;           // By gas name.
  mapping::OctreeBounds bounds;
  uint64_t octomap_version = 0;
};

// One gas's 3D map as drawn (Site3d::GasMap): the voxels above the
// background with enough confidence, and the suspected sources.
struct GasMap3dDrawing {
  std::string gas, unit;
  double cell_m = 0;
  size_t readings = 0, regions = 0;
  // Groups of readings too far-flung to draw within the limit.
  size_t skipped_regions = 0, skipped_readings = 0;
  double background_mean = 0;
  std::vector<std::array<double, 5>> cells;      // x, y, z, mean, confidence.
  std::vector<mapping::GasHotSpot3d> hot_spots;  // The strongest first.
};

struct Site3dHealth {
  uint64_t clouds_inserted = 0, clouds_dropped = 0, clouds_refused = 0;
  uint64_t octree_full = 0, points_inserted = 0, points_dropped = 0;
  double last_insert_ms = 0;
  size_t octree_leaves = 0, octree_bytes = 0;
  uint64_t gas_readings = 0, gas_refused = 0;
};

class Site3d {
 public:
  explicit Site3d(Site3dOptions options = {});
  ~Site3d();
  Site3d(const Site3d&) = delete;
  Site3d& operator=(const Site3d&) = delete;

  // A cloud in the site frame seen from origin_m. False when the queue is
  // full (the cloud is dropped and counted).
  bool SubmitCloud(const std::string& robot, const Eigen::Vector3d& origin_m,
                   std::vector<Eigen::Vector3f> points_m);
  // The robot's pose at time t_s (for its track); kind "ugv" or "uav".
  void AddPose(const std::string& robot, const std::string& kind, double x_m,
               double y_m, double z_m, double t_s);
  // A gas reading where it was taken. Fails on a non-finite or far-off
  // position or value, or a full map.
  Status AddGas(const std::string& robot, const std::string& gas,
                const std::string& unit, double x_m, double y_m, double z_m,
                double value, double t_s);

  // At most max_voxels (and Site3dOptions::max_voxels) occupied voxels.
  // Cost O(leaves).
  Voxels3d Voxels(size_t max_voxels) const;
  // The OctoMap as a .bt file; not_found while it is empty.
  Result<std::string> OctomapBinary() const;
  // Tracks, recent gas readings, the gases mapped in 3D and the map's
  // bounds: what the 3D view draws besides voxels.
  Scene3d Scene() const;
  // One gas's 3D map: voxels above the background with confidence at least
  // min_confidence ([x, y, z, mean, confidence, ...]) and its hot spots,
  // drawn group by group around the readings (KernelDmv3dMap::
  // RenderRegions). Drawn from a copy, so readings keep arriving meanwhile;
  // one drawing at a time, and the same answer for gas_render_interval_s
  // unless readings came.
  // The drawing is shared: the same object until it is drawn again.
  Result<std::shared_ptr<const GasMap3dDrawing>> GasMap(
      const std::string& gas, double min_confidence = 0.3);
  Site3dHealth Health() const;
  const Site3dCounters& counters() const { return counters_; }

  // Drops waiting clouds and joins the worker.
  void Stop();

 private:
  struct Cloud {
    std::string robot;
    Eigen::Vector3d origin_m;
    std::vector<Eigen::Vector3f> points_m;
  };
  struct TrackPoint {
    float x, y, z;
    double t_s;
  };
  struct Track {
    std::string kind;
    std::vector<TrackPoint> points;
  };
  struct GasPoint {
    std::string robot, gas, unit;
    float x, y, z, value;
    double t_s;
  };
  struct GasMap3d {
    std::string unit;
    mapping::KernelDmv3dMap map;
  };
  struct GasRender {
    size_t readings = 0;
    double min_confidence = 0;
    std::chrono::steady_clock::time_point at;
    std::shared_ptr<const GasMap3dDrawing> drawing;
  };
  // On the worker: ray-casts 'cloud' into the OctoMap.
  void Insert(Cloud cloud);

  const Site3dOptions options_;
  Site3dCounters counters_;

  mutable Mutex octree_mutex_;
  mapping::OctreeMap octree_ CANARY_GUARDED_BY(octree_mutex_);

  std::deque<Cloud> queue_ CANARY_GUARDED_BY(worker_.mutex());

  mutable Mutex data_mutex_;
  std::map<std::string, Track> tracks_ CANARY_GUARDED_BY(data_mutex_);
  std::deque<GasPoint> gas_points_ CANARY_GUARDED_BY(data_mutex_);
  std::map<std::string, GasMap3d> gas_maps_ CANARY_GUARDED_BY(data_mutex_);

  // One gas drawing at a time; taken before data_mutex_.
  Mutex render_mutex_ CANARY_ACQUIRED_BEFORE(data_mutex_);
  std::map<std::string, GasRender> renders_ CANARY_GUARDED_BY(data_mutex_);

  WorkerThread worker_;  // Last: its thread reads the members above.
};

}  // namespace canary::server

#endif  // CANARY_SERVER_WORKERS_SITE_3D_H_
