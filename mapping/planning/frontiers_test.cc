#include "mapping/planning/frontiers.h"

#include <gtest/gtest.h>

#include "mapping/planning/ellipse_planner.h"
#include "mapping/testing/synthetic_world.h"

namespace canary::mapping {
namespace {

using testing::CastScan;
using testing::ScanSpec;
using testing::Segment;

// A 2.5 m wide corridor closed at x = 0 and open to the east, scanned from
// near its closed end with a 6 m laser: the map ends where the laser's
// reach does, and that edge across the corridor is the frontier.
OccupancyGrid CorridorSeenFromItsEnd() {
  const std::vector<Segment> world = {{0.025, 0.025, 30.025, 0.025},
                                      {0.025, 2.525, 30.025, 2.525},
                                      {0.025, 0.025, 0.025, 2.525}};
  OccupancyGrid grid({});
  ScanSpec spec;
  spec.beams = 721;
  spec.max_range_m = 6;
  for (int i = 0; i < 3; ++i) {
    grid.InsertScan({1.0, 1.275, 0}, CastScan(world, {1.0, 1.275, 0}, spec, i));
  }
  return grid;
}

TEST(FrontiersTest, TheEdgeOfWhatTheLaserSawIsTheFrontier) {
  const ClearanceRaster raster = BuildClearance(CorridorSeenFromItsEnd());
  const auto frontiers = FindFrontiers(raster);
  ASSERT_FALSE(frontiers.empty());
  const Frontier& f = frontiers.front();  // The largest.
  // Beams that reach no wall within 6 m mark nothing, so the seen part
  // ends in a V from the farthest wall hits back towards the robot.
  EXPECT_GT(f.middle.x_m, 2.0);
  EXPECT_LT(f.middle.x_m, 7.5);
  EXPECT_GT(f.middle.y_m, 0.3);
  EXPECT_LT(f.middle.y_m, 2.2);
  EXPECT_GE(f.length_m, 0.6);
  // The robot may stand on the goal: known free, clear of the walls.
  EXPECT_TRUE(SegmentIsClear(raster, f.goal, f.goal, {}));
  // Nothing lies behind the robot: the closed end is no frontier.
  for (const auto& other : frontiers) EXPECT_GT(other.middle.x_m, 1.5);
}

TEST(FrontiersTest, BoundsKeepTheSearchInTheArea) {
  const ClearanceRaster raster = BuildClearance(CorridorSeenFromItsEnd());
  FrontierOptions options;
  options.bounds = AreaBounds{0, 0, 0.9, 3};
  EXPECT_TRUE(FindFrontiers(raster, options).empty());
  options.bounds = AreaBounds{1.5, 0, 30, 3};
  EXPECT_FALSE(FindFrontiers(raster, options).empty());
}

TEST(FrontiersTest, AClosedRoomScannedAllRoundHasNone) {
  const ClearanceRaster raster = BuildClearance(testing::ScannedSmallRoom());
  EXPECT_TRUE(FindFrontiers(raster).empty());
  EXPECT_TRUE(FindFrontiers(ClearanceRaster{}).empty());
}

}  // namespace
}  // namespace canary::mapping
