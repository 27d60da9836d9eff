#include "server/views/views_3d.h"

#include <cmath>
#include <vector>

#include "common/rounding.h"

namespace canary::server {

using Json = nlohmann::json;

namespace {

// Positions to the centimetre, values to 1e-3.
double Cm(double v) { return RoundToPlaces(v, 2); }
double Milli(double v) { return RoundToPlaces(v, 3); }

}  // namespace

Json VoxelsJson(const Voxels3d& v) {
  std::vector<double> flat;
  flat.reserve(v.voxels.size() * 5);
  for (const mapping::OccupiedVoxel& x : v.voxels) {
    flat.push_back(Cm(x.centre_m.x()));
    flat.push_back(Cm(x.centre_m.y()));
    flat.push_back(Cm(x.centre_m.z()));
    flat.push_back(Cm(x.size_m));
    flat.push_back(Cm(x.probability));
  }
  return {{"frame", "site"},
          {"resolution_m", v.resolution_m},
          {"version", v.version},
          {"count", v.voxels.size()},
          {"truncated", v.truncated},
          {"fields", {"x_m", "y_m", "z_m", "size_m", "probability"}},
          {"voxels", std::move(flat)}};
}

Json SceneJson(const Scene3d& scene) {
  Json tracks = Json::object();
  for (const auto& [robot, track] : scene.tracks) {
    std::vector<double> flat;
    flat.reserve(track.points.size() * 3);
    for (const auto& p : track.points) {
      flat.push_back(Cm(p[0]));
      flat.push_back(Cm(p[1]));
      flat.push_back(Cm(p[2]));
    }
    tracks[robot] = {{"kind", track.kind}, {"points", std::move(flat)}};
  }
  Json gas = Json::array();
  for (const auto& g : scene.gas_readings) {
    std::vector<double> flat;
    flat.reserve(g.readings.size() * 4);
    for (const auto& r : g.readings)
      flat.insert(flat.end(), {Cm(r[0]), Cm(r[1]), Cm(r[2]), Milli(r[3])});
    gas.push_back({{"gas", g.gas},
                   {"unit", g.unit},
                   {"fields", {"x_m", "y_m", "z_m", "value"}},
                   {"readings", std::move(flat)}});
  }
  Json gases = Json::array();
  for (const auto& g : scene.gas_maps) {
    gases.push_back(
        {{"gas", g.gas}, {"unit", g.unit}, {"readings", g.readings}});
  }
  const auto& b = scene.bounds;
  return {{"frame", "site"},
          {"octomap_version", scene.octomap_version},
          {"bounds",
           {{"min", {Cm(b.min_m.x()), Cm(b.min_m.y()), Cm(b.min_m.z())}},
            {"max", {Cm(b.max_m.x()), Cm(b.max_m.y()), Cm(b.max_m.z())}}}},
          {"tracks", std::move(tracks)},
          {"gas_readings", std::move(gas)},
          {"gas_maps", std::move(gases)}};
}

Json LandmarksJson(const Landmarks3d& landmarks) {
  std::vector<double> flat;
  flat.reserve(landmarks.points.size() * 3);
  for (const auto& p : landmarks.points) {
    for (int k = 0; k < 3; ++k) flat.push_back(Cm(p[k]));
  }
  return {{"count", landmarks.count},
          {"shown", landmarks.points.size()},
          {"frame", "site"},
          {"points", std::move(flat)}};
}

Json GasMap3dJson(const GasMap3dDrawing& d) {
  std::vector<double> flat;
  flat.reserve(d.cells.size() * 5);
  for (const auto& c : d.cells) {
    flat.insert(flat.end(),
                {Cm(c[0]), Cm(c[1]), Cm(c[2]), Milli(c[3]), Cm(c[4])});
  }
  Json hot = Json::array();
  for (const auto& h : d.hot_spots) {
    hot.push_back({{"x_m", Cm(h.x_m)},
                   {"y_m", Cm(h.y_m)},
                   {"z_m", Cm(h.z_m)},
                   {"value", Milli(h.value)},
                   {"confidence", Cm(h.confidence)}});
  }
  return {{"gas", d.gas},
          {"unit", d.unit},
          {"frame", "site"},
          {"cell_m", d.cell_m},
          {"readings", d.readings},
          {"regions", d.regions},
          {"skipped_regions", d.skipped_regions},
          {"skipped_readings", d.skipped_readings},
          {"background_mean", Milli(d.background_mean)},
          {"fields", {"x_m", "y_m", "z_m", "mean", "confidence"}},
          {"cells", std::move(flat)},
          {"hot_spots", std::move(hot)}};
}

Json Site3dHealthJson(const Site3dHealth& h) {
  return {{"clouds_inserted", h.clouds_inserted},
          {"clouds_dropped", h.clouds_dropped},
          {"clouds_refused", h.clouds_refused},
          {"octree_full", h.octree_full},
          {"points_inserted", h.points_inserted},
          {"points_dropped", h.points_dropped},
          {"last_insert_ms", RoundToPlaces(h.last_insert_ms, 1)},
          {"octree_leaves", h.octree_leaves},
          {"octree_bytes", h.octree_bytes},
          {"gas_readings_3d", h.gas_readings},
          {"gas_refused_3d", h.gas_refused}};
}

Json VisionHealthJson(const VisionHealth& h) {
  return {{"frames_received", h.frames_received},
          {"frames_processed", h.frames_processed},
          {"frames_dropped", h.frames_dropped},
          {"frames_refused", h.frames_refused},
          {"keyframes", h.keyframes},
          {"landmarks", h.landmarks},
          {"landmarks_merged", h.landmarks_merged},
          {"last_frame_ms", std::round(h.last_frame_ms)},
          {"last_stereo_points", h.last_stereo_points},
          {"checks", h.checks},
          {"checks_failed", h.checks_failed},
          {"relocalizations", h.relocalizations},
          {"visual_vs_pose_median_m", Milli(h.visual_vs_pose_median_m)},
          {"visual_vs_pose_median_deg",
           RoundToPlaces(h.visual_vs_pose_median_deg, 2)},
          {"visual_vs_pose_checks", h.visual_vs_pose_checks}};
}

}  // namespace canary::server
