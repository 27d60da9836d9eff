#include "mapping/planning/path_planner.h"

#include <algorithm>
#include <cmath>
#include <set>

namespace canary::mapping {

Result<PlanningMap> BuildPlanningMap(const OccupancyGrid& grid,
                                     uint64_t version,
                                     const PlanningMapOptions& options,
                                     const std::function<bool()>& cancel) {
  PlanningMap map;
  map.version = version;
  map.options = options;
  GridPlannerOptions grid_options = options.planner.grid;
  grid_options.occupied_probability = options.occupied_probability;
  map.raster = BuildClearance(grid, grid_options);
  FillBeamGaps(&map.raster, options.fill_beam_gaps_cells);
  if (cancel && cancel()) return MakeError("cancelled", "cancelled");
  const auto occupied = OccupiedCellCentres(grid, options.occupied_probability);
  if (!occupied.empty()) {
    auto objects = FindObjects(occupied, options.objects, cancel);
    if (!objects) return Unexpected{objects.error()};
    map.objects = std::move(objects.value());
  }
  for (const auto& o : map.objects) {
    map.shapes.insert(map.shapes.end(), o.parts.begin(), o.parts.end());
  }
  if (cancel && cancel()) return MakeError("cancelled", "cancelled");
  auto graph =
      BuildWaypointGraph(map.shapes, map.raster, options.planner, cancel);
  if (!graph) return Unexpected{graph.error()};
  map.graph = std::move(graph.value());
  return map;
}

ClearanceRaster ForbidGas(const ClearanceRaster& raster,
                          const GasAvoidance& avoid, int64_t* forbidden) {
  ClearanceRaster out = raster;
  int64_t count = 0;
  const GasMapRaster& g = avoid.gas;
  if (g.cell_size_m > 0 && g.width > 0 && g.height > 0) {
    for (int64_t r = 0; r < out.height; ++r) {
      for (int64_t c = 0; c < out.width; ++c) {
        const auto k = static_cast<std::size_t>(r * out.width + c);
        if (out.clearance_m[k] <= 0) continue;
        const double x = (out.ix0 + c + 0.5) * out.resolution_m;
        const double y = (out.iy0 + r + 0.5) * out.resolution_m;
        const int64_t gk = g.CellIndex(x, y);
        if (gk < 0) continue;
        const auto gi = static_cast<std::size_t>(gk);
        const double upper =
            g.mean[gi] +
            avoid.sigmas * std::sqrt(std::max(0.0, g.variance[gi]));
        if (upper > avoid.level) {
          out.clearance_m[k] = 0;
          ++count;
        }
      }
    }
  }
  if (forbidden) *forbidden = count;
  return out;
}

WaypointGraph RestrictGraph(const WaypointGraph& graph,
                            const ClearanceRaster& raster,
                            const GridPlannerOptions& options) {
  WaypointGraph out;
  out.nodes = graph.nodes;
  out.node_shapes = graph.node_shapes;
  out.adjacency.assign(graph.nodes.size(), {});
  std::vector<uint8_t> ok(graph.nodes.size());
  for (std::size_t i = 0; i < graph.nodes.size(); ++i) {
    ok[i] = SegmentIsClear(raster, graph.nodes[i], graph.nodes[i], options);
  }
  for (const auto& [i, j] : graph.edges) {
    if (!ok[i] || !ok[j] ||
        !SegmentIsClear(raster, graph.nodes[i], graph.nodes[j], options)) {
      continue;
    }
    const double d = std::hypot(graph.nodes[i].x_m - graph.nodes[j].x_m,
                                graph.nodes[i].y_m - graph.nodes[j].y_m);
    out.adjacency[i].push_back({j, d});
    out.adjacency[j].push_back({i, d});
    out.edges.push_back({i, j});
  }
  return out;
}

namespace {

class EllipsePathPlanner final : public PathPlanner {
 public:
  std::string_view name() const override { return "ellipse"; }
  Result<PlanOutcome> Plan(const PlanningMap& map, const PlanQuery& query,
                           const std::function<bool()>& cancel) const override {
    PlanOutcome out;
    EllipsePlannerOptions o = map.options.planner;
    o.grid.margin_m += std::max(0.0, query.extra_margin_m);
    Result<EllipsePlan> plan = MakeError("no_path", "");
    if (query.avoid || query.extra_margin_m > 0) {
      ClearanceRaster gassy;
      if (query.avoid) {
        gassy = ForbidGas(map.raster, *query.avoid, &out.gas_cells_forbidden);
      }
      const ClearanceRaster& raster = query.avoid ? gassy : map.raster;
      if (cancel && cancel()) return MakeError("cancelled", "cancelled");
      const WaypointGraph graph = RestrictGraph(map.graph, raster, o.grid);
      plan = PlanOnWaypointGraph(graph, raster, query.start, query.goal, o);
    } else {
      plan = PlanOnWaypointGraph(map.graph, map.raster, query.start, query.goal,
                                 o);
    }
    if (!plan) return Unexpected{plan.error()};
    out.path = std::move(plan->path);
    out.route = std::move(plan->route);
    std::set<int> used;
    for (int v : out.route) {
      if (v < 0 || static_cast<std::size_t>(v) >= map.graph.node_shapes.size())
        continue;
      for (int s : map.graph.node_shapes[static_cast<std::size_t>(v)]) {
        if (s >= 0) used.insert(s);
      }
    }
    out.shapes_used.assign(used.begin(), used.end());
    return out;
  }
};

class GridPathPlanner final : public PathPlanner {
 public:
  std::string_view name() const override { return "grid"; }
  Result<PlanOutcome> Plan(const PlanningMap& map, const PlanQuery& query,
                           const std::function<bool()>& cancel) const override {
    PlanOutcome out;
    GridPlannerOptions o = map.options.planner.grid;
    o.margin_m += std::max(0.0, query.extra_margin_m);
    ClearanceRaster gassy;
    if (query.avoid) {
      gassy = ForbidGas(map.raster, *query.avoid, &out.gas_cells_forbidden);
    }
    const ClearanceRaster& raster = query.avoid ? gassy : map.raster;
    auto path = PlanOnGrid(raster, query.start, query.goal, o, cancel);
    if (!path) return Unexpected{path.error()};
    // A robot drives straight legs, not 5 cm steps.
    const int64_t expansions = path->expansions;
    out.path = ShortcutPath(raster, path->points, o);
    out.path.expansions = expansions;
    return out;
  }
};

}  // namespace

Result<std::unique_ptr<PathPlanner>> MakePathPlanner(std::string_view name) {
  if (name == "ellipse") {
    return std::unique_ptr<PathPlanner>(std::make_unique<EllipsePathPlanner>());
  }
  if (name == "grid") {
    return std::unique_ptr<PathPlanner>(std::make_unique<GridPathPlanner>());
  }
  return MakeError("unknown_planner", "planner '" + std::string(name) +
                                          "' is not one of: ellipse, grid");
}

}  // namespace canary::mapping
