#include "mapping/scan_matching/correlative_matcher_2d.h"

#include <gtest/gtest.h>

#include <cmath>

#include "mapping/testing/synthetic_world.h"

namespace canary::mapping {
namespace {

using testing::Segment;

// An L-shaped hall with rooms off it: nothing repeats, so the right pose
// is the only good one.
std::vector<Segment> Hall() {
  return {{0, 0, 20, 0},    {20, 0, 20, 6}, {20, 6, 8, 6},  {8, 6, 8, 14},
          {8, 14, 0, 14},   {0, 14, 0, 0},  {3, 3, 5, 3},   {5, 3, 5, 4.5},
          {5, 4.5, 3, 4.5}, {3, 4.5, 3, 3}, {14, 2, 14, 4}, {2, 9, 4, 11},
          {16, 0, 16, 1.5}, {0, 7, 1.2, 7}};
}

testing::ScanSpec Spec() {
  testing::ScanSpec spec;
  spec.beams = 361;
  spec.noise_m = 0.01;
  spec.max_range_m = 20;
  return spec;
}

OccupancyGrid HallMap() {
  OccupancyGrid map{OccupancyGridOptions{}};
  for (const Pose2D& at : {Pose2D{4, 7, 0}, Pose2D{12, 3, 0}, Pose2D{4, 2, 1}})
    map.InsertScan(at, testing::CastScan(Hall(), at, Spec(), 3));
  return map;
}

// Metres and tens of degrees off, where a local matcher has no chance: the
// search lands on the true pose to within a cell and a yaw step or two.
TEST(CorrelativeMatcherTest, FindsThePoseFarFromTheGuess) {
  const OccupancyGrid map = HallMap();
  const Pose2D truth{6.3, 4.1, 0.35};
  const auto points =
      ScanToPoints(testing::CastScan(Hall(), truth, Spec(), 11), 20.0);
  const Pose2D guess{truth.x_m - 2.6, truth.y_m + 1.9, truth.yaw_rad - 0.4};
  CorrelativeMatcherOptions options;
  options.linear_window_m = 3.5;
  options.angular_window_rad = 0.5;
  const auto match = MatchCorrelative(map, points, guess, options);
  ASSERT_TRUE(match.has_value());
  EXPECT_NEAR(match->pose_in_map.x_m, truth.x_m, 0.06);
  EXPECT_NEAR(match->pose_in_map.y_m, truth.y_m, 0.06);
  EXPECT_NEAR(match->pose_in_map.yaw_rad, truth.yaw_rad, 0.01);
  EXPECT_GT(match->score, 0.6);
  // Branch and bound scored under 1 % of the poses the window holds
  // (141 x 141 offsets x some 400 yaws).
  EXPECT_LT(match->scored, 141 * 141 * 400 / 100);
}

// The bound is exact: the search returns the best pose of its grid, the
// one an exhaustive scoring of every grid pose finds (a small window).
TEST(CorrelativeMatcherTest, AgreesWithExhaustiveSearch) {
  const OccupancyGrid map = HallMap();
  const Pose2D truth{10.2, 2.7, -0.2};
  const auto points =
      ScanToPoints(testing::CastScan(Hall(), truth, Spec(), 5), 20.0);
  const Pose2D guess{10.0, 2.9, -0.15};
  CorrelativeMatcherOptions deep;
  deep.linear_window_m = 0.6;
  deep.angular_window_rad = 0.08;
  deep.min_score = 0.1;
  CorrelativeMatcherOptions flat = deep;
  flat.depth = 0;  // Every pose scored.
  const auto a = MatchCorrelative(map, points, guess, deep);
  const auto b = MatchCorrelative(map, points, guess, flat);
  ASSERT_TRUE(a.has_value());
  ASSERT_TRUE(b.has_value());
  EXPECT_DOUBLE_EQ(a->score, b->score);
  EXPECT_LT(a->scored, b->scored);
}

// No good pose in the window, nothing usable, or cancelled: no match.
TEST(CorrelativeMatcherTest, NoMatchIsNoMatch) {
  const OccupancyGrid map = HallMap();
  const Pose2D truth{6.3, 4.1, 0.35};
  const auto points =
      ScanToPoints(testing::CastScan(Hall(), truth, Spec(), 11), 20.0);
  CorrelativeMatcherOptions options;
  options.linear_window_m = 2;
  // Far away from the hall.
  EXPECT_FALSE(MatchCorrelative(map, points, {60, 60, 0}, options));
  // An empty map.
  EXPECT_FALSE(MatchCorrelative(OccupancyGrid{OccupancyGridOptions{}}, points,
                                truth, options));
  // Too few points, a NaN guess, a NaN point among good ones.
  EXPECT_FALSE(MatchCorrelative(map, {{1, 0}, {0, 1}}, truth, options));
  EXPECT_FALSE(MatchCorrelative(map, points, {NAN, 4, 0}, options));
  auto with_nan = points;
  with_nan.push_back({NAN, 1});
  EXPECT_TRUE(MatchCorrelative(map, with_nan, truth, options));
  // Cancelled before the first branch.
  EXPECT_FALSE(
      MatchCorrelative(map, points, truth, options, [] { return true; }));
}

// Grids built once for the whole map give the same matches as grids built
// per window, for many scans, and nothing for an empty map.
TEST(CorrelativeMatcherTest, PrecomputedGridsMatchAsPerWindowOnes) {
  const OccupancyGrid map = HallMap();
  const CorrelativeMatcher2D matcher(map, 6);
  EXPECT_GT(matcher.bytes(), 0u);
  CorrelativeMatcherOptions options;
  options.linear_window_m = 3;
  options.angular_window_rad = 0.4;
  int matched = 0;
  for (const Pose2D& truth : {Pose2D{6.3, 4.1, 0.35}, Pose2D{15, 3, -2.5},
                              Pose2D{10.2, 2.7, -0.2}, Pose2D{4, 9, -1.2}}) {
    const auto points =
        ScanToPoints(testing::CastScan(Hall(), truth, Spec(), 7), 20.0);
    const Pose2D guess{truth.x_m + 1.4, truth.y_m - 0.9, truth.yaw_rad + 0.3};
    const auto a = MatchCorrelative(map, points, guess, options);
    const auto b = matcher.Match(points, guess, options);
    ASSERT_EQ(a.has_value(), b.has_value());
    if (!a) continue;
    ++matched;
    EXPECT_DOUBLE_EQ(a->score, b->score);
    EXPECT_DOUBLE_EQ(a->pose_in_map.x_m, b->pose_in_map.x_m);
    EXPECT_DOUBLE_EQ(a->pose_in_map.y_m, b->pose_in_map.y_m);
    EXPECT_DOUBLE_EQ(a->pose_in_map.yaw_rad, b->pose_in_map.yaw_rad);
    EXPECT_NEAR(b->pose_in_map.x_m, truth.x_m, 0.06);
    EXPECT_NEAR(b->pose_in_map.y_m, truth.y_m, 0.06);
  }
  EXPECT_GE(matched, 3);
  const CorrelativeMatcher2D empty(OccupancyGrid{OccupancyGridOptions{}}, 6);
  EXPECT_EQ(empty.bytes(), 0u);
  EXPECT_FALSE(empty.Match(
      ScanToPoints(testing::CastScan(Hall(), {6, 4, 0}, Spec(), 7), 20.0),
      {6, 4, 0}, options));
}

// A corridor fits a scan all along itself: the runner-up a metre or more
// from the best scores almost as well. The hall has one place that fits;
// asking about ambiguity changes nothing about the best match.
TEST(CorrelativeMatcherTest, ACorridorIsAmbiguousAndTheHallIsNot) {
  const std::vector<Segment> corridor = {{0, 0, 60, 0}, {0, 3, 60, 3}};
  OccupancyGrid tube{OccupancyGridOptions{}};
  for (double x = 10; x <= 50; x += 5)
    tube.InsertScan({x, 1.5, 0},
                    testing::CastScan(corridor, {x, 1.5, 0}, Spec(), 2));
  CorrelativeMatcherOptions options;
  options.linear_window_m = 3;
  options.angular_window_rad = 0.2;
  options.ambiguity_radius_m = 1.0;
  options.ambiguity_fraction = 0.9;
  const Pose2D truth{30, 1.4, 0.05};
  const auto in_tube = MatchCorrelative(
      tube, ScanToPoints(testing::CastScan(corridor, truth, Spec(), 4), 20.0),
      {31, 1.5, 0}, options);
  ASSERT_TRUE(in_tube.has_value());
  ASSERT_TRUE(in_tube->runner_up_in_map.has_value());
  const Pose2D& other = *in_tube->runner_up_in_map;
  EXPECT_GE(std::hypot(other.x_m - in_tube->pose_in_map.x_m,
                       other.y_m - in_tube->pose_in_map.y_m),
            1.0 - 1e-9);
  EXPECT_NEAR(other.y_m, in_tube->pose_in_map.y_m, 0.1);  // Along it.
  EXPECT_GT(in_tube->runner_up_score, 0.9 * in_tube->score);
  EXPECT_LE(in_tube->runner_up_score, in_tube->score);

  const OccupancyGrid map = HallMap();
  const Pose2D at{6.3, 4.1, 0.35};
  const auto points =
      ScanToPoints(testing::CastScan(Hall(), at, Spec(), 11), 20.0);
  const Pose2D guess{at.x_m - 1.2, at.y_m + 0.9, at.yaw_rad - 0.2};
  CorrelativeMatcherOptions without = options;
  without.ambiguity_radius_m = 0;
  const auto plain = MatchCorrelative(map, points, guess, without);
  const auto asked = MatchCorrelative(map, points, guess, options);
  ASSERT_TRUE(plain.has_value());
  ASSERT_TRUE(asked.has_value());
  EXPECT_FALSE(asked->runner_up_in_map.has_value());
  EXPECT_EQ(asked->runner_up_score, 0);
  EXPECT_DOUBLE_EQ(asked->score, plain->score);
  EXPECT_DOUBLE_EQ(asked->pose_in_map.x_m, plain->pose_in_map.x_m);
  EXPECT_DOUBLE_EQ(asked->pose_in_map.y_m, plain->pose_in_map.y_m);
}

// The runner-up is exact too: branch and bound with the exclusion finds
// what scoring every pose finds, and it lies outside the radius.
TEST(CorrelativeMatcherTest, TheRunnerUpAgreesWithExhaustiveSearch) {
  const OccupancyGrid map = HallMap();
  const Pose2D truth{10.2, 2.7, -0.2};
  const auto points =
      ScanToPoints(testing::CastScan(Hall(), truth, Spec(), 5), 20.0);
  const Pose2D guess{10.0, 2.9, -0.15};
  CorrelativeMatcherOptions deep;
  deep.linear_window_m = 0.6;
  deep.angular_window_rad = 0.08;
  deep.min_score = 0.1;
  deep.ambiguity_radius_m = 0.25;
  deep.ambiguity_fraction = 0.3;
  CorrelativeMatcherOptions flat = deep;
  flat.depth = 0;
  const auto a = MatchCorrelative(map, points, guess, deep);
  const auto b = MatchCorrelative(map, points, guess, flat);
  ASSERT_TRUE(a.has_value());
  ASSERT_TRUE(b.has_value());
  ASSERT_TRUE(a->runner_up_in_map.has_value());
  ASSERT_TRUE(b->runner_up_in_map.has_value());
  EXPECT_DOUBLE_EQ(a->runner_up_score, b->runner_up_score);
  EXPECT_LT(a->runner_up_score, a->score);
  EXPECT_GE(std::hypot(a->runner_up_in_map->x_m - a->pose_in_map.x_m,
                       a->runner_up_in_map->y_m - a->pose_in_map.y_m),
            0.25 - 1e-9);
  // NaN options are refused, not searched.
  deep.ambiguity_fraction = NAN;
  EXPECT_FALSE(MatchCorrelative(map, points, guess, deep).has_value());
}

// A scan that reaches past the map's known part fits best where the window
// ends (the score keeps rising towards the map): that is flagged, and a
// peak inside the window is not.
TEST(CorrelativeMatcherTest, ABestPoseOnTheWindowsEdgeIsFlagged) {
  const std::vector<Segment> corridor = {{0, 0, 60, 0}, {0, 3, 60, 3}};
  testing::ScanSpec forward = Spec();
  forward.fov_rad = M_PI;  // Ahead only, as a SICK.
  OccupancyGrid ahead{OccupancyGridOptions{}};
  // Known from x = 30 on.
  for (double x = 30; x <= 40; x += 5)
    ahead.InsertScan({x, 1.5, 0},
                     testing::CastScan(corridor, {x, 1.5, 0}, forward, 2));
  CorrelativeMatcherOptions options;
  options.linear_window_m = 1.5;
  options.angular_window_rad = 0.1;
  options.min_score = 0.2;
  // From x = 28 its nearest points, most of them, fall before the known
  // part: the best is as far east as the window allows.
  const Pose2D at{28, 1.5, 0};
  const auto points =
      ScanToPoints(testing::CastScan(corridor, at, forward, 4), 20.0);
  const auto cut = MatchCorrelative(ahead, points, at, options);
  ASSERT_TRUE(cut.has_value());
  EXPECT_TRUE(cut->on_window_edge);
  EXPECT_NEAR(cut->pose_in_map.x_m, at.x_m + 1.5, 0.06);

  const OccupancyGrid map = HallMap();
  const Pose2D truth{6.3, 4.1, 0.35};
  const auto inside = MatchCorrelative(
      map, ScanToPoints(testing::CastScan(Hall(), truth, Spec(), 11), 20.0),
      {truth.x_m - 1, truth.y_m + 1, truth.yaw_rad - 0.05}, options);
  ASSERT_TRUE(inside.has_value());
  EXPECT_FALSE(inside->on_window_edge);
  EXPECT_NEAR(inside->pose_in_map.x_m, truth.x_m, 0.06);
}

}  // namespace
}  // namespace canary::mapping
