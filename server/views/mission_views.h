// Missions, plans, routes and the planning map as the API and the live feed
// show them (docs/api.md, docs/live-protocol.md): positions to millimetres
// (the planning map's to centimetres), angles to 1e-4 rad.
#ifndef CANARY_SERVER_VIEWS_MISSION_VIEWS_H_
#define CANARY_SERVER_VIEWS_MISSION_VIEWS_H_

#include <nlohmann/json.hpp>
#include <string_view>
#include <vector>

#include "mapping/planning/path_planner.h"
#include "server/core/mission.h"

namespace canary::server {

// {"x_m": X, "y_m": Y}.
nlohmann::json XyJson(const mapping::Point2D& p);
// [[x, y], ...].
nlohmann::json PathJson(const std::vector<mapping::Point2D>& points);
std::string_view ShapeKindName(mapping::ObjectShape::Kind kind);
nlohmann::json ShapeJson(const mapping::ObjectShape& shape);
// The gas a route keeps out of, as asked.
nlohmann::json GasAvoidanceJson(const GasAvoidanceRequest& request);
// A mission (the "mission" frame and GET /api/missions).
nlohmann::json MissionJson(const Mission& mission);
// A plan kept for a confirmation (POST /api/plan): its ETA at
// 'default_speed_mps', kept for 'plan_lifetime_s'.
nlohmann::json PlanJson(const StoredPlan& plan, double default_speed_mps,
                        double plan_lifetime_s);
// The planning map as the dashboard's layers draw it (GET
// /api/planning/map), built in 'build_s'.
nlohmann::json PlanningMapJsonOf(const mapping::PlanningMap& map,
                                 double build_s);

}  // namespace canary::server

#endif  // CANARY_SERVER_VIEWS_MISSION_VIEWS_H_
