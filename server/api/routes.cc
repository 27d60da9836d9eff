#include "server/api/routes.h"

namespace canary::server {
namespace {

using boost::beast::http::verb;

constexpr ApiRoute kApiRoutes[] = {
    {RouteId::kLogin, verb::post, "/api/login", Access::kPublic,
     "log in with name and password; sets the session cookie"},
    {RouteId::kLogout, verb::post, "/api/logout", Access::kViewer,
     "end this session"},
    {RouteId::kSession, verb::get, "/api/session", Access::kViewer,
     "who is logged in, the role and the CSRF token"},
    {RouteId::kChangeOwnPassword, verb::post, "/api/session/password",
     Access::kViewer, "change one's own password"},
    {RouteId::kHealth, verb::get, "/api/health", Access::kViewer,
     "station counters"},
    {RouteId::kRobots, verb::get, "/api/robots", Access::kViewer,
     "robots and their state"},
    {RouteId::kProvisionRobot, verb::post, "/api/robots", Access::kAdmin,
     "provision a robot or rotate its token"},
    {RouteId::kAlarms, verb::get, "/api/alarms", Access::kViewer,
     "alarm history"},
    {RouteId::kAlarmsExport, verb::get, "/api/alarms/export", Access::kViewer,
     "the alarm history as CSV, GeoJSON, KML or CAP 1.2 (same filters)"},
    {RouteId::kAlarm, verb::get, "/api/alarms/{}", Access::kViewer,
     "one alarm with the steps of its life"},
    {RouteId::kAlarmCap, verb::get, "/api/alarms/{}/cap", Access::kViewer,
     "one alarm as a CAP 1.2 alert"},
    {RouteId::kAcknowledgeAlarm, verb::post, "/api/alarms/{}/ack",
     Access::kOperator, "acknowledge an alarm"},
    {RouteId::kCommands, verb::get, "/api/commands", Access::kViewer,
     "commands and their states"},
    {RouteId::kPostCommand, verb::post, "/api/robots/{}/commands",
     Access::kOperator, "dispatch a command to a robot"},
    {RouteId::kUsers, verb::get, "/api/users", Access::kAdmin,
     "operator accounts"},
    {RouteId::kCreateUser, verb::post, "/api/users", Access::kAdmin,
     "create an account"},
    {RouteId::kChangeUser, verb::post, "/api/users/{}", Access::kAdmin,
     "change role, password, disable or unlock an account"},
    {RouteId::kAudit, verb::get, "/api/audit", Access::kAdmin, "the audit log"},
    {RouteId::kOccupancyPgm, verb::get, "/api/maps/occupancy.pgm",
     Access::kViewer, "the site map as a ROS map_server image"},
    {RouteId::kOccupancyYaml, verb::get, "/api/maps/occupancy.yaml",
     Access::kViewer, "the map_server YAML for occupancy.pgm"},
    {RouteId::kTrajectoryTum, verb::get, "/api/robots/{}/trajectory.tum",
     Access::kViewer, "a robot's SLAM trajectory in the TUM text format"},
    {RouteId::kGasMaps, verb::get, "/api/gasmaps", Access::kViewer,
     "the gases mapped so far"},
    {RouteId::kGasMap, verb::get, "/api/gasmaps/{}", Access::kViewer,
     "one gas's distribution map (mean, variance, confidence) and its "
     "suspected sources"},
    {RouteId::kPlan, verb::post, "/api/plan", Access::kOperator,
     "plan a path for a robot (a preview: nothing moves)"},
    {RouteId::kRobotGoal, verb::post, "/api/robots/{}/goal", Access::kOperator,
     "plan to a goal and, confirmed, drive there"},
    {RouteId::kRobotExplore, verb::post, "/api/robots/{}/explore",
     Access::kOperator, "explore: frontier goals until the area is mapped"},
    {RouteId::kMissions, verb::get, "/api/missions", Access::kViewer,
     "each robot's mission: goal, path, progress, ETA"},
    {RouteId::kPlanningMap, verb::get, "/api/planning/map", Access::kViewer,
     "the planner's objects, ellipses and waypoint graph"},
    {RouteId::kMap3dVoxels, verb::get, "/api/map3d/voxels", Access::kViewer,
     "the 3D occupancy map's occupied voxels"},
    {RouteId::kMap3dOctomap, verb::get, "/api/map3d/octomap.bt",
     Access::kViewer, "the 3D occupancy map as an OctoMap .bt file"},
    {RouteId::kScene3d, verb::get, "/api/scene3d", Access::kViewer,
     "3D tracks, gas readings and landmarks for the 3D view"},
    {RouteId::kGasMap3d, verb::get, "/api/gasmaps3d/{}", Access::kViewer,
     "one gas's 3D distribution map and its suspected sources"},
    {RouteId::kFeatureMapPly, verb::get, "/api/featuremap.ply", Access::kViewer,
     "the visual landmarks as a PLY point cloud"},
    {RouteId::kFeatureMapPcd, verb::get, "/api/featuremap.pcd", Access::kViewer,
     "the visual landmarks as a PCL point cloud"},
    {RouteId::kRelocalize, verb::post, "/api/robots/{}/relocalize",
     Access::kOperator,
     "localise a robot's newest stereo frame against the visual map"},
    {RouteId::kSensors, verb::get, "/api/sensors", Access::kViewer,
     "every robot's gas sensors: calibration, bump test, due dates, flags"},
    {RouteId::kSensorHistory, verb::get, "/api/sensors/{}/{}", Access::kViewer,
     "a gas sensor's calibration versions and events"},
    {RouteId::kSensorBump, verb::post, "/api/sensors/{}/{}/bump",
     Access::kOperator, "record a bump test of a robot's gas sensor"},
    {RouteId::kSensorCompare, verb::post, "/api/sensors/{}/{}/compare",
     Access::kOperator,
     "compare a sensor's stored readings with a reference log (CSV body)"},
    {RouteId::kReadingsExport, verb::get, "/api/readings/export",
     Access::kViewer,
     "stored gas readings with raw signal, calibration and flags (CSV or "
     "GeoJSON)"},
};

constexpr WebSocketRoute kWebSocketRoutes[] = {
    {"/live", Access::kViewer, "the dashboard's live feed"},
    {"/robot", Access::kPublic, "robot link (token in the hello)"},
};

// Splits "/a/b/c" into its segments; empty segments are kept so "/a//b"
// cannot match "/a/{}/b" with an empty id.
std::vector<std::string_view> Segments(std::string_view path) {
  std::vector<std::string_view> out;
  if (path.empty() || path[0] != '/') return out;
  std::size_t pos = 1;
  while (true) {
    const auto slash = path.find('/', pos);
    out.push_back(path.substr(pos, slash == std::string_view::npos
                                       ? std::string_view::npos
                                       : slash - pos));
    if (slash == std::string_view::npos) break;
    pos = slash + 1;
  }
  return out;
}

bool Matches(std::string_view pattern, std::string_view path,
             std::vector<std::string>* params) {
  const auto want = Segments(pattern);
  const auto got = Segments(path);
  if (want.size() != got.size() || got.empty()) return false;
  params->clear();
  for (std::size_t i = 0; i < want.size(); ++i) {
    if (want[i] == "{}") {
      if (got[i].empty()) return false;
      params->emplace_back(got[i]);
    } else if (want[i] != got[i]) {
      return false;
    }
  }
  return true;
}

}  // namespace

std::span<const ApiRoute> ApiRoutes() { return kApiRoutes; }
std::span<const WebSocketRoute> WebSocketRoutes() { return kWebSocketRoutes; }

RouteMatch MatchRoute(verb method, std::string_view path) {
  RouteMatch match;
  std::vector<std::string> params;
  for (const auto& route : kApiRoutes) {
    if (!Matches(route.pattern, path, &params)) continue;
    match.path_known = true;
    if (route.method == method) {
      match.route = &route;
      match.params = std::move(params);
      return match;
    }
  }
  return match;
}

bool IsStateChanging(verb method) {
  return method != verb::get && method != verb::head && method != verb::options;
}

}  // namespace canary::server
