#include "mapping/grid/occupancy_grid.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "mapping/testing/synthetic_world.h"

namespace canary::mapping {
namespace {

// A scan of a wall parallel to the sensor's y axis at 'distance_m' ahead.
LaserScan WallAhead(double distance_m, int beams = 61) {
  LaserScan scan;
  scan.angle_min_rad = -M_PI / 6;
  scan.angle_max_rad = M_PI / 6;
  scan.angle_increment_rad =
      beams > 1 ? (scan.angle_max_rad - scan.angle_min_rad) / (beams - 1) : 0.0;
  if (beams == 1) scan.angle_min_rad = scan.angle_max_rad = 0;
  scan.range_min_m = 0.1;
  scan.range_max_m = 30;
  for (int i = 0; i < beams; ++i) {
    scan.ranges_m.push_back(
        static_cast<float>(distance_m / std::cos(scan.AngleOf(i))));
  }
  return scan;
}

TEST(OccupancyGridTest, UnobservedCellsAreUnknown) {
  OccupancyGrid grid({});
  EXPECT_FALSE(grid.ProbabilityAt(1.0, 1.0).has_value());
  EXPECT_EQ(grid.tile_count(), 0u);
}

TEST(OccupancyGridTest, WallBecomesOccupiedAndRayFree) {
  OccupancyGrid grid({});
  const LaserScan scan = WallAhead(4.0);
  for (int i = 0; i < 5; ++i) grid.InsertScan({0, 0, 0}, scan);
  const auto wall = grid.ProbabilityAt(4.01, 0.0);
  const auto free_space = grid.ProbabilityAt(2.0, 0.0);
  ASSERT_TRUE(wall.has_value());
  ASSERT_TRUE(free_space.has_value());
  EXPECT_GT(*wall, 0.9);
  EXPECT_LT(*free_space, 0.2);
  EXPECT_FALSE(grid.ProbabilityAt(6.0, 0.0).has_value());  // Behind the wall.
}

TEST(OccupancyGridTest, PoseRotatesTheScan) {
  OccupancyGrid grid({});
  // Sensor at (1, 1) looking along +y: the wall is at y = 4.
  for (int i = 0; i < 5; ++i) grid.InsertScan({1, 1, M_PI / 2}, WallAhead(3.0));
  ASSERT_TRUE(grid.ProbabilityAt(1.0, 4.01).has_value());
  EXPECT_GT(*grid.ProbabilityAt(1.0, 4.01), 0.9);
  EXPECT_LT(*grid.ProbabilityAt(1.0, 2.5), 0.2);
}

TEST(OccupancyGridTest, InvalidReturnsAreSkipped) {
  OccupancyGrid grid({});
  LaserScan scan = WallAhead(4.0, 3);
  scan.ranges_m = {std::numeric_limits<float>::infinity(), std::nanf(""),
                   0.01f};
  grid.InsertScan({0, 0, 0}, scan);
  EXPECT_EQ(grid.tile_count(), 0u);
}

TEST(OccupancyGridTest, NegativeCoordinatesUseFloorTiles) {
  OccupancyGrid grid({});
  const CellIndex c = grid.CellOf(-0.01, -3.2);
  EXPECT_EQ(c.x, -1);
  EXPECT_EQ(c.y, -64);
  const TileIndex t = grid.TileOf(c);
  EXPECT_EQ(t.x, -1);
  EXPECT_EQ(t.y, -1);
  EXPECT_EQ(grid.TileOf({-65, 63}).x, -2);
  EXPECT_EQ(grid.TileOf({-65, 63}).y, 0);
}

TEST(OccupancyGridTest, TileBoundsHoldEveryTileAndNoMore) {
  OccupancyGrid grid({});
  EXPECT_FALSE(grid.TileBounds().has_value());
  // Two scans far apart, one on each side of the origin.
  grid.InsertScan({-10, 5, 0}, WallAhead(1.0, 3));
  grid.InsertScan({20, -7, M_PI}, WallAhead(1.0, 3));
  const auto box = grid.TileBounds();
  ASSERT_TRUE(box.has_value());
  const TileIndex a = grid.TileOf(grid.CellOf(-10, 5));
  const TileIndex b = grid.TileOf(grid.CellOf(20, -7));
  EXPECT_LE(box->min.x, a.x);
  EXPECT_GE(box->max.y, a.y);
  EXPECT_GE(box->max.x, b.x);
  EXPECT_LE(box->min.y, b.y);
  bool min_x = false, max_x = false, min_y = false, max_y = false;
  for (const TileIndex& t : grid.AllTiles()) {
    EXPECT_TRUE(t.x >= box->min.x && t.x <= box->max.x && t.y >= box->min.y &&
                t.y <= box->max.y);
    min_x |= t.x == box->min.x;
    max_x |= t.x == box->max.x;
    min_y |= t.y == box->min.y;
    max_y |= t.y == box->max.y;
  }
  // Tight: each side touches a tile.
  EXPECT_TRUE(min_x && max_x && min_y && max_y);
  EXPECT_EQ(box->width_tiles(), box->max.x - box->min.x + 1);
  EXPECT_GE(box->width_tiles(), 9);  // 30 m at 3.2 m a tile.
}

TEST(OccupancyGridTest, DirtyTilesAreReportedOnce) {
  OccupancyGrid grid({});
  grid.InsertScan({0, 0, 0}, WallAhead(4.0));
  const auto dirty = grid.TakeDirtyTiles();
  EXPECT_FALSE(dirty.empty());
  EXPECT_EQ(dirty.size(), grid.tile_count());
  EXPECT_TRUE(grid.TakeDirtyTiles().empty());
}

TEST(OccupancyGridTest, TileBytesAreRowMajorFromLowestY) {
  OccupancyGridOptions options;
  options.resolution_m = 1.0;
  options.tile_cells = 8;
  OccupancyGrid grid(options);
  // Sensor at (0.5, 0.5) looking +y at a wall 5 m away: hit cell (0, 5).
  LaserScan scan = WallAhead(5.0, 1);
  scan.angle_min_rad = scan.angle_max_rad = scan.angle_increment_rad = 0;
  for (int i = 0; i < 5; ++i) grid.InsertScan({0.5, 0.5, M_PI / 2}, scan);
  const auto bytes = grid.TileBytes({0, 0});
  ASSERT_EQ(bytes.size(), 64u);
  EXPECT_GT(bytes[5 * 8 + 0], 90);  // Row 5, column 0: the wall.
  EXPECT_LT(bytes[2 * 8 + 0], 20);  // Row 2: free.
  EXPECT_EQ(bytes[7 * 8 + 0], OccupancyGrid::kUnknownByte);
  EXPECT_EQ(bytes[0 * 8 + 3], OccupancyGrid::kUnknownByte);
}

TEST(OccupancyGridTest, CopiesAreIndependent) {
  OccupancyGrid a({});
  a.InsertScan({0, 0, 0}, WallAhead(4.0));
  OccupancyGrid b = a;
  for (int i = 0; i < 10; ++i) b.InsertScan({0, 0, M_PI}, WallAhead(2.0));
  EXPECT_FALSE(a.ProbabilityAt(-2.01, 0.0).has_value());
  EXPECT_GT(*b.ProbabilityAt(-2.01, 0.0), 0.9);
  a.InsertScan({0, 0, 0}, WallAhead(4.0));  // Must not write through b's cache.
  EXPECT_FALSE(a.ProbabilityAt(-2.01, 0.0).has_value());
}

// Particles copy their map every resampling: copies share tiles until one
// side writes, and a write on either side never shows on the other.
TEST(OccupancyGridTest, CopiesShareTilesUntilEitherSideWrites) {
  OccupancyGrid a({});
  a.InsertScan({0, 0, 0}, WallAhead(4.0));
  const std::size_t tiles = a.tile_count();
  ASSERT_GE(tiles, 2u);
  EXPECT_EQ(a.shared_tile_count(), 0u);
  OccupancyGrid b = a;
  EXPECT_EQ(a.shared_tile_count(), tiles);
  EXPECT_EQ(b.shared_tile_count(), tiles);
  const double before = *a.ProbabilityAt(4.01, 0.0);
  // a writes the tile of the wall (through the tile cache it had before the
  // copy, which must have been dropped): b keeps the old value.
  for (int i = 0; i < 5; ++i) a.InsertScan({0, 0, 0}, WallAhead(4.0));
  EXPECT_GT(*a.ProbabilityAt(4.01, 0.0), before);
  EXPECT_DOUBLE_EQ(*b.ProbabilityAt(4.01, 0.0), before);
  EXPECT_LT(a.shared_tile_count(), tiles);
  // b writes elsewhere: a does not see it, and tiles neither wrote stay
  // shared.
  OccupancyGrid c = b;
  c.InsertScan({0, 0, M_PI}, WallAhead(2.0));
  EXPECT_FALSE(b.ProbabilityAt(-2.01, 0.0).has_value());
  EXPECT_TRUE(c.ProbabilityAt(-2.01, 0.0).has_value());
  EXPECT_DOUBLE_EQ(*c.ProbabilityAt(4.01, 0.0), before);
  EXPECT_GT(c.shared_tile_count(), 0u);
  // The copy's changes are its own to report.
  EXPECT_FALSE(c.TakeDirtyTiles().empty());
}

// What the station's SLAM worker does each time it publishes: the tiles
// changed since its last copy go over as deep copies, and the receiving map
// then equals the sender's, tile for tile.
TEST(OccupancyGridTest, PatchesCarryExactlyTheChangedTiles) {
  OccupancyGrid sender({});
  OccupancyGrid receiver({});
  OccupancyGrid published = sender;  // Empty: everything is new.
  sender.InsertScan({0, 0, 0}, WallAhead(4.0));
  auto changed = sender.TilesChangedSince(published);
  EXPECT_EQ(changed, sender.AllTiles());
  ASSERT_TRUE(receiver.ApplyPatch(sender.CopyOfTiles(changed), {}));
  published = sender;
  EXPECT_TRUE(sender.TilesChangedSince(published).empty());
  EXPECT_EQ(receiver.AllTiles(), sender.AllTiles());
  // A patch is a deep copy: writing the sender does not reach the receiver.
  const double before = *receiver.ProbabilityAt(4.01, 0.0);
  for (int i = 0; i < 5; ++i) sender.InsertScan({0, 0, 0}, WallAhead(4.0));
  EXPECT_DOUBLE_EQ(*receiver.ProbabilityAt(4.01, 0.0), before);
  // Only the tiles the new scans touched, which include the wall's.
  changed = sender.TilesChangedSince(published);
  const TileIndex wall = sender.TileOf(sender.CellOf(4.01, 0.0));
  EXPECT_NE(std::find(changed.begin(), changed.end(), wall), changed.end());
  receiver.TakeDirtyTiles();
  ASSERT_TRUE(receiver.ApplyPatch(sender.CopyOfTiles(changed), {}));
  EXPECT_EQ(receiver.TakeDirtyTiles(), changed);
  for (const TileIndex& t : sender.AllTiles())
    EXPECT_EQ(receiver.TileBytes(t), sender.TileBytes(t));
  // A tile the sender no longer has (another particle became the best) is
  // listed too, and the receiver drops it.
  OccupancyGrid other({});
  other.InsertScan({0, 0, 0}, WallAhead(2.0));
  const auto gone = other.TilesChangedSince(sender);
  EXPECT_FALSE(gone.empty());
  std::vector<TileIndex> removed;
  for (const TileIndex& t : gone)
    if (other.TileBytes(t) == OccupancyGrid({}).TileBytes(t))
      removed.push_back(t);
  ASSERT_FALSE(removed.empty());
  ASSERT_TRUE(receiver.ApplyPatch(other.CopyOfTiles(gone), removed));
  for (const TileIndex& t : removed)
    EXPECT_EQ(receiver.TileBytes(t), OccupancyGrid({}).TileBytes(t));
  // Tile sizes must agree.
  OccupancyGridOptions coarse;
  coarse.tile_cells = 32;
  EXPECT_FALSE(receiver.ApplyPatch(OccupancyGrid(coarse), {}));
}

// Two robots' maps of one site add up in log-odds: a wall both saw is more
// certain than in either, a cell only one saw keeps its value.
TEST(OccupancyGridTest, SummedTilesMergeTwoMaps) {
  OccupancyGrid a({}), b({}), site({});
  a.InsertScan({0, 0, 0}, WallAhead(4.0));
  b.InsertScan({0, 0, 0}, WallAhead(4.0));
  b.InsertScan({0, 0, M_PI}, WallAhead(2.0));
  std::vector<TileIndex> tiles = b.AllTiles();
  for (const TileIndex& t : a.AllTiles()) tiles.push_back(t);
  for (const TileIndex& t : tiles) ASSERT_TRUE(site.SetTileToSum(t, {&a, &b}));
  EXPECT_GT(*site.ProbabilityAt(4.01, 0.0), *a.ProbabilityAt(4.01, 0.0));
  EXPECT_DOUBLE_EQ(*site.ProbabilityAt(-2.01, 0.0),
                   *b.ProbabilityAt(-2.01, 0.0));
  EXPECT_LT(*site.ProbabilityAt(2.0, 0.0), *a.ProbabilityAt(2.0, 0.0));
  // Clamped like any cell.
  OccupancyGridOptions options;
  for (int i = 0; i < 20; ++i) a.InsertScan({0, 0, 0}, WallAhead(4.0));
  const TileIndex wall = a.TileOf(a.CellOf(4.01, 0.0));
  ASSERT_TRUE(site.SetTileToSum(wall, {&a, &a, &a}));
  EXPECT_NEAR(*site.ProbabilityAt(4.01, 0.0), options.max_probability, 1e-6);
  // No source has it: the tile goes.
  OccupancyGrid empty({});
  ASSERT_TRUE(site.SetTileToSum(wall, {&empty}));
  EXPECT_FALSE(site.ProbabilityAt(4.01, 0.0).has_value());
  // The budget holds.
  options.max_tiles = 1;
  OccupancyGrid small(options);
  const auto b_tiles = b.AllTiles();
  ASSERT_GE(b_tiles.size(), 2u);
  EXPECT_TRUE(small.SetTileToSum(b_tiles[0], {&b}));
  EXPECT_FALSE(small.SetTileToSum(b_tiles[1], {&b}));
  EXPECT_EQ(small.tile_count(), 1u);
}

TEST(OccupancyGridTest, TileBudgetBoundsMemory) {
  OccupancyGridOptions options;
  options.max_tiles = 1;
  OccupancyGrid grid(options);
  const int64_t dropped = grid.InsertScan({0, 0, 0}, WallAhead(10.0));
  EXPECT_EQ(grid.tile_count(), 1u);
  EXPECT_GT(dropped, 0);
}

// A 4 m corridor scanned every 0.5 m along its axis with a 1 degree laser,
// as a robot drives it: the far parts of its walls are only ever seen at
// grazing angles, by rays that run beside the wall for their last metre. With
// keep_grazing_walls those rays leave the wall others hit there alone; without
// it they erase much of it.
double CorridorWallOccupiedFraction(bool keep_grazing_walls) {
  OccupancyGridOptions options;
  options.keep_grazing_walls = keep_grazing_walls;
  OccupancyGrid grid(options);
  const std::vector<testing::Segment> corridor = {{-5, 0, 60, 0},
                                                  {-5, 4, 60, 4}};
  testing::ScanSpec spec;
  spec.beams = 181;
  spec.fov_rad = M_PI;
  spec.max_range_m = 20;
  spec.noise_m = 0.01;
  for (int i = 0; i < 40; ++i) {
    const Pose2D at{0.5 * i, 2.0, 0};
    grid.InsertScan(at, testing::CastScan(corridor, at, spec, i + 1));
  }
  // The wall y = 4 lies on a cell boundary; its hits fall in the rows either
  // side. A 5 cm stretch of it counts when one of the two is occupied.
  int occupied = 0, stretches = 0;
  for (double x = 22.025; x < 36; x += 0.05, ++stretches) {
    const auto below = grid.ProbabilityAt(x, 3.975);
    const auto above = grid.ProbabilityAt(x, 4.025);
    if ((below && *below > 0.6) || (above && *above > 0.6)) ++occupied;
  }
  return static_cast<double>(occupied) / stretches;
}

TEST(OccupancyGridTest, GrazingRaysDoNotEraseTheWallTheyRunBeside) {
  const double kept = CorridorWallOccupiedFraction(true);
  const double cleared = CorridorWallOccupiedFraction(false);
  EXPECT_GT(kept, cleared + 0.1) << kept << " vs " << cleared;
  // (Measured: 0.54 against 0.34; hits 0.5 to 3 m apart out there leave
  // gaps either way.)
  EXPECT_GT(kept, 0.45) << kept;
}

}  // namespace
}  // namespace canary::mapping
