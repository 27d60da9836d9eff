// Mission control's API: /api/plan (a preview to confirm), goals and
// exploration per robot, the missions, the planning map for the dashboard's
// layers. Pipeline thread; planning itself runs on the PlanningWorker.
#include <boost/beast/http.hpp>
#include <cmath>
#include <limits>

#include "common/logging.h"
#include "common/time.h"
#include "robot-link/protocol/codec.h"
#include "server/app/station.h"
#include "server/app/station_missions_internal.h"
#include "server/core/wall_clock.h"

namespace canary::server {

namespace http = boost::beast::http;
using Json = nlohmann::json;
using mapping::Point2D;
using mission_internal::GasAvoidanceJson;
using mission_internal::ParseGasAvoidance;
using mission_internal::ParseXy;
using mission_internal::PathJson;
using mission_internal::ShapeJson;
using mission_internal::XyJson;

Json PlanningMapJsonOf(const mapping::PlanningMap& map, double build_s) {
  Json objects = Json::array();
  for (std::size_t i = 0; i < map.objects.size(); ++i) {
    const auto& o = map.objects[i];
    std::string change = "static";
    double shift_m = 0;
    if (i < map.changes.size()) {
      const auto& c = map.changes[i];
      change = c.kind == mapping::ObjectChange::Kind::kNew     ? "new"
               : c.kind == mapping::ObjectChange::Kind::kMoved ? "moved"
                                                               : "static";
      shift_m = c.shift_m;
    } else if (map.changes.empty()) {
      change = "first";
    }
    Json parts = Json::array();
    for (const auto& p : o.parts) parts.push_back(ShapeJson(p));
    Json points = Json::array();
    for (const auto& p : o.points) {
      points.push_back(
          {std::round(p.x_m * 100) / 100, std::round(p.y_m * 100) / 100});
    }
    objects.push_back({{"shape", ShapeJson(o.shape)},
                       {"parts", std::move(parts)},
                       {"points", std::move(points)},
                       {"change", change},
                       {"shift_m", RoundToPlaces(shift_m, 3)}});
  }
  Json nodes = Json::array(), kinds = Json::array(), edges = Json::array();
  for (std::size_t i = 0; i < map.graph.nodes.size(); ++i) {
    const auto& n = map.graph.nodes[i];
    nodes.push_back(
        {std::round(n.x_m * 100) / 100, std::round(n.y_m * 100) / 100});
    const auto& s = i < map.graph.node_shapes.size()
                        ? map.graph.node_shapes[i]
                        : std::array<int, 2>{-1, -1};
    kinds.push_back(s[0] < 0 ? "ridge" : s[1] < 0 ? "ring" : "passage");
  }
  for (const auto& [a, b] : map.graph.edges) edges.push_back({a, b});
  const auto& g = map.options.planner.grid;
  return {{"version", map.version},
          {"build_s", std::round(build_s * 1000) / 1000},
          {"robot_radius_m", g.robot_radius_m},
          {"margin_m", g.margin_m},
          {"objects", std::move(objects)},
          {"waypoints", std::move(nodes)},
          {"waypoint_kinds", std::move(kinds)},
          {"edges", std::move(edges)}};
}

HttpResponse Station::PlanningMapResponse(const HttpRequest& request) const {
  std::shared_ptr<const std::string> json;
  {
    MutexLock lock(planning_json_mutex_);
    json = planning_json_;
  }
  if (!json) {
    return ErrorResponse(http::status::not_found, "no_planning_map",
                         "the site map is not ready for planning yet",
                         request.version(), request.keep_alive());
  }
  return JsonResponse(http::status::ok, *json, request.version(),
                      request.keep_alive());
}

Result<mapping::GasAvoidance> Station::GasAvoidanceFor(
    const GasAvoidanceRequest& request) const {
  mapping::GasAvoidance a;
  a.level = request.above;
  a.sigmas = request.sigmas.value_or(config_.missions.gas_sigmas);
  // Rendering caches per gas version; the cast is for that cache only.
  auto rendered = const_cast<GasMaps&>(gas_maps_).Render(
      request.gas, std::numeric_limits<double>::quiet_NaN());
  if (!rendered) {
    return MakeError("bad_field", "no gas map for '" + request.gas +
                                      "': " + rendered.error().message);
  }
  a.gas = (*rendered)->raster;
  return a;
}

Json Station::PlanJson(const StoredPlan& plan) const {
  const auto& path = plan.outcome.path;
  Json avoid = nullptr;
  if (plan.avoid_gas) {
    avoid = GasAvoidanceJson(*plan.avoid_gas);
    avoid["cells_forbidden"] = plan.outcome.gas_cells_forbidden;
  }
  Json shapes = Json::array();
  for (const auto& s : plan.shapes_used) shapes.push_back(ShapeJson(s));
  return {
      {"id", plan.id},
      {"robot", plan.robot},
      {"planner", plan.planner},
      {"start", XyJson(plan.start)},
      {"goal", XyJson(plan.goal)},
      {"path", PathJson(path.points)},
      {"length_m", RoundToPlaces(path.length_m, 3)},
      {"min_clearance_m", RoundToPlaces(path.min_clearance_m, 3)},
      {"eta_s", std::round(path.length_m / config_.missions.default_speed_mps)},
      {"waypoints_used", plan.outcome.route.size()},
      {"shapes_used", shapes},
      {"start_moved_m", RoundToPlaces(plan.start_moved_m, 3)},
      {"goal_moved_m", RoundToPlaces(plan.goal_moved_m, 3)},
      {"avoid_gas", avoid},
      {"map_version", plan.map_version},
      {"expires_in_s", config_.missions.plan_lifetime_s}};
}

HttpResponse Station::MissionsList(const HttpRequest& request) const {
  Json list = Json::array();
  for (const auto& [id, m] : missions_->missions())
    list.push_back(MissionJson(m));
  return JsonResponse(http::status::ok, Dump({{"missions", list}}),
                      request.version(), request.keep_alive());
}

void Station::MissionApi(const HttpRequest& request, const ApiCall& call,
                         std::function<void(HttpResponse)> respond) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  auto fail = [&](http::status status, const std::string& code,
                  const std::string& message) {
    missions_->counters().plans_failed++;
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
  auto rit = robots_.find(robot_id);
  if (!robot_link::IsValidRobotId(robot_id) || rit == robots_.end()) {
    return fail(http::status::not_found, "unknown_robot",
                "no robot '" + robot_id + "' has connected");
  }
  RobotState& robot = rit->second;
  const bool confirm = body.contains("confirm") &&
                       body["confirm"].is_boolean() &&
                       body["confirm"].get<bool>();
  if (body.contains("confirm") && !body["confirm"].is_boolean()) {
    return fail(http::status::bad_request, "bad_field",
                "field 'confirm' must be true or false");
  }
  const bool connected = robot.session_id != 0 && !robot.session.expired();
  // A mission that would drive the robot waits for its gas sensors to be
  // trustworthy, when the station is set so (gas_sensors in the config).
  if (route != RouteId::kPlan && confirm) {
    const auto blockers =
        gas_sensors_.MissionBlockers(robot_id, ToUnixSeconds(Now()));
    if (!blockers.empty()) {
      std::string why;
      for (const auto& b : blockers) why += (why.empty() ? "" : "; ") + b;
      return fail(http::status::conflict, "sensor_not_ready",
                  "robot '" + robot_id +
                      "' has gas sensors that cannot be trusted: " + why +
                      " (bump test or calibrate them: canary-calibrate)");
    }
  }
  missions_->ExpirePlans();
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
    std::optional<mapping::AreaBounds> bounds = config_.missions.explore_bounds;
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
    const Mission& m = missions_->StartExplore(robot_id, bounds, by);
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
    auto m =
        missions_->DispatchPlan(body["plan_id"].get<int64_t>(), robot_id, by);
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
  } else if (robot.view.pose) {
    start = Point2D{robot.view.pose->x_m, robot.view.pose->y_m};
  } else {
    return fail(http::status::conflict, "no_position",
                "robot '" + robot_id + "' has not reported a position yet");
  }
  MissionControl::PlanRequest plan;
  plan.robot = robot_id;
  plan.start = *start;
  plan.goal = *goal;
  plan.by = by;
  plan.planner = config_.missions.planner;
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
    auto avoid = GasAvoidanceFor(*plan.avoid_request);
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
  const bool posted = missions_->Plan(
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
          return respond(JsonResponse(http::status::ok,
                                      Dump({{"plan", PlanJson(answer->plan)}}),
                                      v, ka));
        }
        respond(JsonResponse(http::status::accepted,
                             Dump({{"plan", PlanJson(answer->plan)},
                                   {"mission", MissionJson(*answer->mission)}}),
                             v, ka));
      });
  if (!posted) {
    return fail(http::status::service_unavailable, "planner_busy",
                "too many plans waiting; try again");
  }
}

}  // namespace canary::server
