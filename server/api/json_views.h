// JSON renderings of station state for the HTTP API and the /live feed
// (docs/live-protocol.md). The only place the server's domain types meet JSON.
#ifndef CANARY_SERVER_API_JSON_VIEWS_H_
#define CANARY_SERVER_API_JSON_VIEWS_H_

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
#include "storage/account_store.h"
#include "storage/station_store.h"

namespace canary::server {

struct GasLatest {
  double value = 0;
  std::string unit;
  Time stamp{};
  std::string flags;  // Its sensor's (mapping::FormatSensorFlags).
};

// What the station knows about one robot, as shown to operators.
struct RobotView {
  std::string id;
  robot_link::RobotKind kind = robot_link::RobotKind::kUgv;
  bool connected = false;
  std::optional<Pose3> pose;
  Time last_seen{};  // Station clock.
  std::map<std::string, GasLatest> gas;
  std::optional<robot_link::GpsFix> gps;
  std::optional<double> heading_rad;
  std::optional<robot_link::RobotStatus> status;
  std::optional<robot_link::Imu> imu;
  // Station clock minus robot clock, and the round trip of the sample it
  // came from; unset until the first time reply.
  std::optional<double> clock_offset_s, rtt_s;
  double clock_rate = 0;  // d(offset)/dt: 0 for a clock keeping pace.
  uint64_t stereo_frames = 0, point_clouds = 0;
  uint64_t bulk_bytes = 0;  // Bytes of binary frames accepted.
  uint64_t warnings = 0;    // Robot-side warnings stored.
  uint64_t messages_accepted = 0;
  uint64_t duplicates = 0;  // Resent messages the station already had.
  std::map<std::string, uint64_t> rejected_by_code;  // Error code -> count.
  // The sensors its hello listed, known types or not (a newer robot's
  // sensor is listed, its data refused by name).
  std::vector<robot_link::SensorInfo> declared_sensors;
  // Its laser SLAM, once the filter has processed a scan.
  struct Slam {
    int particles = 0;
    uint64_t processed_scans = 0;
    uint64_t resamplings = 0;
    double neff = 0;  // Effective sample size after the last update.
    // How far the map pose is from the odometry's now.
    double correction_m = 0;
    double correction_rad = 0;
  };
  std::optional<Slam> slam;
};

nlohmann::json RobotJson(const RobotView& robot);
nlohmann::json AlarmJson(const storage::AlarmRecord& alarm);
nlohmann::json CommandJson(const storage::CommandRecord& command);
nlohmann::json UserJson(const storage::UserRecord& user, Time now);
nlohmann::json AuditJson(const storage::AuditRecord& entry);
nlohmann::json SiteJson(const geo::SiteOrigin& site);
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

#endif  // CANARY_SERVER_API_JSON_VIEWS_H_
