#include "server/views/mission_views.h"

#include <array>
#include <cmath>
#include <string>

#include "common/rounding.h"
#include "common/time.h"

namespace canary::server {

using Json = nlohmann::json;
using mapping::Point2D;

Json XyJson(const Point2D& p) {
  return {{"x_m", RoundToPlaces(p.x_m, 3)}, {"y_m", RoundToPlaces(p.y_m, 3)}};
}
Json PathJson(const std::vector<Point2D>& points) {
  Json a = Json::array();
  for (const auto& p : points)
    a.push_back({RoundToPlaces(p.x_m, 3), RoundToPlaces(p.y_m, 3)});
  return a;
}
std::string_view ShapeKindName(mapping::ObjectShape::Kind k) {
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
Json ShapeJson(const mapping::ObjectShape& s) {
  return {{"kind", ShapeKindName(s.kind)},
          {"centre_x_m", RoundToPlaces(s.centre_x_m, 3)},
          {"centre_y_m", RoundToPlaces(s.centre_y_m, 3)},
          {"half_length_m", RoundToPlaces(s.half_length_m, 3)},
          {"half_width_m", RoundToPlaces(s.half_width_m, 3)},
          {"angle_rad", std::round(s.angle_rad * 1e4) / 1e4}};
}

// As the API shows it: what was asked.
Json GasAvoidanceJson(const GasAvoidanceRequest& r) {
  Json j = {{"gas", r.gas}, {"above", r.above}};
  if (r.sigmas) j["sigmas"] = *r.sigmas;
  return j;
}

Json MissionJson(const Mission& m) {
  Json bounds = nullptr;
  if (m.bounds) {
    bounds = {{"min_x_m", m.bounds->min_x_m},
              {"min_y_m", m.bounds->min_y_m},
              {"max_x_m", m.bounds->max_x_m},
              {"max_y_m", m.bounds->max_y_m}};
  }
  return {{"robot", m.robot},
          {"mode", MissionModeName(m.mode)},
          {"state", MissionStateName(m.state)},
          {"message", m.message},
          {"planner", m.planner},
          {"goal", m.goal ? XyJson(*m.goal) : Json(nullptr)},
          {"path", PathJson(m.path)},
          {"length_m", RoundToPlaces(m.length_m, 3)},
          {"remaining_m", RoundToPlaces(m.remaining_m, 3)},
          {"progress_pct", std::round(m.progress_pct * 10) / 10},
          {"eta_s", m.eta_s ? Json(std::round(*m.eta_s)) : Json(nullptr)},
          {"command_id", m.command_id ? Json(m.command_id) : Json(nullptr)},
          {"replans", m.replans},
          {"goals_reached", m.goals_reached},
          {"frontiers", m.frontiers ? Json(*m.frontiers) : Json(nullptr)},
          {"bounds", bounds},
          {"avoid_gas",
           [&] {
             if (!m.avoid_gas) return Json(nullptr);
             Json j = GasAvoidanceJson(*m.avoid_gas);
             if (m.avoid_gas_cells_forbidden)
               j["cells_forbidden"] = *m.avoid_gas_cells_forbidden;
             return j;
           }()},
          {"started_by", m.started_by},
          {"started", FormatIso8601(m.started)},
          {"updated", FormatIso8601(m.updated)}};
}

Json PlanJson(const StoredPlan& plan, double default_speed_mps,
              double plan_lifetime_s) {
  const auto& path = plan.outcome.path;
  Json avoid = nullptr;
  if (plan.avoid_gas) {
    avoid = GasAvoidanceJson(*plan.avoid_gas);
    avoid["cells_forbidden"] = plan.outcome.gas_cells_forbidden;
  }
  Json shapes = Json::array();
  for (const auto& s : plan.shapes_used) shapes.push_back(ShapeJson(s));
  return {{"id", plan.id},
          {"robot", plan.robot},
          {"planner", plan.planner},
          {"start", XyJson(plan.start)},
          {"goal", XyJson(plan.goal)},
          {"path", PathJson(path.points)},
          {"length_m", RoundToPlaces(path.length_m, 3)},
          {"min_clearance_m", RoundToPlaces(path.min_clearance_m, 3)},
          {"eta_s", std::round(path.length_m / default_speed_mps)},
          {"waypoints_used", plan.outcome.route.size()},
          {"shapes_used", shapes},
          {"start_moved_m", RoundToPlaces(plan.start_moved_m, 3)},
          {"goal_moved_m", RoundToPlaces(plan.goal_moved_m, 3)},
          {"avoid_gas", avoid},
          {"map_version", plan.map_version},
          {"expires_in_s", plan_lifetime_s}};
}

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

}  // namespace canary::server
