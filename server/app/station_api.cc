// Station, the HTTP application: every /api/ request to the router
// (server/api/api_router.h: access checked, then each route on the thread
// that owns what it reads), the routes of the station's own state (health,
// the robots, the map downloads), and dashboards whose login ended closed.

#include <boost/beast/http.hpp>

#include "common/logging.h"
#include "server/api/map_downloads.h"
#include "server/app/station.h"
#include "server/core/wall_clock.h"
#include "server/views/json_views.h"

namespace canary::server {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using Json = nlohmann::json;

std::optional<HttpResponse> Station::CheckFileAccess(
    const HttpRequest& request) {
  return router_->CheckFileAccess(request);
}

void Station::HandleApi(const HttpRequest& request, const std::string& remote,
                        std::function<void(HttpResponse)> respond) {
  router_->Handle(request, remote, std::move(respond));
}

void Station::CloseEndedDashboardSessions() {
  const Time now = Now();
  for (const auto& s : live_.Sessions()) {
    if (!auth_->SessionValid(s->principal(), now)) {
      CANARY_LOG(Info) << "dashboard " << s->remote()
                       << ": its login session ended; closing";
      s->Close(websocket::close_code::policy_error, "session ended");
    }
  }
}

HttpResponse Station::StationRoutes(const HttpRequest& request,
                                    const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const RouteId route = call.route->id;
  if (route == RouteId::kHealth)
    return JsonResponse(http::status::ok, Dump(HealthJson()), v, ka);
  if (route == RouteId::kOccupancyPgm || route == RouteId::kOccupancyYaml) {
    return OccupancyDownload(mapping_->grid(), route == RouteId::kOccupancyPgm,
                             request);
  }
  if (route == RouteId::kTrajectoryTum) {
    const RobotState* robot = robots_.Find(call.params[0]);
    return TrajectoryDownload(
        call.params[0], robot ? &robot->slam_trajectory : nullptr, request);
  }
  if (route == RouteId::kRobots) {
    Json arr = Json::array();
    for (const auto& [id, r] : robots_) {
      arr.push_back(RobotJson(r.view, SensorsOf(r)));
    }
    return JsonResponse(http::status::ok, Dump({{"robots", std::move(arr)}}), v,
                        ka);
  }
  return ErrorResponse(http::status::internal_server_error, "internal",
                       "no handler for " + std::string(call.route->pattern), v,
                       ka);
}

}  // namespace canary::server
