#include "mapping/planning/path_planner.h"

#include <gtest/gtest.h>

#include <cmath>

#include "mapping/testing/synthetic_world.h"

namespace canary::mapping {
namespace {

using testing::HallWithDoor;

PlanningMap Hall() {
  auto map = BuildPlanningMap(HallWithDoor(1.2), 7);
  EXPECT_TRUE(map) << map.error().message;
  return std::move(map.value());
}

TEST(PathPlannerTest, BothPlannersByNameCrossTheHallThroughTheDoor) {
  const PlanningMap map = Hall();
  EXPECT_EQ(map.version, 7u);
  EXPECT_FALSE(map.objects.empty());
  EXPECT_GE(map.shapes.size(), map.objects.size());
  EXPECT_EQ(map.graph.node_shapes.size(), map.graph.nodes.size());
  const PlanQuery query{{2, 1}, {8, 5}};
  double length[2];
  int i = 0;
  for (const char* name : {"ellipse", "grid"}) {
    auto planner = MakePathPlanner(name);
    ASSERT_TRUE(planner);
    EXPECT_EQ((*planner)->name(), name);
    auto plan = (*planner)->Plan(map, query, {});
    ASSERT_TRUE(plan) << name << ": " << plan.error().message;
    EXPECT_GE(plan->path.min_clearance_m, 0.35 - 1e-6) << name;
    for (std::size_t k = 1; k < plan->path.points.size(); ++k) {
      EXPECT_TRUE(SegmentIsClear(map.raster, plan->path.points[k - 1],
                                 plan->path.points[k], {}))
          << name;
    }
    // Straight legs a robot can drive, not one point per cell.
    EXPECT_LT(plan->path.points.size(), 12u) << name;
    length[i++] = plan->path.length_m;
  }
  EXPECT_LT(std::abs(length[0] - length[1]), 0.1 * length[1]);
  // More room: the door (1.2 m) still fits 0.3 m + 0.05 m + 0.2 m on each
  // side, not + 0.3 m.
  for (const char* name : {"ellipse", "grid"}) {
    auto planner = MakePathPlanner(name);
    PlanQuery roomy = query;
    roomy.extra_margin_m = 0.2;
    auto wide = (*planner)->Plan(map, roomy, {});
    ASSERT_TRUE(wide) << name << ": " << wide.error().message;
    EXPECT_GE(wide->path.min_clearance_m, 0.55 - 1e-6) << name;
    roomy.extra_margin_m = 0.3;
    auto none = (*planner)->Plan(map, roomy, {});
    ASSERT_FALSE(none) << name;
  }
  auto unknown = MakePathPlanner("rrt");
  ASSERT_FALSE(unknown);
  EXPECT_EQ(unknown.error().code, "unknown_planner");
}

// A gas map over the hall: 'high' inside the box, background elsewhere,
// and a variance of 'variance' everywhere.
GasMapRaster GasBox(double x0, double y0, double x1, double y1, double high,
                    double variance) {
  GasMapRaster g;
  g.cell_size_m = 0.25;
  g.width = 40;
  g.height = 24;
  const auto n = static_cast<std::size_t>(g.width * g.height);
  g.mean.assign(n, 0.1);
  g.variance.assign(n, variance);
  for (int r = 0; r < g.height; ++r) {
    for (int c = 0; c < g.width; ++c) {
      const double x = g.CellCentreX(c), y = g.CellCentreY(r);
      if (x >= x0 && x <= x1 && y >= y0 && y <= y1) {
        g.mean[static_cast<std::size_t>(r * g.width + c)] = high;
      }
    }
  }
  return g;
}

TEST(PathPlannerTest, ARescueRouteKeepsOutOfGasAboveTheLevel) {
  const PlanningMap map = Hall();
  // Gas over the middle of the west room: the straight way to the door
  // runs through it.
  const GasAvoidance avoid{GasBox(2.5, 1.5, 4.0, 4.5, 50, 0.01), 10, 1};
  const PlanQuery plain{{1, 3}, {8, 3}};
  PlanQuery careful = plain;
  careful.avoid = &avoid;
  int64_t forbidden = 0;
  const ClearanceRaster gassy = ForbidGas(map.raster, avoid, &forbidden);
  EXPECT_GT(forbidden, 1000);
  for (const char* name : {"ellipse", "grid"}) {
    auto planner = MakePathPlanner(name);
    ASSERT_TRUE(planner);
    auto direct = (*planner)->Plan(map, plain, {});
    auto around = (*planner)->Plan(map, careful, {});
    ASSERT_TRUE(direct && around) << name;
    EXPECT_EQ(around->gas_cells_forbidden, forbidden);
    EXPECT_GT(around->path.length_m, direct->path.length_m + 0.3) << name;
    for (std::size_t k = 1; k < around->path.points.size(); ++k) {
      EXPECT_TRUE(SegmentIsClear(gassy, around->path.points[k - 1],
                                 around->path.points[k], {}))
          << name << " leg " << k;
    }
  }
  // Gas across the door: no route below the level.
  const GasAvoidance door{GasBox(4.5, 0, 5.5, 6, 50, 0.01), 10, 1};
  careful.avoid = &door;
  for (const char* name : {"ellipse", "grid"}) {
    auto none = (*MakePathPlanner(name))->Plan(map, careful, {});
    ASSERT_FALSE(none) << name;
    EXPECT_EQ(none.error().code, "no_path") << name;
  }
  // Uncertainty counts: a mean of 8 below the level of 10, but a standard
  // deviation of 3 puts two sigmas above it.
  const GasAvoidance unsure{GasBox(4.5, 0, 5.5, 6, 8, 9), 10, 2};
  careful.avoid = &unsure;
  EXPECT_FALSE((*MakePathPlanner("grid"))->Plan(map, careful, {}));
  const GasAvoidance sure{GasBox(4.5, 0, 5.5, 6, 8, 9), 10, 0};
  careful.avoid = &sure;
  EXPECT_TRUE((*MakePathPlanner("grid"))->Plan(map, careful, {}));
}

TEST(PathPlannerTest, RestrictedGraphDropsWhatTheGasForbids) {
  const PlanningMap map = Hall();
  const GasAvoidance door{GasBox(4.5, 0, 5.5, 6, 50, 0.01), 10, 1};
  const ClearanceRaster gassy = ForbidGas(map.raster, door);
  const WaypointGraph kept = RestrictGraph(map.graph, gassy, {});
  EXPECT_EQ(kept.nodes.size(), map.graph.nodes.size());
  EXPECT_LT(kept.edges.size(), map.graph.edges.size());
  for (const auto& [i, j] : kept.edges) {
    // No edge crosses the cross wall's door any more.
    EXPECT_EQ(kept.nodes[i].x_m < 5, kept.nodes[j].x_m < 5);
  }
}

}  // namespace
}  // namespace canary::mapping
