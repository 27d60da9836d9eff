#include "server/api/commands_api.h"

#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>

#include "robot-link/protocol/codec.h"
#include "server/api/query_params.h"
#include "server/views/json_views.h"

namespace canary::server {

namespace http = boost::beast::http;
using Json = nlohmann::json;

HttpResponse CommandsApi::List(const HttpRequest& request) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string query = QueryOf(request);
  bool bad = false;
  const int64_t limit = QueryInt(query, "limit", &bad).value_or(100);
  const std::string robot = QueryString(query, "robot");
  if (bad || limit < 1 || limit > 1000 ||
      (!robot.empty() && !robot_link::IsValidRobotId(robot))) {
    return ErrorResponse(http::status::bad_request, "bad_parameter",
                         "limit must be 1..1000 and robot a robot id", v, ka);
  }
  auto list = deps_.store->ListCommands(robot, limit);
  if (!list) {
    deps_.health->Failed(list.error().message);
    return ErrorResponse(http::status::service_unavailable, "storage_error",
                         list.error().message, v, ka);
  }
  Json arr = Json::array();
  for (const auto& c : *list) arr.push_back(CommandJson(c));
  return JsonResponse(http::status::ok, Dump({{"commands", std::move(arr)}}), v,
                      ka);
}

HttpResponse CommandsApi::Post(const HttpRequest& request,
                               const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string& robot_id = call.params.at(0);
  if (!robot_link::IsValidRobotId(robot_id) || !deps_.known(robot_id)) {
    return ErrorResponse(http::status::not_found, "unknown_robot",
                         "no robot '" + robot_id + "' has connected", v, ka);
  }
  const Json body = Json::parse(request.body(), nullptr, false);
  if (body.is_discarded() || !body.is_object() || !body.contains("command") ||
      !body["command"].is_string()) {
    return ErrorResponse(http::status::bad_request, "bad_command",
                         "body must be {\"command\": NAME, \"args\": {...}}", v,
                         ka);
  }
  const std::string name = body["command"].get<std::string>();
  const Json args = body.contains("args") && !body["args"].is_null()
                        ? body["args"]
                        : Json::object();
  auto decoded = robot_link::DecodeCommandArgs(name, Dump(args));
  if (!decoded) {
    return ErrorResponse(http::status::bad_request, decoded.error().code,
                         decoded.error().message, v, ka);
  }
  auto c = deps_.issue(robot_id, *decoded, call.actor());
  if (!c) {
    const std::string& code = c.error().code;
    return ErrorResponse(code == "robot_not_connected"
                             ? http::status::conflict
                             : http::status::service_unavailable,
                         code, c.error().message, v, ka);
  }
  return JsonResponse(http::status::accepted,
                      Dump({{"command", CommandJson(*c)}}), v, ka);
}

}  // namespace canary::server
