#include "mapping/planning/ellipse_planner.h"

#include <gtest/gtest.h>

#include <vector>

#include "mapping/clustering/object_map.h"
#include "mapping/testing/synthetic_world.h"

namespace canary::mapping {
namespace {

using testing::HallWithDoor;

// The papers' planner on the same hall: the obstacles' shapes from the
// map's objects, waypoints between them, a route as short as the grid's
// optimum give or take a tenth, never closer to a wall than the robot's
// radius.
TEST(EllipsePlannerTest, FindsTheDoorAsShortAsTheGridAndAsClear) {
  const OccupancyGrid grid = HallWithDoor(1.2);
  const auto raster = BuildClearance(grid);
  auto objects = FindObjects(OccupiedCellCentres(grid));
  ASSERT_TRUE(objects);
  std::vector<ObjectShape> shapes;
  for (const auto& o : *objects) {
    shapes.insert(shapes.end(), o.parts.begin(), o.parts.end());
  }
  ASSERT_FALSE(shapes.empty());
  auto plan = PlanThroughEllipses(shapes, raster, {2, 1}, {8, 5});
  ASSERT_TRUE(plan) << plan.error().message;
  auto optimum = PlanOnGrid(raster, {2, 1}, {8, 5});
  ASSERT_TRUE(optimum);
  EXPECT_LT(plan->path.length_m, optimum->length_m * 1.10)
      << plan->path.length_m << " vs " << optimum->length_m;
  EXPECT_GE(plan->path.min_clearance_m, 0.35 - 1e-6);
  for (std::size_t i = 1; i < plan->path.points.size(); ++i) {
    EXPECT_TRUE(SegmentIsClear(raster, plan->path.points[i - 1],
                               plan->path.points[i], {}));
  }
  EXPECT_GT(plan->graph.nodes.size(), 10u);  // The topological map.
  EXPECT_FALSE(plan->graph.edges.empty());
  // The ellipses' own waypoints (no ridge places) find the door too.
  EllipsePlannerOptions shapes_only;
  shapes_only.ridge_spacing_m = 0;
  auto by_shapes =
      PlanThroughEllipses(shapes, raster, {2, 1}, {8, 5}, shapes_only);
  ASSERT_TRUE(by_shapes) << by_shapes.error().message;
  EXPECT_LT(by_shapes->path.length_m, optimum->length_m * 1.15);
  EXPECT_GE(by_shapes->path.min_clearance_m, 0.35 - 1e-6);
  EXPECT_LT(by_shapes->graph.nodes.size(), plan->graph.nodes.size());
  // No door, no route; a goal in a wall is refused.
  const auto closed = BuildClearance(HallWithDoor(0.5));
  auto none = PlanThroughEllipses(shapes, closed, {2, 1}, {8, 5});
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().code, "no_path");
  auto wall = PlanThroughEllipses(shapes, raster, {2, 1}, {5.02, 5});
  ASSERT_FALSE(wall);
  EXPECT_EQ(wall.error().code, "goal_blocked");
}

}  // namespace
}  // namespace canary::mapping
