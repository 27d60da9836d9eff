#include "server/core/mission.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/rounding.h"

namespace canary::server {

using mapping::Point2D;

double Distance(const Point2D& a, const Point2D& b) {
  return std::hypot(a.x_m - b.x_m, a.y_m - b.y_m);
}

double PathLength(const std::vector<Point2D>& path, std::size_t from) {
  double len = 0;
  for (std::size_t i = from + 1; i < path.size(); ++i)
    len += Distance(path[i - 1], path[i]);
  return len;
}

double DistanceToSegment(const Point2D& p, const Point2D& a, const Point2D& b,
                         double* t_out) {
  const double dx = b.x_m - a.x_m, dy = b.y_m - a.y_m;
  const double l2 = dx * dx + dy * dy;
  double t = l2 > 0 ? ((p.x_m - a.x_m) * dx + (p.y_m - a.y_m) * dy) / l2 : 1;
  t = std::clamp(t, 0.0, 1.0);
  if (t_out) *t_out = t;
  return std::hypot(p.x_m - (a.x_m + t * dx), p.y_m - (a.y_m + t * dy));
}

std::vector<Point2D> RouteFromHere(std::vector<Point2D> route,
                                   const Point2D& here,
                                   const mapping::ClearanceRaster& raster,
                                   const mapping::GridPlannerOptions& grid) {
  if (route.size() < 2 || Distance(here, route[0]) <= kMovedSincePlannedM)
    return route;
  for (std::size_t k = std::min<std::size_t>(2, route.size() - 1); k >= 1;
       --k) {
    if (mapping::SegmentIsClear(raster, here, route[k], grid)) {
      route.erase(route.begin() + 1,
                  route.begin() + static_cast<std::ptrdiff_t>(k));
      route[0] = here;
      break;
    }
  }
  return route;
}

std::vector<std::array<double, 2>> RouteInOdometryFrame(
    const std::vector<Point2D>& route,
    const std::optional<mapping::Pose2D>& odometry_from_site) {
  std::vector<std::array<double, 2>> out;
  out.reserve(route.size());
  for (const auto& p : route) {
    mapping::Pose2D q{p.x_m, p.y_m, 0};
    if (odometry_from_site) q = mapping::Compose(*odometry_from_site, q);
    out.push_back({RoundToPlaces(q.x_m, 3), RoundToPlaces(q.y_m, 3)});
  }
  return out;
}

void CountFailedGoal(Mission& m, const Point2D& goal) {
  bool known = false;
  for (auto& [g, n] : m.failed_goals) {
    if (Distance(g, goal) < kFailedGoalRadiusM) {
      ++n;
      known = true;
    }
  }
  if (!known) RememberGoal(m, goal, 1);
}

void GiveUpGoal(Mission& m, const Point2D& goal, int max_attempts) {
  bool known = false;
  for (auto& [g, n] : m.failed_goals) {
    if (Distance(g, goal) < kFailedGoalRadiusM) {
      n = std::max(n, max_attempts);
      known = true;
    }
  }
  if (!known) RememberGoal(m, goal, max_attempts);
}

void RememberGoal(Mission& m, const Point2D& goal, int count) {
  if (m.failed_goals.size() < kMaxFailedGoals)
    m.failed_goals.push_back({goal, count});
}

std::vector<Point2D> GivenUpGoals(const Mission& m, int max_attempts) {
  std::vector<Point2D> out;
  for (const auto& [g, n] : m.failed_goals) {
    if (n >= max_attempts) out.push_back(g);
  }
  return out;
}

double EtaSpeedMps(const Mission& m, double default_speed_mps) {
  return m.driving_s > 5 && m.driven_m / m.driving_s > 0.05
             ? m.driven_m / m.driving_s
             : default_speed_mps;
}

RouteProgress ProgressAlong(const Mission& m, const Point2D& here,
                            double default_speed_mps) {
  RouteProgress p;
  p.leg = m.path_index;
  double best_d = std::numeric_limits<double>::infinity();
  for (std::size_t i = std::max<std::size_t>(m.path_index, 1);
       i < m.path.size() && i <= m.path_index + 2; ++i) {
    const double d = DistanceToSegment(here, m.path[i - 1], m.path[i], nullptr);
    if (d < best_d - 1e-9) {
      best_d = d;
      p.leg = i;
    }
  }
  p.remaining_m = p.leg < m.path.size() ? Distance(here, m.path[p.leg]) +
                                              PathLength(m.path, p.leg)
                                        : 0;
  p.progress_pct =
      m.length_m > 0
          ? std::clamp(100 * (1 - p.remaining_m / m.length_m), 0.0, 100.0)
          : 0;
  p.eta_s = p.remaining_m / EtaSpeedMps(m, default_speed_mps);
  p.changed = std::abs(p.progress_pct - m.progress_pct) >= 1 || !m.eta_s ||
              std::abs(p.eta_s - *m.eta_s) >= 2;
  return p;
}

}  // namespace canary::server
