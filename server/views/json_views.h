// JSON renderings of station state for the HTTP API (server/api) and the
// /live feed (server/live, docs/live-protocol.md): the one place the
// server's domain types meet JSON, below both.
#ifndef CANARY_SERVER_VIEWS_JSON_VIEWS_H_
#define CANARY_SERVER_VIEWS_JSON_VIEWS_H_

#include <array>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "common/geo/local_frame.h"
#include "common/time.h"
#include "mapping/grid/occupancy_grid.h"
#include "robot-link/protocol/messages.h"
#include "server/core/gas_sensors.h"
#include "server/core/pose3.h"
#include "server/core/robot_view.h"
#include "server/core/site_frame_service.h"
#include "storage/account_store.h"
#include "storage/station_store.h"

namespace canary::server {

nlohmann::json RobotJson(const RobotView& robot);
// The robot with its gas sensors' panel under "sensors" (/api/robots, the
// live feed's robot frames).
nlohmann::json RobotJson(const RobotView& robot,
                         const std::vector<SensorPanel>& sensors);
nlohmann::json AlarmJson(const storage::AlarmRecord& alarm);
nlohmann::json CommandJson(const storage::CommandRecord& command);
nlohmann::json UserJson(const storage::UserRecord& user, Time now);
nlohmann::json AuditJson(const storage::AuditRecord& entry);
nlohmann::json SiteJson(const geo::SiteOrigin& site);
// The site frame's tie to WGS84 in use: SiteJson, where it came from, and
// the GPS fit's quality when it is fitted.
nlohmann::json SiteFrameJson(const SiteFrameService::View& view);
// [[x, y], ...] to millimetres: trails and trajectories.
nlohmann::json PointsJson(const std::vector<std::array<double, 2>>& points);
// One sensor of a robot's panel (docs/api.md, GET /api/sensors).
nlohmann::json SensorPanelJson(const SensorPanel& sensor);
// A robot's panel: its sensors in order, as a JSON array.
nlohmann::json SensorPanelsJson(const std::vector<SensorPanel>& sensors);

std::string Base64Encode(const std::vector<uint8_t>& bytes);

// 'tiles' frames for the given tiles, at most 'tiles_per_frame' in each.
std::vector<std::string> TileFrames(
    const mapping::OccupancyGrid& grid,
    const std::vector<mapping::TileIndex>& tiles, std::size_t tiles_per_frame);

// Dumps with invalid UTF-8 replaced, so rendering never throws.
std::string Dump(const nlohmann::json& j);

}  // namespace canary::server

#endif  // CANARY_SERVER_VIEWS_JSON_VIEWS_H_
