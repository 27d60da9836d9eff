// What mission control plans on: one version of the site map turned into
// a clearance raster, its objects (clusters with their shapes) and the
// waypoint graph, built once per map version; and a small planner
// interface with two implementations picked by name ("ellipse": the
// papers' waypoint planner, ellipse_planner.h; "grid": A* on the raster,
// grid_planner.h, the yardstick). Gas-aware queries forbid the cells where
// a gas map says the concentration may be above a level, and plan around
// them. Frames: the site frame, metres.
#ifndef CANARY_MAPPING_PLANNING_PATH_PLANNER_H_
#define CANARY_MAPPING_PLANNING_PATH_PLANNER_H_

#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "common/result.h"
#include "mapping/clustering/object_map.h"
#include "mapping/gas/kernel_dmv.h"
#include "mapping/grid/occupancy_grid.h"
#include "mapping/planning/ellipse_planner.h"
#include "mapping/planning/grid_planner.h"

namespace canary::mapping {

struct PlanningMapOptions {
  EllipsePlannerOptions planner;  // Robot radius, margin, waypoints.
  ObjectMapOptions objects;
  double occupied_probability = 0.65;  // A cell above this is an obstacle.
  // FillBeamGaps up to this many cells (0: off).
  int fill_beam_gaps_cells = 4;
};

// Immutable once built: shared between the planner thread and readers.
struct PlanningMap {
  uint64_t version = 0;  // The caller's map version.
  ClearanceRaster raster;
  std::vector<MapObject> objects;
  std::vector<ObjectShape> shapes;  // Every object's parts, in order.
  WaypointGraph graph;
  PlanningMapOptions options;
  // Per object, against the map built before this one (CompareObjects):
  // what moved or is new (a dynamic obstacle, or a wall seen for the first
  // time). Empty for the first map.
  std::vector<ObjectChange> changes;
};

// Objects, raster and graph of 'grid'. Errors: "cancelled" (asked
// between stages and inside them), and those of FindObjects. Cost: the
// object stage (about 1 s on a 60 m x 60 m SLAM map, docs/BENCHMARKS.md)
// plus BuildWaypointGraph.
Result<PlanningMap> BuildPlanningMap(const OccupancyGrid& grid,
                                     uint64_t version,
                                     const PlanningMapOptions& options = {},
                                     const std::function<bool()>& cancel = {});

// Cells to keep out of, because of gas: where mean + sigmas x standard
// deviation of 'gas' is above 'level' (in the gas map's unit). A cell the
// gas map does not cover is allowed.
struct GasAvoidance {
  GasMapRaster gas;
  double level = 0;
  double sigmas = 1.0;
};

// A copy of 'raster' whose cells above the gas level are impassable
// (clearance 0, as if occupied; their neighbours keep their clearance:
// gas is no wall). Also returns how many cells it forbade. Cost O(cells).
ClearanceRaster ForbidGas(const ClearanceRaster& raster,
                          const GasAvoidance& avoid,
                          int64_t* forbidden = nullptr);

// 'graph' without the nodes and edges 'raster' no longer allows (node
// indices kept; a dropped node keeps no edges). Cost: a clearance walk per
// edge.
WaypointGraph RestrictGraph(const WaypointGraph& graph,
                            const ClearanceRaster& raster,
                            const GridPlannerOptions& options);

struct PlanQuery {
  Point2D start, goal;
  const GasAvoidance* avoid = nullptr;  // Null: gas does not matter.
  // More room than the map's margin (e.g. after a robot refused a route
  // as too close to a wall the map has slightly wrong).
  double extra_margin_m = 0;
};

struct PlanOutcome {
  PlannedPath path;
  std::vector<int> route;        // Waypoint-graph nodes used ("ellipse").
  std::vector<int> shapes_used;  // Shapes whose waypoints the route uses.
  int64_t gas_cells_forbidden = 0;
};

// The planner interface (navigation2-style: small, picked by name).
class PathPlanner {
 public:
  virtual ~PathPlanner() = default;
  virtual std::string_view name() const = 0;
  // A path on 'map' (errors as PlanOnGrid: "start_blocked",
  // "goal_blocked", "no_path", "cancelled", "bad_argument"). Thread-safe:
  // the map is only read.
  virtual Result<PlanOutcome> Plan(
      const PlanningMap& map, const PlanQuery& query,
      const std::function<bool()>& cancel) const = 0;
};

// "ellipse" or "grid"; error "unknown_planner" naming the choices.
Result<std::unique_ptr<PathPlanner>> MakePathPlanner(std::string_view name);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_PLANNING_PATH_PLANNER_H_
