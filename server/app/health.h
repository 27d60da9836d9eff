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

#include "server/api/alarms_api.h"
#include "server/auth/auth_service.h"
#include "server/core/core_services.h"
#include "server/core/mission_control.h"
#include "server/link/link_registry.h"
#include "server/link/link_service.h"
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
  const CoreServices* core = nullptr;
  const LinkService* link = nullptr;
  const ApiCounters* api = nullptr;
  const MissionControl* missions = nullptr;
  const PlanningWorker* planning = nullptr;
  std::string planner;  // The configured one.
  const SlamWorker* slam = nullptr;
  const AuthService* auth = nullptr;
  const ConnectionLimit* connection_limit = nullptr;
  const HttpCounters* http = nullptr;
  const LinkRegistry* links = nullptr;
  Site3dHealth site3d;
  VisionHealth vision;
  std::size_t live_clients = 0;
  double uptime_s = 0;
  // How often each robot's frame goes to the dashboards now (lower while
  // they cannot keep up).
  double live_robot_hz = 10;
};

nlohmann::json HealthJson(const HealthSources& s);

}  // namespace canary::server

#endif  // CANARY_SERVER_APP_HEALTH_H_
