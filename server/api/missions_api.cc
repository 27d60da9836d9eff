#include "server/api/missions_api.h"

#include <boost/beast/http.hpp>
#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "robot-link/protocol/codec.h"
#include "server/views/json_views.h"
#include "server/views/mission_views.h"

namespace canary::server {

namespace http = boost::beast::http;
using Json = nlohmann::json;
using mapping::Point2D;

namespace {

// A {"x_m": X, "y_m": Y} object (both finite, |v| <= 1e5), or an error
// naming 'field'.
std::optional<Point2D> ParseXy(const Json& j, const std::string& field,
                               std::string* error) {
  if (!j.is_object() || !j.contains("x_m") || !j.contains("y_m") ||
      !j["x_m"].is_number() || !j["y_m"].is_number()) {
    *error = "field '" + field + "' must be {\"x_m\": number, \"y_m\": number}";
    return std::nullopt;
  }
  const Point2D p{j["x_m"].get<double>(), j["y_m"].get<double>()};
  if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m) || std::abs(p.x_m) > 1e5 ||
      std::abs(p.y_m) > 1e5) {
    *error = "field '" + field + "' must be finite and within 100 km";
    return std::nullopt;
  }
  return p;
}

// The "avoid_gas" field of a plan or goal request: {"gas": NAME, "above":
// LEVEL, "sigmas": N (optional, 0..5)}, or an error naming what is wrong.
std::optional<GasAvoidanceRequest> ParseGasAvoidance(const Json& spec,
                                                     std::string* error) {
  if (!spec.is_object() || !spec.contains("gas") || !spec["gas"].is_string() ||
      !spec.contains("above") || !spec["above"].is_number()) {
    *error =
        "field 'avoid_gas' must be {\"gas\": NAME, \"above\": LEVEL, "
        "\"sigmas\": N (optional)}";
    return std::nullopt;
  }
  GasAvoidanceRequest r;
  r.gas = spec["gas"].get<std::string>();
  r.above = spec["above"].get<double>();
  if (spec.contains("sigmas")) {
    if (!spec["sigmas"].is_number() || spec["sigmas"].get<double>() < 0 ||
        spec["sigmas"].get<double>() > 5) {
      *error = "field 'avoid_gas.sigmas' must be a number 0..5";
      return std::nullopt;
    }
    r.sigmas = spec["sigmas"].get<double>();
  }
  if (!std::isfinite(r.above) || r.above < 0) {
    *error = "field 'avoid_gas.above' must be a finite level >= 0";
    return std::nullopt;
  }
  return r;
}

}  // namespace

HttpResponse MissionsApi::List(const HttpRequest& request) const {
  Json list = Json::array();
  for (const auto& [id, m] : deps_.missions->missions())
    list.push_back(MissionJson(m));
  return JsonResponse(http::status::ok, Dump({{"missions", list}}),
                      request.version(), request.keep_alive());
}

void MissionsApi::Handle(const HttpRequest& request, const ApiCall& call,
                         Respond respond) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  auto fail = [&](http::status status, const std::string& code,
                  const std::string& message) {
    deps_.missions->counters().plans_failed++;
    respond(ErrorResponse(status, code, message, v, ka));
  };
  const Json body = request.body().empty()
                        ? Json::object()
                        : Json::parse(request.body(), nullptr, false);
  if (body.is_discarded() || !body.is_object()) {
    return fail(http::status::bad_request, "bad_json",
                "the body must be a JSON object");
  }
  const RouteId route = call.route->id;
  std::string robot_id;
  if (route == RouteId::kPlan) {
    if (!body.contains("robot") || !body["robot"].is_string()) {
      return fail(http::status::bad_request, "bad_field",
                  "field 'robot' must be a robot id");
    }
    robot_id = body["robot"].get<std::string>();
  } else {
    robot_id = call.params.at(0);
  }
  const std::optional<MissionRobot> robot = robot_link::IsValidRobotId(robot_id)
                                                ? deps_.robot(robot_id)
                                                : std::nullopt;
  if (!robot) {
    return fail(http::status::not_found, "unknown_robot",
                "no robot '" + robot_id + "' has connected");
  }
  const bool confirm = body.contains("confirm") &&
                       body["confirm"].is_boolean() &&
                       body["confirm"].get<bool>();
  if (body.contains("confirm") && !body["confirm"].is_boolean()) {
    return fail(http::status::bad_request, "bad_field",
                "field 'confirm' must be true or false");
  }
  const bool connected = robot->connected;
  // A mission that would drive the robot waits for its gas sensors to be
  // trustworthy, when the station is set so (gas_sensors in the config).
  if (route != RouteId::kPlan && confirm) {
    const auto blockers = deps_.sensors->MissionBlockers(
        robot_id, ToUnixSeconds(deps_.clock->Now()));
    if (!blockers.empty()) {
      std::string why;
      for (const auto& b : blockers) why += (why.empty() ? "" : "; ") + b;
      return fail(http::status::conflict, "sensor_not_ready",
                  "robot '" + robot_id +
                      "' has gas sensors that cannot be trusted: " + why +
                      " (bump test or calibrate them: canary-calibrate)");
    }
  }
  deps_.missions->ExpirePlans();
  const MissionOperator by{call.actor().name, call.actor().remote};

  if (route == RouteId::kRobotExplore) {
    if (!confirm) {
      return fail(http::status::bad_request, "confirm_required",
                  "explore drives the robot on its own: send "
                  "{\"confirm\": true}");
    }
    if (!connected) {
      return fail(http::status::conflict, "robot_not_connected",
                  "robot '" + robot_id + "' is not connected");
    }
    std::optional<mapping::AreaBounds> bounds = deps_.options->explore_bounds;
    if (body.contains("bounds") && !body["bounds"].is_null()) {
      const Json& b = body["bounds"];
      auto num = [&](const char* k) {
        return b.is_object() && b.contains(k) && b[k].is_number()
                   ? std::optional<double>(b[k].get<double>())
                   : std::nullopt;
      };
      const auto x0 = num("min_x_m"), y0 = num("min_y_m"), x1 = num("max_x_m"),
                 y1 = num("max_y_m");
      if (!x0 || !y0 || !x1 || !y1 || !(*x1 > *x0) || !(*y1 > *y0) ||
          std::abs(*x0) > 1e5 || std::abs(*x1) > 1e5 || std::abs(*y0) > 1e5 ||
          std::abs(*y1) > 1e5) {
        return fail(http::status::bad_request, "bad_field",
                    "field 'bounds' must be {min_x_m, min_y_m, max_x_m, "
                    "max_y_m}, max above min");
      }
      bounds = mapping::AreaBounds{*x0, *y0, *x1, *y1};
    }
    const Mission& m = deps_.missions->StartExplore(robot_id, bounds, by);
    return respond(JsonResponse(http::status::accepted,
                                Dump({{"mission", MissionJson(m)}}), v, ka));
  }

  // A goal by a confirmed plan.
  if (route == RouteId::kRobotGoal && body.contains("plan_id")) {
    if (!body["plan_id"].is_number_integer()) {
      return fail(http::status::bad_request, "bad_field",
                  "field 'plan_id' must be an integer");
    }
    if (!confirm) {
      return fail(http::status::bad_request, "confirm_required",
                  "dispatching moves the robot: send {\"plan_id\": N, "
                  "\"confirm\": true}");
    }
    auto m = deps_.missions->DispatchPlan(body["plan_id"].get<int64_t>(),
                                          robot_id, by);
    if (!m) {
      const std::string& code = m.error().code;
      const auto status = code == "unknown_plan" ? http::status::not_found
                          : code == "not_dispatched"
                              ? http::status::service_unavailable
                              : http::status::conflict;
      return fail(status, code, m.error().message);
    }
    return respond(JsonResponse(http::status::accepted,
                                Dump({{"mission", MissionJson(**m)}}), v, ka));
  }

  // A plan: POST /api/plan, or a goal by position (a preview without
  // confirm, dispatched with it).
  std::string error;
  std::optional<Point2D> goal;
  if (route == RouteId::kPlan) {
    goal = body.contains("goal") ? ParseXy(body["goal"], "goal", &error)
                                 : std::nullopt;
    if (!body.contains("goal")) error = "field 'goal' is required";
  } else {
    goal = ParseXy(body, "x_m/y_m", &error);
  }
  if (!goal) return fail(http::status::bad_request, "bad_field", error);
  std::optional<Point2D> start;
  if (route == RouteId::kPlan && body.contains("start") &&
      !body["start"].is_null()) {
    start = ParseXy(body["start"], "start", &error);
    if (!start) return fail(http::status::bad_request, "bad_field", error);
  } else if (robot->pose) {
    start = Point2D{robot->pose->x_m, robot->pose->y_m};
  } else {
    return fail(http::status::conflict, "no_position",
                "robot '" + robot_id + "' has not reported a position yet");
  }
  MissionControl::PlanRequest plan;
  plan.robot = robot_id;
  plan.start = *start;
  plan.goal = *goal;
  plan.by = by;
  plan.planner = deps_.options->planner;
  if (body.contains("planner")) {
    if (!body["planner"].is_string()) {
      return fail(http::status::bad_request, "bad_field",
                  "field 'planner' must be \"ellipse\" or \"grid\"");
    }
    plan.planner = body["planner"].get<std::string>();
  }
  if (auto planner = mapping::MakePathPlanner(plan.planner); !planner) {
    return fail(http::status::bad_request, "bad_field",
                "field 'planner': " + planner.error().message);
  }
  if (body.contains("avoid_gas") && !body["avoid_gas"].is_null()) {
    plan.avoid_request = ParseGasAvoidance(body["avoid_gas"], &error);
    if (!plan.avoid_request)
      return fail(http::status::bad_request, "bad_field", error);
    auto avoid = deps_.gas_avoidance(*plan.avoid_request);
    if (!avoid) {
      return fail(http::status::bad_request, "bad_field",
                  avoid.error().message);
    }
    plan.avoid = std::move(avoid.value());
  }
  plan.dispatch = route == RouteId::kRobotGoal && confirm;
  if (plan.dispatch && !connected) {
    return fail(http::status::conflict, "robot_not_connected",
                "robot '" + robot_id + "' is not connected");
  }
  const bool posted = deps_.missions->Plan(
      std::move(plan),
      [this, respond, v, ka](Result<MissionControl::PlanAnswer> answer) {
        if (!answer) {
          const std::string& code = answer.error().code;
          const auto status =
              code == "no_map"           ? http::status::service_unavailable
              : code == "bad_argument"   ? http::status::bad_request
              : code == "internal"       ? http::status::internal_server_error
              : code == "superseded"     ? http::status::conflict
              : code == "not_dispatched" ? http::status::service_unavailable
                                         : http::status::unprocessable_entity;
          return respond(
              ErrorResponse(status, code, answer.error().message, v, ka));
        }
        if (!answer->mission) {
          return respond(JsonResponse(
              http::status::ok,
              Dump({{"plan",
                     PlanJson(answer->plan, deps_.options->default_speed_mps,
                              deps_.options->plan_lifetime_s)}}),
              v, ka));
        }
        respond(JsonResponse(
            http::status::accepted,
            Dump({{"plan",
                   PlanJson(answer->plan, deps_.options->default_speed_mps,
                            deps_.options->plan_lifetime_s)},
                  {"mission", MissionJson(*answer->mission)}}),
            v, ka));
      });
  if (!posted) {
    return fail(http::status::service_unavailable, "planner_busy",
                "too many plans waiting; try again");
  }
}

}  // namespace canary::server
