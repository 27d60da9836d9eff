#include "server/api/api_service.h"

#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>

#include "server/api/map_downloads.h"
#include "server/views/json_views.h"

namespace canary::server {

namespace http = boost::beast::http;
using Json = nlohmann::json;

ApiService::ApiService(Deps deps)
    : deps_(std::move(deps)),
      alarms_(AlarmsApi::Deps{&deps_.core->store, &deps_.core->health,
                              &deps_.core->alarms, &deps_.core->gas_alarms,
                              deps_.auth, deps_.clock, &counters_,
                              deps_.pipeline,
                              [this](const storage::AlarmRecord& a) {
                                deps_.display->ShowAlarmAcknowledged(a);
                              }}),
      gas_maps_(GasMapsApi::Deps{&deps_.core->gas_maps, &deps_.core->gas_alarms,
                                 &deps_.core->site_frame, &counters_}),
      sensors_(SensorsApi::Deps{&deps_.core->gas_sensors, &deps_.core->readings,
                                &deps_.core->site_frame, deps_.auth,
                                &deps_.core->health, deps_.clock, &counters_,
                                deps_.pipeline, deps_.sensor_records_changed}),
      commands_(CommandsApi::Deps{
          &deps_.core->store, &deps_.core->health,
          [this](const std::string& id) { return deps_.robots->contains(id); },
          deps_.issue_command}),
      robots_(RobotsApi::Deps{&deps_.core->store, deps_.auth, deps_.clock}),
      missions_(MissionsApi::Deps{deps_.missions, deps_.mission_options,
                                  &deps_.core->gas_sensors, deps_.clock,
                                  [this](const std::string& id) {
                                    return deps_.robots->MissionRobotOf(id);
                                  },
                                  [this](const GasAvoidanceRequest& request) {
                                    return deps_.core->gas_maps.Avoidance(
                                        request,
                                        deps_.mission_options->gas_sigmas);
                                  }}),
      site3d_(Site3dApi::Deps{
          deps_.site3d, deps_.vision, deps_.auth, deps_.clock, deps_.pipeline,
          [this](const std::string& id) { return deps_.robots->contains(id); },
          deps_.apply_visual_pose}),
      router_(ApiRouter::Deps{
          deps_.auth, deps_.clock, deps_.tls, deps_.pipeline, deps_.accounts,
          ApiRouter::Handlers{
              &alarms_, &gas_maps_, &sensors_, &commands_, &robots_, &missions_,
              &site3d_,
              [this](const HttpRequest& request) {
                return planning_map_.Get(request);
              },
              [this](const HttpRequest& request, const ApiCall& call) {
                return StateRoutes(request, call);
              }}}) {}

HttpResponse ApiService::StateRoutes(const HttpRequest& request,
                                     const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  switch (call.route->id) {
    case RouteId::kHealth:
      return JsonResponse(http::status::ok, Dump(deps_.health_json()), v, ka);
    case RouteId::kOccupancyPgm:
    case RouteId::kOccupancyYaml:
      return OccupancyDownload(
          *deps_.grid, call.route->id == RouteId::kOccupancyPgm, request);
    case RouteId::kTrajectoryTum: {
      return TrajectoryDownload(call.params[0],
                                deps_.robots->SlamTrajectory(call.params[0]),
                                request);
    }
    case RouteId::kRobots: {
      const double now_s = ToUnixSeconds(deps_.clock->Now());
      Json arr = Json::array();
      for (const RobotView& r : deps_.robots->Views()) {
        arr.push_back(
            RobotJson(r, deps_.core->gas_sensors.RobotSensors(r.id, now_s)));
      }
      return JsonResponse(http::status::ok, Dump({{"robots", std::move(arr)}}),
                          v, ka);
    }
    default:
      return ErrorResponse(http::status::internal_server_error, "internal",
                           "no handler for " + std::string(call.route->pattern),
                           v, ka);
  }
}

}  // namespace canary::server
