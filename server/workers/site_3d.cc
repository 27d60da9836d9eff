#include "server/workers/site_3d.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <optional>
#include <sstream>

namespace canary::server {

Site3d::Site3d(Site3dOptions options)
    : options_(options),
      octree_(options.octree),
      worker_(WorkerThreadOptions{.name = "3D"}) {
  worker_.Start(
      [this]() CANARY_REQUIRES(worker_.mutex()) { return !queue_.empty(); },
      [this]() CANARY_REQUIRES(worker_.mutex()) {
        auto cloud = std::make_shared<Cloud>(std::move(queue_.front()));
        queue_.pop_front();
        return [this, cloud] { Insert(std::move(*cloud)); };
      });
}

Site3d::~Site3d() { Stop(); }

void Site3d::Stop() {
  worker_.Stop([this]() CANARY_REQUIRES(worker_.mutex()) { queue_.clear(); });
}

bool Site3d::SubmitCloud(const std::string& robot,
                         const Eigen::Vector3d& origin_m,
                         std::vector<Eigen::Vector3f> points_m) {
  {
    MutexLock lock(worker_.mutex());
    if (worker_.stopping() || queue_.size() >= options_.max_queued_clouds) {
      counters_.clouds_dropped++;
      return false;
    }
    queue_.push_back({robot, origin_m, std::move(points_m)});
  }
  worker_.Notify();
  return true;
}

void Site3d::Insert(Cloud cloud) {
  const auto start = std::chrono::steady_clock::now();
  Result<mapping::CloudInsertResult> result =
      MakeError("bad_cloud", "not inserted");
  // Nothing a cloud holds may stop the worker (or, escaping, the
  // station): a failure costs that cloud.
  try {
    MutexLock lock(octree_mutex_);
    if (counters_.octree_bytes.load() >= options_.max_octree_bytes) {
      counters_.octree_full++;
      return;
    }
    result = octree_.InsertCloud(cloud.origin_m, cloud.points_m);
    // memoryUsage walks the tree: a few ms at the cap, beside a cloud's
    // 10-30 ms.
    counters_.octree_bytes = octree_.memory_bytes();
  } catch (const std::exception& e) {
    result = MakeError("insert_failed", e.what());
  }
  if (!result) {
    counters_.clouds_refused++;
    return;
  }
  counters_.clouds_inserted++;
  counters_.points_inserted += result->points_used;
  counters_.points_dropped += result->points_dropped;
  counters_.last_insert_ms = std::chrono::duration<double, std::milli>(
                                 std::chrono::steady_clock::now() - start)
                                 .count();
}

void Site3d::AddPose(const std::string& robot, const std::string& kind,
                     double x_m, double y_m, double z_m, double t_s) {
  if (!std::isfinite(x_m) || !std::isfinite(y_m) || !std::isfinite(z_m)) {
    return;
  }
  MutexLock lock(data_mutex_);
  Track& track = tracks_[robot];
  track.kind = kind;
  if (!track.points.empty()) {
    const TrackPoint& last = track.points.back();
    if (std::hypot(x_m - last.x, y_m - last.y, z_m - last.z) <
        options_.track_step_m) {
      return;
    }
  }
  track.points.push_back({static_cast<float>(x_m), static_cast<float>(y_m),
                          static_cast<float>(z_m), t_s});
  if (track.points.size() > options_.max_track_points) {
    // Keep every second point of the older half: the shape stays.
    std::vector<TrackPoint> thinned;
    const size_t half = track.points.size() / 2;
    for (size_t i = 0; i < track.points.size(); ++i) {
      if (i >= half || i % 2 == 0) thinned.push_back(track.points[i]);
    }
    track.points.swap(thinned);
  }
}

Status Site3d::AddGas(const std::string& robot, const std::string& gas,
                      const std::string& unit, double x_m, double y_m,
                      double z_m, double value, double t_s) {
  // Checked before a new gas takes a slot and fixes its unit.
  const double limit = options_.gas.max_abs_coordinate_m;
  if (!std::isfinite(x_m) || !std::isfinite(y_m) || !std::isfinite(z_m) ||
      !std::isfinite(value) || !std::isfinite(t_s) || std::abs(x_m) > limit ||
      std::abs(y_m) > limit || std::abs(z_m) > limit) {
    counters_.gas_refused++;
    return MakeError("bad_reading",
                     "a gas reading's position or value is not finite or is "
                     "off the site");
  }
  MutexLock lock(data_mutex_);
  auto it = gas_maps_.find(gas);
  if (it == gas_maps_.end()) {
    if (gas_maps_.size() >= 16) {
      counters_.gas_refused++;
      return MakeError("too_many_gases", "at most 16 gases are mapped in 3D");
    }
    auto map = mapping::KernelDmv3dMap::Create(options_.gas);
    if (!map) return MakeError(map.error().code, map.error().message);
    it = gas_maps_.emplace(gas, GasMap3d{unit, std::move(*map)}).first;
  }
  GasMap3d& g = it->second;
  if (g.unit != unit) {
    counters_.gas_refused++;
    return MakeError("unit_mismatch",
                     gas + " is mapped in " + g.unit + ", not " + unit);
  }
  if (g.map.size() >= options_.max_gas_readings) {
    counters_.gas_refused++;
    return MakeError("map_full", "the 3D " + gas + " map is full");
  }
  const mapping::GasReading3d reading{x_m, y_m, z_m, value, t_s};
  if (auto st = g.map.Add(reading); !st) {
    counters_.gas_refused++;
    return st;
  }
  gas_points_.push_back({robot, gas, unit, static_cast<float>(x_m),
                         static_cast<float>(y_m), static_cast<float>(z_m),
                         static_cast<float>(value), t_s});
  while (gas_points_.size() > options_.max_gas_points) gas_points_.pop_front();
  counters_.gas_readings++;
  return OkStatus();
}

Voxels3d Site3d::Voxels(size_t max_voxels) const {
  Voxels3d out;
  MutexLock lock(octree_mutex_);
  out.voxels = octree_.OccupiedVoxels(std::min(max_voxels, options_.max_voxels),
                                      &out.truncated);
  out.resolution_m = octree_.resolution_m();
  out.version = octree_.version();
  return out;
}

Result<std::string> Site3d::OctomapBinary() const {
  std::ostringstream out;
  {
    MutexLock lock(octree_mutex_);
    if (octree_.leaf_count() == 0) {
      return MakeError("empty_map", "no depth cloud has been mapped yet");
    }
    if (auto st = octree_.WriteBinary(out); !st) {
      return MakeError(st.error().code, st.error().message);
    }
  }
  return std::move(out).str();
}

Scene3d Site3d::Scene() const {
  Scene3d out;
  {
    MutexLock lock(data_mutex_);
    for (const auto& [robot, track] : tracks_) {
      Scene3d::Track& t = out.tracks[robot];
      t.kind = track.kind;
      t.points.reserve(track.points.size());
      for (const TrackPoint& p : track.points)
        t.points.push_back({p.x, p.y, p.z});
    }
    // Per gas: the readings' positions and values.
    std::map<std::string, Scene3d::GasReadings> by_gas;
    for (const GasPoint& p : gas_points_) {
      auto& entry = by_gas[p.gas];
      entry.gas = p.gas;
      entry.unit = p.unit;
      entry.readings.push_back({p.x, p.y, p.z, p.value});
    }
    for (auto& [name, entry] : by_gas)
      out.gas_readings.push_back(std::move(entry));
    for (const auto& [name, g] : gas_maps_)
      out.gas_maps.push_back({name, g.unit, g.map.size()});
  }
  MutexLock lock(octree_mutex_);
  out.bounds = octree_.bounds();
  out.octomap_version = octree_.version();
  return out;
}

Result<std::shared_ptr<const GasMap3dDrawing>> Site3d::GasMap(
    const std::string& gas, double min_confidence) {
  using Drawing = std::shared_ptr<const GasMap3dDrawing>;
  const auto interval =
      std::chrono::duration<double>(options_.gas_render_interval_s);
  // The last drawing when it will do; shared, so no lock is held while
  // the caller copies or sends it.
  auto cached = [&](std::chrono::steady_clock::time_point now) CANARY_REQUIRES(
                    data_mutex_) -> std::optional<Result<Drawing>> {
    const auto it = gas_maps_.find(gas);
    if (it == gas_maps_.end()) {
      return Result<Drawing>(MakeError("unknown_gas", "no 3D map of " + gas));
    }
    const auto r = renders_.find(gas);
    if (r != renders_.end() && r->second.min_confidence == min_confidence &&
        (r->second.readings == it->second.map.size() ||
         now - r->second.at < interval)) {
      return Result<Drawing>(r->second.drawing);
    }
    return std::nullopt;
  };
  {
    MutexLock lock(data_mutex_);
    if (auto hit = cached(std::chrono::steady_clock::now())) return *hit;
  }
  // One drawing at a time (each may take a second and 100 MB); a request
  // that waited finds the drawing just made.
  MutexLock render_lock(render_mutex_);
  const auto now = std::chrono::steady_clock::now();
  std::optional<mapping::KernelDmv3dMap> copy;
  std::string unit;
  {
    MutexLock lock(data_mutex_);
    if (auto hit = cached(now)) return *hit;
    const auto it = gas_maps_.find(gas);
    // A copy (a memcpy of its blocks and readings) is drawn, not the map:
    // AddGas waits for the copy, not for the drawing.
    copy.emplace(it->second.map);
    unit = it->second.unit;
  }
  auto regions = copy->RenderRegions(1.0, options_.max_gas_render_cells);
  if (!regions) {
    return MakeError(regions.error().code, regions.error().message);
  }
  GasMap3dDrawing out;
  const double floor = copy->BackgroundMean();
  mapping::HotSpotOptions spots;
  std::vector<mapping::GasHotSpot3d> hot_spots;
  double cell_m = 0;
  for (const mapping::GasVoxelRaster& raster : regions->rasters) {
    cell_m = raster.cell_size_m;
    for (int iz = 0; iz < raster.nz; ++iz) {
      for (int iy = 0; iy < raster.ny; ++iy) {
        for (int ix = 0; ix < raster.nx; ++ix) {
          const size_t i =
              (static_cast<size_t>(iz) * raster.ny + iy) * raster.nx + ix;
          if (raster.confidence[i] < min_confidence) continue;
          if (!(raster.mean[i] > floor)) continue;
          const auto c = raster.CellCentre(ix, iy, iz);
          out.cells.push_back(
              {c[0], c[1], c[2], raster.mean[i], raster.confidence[i]});
        }
      }
    }
    const auto found =
        mapping::FindHotSpots3d(raster, spots, &copy->readings());
    hot_spots.insert(hot_spots.end(), found.begin(), found.end());
  }
  // The strongest first, across groups, as many as one raster may give.
  std::sort(hot_spots.begin(), hot_spots.end(),
            [](const auto& a, const auto& b) { return a.value > b.value; });
  if (!hot_spots.empty()) {
    const double top_excess = hot_spots.front().value - floor;
    std::erase_if(hot_spots, [&](const mapping::GasHotSpot3d& h) {
      return h.value - floor < spots.min_relative_excess * top_excess;
    });
  }
  if (hot_spots.size() > static_cast<size_t>(spots.max_count)) {
    hot_spots.resize(static_cast<size_t>(spots.max_count));
  }
  out.gas = gas;
  out.unit = unit;
  out.cell_m = cell_m;
  out.readings = copy->size();
  out.regions = regions->rasters.size();
  out.skipped_regions = regions->skipped_regions;
  out.skipped_readings = regions->skipped_readings;
  out.background_mean = floor;
  out.hot_spots = std::move(hot_spots);
  auto shared = std::make_shared<const GasMap3dDrawing>(std::move(out));
  MutexLock lock(data_mutex_);
  renders_[gas] = GasRender{copy->size(), min_confidence, now, shared};
  return shared;
}

Site3dHealth Site3d::Health() const {
  Site3dHealth h;
  {
    MutexLock lock(octree_mutex_);
    h.octree_leaves = octree_.leaf_count();
    h.octree_bytes = octree_.memory_bytes();
  }
  h.clouds_inserted = counters_.clouds_inserted.load();
  h.clouds_dropped = counters_.clouds_dropped.load();
  h.clouds_refused = counters_.clouds_refused.load();
  h.octree_full = counters_.octree_full.load();
  h.points_inserted = counters_.points_inserted.load();
  h.points_dropped = counters_.points_dropped.load();
  h.last_insert_ms = counters_.last_insert_ms.load();
  h.gas_readings = counters_.gas_readings.load();
  h.gas_refused = counters_.gas_refused.load();
  return h;
}

}  // namespace canary::server
