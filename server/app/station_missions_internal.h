// What the mission control files share (station_missions.cc and
// station_mission_api.cc): their limits and small helpers. Internal to
// server/app; not an interface.
#ifndef CANARY_SERVER_APP_STATION_MISSIONS_INTERNAL_H_
#define CANARY_SERVER_APP_STATION_MISSIONS_INTERNAL_H_

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <nlohmann/json.hpp>
#include <vector>

#include "common/result.h"
#include "common/rounding.h"
#include "mapping/planning/path_planner.h"
#include "server/core/mission.h"
#include "server/workers/planning_worker.h"

namespace canary::server::mission_internal {

using Json = nlohmann::json;
using mapping::Point2D;

constexpr std::size_t kMaxPlans = 64;
constexpr std::size_t kMaxFollowPathPoints = 1000;  // robot-link 7.1.
// A start or goal closer to a wall than the planner's clearance moves to
// the nearest cell the robot may stand on, this far at most.
constexpr double kMaxStartSnapM = 1.0;
constexpr double kMaxGoalSnapM = 0.6;
// Explore: a frontier goal this close to the robot is reached (one near a
// goal given up on is skipped: kFailedGoalRadiusM, core/mission.h).
constexpr double kReachedGoalRadiusM = 0.75;
// The current frontier goal still counts while a frontier lies this close.
constexpr double kGoalStillFrontierM = 2.0;
// Explore steps in a row that found frontiers but reached none, before
// the area counts as explored as far as it can be.
constexpr int kMaxIdleExploreSteps = 5;
// Extra room asked for after refused routes, and how long a mission waits
// for a new map before it gives up.
constexpr double kMaxExtraMarginM = 0.3;
constexpr auto kMaxWaitForMap = std::chrono::seconds(30);
// Watchdogs: a planning job that never answers, a robot whose link is
// down, a robot that makes no progress along its route; and how often a
// goal mission replans in all (new maps blocking its route included).
constexpr auto kMaxPlanningJob = std::chrono::seconds(30);
constexpr auto kMaxDisconnected = std::chrono::seconds(30);
constexpr auto kMaxNoProgress = std::chrono::seconds(60);
constexpr int kMaxReplansPerMission = 20;
// Driven this far along an accepted route, a mission's run of refused or
// failed routes is over.
constexpr double kProgressEndsFailureRunM = 1.0;

inline Json XyJson(const Point2D& p) {
  return {{"x_m", RoundToPlaces(p.x_m, 3)}, {"y_m", RoundToPlaces(p.y_m, 3)}};
}
inline Json PathJson(const std::vector<Point2D>& points) {
  Json a = Json::array();
  for (const auto& p : points)
    a.push_back({RoundToPlaces(p.x_m, 3), RoundToPlaces(p.y_m, 3)});
  return a;
}
inline std::string_view ShapeKindName(mapping::ObjectShape::Kind k) {
  switch (k) {
    case mapping::ObjectShape::Kind::kEllipse:
      return "ellipse";
    case mapping::ObjectShape::Kind::kSegment:
      return "segment";
    case mapping::ObjectShape::Kind::kBox:
      return "box";
    case mapping::ObjectShape::Kind::kPoint:
      return "point";
  }
  return "point";
}
inline Json ShapeJson(const mapping::ObjectShape& s) {
  return {{"kind", ShapeKindName(s.kind)},
          {"centre_x_m", RoundToPlaces(s.centre_x_m, 3)},
          {"centre_y_m", RoundToPlaces(s.centre_y_m, 3)},
          {"half_length_m", RoundToPlaces(s.half_length_m, 3)},
          {"half_width_m", RoundToPlaces(s.half_width_m, 3)},
          {"angle_rad", std::round(s.angle_rad * 1e4) / 1e4}};
}

// A {"x_m": X, "y_m": Y} object (both finite, |v| <= 1e5), or an error
// naming 'field'.
inline std::optional<Point2D> ParseXy(const Json& j, const std::string& field,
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
inline std::optional<GasAvoidanceRequest> ParseGasAvoidance(
    const Json& spec, std::string* error) {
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

// As the API shows it: what was asked.
inline Json GasAvoidanceJson(const GasAvoidanceRequest& r) {
  Json j = {{"gas", r.gas}, {"above", r.above}};
  if (r.sigmas) j["sigmas"] = *r.sigmas;
  return j;
}

// A plan from where the robot is: a start or goal just inside the
// planner's clearance of a wall moves to the nearest good cell (the
// robot drives the short way there), so a robot parked by a wall can
// still be sent somewhere. Runs on the planning worker.
struct PlanAttempt {
  Result<mapping::PlanOutcome> outcome =
      MakeError("no_map", "the site map is not ready for planning yet");
  double start_moved_m = 0, goal_moved_m = 0;
};
inline PlanAttempt PlanFromRobot(const mapping::PathPlanner& planner,
                                 const mapping::PlanningMap& map, Point2D start,
                                 Point2D goal,
                                 const mapping::GasAvoidance* avoid,
                                 double extra_margin_m,
                                 const std::function<bool()>& cancel) {
  PlanAttempt out;
  mapping::GridPlannerOptions grid = map.options.planner.grid;
  grid.margin_m += extra_margin_m;
  mapping::PlanQuery q{start, goal, avoid, extra_margin_m};
  // Snapped where the plan may go: out of the gas too, if it must be.
  mapping::ClearanceRaster gassy;
  if (avoid) gassy = mapping::ForbidGas(map.raster, *avoid);
  const mapping::ClearanceRaster& allowed = avoid ? gassy : map.raster;
  if (auto s = mapping::NearestPassable(allowed, start, kMaxStartSnapM, grid)) {
    q.start = *s;
  }
  if (auto g = mapping::NearestPassable(allowed, goal, kMaxGoalSnapM, grid)) {
    q.goal = *g;
  }
  out.start_moved_m = Distance(start, q.start);
  out.goal_moved_m = Distance(goal, q.goal);
  out.outcome = planner.Plan(map, q, cancel);
  if (out.outcome && out.start_moved_m > 0) {
    // Drive from where the robot really is; the clearance reported is the
    // whole route's, that first short leg included.
    std::vector<Point2D> pts = std::move(out.outcome->path.points);
    pts.insert(pts.begin(), start);
    const int64_t expansions = out.outcome->path.expansions;
    out.outcome->path = mapping::MeasuredPath(map.raster, std::move(pts));
    out.outcome->path.expansions = expansions;
  }
  return out;
}

// Whether the legs from path[from] on still leave the robot room (its
// radius; the margin is for planning, not for giving up a route).
inline bool RouteStillClear(const mapping::PlanningMap& map,
                            const std::vector<Point2D>& path,
                            std::size_t from) {
  mapping::GridPlannerOptions o = map.options.planner.grid;
  o.margin_m = 0;
  for (std::size_t i = std::max<std::size_t>(from, 1); i < path.size(); ++i) {
    if (!mapping::SegmentIsClear(map.raster, path[i - 1], path[i], o)) {
      return false;
    }
  }
  return true;
}

}  // namespace canary::server::mission_internal

#endif  // CANARY_SERVER_APP_STATION_MISSIONS_INTERNAL_H_
