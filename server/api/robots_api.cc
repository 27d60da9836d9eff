#include "server/api/robots_api.h"

#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>

#include "common/logging.h"
#include "common/security/token.h"
#include "robot-link/protocol/codec.h"
#include "server/views/json_views.h"

namespace canary::server {

namespace http = boost::beast::http;
using Json = nlohmann::json;

HttpResponse RobotsApi::Provision(const HttpRequest& request,
                                  const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const Json body = Json::parse(request.body(), nullptr, false);
  if (body.is_discarded() || !body.is_object() || !body.contains("id") ||
      !body["id"].is_string()) {
    return ErrorResponse(http::status::bad_request, "bad_request",
                         "body must be {\"id\": ID, \"kind\": ugv|uav} or "
                         "{\"id\": ID, \"rotate\": true}",
                         v, ka);
  }
  const std::string id = body["id"].get<std::string>();
  const bool rotate = body.value("rotate", false) == true;
  std::string kind = body.value("kind", std::string());
  if (!robot_link::IsValidRobotId(id)) {
    return ErrorResponse(http::status::bad_request, "bad_robot_id",
                         "robot ids are 1..32 of [A-Za-z0-9_-]", v, ka);
  }
  if (rotate) {
    auto existing = deps_.store->FindRobot(id);
    if (!existing || !existing->has_value()) {
      return ErrorResponse(http::status::not_found, "not_found",
                           "robot '" + id + "' is unknown", v, ka);
    }
    kind = (*existing)->kind;
  } else if (kind != "ugv" && kind != "uav") {
    return ErrorResponse(http::status::bad_request, "bad_kind",
                         "kind must be ugv or uav", v, ka);
  }
  auto token = security::GenerateToken();
  if (!token) {
    return ErrorResponse(http::status::service_unavailable, "crypto",
                         token.error().message, v, ka);
  }
  const Time now = deps_.clock->Now();
  if (auto s = deps_.store->ProvisionRobot(
          id, kind, security::Sha256Hex(*token), now, rotate);
      !s) {
    deps_.auth->Audit(call.actor(), rotate ? "robot_rotate" : "robot_add", id,
                      "failed", s.error().message, now);
    return ErrorResponse(s.error().code == "exists" ? http::status::conflict
                                                    : http::status::bad_request,
                         s.error().code, s.error().message, v, ka);
  }
  deps_.auth->Audit(call.actor(), rotate ? "robot_rotate" : "robot_add", id,
                    "ok", kind, now);
  CANARY_LOG(Info) << "robot " << id << " (" << kind << ") "
                   << (rotate ? "has a new token" : "provisioned") << " by "
                   << call.actor().name;
  // The token is shown this once; the station keeps only its hash.
  return JsonResponse(rotate ? http::status::ok : http::status::created,
                      Dump({{"id", id}, {"kind", kind}, {"token", *token}}), v,
                      ka);
}

}  // namespace canary::server
