// The papers' planner: waypoints from the connections between neighbouring
// obstacle shapes (ellipses, or segments and boxes where an object is no
// ellipse), a graph over them, the shortest route through it.
//
// Waypoints (our construction; the papers only say "waypoints obtained
// after the connection of the neighbour ellipses"): for each pair of
// shapes whose inflated outlines (robot radius plus margin) come within
// max_neighbour_gap_m, the midpoint of their closest approach: the middle
// of the passage between them; and a ring of points just outside each
// inflated outline, so a lone obstacle can be rounded; and, so that rooms
// and open halls have places too, the clearance ridge (cells at least as
// far from the walls as their neighbours on a line through them: a
// Voronoi-like skeleton), one place per ridge_spacing_m square. Edges join
// waypoints up to max_edge_m apart whose straight segment keeps the
// robot's clearance on the grid's clearance raster (grid_planner.h), so a
// shape that fits its object badly can cost length, never safety. Dijkstra
// then finds the shortest route; shortcuts smooth it. The waypoint graph is
// also the site's topological map (places and the passages between them).
// Frames: the site frame, metres.
#ifndef CANARY_MAPPING_PLANNING_ELLIPSE_PLANNER_H_
#define CANARY_MAPPING_PLANNING_ELLIPSE_PLANNER_H_

#include <array>
#include <functional>
#include <span>
#include <vector>

#include "common/result.h"
#include "mapping/clustering/ellipse_fit.h"
#include "mapping/planning/grid_planner.h"

namespace canary::mapping {

struct EllipsePlannerOptions {
  GridPlannerOptions grid;  // Robot radius, margin, what is passable.
  double max_neighbour_gap_m = 6.0;
  double max_edge_m = 8.0;
  int ring_points = 8;
  double ring_offset_m = 0.15;   // Beyond the inflated outline.
  double ridge_spacing_m = 0.5;  // 0: no ridge places.
};

struct WaypointGraph {
  std::vector<Point2D> nodes;
  // Per node, the shapes it comes from: {i, -1} a ring point round shape
  // i, {i, j} the passage between shapes i and j, {-1, -1} a ridge place.
  std::vector<std::array<int, 2>> node_shapes;
  std::vector<std::pair<int, int>> edges;
  std::vector<std::vector<std::pair<int, double>>> adjacency;  // Per node.
};

struct EllipsePlan {
  PlannedPath path;
  WaypointGraph graph;     // Filled by PlanThroughEllipses only.
  std::vector<int> route;  // Graph nodes the route passes, start to goal.
};

// The waypoints and their edges, once per map. Error "cancelled". Cost:
// shapes^2 x outline points for the passages, nodes^2 distance checks and
// a clearance walk per candidate edge.
Result<WaypointGraph> BuildWaypointGraph(
    std::span<const ObjectShape> shapes, const ClearanceRaster& raster,
    const EllipsePlannerOptions& options = {},
    const std::function<bool()>& cancel = {});

// A route on a built graph: start and goal joined to the waypoints they
// see within max_edge_m (or to each other), Dijkstra, shortcuts. Errors as
// PlanOnGrid ("start_blocked", "goal_blocked", "no_path"). Cost: the
// nodes, the clearance walks to those in reach, and Dijkstra.
Result<EllipsePlan> PlanOnWaypointGraph(
    const WaypointGraph& graph, const ClearanceRaster& raster, Point2D start,
    Point2D goal, const EllipsePlannerOptions& options = {});

// Both in one (graph built for this one query).
Result<EllipsePlan> PlanThroughEllipses(
    std::span<const ObjectShape> shapes, const ClearanceRaster& raster,
    Point2D start, Point2D goal, const EllipsePlannerOptions& options = {},
    const std::function<bool()>& cancel = {});

// 'points' as they are, with their length and the least clearance of the
// cells along their legs. Cost: a clearance walk per leg.
PlannedPath MeasuredPath(const ClearanceRaster& raster,
                         std::vector<Point2D> points);

// 'points' (a path that keeps clear, e.g. PlanOnGrid's cell centres) with
// the points between two that see each other dropped: from each kept
// point, straight on to the last of the next points still in sight. Its
// length and min clearance recomputed. Cost: a clearance walk per point.
PlannedPath ShortcutPath(const ClearanceRaster& raster,
                         std::span<const Point2D> points,
                         const GridPlannerOptions& options);

// Whether the robot may drive straight from a to b (every half cell along
// it passable).
bool SegmentIsClear(const ClearanceRaster& raster, Point2D a, Point2D b,
                    const GridPlannerOptions& options);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_PLANNING_ELLIPSE_PLANNER_H_
