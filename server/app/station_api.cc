// Station, the HTTP application: every admitted /api/ request's routing
// (server/api/api_gate.h checks access first), and the handlers that read or
// change pipeline state (alarms, commands, gas maps, robots). Becoming handler
// files in server/api (issue 25).
#include <unistd.h>

#include <boost/asio/post.hpp>
#include <boost/beast/http.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>

#include "common/geo/mgrs.h"
#include "common/logging.h"
#include "common/security/token.h"
#include "mapping/features/known_rigs.h"
#include "mapping/grid/map_export.h"
#include "robot-link/protocol/codec.h"
#include "server/api/accounts_api.h"
#include "server/api/alarm_export.h"
#include "server/api/alarm_query.h"
#include "server/api/answer.h"
#include "server/api/api_gate.h"
#include "server/api/export_job.h"
#include "server/api/query_params.h"
#include "server/api/spool_file.h"
#include "server/app/station.h"
#include "server/app/station_internal.h"
#include "server/app/traffic_capture.h"
#include "server/core/wall_clock.h"

namespace canary::server {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using Json = nlohmann::json;
using robot_link::RobotKind;
using station_internal::Sv;
using station_internal::TumTrajectory;

namespace {

constexpr int kMaxPendingAccountCalls = 16;

}  // namespace

std::optional<HttpResponse> Station::CheckFileAccess(
    const HttpRequest& request) {
  return server::CheckFileAccess(request, *auth_, Now());
}

void Station::HandleApi(const HttpRequest& request, const std::string& remote,
                        std::function<void(HttpResponse)> respond) {
  auto admitted = AdmitApiRequest(request, remote, *auth_, tls_, Now());
  if (auto* refusal = std::get_if<HttpResponse>(&admitted)) {
    return respond(std::move(*refusal));
  }
  ApiCall call = std::get<ApiCall>(std::move(admitted));
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  if (IsAccountRoute(call.route->id)) {
    if (pending_account_calls_.fetch_add(1) >= kMaxPendingAccountCalls) {
      pending_account_calls_--;
      auto res = ErrorResponse(http::status::service_unavailable, "busy",
                               "too many logins at once; try again", v, ka);
      res.set(http::field::retry_after, "1");
      return respond(std::move(res));
    }
    net::post(auth_worker_, [this, request, call = std::move(call),
                             respond = std::move(respond)] {
      // Not pending once answered or failed.
      struct Done {
        std::atomic<int>& pending;
        ~Done() { pending--; }
      };
      AnswerOrFail("account handler", request.version(), respond, [&] {
        HttpResponse res;
        {
          Done done{pending_account_calls_};
          res = AnswerAccountCall(*auth_, request, call, Now());
        }
        respond(std::move(res));
      });
    });
    return;
  }
  if (call.route->id == RouteId::kPlanningMap) {
    return respond(PlanningMapResponse(request));  // Immutable: any thread.
  }
  if (call.route->id == RouteId::kRelocalize) {
    net::post(pipeline_, [this, request, call = std::move(call),
                          respond = std::move(respond)] {
      AnswerOrFail("relocalize API", request.version(), respond,
                   [&] { RelocalizeApi(request, call, respond); });
    });
    return;
  }
  if (call.route->id == RouteId::kMap3dVoxels ||
      call.route->id == RouteId::kMap3dOctomap ||
      call.route->id == RouteId::kScene3d ||
      call.route->id == RouteId::kGasMap3d ||
      call.route->id == RouteId::kFeatureMapPly ||
      call.route->id == RouteId::kFeatureMapPcd) {
    return respond(Site3dResponse(request, call));  // Thread-safe.
  }
  if (call.route->id == RouteId::kPlan ||
      call.route->id == RouteId::kRobotGoal ||
      call.route->id == RouteId::kRobotExplore) {
    net::post(pipeline_, [this, request, call = std::move(call),
                          respond = std::move(respond)] {
      AnswerOrFail("mission API", request.version(), respond,
                   [&] { missions_api_->Handle(request, call, respond); });
    });
    return;
  }
  if (call.route->id == RouteId::kReadingsExport) {
    net::post(pipeline_, [this, request, respond = std::move(respond)] {
      AnswerOrFail("readings export", request.version(), respond, [&] {
        sensors_api_->StartReadingsExport(request, respond);
      });
    });
    return;
  }
  if (call.route->id == RouteId::kAlarmsExport) {
    net::post(pipeline_, [this, request, respond = std::move(respond)] {
      AnswerOrFail("alarm export", request.version(), respond,
                   [&] { alarms_api_->StartExport(request, respond); });
    });
    return;
  }
  // The database and state live on the pipeline thread; answer from there.
  net::post(pipeline_, [this, request, call = std::move(call),
                        respond = std::move(respond)] {
    AnswerOrFail("API handler", request.version(), respond,
                 [&] { respond(PipelineApi(request, call)); });
  });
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

HttpResponse Station::PipelineApi(const HttpRequest& request,
                                  const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string target(request.target());
  const auto q = target.find('?');
  const std::string query = q == std::string::npos ? "" : target.substr(q + 1);
  const RouteId route = call.route->id;
  if (route == RouteId::kPostCommand) return commands_api_->Post(request, call);
  if (route == RouteId::kSensors || route == RouteId::kSensorHistory ||
      route == RouteId::kSensorBump || route == RouteId::kSensorCompare) {
    return sensors_api_->Handle(request, call);
  }
  if (route == RouteId::kAcknowledgeAlarm) {
    return alarms_api_->Acknowledge(request, call);
  }
  if (route == RouteId::kAlarmCap) return alarms_api_->Cap(request, call);
  if (route == RouteId::kAlarm) return alarms_api_->WithHistory(request, call);
  if (route == RouteId::kAlarms) return alarms_api_->List(request, call);
  if (route == RouteId::kGasMaps) return gas_maps_api_->List(request);
  if (route == RouteId::kGasMap) return gas_maps_api_->Map(request, call);
  if (route == RouteId::kMissions) return missions_api_->List(request);
  if (route == RouteId::kProvisionRobot) {
    return robots_api_->Provision(request, call);
  }
  if (route == RouteId::kCommands) return commands_api_->List(request);
  if (route == RouteId::kHealth)
    return JsonResponse(http::status::ok, Dump(HealthJson()), v, ka);
  if (route == RouteId::kOccupancyPgm || route == RouteId::kOccupancyYaml) {
    auto image = mapping::RenderMapServerImage(grid_);
    if (!image) {
      return ErrorResponse(image.error().code == "empty_map"
                               ? http::status::not_found
                               : http::status::unprocessable_entity,
                           image.error().code, image.error().message, v, ka);
    }
    std::ostringstream out;
    if (route == RouteId::kOccupancyPgm) {
      mapping::WritePgm(*image, out);
      return DownloadResponse("image/x-portable-graymap", std::move(out).str(),
                              "occupancy.pgm", v, ka);
    }
    mapping::WriteMapServerYaml(*image, "occupancy.pgm", out);
    return DownloadResponse("application/yaml", std::move(out).str(),
                            "occupancy.yaml", v, ka);
  }
  if (route == RouteId::kTrajectoryTum) {
    const RobotState* robot = robots_.Find(call.params[0]);
    if (robot == nullptr) {
      return ErrorResponse(http::status::not_found, "unknown_robot",
                           "no robot " + call.params[0], v, ka);
    }
    if (robot->slam_trajectory.empty()) {
      return ErrorResponse(
          http::status::not_found, "no_trajectory",
          "robot " + call.params[0] + " has no SLAM trajectory yet", v, ka);
    }
    return DownloadResponse("text/plain; charset=utf-8",
                            TumTrajectory(robot->slam_trajectory),
                            call.params[0] + "-trajectory.tum", v, ka);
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
