#include "mapping/planning/grid_planner.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "mapping/testing/synthetic_world.h"

namespace canary::mapping {
namespace {

using testing::HallWithDoor;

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

// A map as the station and canary-slam write it gives the same raster.
TEST(GridPlannerTest, AMapServerMapGivesTheGridsClearance) {
  const OccupancyGrid grid = testing::ScannedSmallRoom();
  const auto from_grid = BuildClearance(grid);
  auto image = RenderMapServerImage(grid);
  ASSERT_TRUE(image);
  MapServerYaml yaml;
  yaml.resolution_m = image->resolution_m;
  yaml.origin_x_m = image->origin_x_m;
  yaml.origin_y_m = image->origin_y_m;
  const auto from_image = BuildClearance(*image, yaml);
  ASSERT_EQ(from_image.width, from_grid.width);
  ASSERT_EQ(from_image.ix0, from_grid.ix0);
  ASSERT_EQ(from_image.iy0, from_grid.iy0);
  for (std::size_t k = 0; k < from_grid.clearance_m.size(); ++k) {
    ASSERT_FLOAT_EQ(from_image.clearance_m[k], from_grid.clearance_m[k]) << k;
    ASSERT_EQ(from_image.known_free[k], from_grid.known_free[k]) << k;
  }
}

TEST(GridPlannerTest, ThroughTheDoorShortestAndClear) {
  const auto r = BuildClearance(HallWithDoor(1.2));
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
  const auto open = BuildClearance(HallWithDoor(1.2));
  auto start = PlanOnGrid(open, {5.02, 1}, {8, 5});  // In the wall.
  ASSERT_FALSE(start);
  EXPECT_EQ(start.error().code, "start_blocked");
  auto goal = PlanOnGrid(open, {2, 1}, {50, 5});  // Off the map.
  ASSERT_FALSE(goal);
  EXPECT_EQ(goal.error().code, "goal_blocked");
  // A door too narrow for the robot: no way through.
  const auto narrow = BuildClearance(HallWithDoor(0.5));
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

// A robot parked closer to a wall than the planner's clearance can still
// be planned for: from the nearest cell it may stand on.
TEST(GridPlannerTest, NearestPassableCellToAPointByAWall) {
  const auto raster = BuildClearance(HallWithDoor(1.2));
  // 0.2 m from the west wall (x = 0.025..0.075): the clearance needed is
  // 0.35 m, so the nearest good cell is about 0.15 m further east.
  const auto near = NearestPassable(raster, {0.3, 3}, 1.0);
  ASSERT_TRUE(near);
  EXPECT_NEAR(near->y_m, 3.0, 0.05);
  EXPECT_GT(near->x_m, 0.39);
  EXPECT_LT(near->x_m, 0.5);
  // A point already good is its own answer.
  const auto same = NearestPassable(raster, {2.5, 3}, 1.0);
  ASSERT_TRUE(same);
  EXPECT_DOUBLE_EQ(same->x_m, 2.5);
  // Nothing within reach, or off the map.
  EXPECT_FALSE(NearestPassable(raster, {0.3, 3}, 0.05));
  EXPECT_FALSE(NearestPassable(raster, {-20, 3}, 1.0));
}

// One sparse scan (a beam every 2 degrees) from the middle of the hall's
// west room: the beams alone leave gaps no path fits through at a few
// metres; filled, the room is free up to its walls, and the walls stay.
TEST(GridPlannerTest, FilledBeamGapsLetARobotPlanFromOneScan) {
  const std::vector<testing::Segment> world = {{0.025, 0.025, 10.025, 0.025},
                                               {10.025, 0.025, 10.025, 6.025},
                                               {10.025, 6.025, 0.025, 6.025},
                                               {0.025, 6.025, 0.025, 0.025}};
  OccupancyGrid grid({});
  testing::ScanSpec spec;
  spec.beams = 180;
  spec.fov_rad = 2 * M_PI - 2 * M_PI / 180;
  spec.max_range_m = 15;
  grid.InsertScan({5, 3, 0}, testing::CastScan(world, {5, 3, 0}, spec, 1));
  GridPlannerOptions o;
  o.free_probability = 0.45;  // One miss.
  ClearanceRaster raster = BuildClearance(grid, o);
  const std::vector<float> clearance = raster.clearance_m;
  const auto free_before =
      std::count(raster.known_free.begin(), raster.known_free.end(), 1);
  EXPECT_FALSE(PlanOnGrid(raster, {5, 3}, {8.5, 5}, o));
  FillBeamGaps(&raster, 4);
  const auto free_after =
      std::count(raster.known_free.begin(), raster.known_free.end(), 1);
  EXPECT_GT(free_after, free_before * 3 / 2);
  EXPECT_EQ(raster.clearance_m, clearance);
  auto plan = PlanOnGrid(raster, {5, 3}, {8.5, 5}, o);
  ASSERT_TRUE(plan) << plan.error().message;
  // Nothing outside the walls became free.
  for (int64_t y = 0; y < raster.height; ++y) {
    for (int64_t x = 0; x < raster.width; ++x) {
      const double cx = (raster.ix0 + x + 0.5) * raster.resolution_m;
      const double cy = (raster.iy0 + y + 0.5) * raster.resolution_m;
      if (cx < 0 || cy < 0 || cx > 10.05 || cy > 6.05) {
        EXPECT_FALSE(
            raster.known_free[static_cast<std::size_t>(y * raster.width + x)])
            << cx << " " << cy;
      }
    }
  }
}

}  // namespace
}  // namespace canary::mapping
