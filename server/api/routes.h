// Every HTTP API endpoint and WebSocket of the station, with the access it
// needs. The station dispatches only through this table and checks access
// before any handler runs, so an endpoint cannot be reached without its
// check; the tests walk the same table.
#ifndef CANARY_SERVER_API_ROUTES_H_
#define CANARY_SERVER_API_ROUTES_H_

// Beast 1.74's verb.hpp uses std::ostream without including it.
#include <boost/beast/http/verb.hpp>
#include <optional>
#include <ostream>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "server/auth/roles.h"

namespace canary::server {

enum class RouteId {
  kLogin,
  kLogout,
  kSession,
  kChangeOwnPassword,
  kHealth,
  kRobots,
  kProvisionRobot,
  kAlarms,
  kAlarmsExport,
  kAlarm,
  kAlarmCap,
  kAcknowledgeAlarm,
  kCommands,
  kPostCommand,
  kUsers,
  kCreateUser,
  kChangeUser,
  kAudit,
  kOccupancyPgm,
  kOccupancyYaml,
  kTrajectoryTum,
  kGasMaps,
  kGasMap,
  kPlan,
  kRobotGoal,
  kRobotExplore,
  kMissions,
  kPlanningMap,
  kMap3dVoxels,
  kMap3dOctomap,
  kScene3d,
  kGasMap3d,
  kFeatureMapPly,
  kFeatureMapPcd,
  kRelocalize,
  kSensors,
  kSensorHistory,
  kSensorBump,
  kSensorCompare,
  kReadingsExport,
};

struct ApiRoute {
  RouteId id;
  boost::beast::http::verb method;
  // "/api/robots/{}/commands": each {} matches one non-empty path segment.
  std::string_view pattern;
  Access access;
  std::string_view summary;
};

struct WebSocketRoute {
  std::string_view path;
  // kPublic here means "not by session": robots authenticate with their
  // token in the hello (docs/robot-link.md).
  Access access;
  std::string_view summary;
};

std::span<const ApiRoute> ApiRoutes();
std::span<const WebSocketRoute> WebSocketRoutes();

struct RouteMatch {
  const ApiRoute* route = nullptr;  // Null: no route for this path.
  bool path_known = false;          // Some route has this path (405 if
                                    // 'route' is null).
  std::vector<std::string> params;  // The {} segments, in order.
};

// Finds the route for 'method' and 'path' (no query string).
RouteMatch MatchRoute(boost::beast::http::verb method, std::string_view path);

// Whether a request with 'method' changes state (needs the CSRF token).
bool IsStateChanging(boost::beast::http::verb method);

}  // namespace canary::server

#endif  // CANARY_SERVER_API_ROUTES_H_
