#include "server/api/api_router.h"

#include <boost/asio/post.hpp>
#include <boost/beast/http.hpp>
#include <memory>

#include "server/api/accounts_api.h"
#include "server/api/api_gate.h"

namespace canary::server {

namespace net = boost::asio;
namespace http = boost::beast::http;

std::optional<HttpResponse> ApiRouter::CheckFileAccess(
    const HttpRequest& request) const {
  return server::CheckFileAccess(request, *deps_.auth, deps_.clock->Now());
}

void ApiRouter::Post(net::io_context& where, const char* what,
                     const HttpRequest& request, Respond respond, Work work) {
  // The request is copied once, into the job.
  net::post(where, [what, request, respond = std::move(respond),
                    work = std::move(work)] {
    AnswerOrFail(what, request.version(), respond,
                 [&] { work(request, respond); });
  });
}

void ApiRouter::Handle(const HttpRequest& request, const std::string& remote,
                       Respond respond) {
  auto admitted = AdmitApiRequest(request, remote, *deps_.auth, deps_.tls,
                                  deps_.clock->Now());
  if (auto* refusal = std::get_if<HttpResponse>(&admitted)) {
    return respond(std::move(*refusal));
  }
  auto call =
      std::make_shared<const ApiCall>(std::get<ApiCall>(std::move(admitted)));
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const RouteId route = call->route->id;
  const Handlers& h = deps_.handlers;
  if (IsAccountRoute(route)) {
    if (pending_account_calls_.fetch_add(1) >= kMaxPendingAccountCalls) {
      pending_account_calls_--;
      auto res = ErrorResponse(http::status::service_unavailable, "busy",
                               "too many logins at once; try again", v, ka);
      res.set(http::field::retry_after, "1");
      return respond(std::move(res));
    }
    return Post(*deps_.accounts, "account handler", request, std::move(respond),
                [this, call](const HttpRequest& req, const Respond& answer) {
                  // Not pending once answered or failed.
                  struct Done {
                    std::atomic<int>& pending;
                    ~Done() { pending--; }
                  };
                  HttpResponse res;
                  {
                    Done done{pending_account_calls_};
                    res = AnswerAccountCall(*deps_.auth, req, *call,
                                            deps_.clock->Now());
                  }
                  answer(std::move(res));
                });
  }
  switch (route) {
    case RouteId::kPlanningMap:
      if (h.planning_map) return respond(h.planning_map(request));
      break;
    case RouteId::kMap3dVoxels:
    case RouteId::kMap3dOctomap:
    case RouteId::kScene3d:
    case RouteId::kGasMap3d:
    case RouteId::kFeatureMapPly:
    case RouteId::kFeatureMapPcd:
      if (h.site3d) return respond(h.site3d->Get(request, *call));
      break;
    case RouteId::kRelocalize:
      if (!h.site3d) break;
      return Post(*deps_.pipeline, "relocalize API", request,
                  std::move(respond),
                  [site3d = h.site3d, call](const HttpRequest& req,
                                            const Respond& answer) {
                    site3d->Relocalize(req, *call, answer);
                  });
    case RouteId::kPlan:
    case RouteId::kRobotGoal:
    case RouteId::kRobotExplore:
      if (!h.missions) break;
      return Post(*deps_.pipeline, "mission API", request, std::move(respond),
                  [missions = h.missions, call](const HttpRequest& req,
                                                const Respond& answer) {
                    missions->Handle(req, *call, answer);
                  });
    case RouteId::kReadingsExport:
      if (!h.sensors) break;
      return Post(
          *deps_.pipeline, "readings export", request, std::move(respond),
          [sensors = h.sensors](const HttpRequest& req, const Respond& answer) {
            sensors->StartReadingsExport(req, answer);
          });
    case RouteId::kAlarmsExport:
      if (!h.alarms) break;
      return Post(
          *deps_.pipeline, "alarm export", request, std::move(respond),
          [alarms = h.alarms](const HttpRequest& req, const Respond& answer) {
            alarms->StartExport(req, answer);
          });
    default:
      // The database and state live on the pipeline thread; answer there.
      return Post(*deps_.pipeline, "API handler", request, std::move(respond),
                  [this, call](const HttpRequest& req, const Respond& answer) {
                    answer(OnPipeline(req, *call));
                  });
  }
  respond(ErrorResponse(http::status::internal_server_error, "internal",
                        "no handler for " + std::string(call->route->pattern),
                        v, ka));
}

HttpResponse ApiRouter::OnPipeline(const HttpRequest& request,
                                   const ApiCall& call) {
  const Handlers& h = deps_.handlers;
  switch (call.route->id) {
    case RouteId::kPostCommand:
      if (h.commands) return h.commands->Post(request, call);
      break;
    case RouteId::kCommands:
      if (h.commands) return h.commands->List(request);
      break;
    case RouteId::kSensors:
    case RouteId::kSensorHistory:
    case RouteId::kSensorBump:
    case RouteId::kSensorCompare:
      if (h.sensors) return h.sensors->Handle(request, call);
      break;
    case RouteId::kAcknowledgeAlarm:
      if (h.alarms) return h.alarms->Acknowledge(request, call);
      break;
    case RouteId::kAlarmCap:
      if (h.alarms) return h.alarms->Cap(request, call);
      break;
    case RouteId::kAlarm:
      if (h.alarms) return h.alarms->WithHistory(request, call);
      break;
    case RouteId::kAlarms:
      if (h.alarms) return h.alarms->List(request, call);
      break;
    case RouteId::kGasMaps:
      if (h.gas_maps) return h.gas_maps->List(request);
      break;
    case RouteId::kGasMap:
      if (h.gas_maps) return h.gas_maps->Map(request, call);
      break;
    case RouteId::kMissions:
      if (h.missions) return h.missions->List(request);
      break;
    case RouteId::kProvisionRobot:
      if (h.robots) return h.robots->Provision(request, call);
      break;
    default:
      if (h.station) return h.station(request, call);
      break;
  }
  return ErrorResponse(http::status::internal_server_error, "internal",
                       "no handler for " + std::string(call.route->pattern),
                       request.version(), request.keep_alive());
}

}  // namespace canary::server
