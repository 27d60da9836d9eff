// What the mission control files share (station_missions.cc and
// station_mission_api.cc): missions, plans and routes as JSON, and the
// API's fields parsed. Internal to server/app; not an interface.
#ifndef CANARY_SERVER_APP_STATION_MISSIONS_INTERNAL_H_
#define CANARY_SERVER_APP_STATION_MISSIONS_INTERNAL_H_

#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/rounding.h"
#include "mapping/planning/path_planner.h"
#include "server/core/mission.h"

namespace canary::server::mission_internal {

using Json = nlohmann::json;
using mapping::Point2D;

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

}  // namespace canary::server::mission_internal

#endif  // CANARY_SERVER_APP_STATION_MISSIONS_INTERNAL_H_
