// The 3D routes' and /api/health's JSON for what the 3D and vision workers
// hand out as plain values (docs/api.md: /api/map3d/*): rounded to the
// centimetre (values to 1e-3), flat arrays the browser reads as typed
// arrays, the frame named.
#ifndef CANARY_SERVER_VIEWS_VIEWS_3D_H_
#define CANARY_SERVER_VIEWS_VIEWS_3D_H_

#include <nlohmann/json.hpp>

#include "server/workers/site_3d.h"
#include "server/workers/vision_worker.h"

namespace canary::server {

// {frame, resolution_m, version, count, truncated, fields, voxels: [x, y,
// z, size, probability, ...]}.
nlohmann::json VoxelsJson(const Voxels3d& voxels);
// {frame, octomap_version, bounds, tracks, gas_readings, gas_maps}; the
// caller adds "landmarks".
nlohmann::json SceneJson(const Scene3d& scene);
// {count, shown, frame, points: [x, y, z, ...]}.
nlohmann::json LandmarksJson(const Landmarks3d& landmarks);
// {gas, unit, frame, cell_m, readings, regions, skipped_regions,
// skipped_readings, background_mean, fields, cells, hot_spots}.
nlohmann::json GasMap3dJson(const GasMap3dDrawing& drawing);
nlohmann::json Site3dHealthJson(const Site3dHealth& health);
nlohmann::json VisionHealthJson(const VisionHealth& health);

}  // namespace canary::server

#endif  // CANARY_SERVER_VIEWS_VIEWS_3D_H_
