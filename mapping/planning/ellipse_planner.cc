#include "mapping/planning/ellipse_planner.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <queue>

namespace canary::mapping {
namespace {

// Points on a shape's outline grown by 'grow' metres.
std::vector<Point2D> Outline(const ObjectShape& s, double grow, int n) {
  std::vector<Point2D> out;
  const double ca = std::cos(s.angle_rad), sa = std::sin(s.angle_rad);
  const double a = s.half_length_m + grow, b = s.half_width_m + grow;
  for (int i = 0; i < n; ++i) {
    const double t = 2 * std::numbers::pi * i / n;
    double u, v;
    if (s.kind == ObjectShape::Kind::kEllipse) {
      u = a * std::cos(t);
      v = b * std::sin(t);
    } else {
      // A box (a segment or a point is a box of width 0, grown): the ray
      // at t to the grown rectangle.
      const double c = std::cos(t), d = std::sin(t);
      const double k = std::min(std::abs(c) > 1e-12 ? a / std::abs(c) : 1e18,
                                std::abs(d) > 1e-12 ? b / std::abs(d) : 1e18);
      u = k * c;
      v = k * d;
    }
    out.push_back(
        {s.centre_x_m + ca * u - sa * v, s.centre_y_m + sa * u + ca * v});
  }
  return out;
}

}  // namespace

namespace {

// f(k) for the raster index of every half cell along a to b (-1 off the
// raster), until f returns false. False if it did.
template <class F>
bool WalkSegment(const ClearanceRaster& r, Point2D a, Point2D b, F&& f) {
  const double len = std::hypot(b.x_m - a.x_m, b.y_m - a.y_m);
  const int steps =
      std::max(1, static_cast<int>(std::ceil(len / (0.5 * r.resolution_m))));
  for (int i = 0; i <= steps; ++i) {
    const double t = static_cast<double>(i) / steps;
    const int64_t k =
        r.Index(static_cast<int64_t>(
                    std::floor((a.x_m + t * (b.x_m - a.x_m)) / r.resolution_m)),
                static_cast<int64_t>(std::floor((a.y_m + t * (b.y_m - a.y_m)) /
                                                r.resolution_m)));
    if (!f(k)) return false;
  }
  return true;
}

}  // namespace

PlannedPath MeasuredPath(const ClearanceRaster& raster,
                         std::vector<Point2D> points) {
  PlannedPath path;
  path.points = std::move(points);
  path.min_clearance_m = std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < path.points.size(); ++i) {
    const Point2D& a = path.points[i - 1];
    const Point2D& b = path.points[i];
    path.length_m += std::hypot(b.x_m - a.x_m, b.y_m - a.y_m);
    WalkSegment(raster, a, b, [&](int64_t c) {
      if (c >= 0) {
        path.min_clearance_m =
            std::min<double>(path.min_clearance_m,
                             raster.clearance_m[static_cast<std::size_t>(c)]);
      }
      return true;
    });
  }
  return path;
}

bool SegmentIsClear(const ClearanceRaster& r, Point2D a, Point2D b,
                    const GridPlannerOptions& options) {
  if (!(r.resolution_m > 0) || r.width == 0) return false;
  const double need = options.robot_radius_m + options.margin_m;
  return WalkSegment(r, a, b, [&](int64_t k) {
    return k >= 0 && r.clearance_m[static_cast<std::size_t>(k)] >= need &&
           (options.unknown_is_passable ||
            r.known_free[static_cast<std::size_t>(k)]);
  });
}

Result<WaypointGraph> BuildWaypointGraph(std::span<const ObjectShape> shapes,
                                         const ClearanceRaster& raster,
                                         const EllipsePlannerOptions& o,
                                         const std::function<bool()>& cancel) {
  const double inflate = o.grid.robot_radius_m + o.grid.margin_m;
  WaypointGraph graph;
  std::vector<Point2D> candidates;
  std::vector<std::array<int, 2>> candidate_shapes;
  // Rings round each shape, and the passages between neighbours.
  std::vector<std::vector<Point2D>> outlines;
  for (const auto& s : shapes) {
    outlines.push_back(Outline(s, inflate, 24));
    for (const auto& p :
         Outline(s, inflate + o.ring_offset_m, std::max(3, o.ring_points))) {
      candidates.push_back(p);
      candidate_shapes.push_back({static_cast<int>(outlines.size()) - 1, -1});
    }
  }
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    if (cancel && cancel()) return MakeError("cancelled", "cancelled");
    for (std::size_t j = i + 1; j < shapes.size(); ++j) {
      // Far apart centres cannot be neighbours: skip the outline pairs.
      const double reach = shapes[i].half_length_m + shapes[j].half_length_m +
                           2 * inflate + o.max_neighbour_gap_m;
      if (std::hypot(shapes[i].centre_x_m - shapes[j].centre_x_m,
                     shapes[i].centre_y_m - shapes[j].centre_y_m) > reach) {
        continue;
      }
      double best = std::numeric_limits<double>::infinity();
      Point2D a{}, b{};
      for (const auto& p : outlines[i]) {
        for (const auto& q : outlines[j]) {
          const double d = std::hypot(p.x_m - q.x_m, p.y_m - q.y_m);
          if (d < best) {
            best = d;
            a = p;
            b = q;
          }
        }
      }
      if (best <= o.max_neighbour_gap_m) {
        candidates.push_back({0.5 * (a.x_m + b.x_m), 0.5 * (a.y_m + b.y_m)});
        candidate_shapes.push_back({static_cast<int>(i), static_cast<int>(j)});
      }
    }
  }
  // Ridge places: per square of ridge_spacing_m, the ridge cell farthest
  // from the walls.
  if (o.ridge_spacing_m > 0 && raster.width > 2 && raster.height > 2) {
    const double need = o.grid.robot_radius_m + o.grid.margin_m;
    std::map<std::pair<int64_t, int64_t>, std::pair<float, int64_t>> best;
    const int64_t w = raster.width;
    for (int64_t y = 1; y + 1 < raster.height; ++y) {
      for (int64_t x = 1; x + 1 < w; ++x) {
        const int64_t k = y * w + x;
        const float c = raster.clearance_m[static_cast<std::size_t>(k)];
        if (c < need || c > 1e8 ||
            !raster.known_free[static_cast<std::size_t>(k)])
          continue;
        auto at = [&](int64_t kk) {
          return raster.clearance_m[static_cast<std::size_t>(kk)];
        };
        // A local maximum along one of the four lines through the cell,
        // strictly above one side: beside a straight wall the cells along
        // it are equal, and equal is no ridge.
        auto peak = [&](int64_t a, int64_t b) {
          return c >= at(a) && c >= at(b) && (c > at(a) || c > at(b));
        };
        const bool ridge = peak(k - 1, k + 1) || peak(k - w, k + w) ||
                           peak(k - w - 1, k + w + 1) ||
                           peak(k - w + 1, k + w - 1);
        if (!ridge) continue;
        const double px = (raster.ix0 + x + 0.5) * raster.resolution_m;
        const double py = (raster.iy0 + y + 0.5) * raster.resolution_m;
        const std::pair<int64_t, int64_t> bin{
            static_cast<int64_t>(std::floor(px / o.ridge_spacing_m)),
            static_cast<int64_t>(std::floor(py / o.ridge_spacing_m))};
        auto [it, added] = best.try_emplace(bin, c, k);
        if (!added && c > it->second.first) it->second = {c, k};
      }
    }
    for (const auto& [bin, place] : best) {
      const int64_t k = place.second;
      candidates.push_back({(raster.ix0 + k % w + 0.5) * raster.resolution_m,
                            (raster.iy0 + k / w + 0.5) * raster.resolution_m});
      candidate_shapes.push_back({-1, -1});
    }
  }
  // Only waypoints the robot may stand on.
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    if (SegmentIsClear(raster, candidates[i], candidates[i], o.grid)) {
      graph.nodes.push_back(candidates[i]);
      graph.node_shapes.push_back(candidate_shapes[i]);
    }
  }
  const int n = static_cast<int>(graph.nodes.size());
  graph.adjacency.assign(static_cast<std::size_t>(n), {});
  // Candidate edges from buckets of max_edge_m: each node against the
  // nodes of its own and the eight neighbouring buckets.
  std::map<std::pair<int64_t, int64_t>, std::vector<int>> buckets;
  auto bucket = [&](const Point2D& p) {
    return std::pair<int64_t, int64_t>{
        static_cast<int64_t>(std::floor(p.x_m / o.max_edge_m)),
        static_cast<int64_t>(std::floor(p.y_m / o.max_edge_m))};
  };
  for (int i = 0; i < n; ++i) buckets[bucket(graph.nodes[i])].push_back(i);
  for (int i = 0; i < n; ++i) {
    if (cancel && cancel()) return MakeError("cancelled", "cancelled");
    const auto& p = graph.nodes[i];
    const auto [bx, by] = bucket(p);
    for (int64_t dy = -1; dy <= 1; ++dy) {
      for (int64_t dx = -1; dx <= 1; ++dx) {
        auto it = buckets.find({bx + dx, by + dy});
        if (it == buckets.end()) continue;
        for (int j : it->second) {
          if (j <= i) continue;
          const auto& q = graph.nodes[j];
          const double d = std::hypot(p.x_m - q.x_m, p.y_m - q.y_m);
          if (d > o.max_edge_m || !SegmentIsClear(raster, p, q, o.grid))
            continue;
          graph.adjacency[i].push_back({j, d});
          graph.adjacency[j].push_back({i, d});
          graph.edges.push_back({i, j});
        }
      }
    }
  }
  return graph;
}

Result<EllipsePlan> PlanOnWaypointGraph(const WaypointGraph& graph,
                                        const ClearanceRaster& raster,
                                        Point2D start, Point2D goal,
                                        const EllipsePlannerOptions& o) {
  // The ends must be where the robot may be, as for the grid planner.
  for (double v : {start.x_m, start.y_m, goal.x_m, goal.y_m}) {
    if (!std::isfinite(v)) return MakeError("bad_argument", "not finite");
  }
  if (raster.resolution_m <= 0 || raster.width == 0) {
    return MakeError("no_path", "no map");
  }
  if (!SegmentIsClear(raster, start, start, o.grid)) {
    return MakeError("start_blocked",
                     "the start is off the map, unknown, or too close to a "
                     "wall");
  }
  if (!SegmentIsClear(raster, goal, goal, o.grid)) {
    return MakeError("goal_blocked",
                     "the goal is off the map, unknown, or too close to a "
                     "wall");
  }
  const int n = static_cast<int>(graph.nodes.size());
  const int s = n, g = n + 1;  // The ends, after the waypoints.
  auto node = [&](int i) {
    return i == s ? start : i == g ? goal : graph.nodes[i];
  };
  std::vector<std::pair<int, double>> from_start, to_goal;
  for (int i = 0; i < n; ++i) {
    for (auto [end, list] : {std::pair{start, &from_start}, {goal, &to_goal}}) {
      const double d = std::hypot(graph.nodes[i].x_m - end.x_m,
                                  graph.nodes[i].y_m - end.y_m);
      if (d <= o.max_edge_m &&
          SegmentIsClear(raster, end, graph.nodes[i], o.grid)) {
        list->push_back({i, d});
      }
    }
  }
  const bool direct = SegmentIsClear(raster, start, goal, o.grid);
  // Dijkstra from the start to the goal.
  std::vector<double> dist(static_cast<std::size_t>(n + 2),
                           std::numeric_limits<double>::infinity());
  std::vector<int> from(static_cast<std::size_t>(n + 2), -1);
  std::vector<double> to_goal_of(static_cast<std::size_t>(n), -1);
  for (const auto& [i, d] : to_goal) to_goal_of[i] = d;
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> open;
  dist[s] = 0;
  open.push({0, s});
  auto relax = [&](int u, int v, double w) {
    if (dist[u] + w < dist[v]) {
      dist[v] = dist[u] + w;
      from[v] = u;
      open.push({dist[v], v});
    }
  };
  while (!open.empty()) {
    const auto [d, u] = open.top();
    open.pop();
    if (d > dist[u]) continue;
    if (u == g) break;
    if (u == s) {
      for (const auto& [v, w] : from_start) relax(u, v, w);
      if (direct) {
        relax(u, g, std::hypot(goal.x_m - start.x_m, goal.y_m - start.y_m));
      }
      continue;
    }
    for (const auto& [v, w] : graph.adjacency[u]) relax(u, v, w);
    if (to_goal_of[u] >= 0) relax(u, g, to_goal_of[u]);
  }
  if (!std::isfinite(dist[g])) {
    return MakeError("no_path", "no route through the waypoints");
  }
  EllipsePlan plan;
  std::vector<int> route;
  for (int v = g; v != -1; v = from[v]) route.push_back(v);
  std::reverse(route.begin(), route.end());
  for (int v : route) {
    if (v < n) plan.route.push_back(v);
  }
  // Shortcuts: from each kept point, the farthest later one in sight.
  std::vector<Point2D> smooth = {node(route.front())};
  for (std::size_t i = 0; i + 1 < route.size();) {
    std::size_t j = route.size() - 1;
    while (j > i + 1 &&
           !SegmentIsClear(raster, node(route[i]), node(route[j]), o.grid)) {
      --j;
    }
    smooth.push_back(node(route[j]));
    i = j;
  }
  plan.path = MeasuredPath(raster, std::move(smooth));
  return plan;
}

PlannedPath ShortcutPath(const ClearanceRaster& raster,
                         std::span<const Point2D> points,
                         const GridPlannerOptions& options) {
  std::vector<Point2D> kept;
  if (!points.empty()) kept.push_back(points.front());
  for (std::size_t i = 0; i + 1 < points.size();) {
    std::size_t j = i + 1;
    while (j + 1 < points.size() &&
           SegmentIsClear(raster, points[i], points[j + 1], options)) {
      ++j;
    }
    kept.push_back(points[j]);
    i = j;
  }
  return MeasuredPath(raster, std::move(kept));
}

Result<EllipsePlan> PlanThroughEllipses(std::span<const ObjectShape> shapes,
                                        const ClearanceRaster& raster,
                                        Point2D start, Point2D goal,
                                        const EllipsePlannerOptions& o,
                                        const std::function<bool()>& cancel) {
  auto graph = BuildWaypointGraph(shapes, raster, o, cancel);
  if (!graph) return Unexpected{graph.error()};
  auto plan = PlanOnWaypointGraph(*graph, raster, start, goal, o);
  if (plan) plan->graph = std::move(*graph);
  return plan;
}

}  // namespace canary::mapping
