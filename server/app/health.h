// /api/health (and the live feed's stats frame): the station's counters and
// every service's, in one body (docs/api.md). Built on the pipeline thread
// from what each service reports; the counters are atomics any thread reads.
#ifndef CANARY_SERVER_APP_HEALTH_H_
#define CANARY_SERVER_APP_HEALTH_H_

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mapping/grid/occupancy_grid.h"
#include "server/api/alarms_api.h"
#include "server/auth/auth_service.h"
#include "server/core/alarm_book.h"
#include "server/core/gas_alarms.h"
#include "server/core/gas_pipeline.h"
#include "server/core/gas_sensors.h"
#include "server/core/mission_control.h"
#include "server/core/readings_recorder.h"
#include "server/core/site_frame_service.h"
#include "server/core/storage_health.h"
#include "server/link/robot_link_handler.h"
#include "server/link/robot_motion.h"
#include "server/link/site_mapping.h"
#include "server/net/connection_limit.h"
#include "server/net/http_message.h"
#include "server/workers/planning_worker.h"
#include "server/workers/site_3d.h"
#include "server/workers/slam_worker.h"
#include "server/workers/vision_worker.h"

namespace canary::server {

// The station's own counters on /api/health and the dashboard (the
// link's, the maps' and each service's are theirs); read from any thread.
struct StationCounters {
  std::atomic<uint64_t> live_frames_dropped{0};
};

// Everything /api/health reports, from where it is kept. Null pointers:
// a part the station runs without (SLAM off; no connection limit or HTTP
// counters, as in tests).
struct HealthSources {
  const StationCounters* station = nullptr;
  const RobotLinkHandler::Counters* link = nullptr;
  uint64_t sensor_record_reloads = 0;  // Calibration records reloaded.
  const RobotMotion::Counters* motion = nullptr;
  const SiteMapping::Counters* mapping = nullptr;
  const StorageHealth* storage = nullptr;
  const AlarmBook* alarms = nullptr;
  const GasAlarms* gas_alarms = nullptr;
  const GasPipeline* gas = nullptr;
  const GasSensors* sensors = nullptr;
  const ReadingsRecorder* readings = nullptr;
  const SiteFrameService* site_frame = nullptr;
  const ApiCounters* api = nullptr;
  const MissionControl* missions = nullptr;
  const PlanningWorker* planning = nullptr;
  std::string planner;  // The configured one.
  const SlamWorker* slam = nullptr;
  const mapping::OccupancyGrid* grid = nullptr;
  const AuthService* auth = nullptr;
  const ConnectionLimit* connection_limit = nullptr;
  const HttpCounters* http = nullptr;
  Site3dHealth site3d;
  VisionHealth vision;
  std::vector<std::string> connected_robots;
  std::map<std::string, uint64_t> rejected_by_code;
  std::size_t live_clients = 0;
  double uptime_s = 0;
};

nlohmann::json HealthJson(const HealthSources& s);

}  // namespace canary::server

#endif  // CANARY_SERVER_APP_HEALTH_H_
