#include "mapping/planning/grid_planner.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "mapping/testing/synthetic_world.h"

namespace canary::mapping {
namespace {

// A 10 m x 6 m hall with a cross wall at x = 5 and a door of 'door_m' in
// it, scanned from both sides.
OccupancyGrid Hall(double door_m) {
  const double y0 = 3 - door_m / 2, y1 = 3 + door_m / 2;
  const std::vector<testing::Segment> world = {
      {0.025, 0.025, 10.025, 0.025}, {10.025, 0.025, 10.025, 6.025},
      {10.025, 6.025, 0.025, 6.025}, {0.025, 6.025, 0.025, 0.025},
      {5.025, 0.025, 5.025, y0},     {5.025, y1, 5.025, 6.025}};
  OccupancyGrid grid({});
  testing::ScanSpec spec;
  spec.beams = 721;
  spec.fov_rad = 2 * M_PI - 0.01;
  spec.max_range_m = 15;
  for (const Pose2D at :
       {Pose2D{2.5, 3, 0}, Pose2D{7.5, 3, 0}, Pose2D{2.5, 1.5, 0},
        Pose2D{7.5, 4.5, 0}, Pose2D{5.0, 3, 0}, Pose2D{1.2, 5, 0},
        Pose2D{8.8, 1, 0}}) {
    for (int i = 0; i < 3; ++i) {
      grid.InsertScan(at, testing::CastScan(world, at, spec, i + 1));
    }
  }
  return grid;
}

TEST(GridPlannerTest, ClearanceIsTheDistanceToTheNearestWall) {
  const auto r = BuildClearance(testing::ScannedSmallRoom());
  ASSERT_GT(r.width, 0);
  auto at = [&](double x, double y) {
    return r.clearance_m[static_cast<std::size_t>(
        r.Index(static_cast<int64_t>(std::floor(x / r.resolution_m)),
                static_cast<int64_t>(std::floor(y / r.resolution_m))))];
  };
  // The room's walls run through cells centred at 0.025 and 4.025 / 3.025.
  EXPECT_NEAR(at(2.0, 1.5), 1.475, 0.06);
  EXPECT_NEAR(at(0.5, 1.5), 0.475, 0.06);
  EXPECT_NEAR(at(3.9, 2.9), std::hypot(0.1, 0.1), 0.06);
}

TEST(GridPlannerTest, ThroughTheDoorShortestAndClear) {
  const auto r = BuildClearance(Hall(1.2));
  auto path = PlanOnGrid(r, {2, 1}, {8, 5});
  ASSERT_TRUE(path) << path.error().message;
  // Through the door (x = 5, y 2.4..3.6), never nearer a wall than the
  // robot's radius.
  bool through_door = false;
  for (const auto& p : path->points) {
    if (std::abs(p.x_m - 5.0) < 0.05) {
      through_door = p.y_m > 2.4 && p.y_m < 3.6;
    }
  }
  EXPECT_TRUE(through_door);
  EXPECT_GE(path->min_clearance_m, 0.35 - 1e-6);
  // Longer than the straight line, not much longer than via the door.
  const double via_door = std::hypot(3, 2) + std::hypot(3, 2);
  EXPECT_GT(path->length_m, std::hypot(6, 4));
  EXPECT_LT(path->length_m, via_door * 1.1);
}

TEST(GridPlannerTest, BlockedEndsAndNoWayAreErrors) {
  const auto open = BuildClearance(Hall(1.2));
  auto start = PlanOnGrid(open, {5.02, 1}, {8, 5});  // In the wall.
  ASSERT_FALSE(start);
  EXPECT_EQ(start.error().code, "start_blocked");
  auto goal = PlanOnGrid(open, {2, 1}, {50, 5});  // Off the map.
  ASSERT_FALSE(goal);
  EXPECT_EQ(goal.error().code, "goal_blocked");
  // A door too narrow for the robot: no way through.
  const auto narrow = BuildClearance(Hall(0.5));
  auto none = PlanOnGrid(narrow, {2, 1}, {8, 5});
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().code, "no_path");
  // Cancelled, and a budget.
  auto cancelled = PlanOnGrid(open, {2, 1}, {8, 5}, {}, [] { return true; });
  ASSERT_FALSE(cancelled);
  EXPECT_EQ(cancelled.error().code, "cancelled");
  GridPlannerOptions tight;
  tight.max_expansions = 10;
  EXPECT_EQ(PlanOnGrid(open, {2, 1}, {8, 5}, tight).error().code, "too_long");
  EXPECT_EQ(PlanOnGrid(open, {std::nan(""), 1}, {8, 5}).error().code,
            "bad_argument");
}

}  // namespace
}  // namespace canary::mapping
