// Station, the HTTP application: every admitted /api/ request routed to its
// handler (server/api/api_gate.h checks access first; the handler files are
// server/api/*_api.h) on the thread that owns what it reads: the accounts
// worker, the pipeline, or any thread for what is immutable.

#include <boost/asio/post.hpp>
#include <boost/beast/http.hpp>

#include "common/logging.h"
#include "server/api/accounts_api.h"
#include "server/api/answer.h"
#include "server/api/api_gate.h"
#include "server/api/export_job.h"
#include "server/api/map_downloads.h"
#include "server/app/station.h"
#include "server/app/station_internal.h"
#include "server/core/wall_clock.h"

namespace canary::server {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using Json = nlohmann::json;
using robot_link::RobotKind;
using station_internal::Sv;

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
                   [&] { site3d_api_->Relocalize(request, call, respond); });
    });
    return;
  }
  if (call.route->id == RouteId::kMap3dVoxels ||
      call.route->id == RouteId::kMap3dOctomap ||
      call.route->id == RouteId::kScene3d ||
      call.route->id == RouteId::kGasMap3d ||
      call.route->id == RouteId::kFeatureMapPly ||
      call.route->id == RouteId::kFeatureMapPcd) {
    return respond(site3d_api_->Get(request, call));  // Thread-safe.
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
