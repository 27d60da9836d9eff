#include "server/core/mission.h"

#include <gtest/gtest.h>

#include <cmath>

namespace canary::server {
namespace {

using mapping::Point2D;

// An L-shaped route: 10 m east, then 5 m north.
Mission Driving() {
  Mission m;
  m.mode = MissionMode::kGoal;
  m.state = MissionState::kDriving;
  m.path = {{0, 0}, {10, 0}, {10, 5}};
  m.length_m = PathLength(m.path, 0);
  m.path_index = 1;
  return m;
}

TEST(MissionBookkeepingTest, RouteGeometry) {
  EXPECT_DOUBLE_EQ(PathLength({{0, 0}, {3, 4}, {3, 10}}, 0), 11);
  EXPECT_DOUBLE_EQ(PathLength({{0, 0}, {3, 4}, {3, 10}}, 1), 6);
  EXPECT_DOUBLE_EQ(PathLength({{0, 0}}, 0), 0);
  double t = -1;
  EXPECT_DOUBLE_EQ(DistanceToSegment({5, 2}, {0, 0}, {10, 0}, &t), 2);
  EXPECT_DOUBLE_EQ(t, 0.5);
  EXPECT_DOUBLE_EQ(DistanceToSegment({-3, 4}, {0, 0}, {10, 0}, &t), 5);
  EXPECT_DOUBLE_EQ(t, 0);  // Before the start: the start.
  EXPECT_DOUBLE_EQ(DistanceToSegment({1, 1}, {2, 2}, {2, 2}, nullptr),
                   std::sqrt(2.0));  // A point-long leg.
}

TEST(MissionBookkeepingTest, ProgressFollowsTheLegTheRobotIsOn) {
  Mission m = Driving();
  // Half way along the first leg, a little off it.
  RouteProgress p = ProgressAlong(m, {5, 0.2}, 0.5);
  EXPECT_EQ(p.leg, 1u);
  EXPECT_NEAR(p.remaining_m, std::hypot(5, 0.2) + 5, 1e-9);
  EXPECT_NEAR(p.progress_pct, 100 * (1 - p.remaining_m / 15), 1e-9);
  EXPECT_NEAR(p.eta_s, p.remaining_m / 0.5, 1e-9);
  EXPECT_TRUE(p.changed);  // Nothing shown yet.
  // Round the corner: the second leg.
  p = ProgressAlong(m, {10.1, 2}, 0.5);
  EXPECT_EQ(p.leg, 2u);
  EXPECT_NEAR(p.remaining_m, std::hypot(0.1, 3), 1e-9);
  // At the end nothing remains, and never more than 100 %.
  m.path_index = 2;
  p = ProgressAlong(m, {10, 5}, 0.5);
  EXPECT_NEAR(p.remaining_m, 0, 1e-9);
  EXPECT_DOUBLE_EQ(p.progress_pct, 100);
  // Behind the start: 0 %, not negative.
  m.path_index = 1;
  EXPECT_DOUBLE_EQ(ProgressAlong(m, {-5, 0}, 0.5).progress_pct, 0);
}

TEST(MissionBookkeepingTest, OnlyAVisibleChangeIsSentAgain) {
  Mission m = Driving();
  RouteProgress p = ProgressAlong(m, {5, 0}, 0.5);
  m.progress_pct = p.progress_pct;
  m.eta_s = p.eta_s;
  // 0.5 % on and 1 s sooner: not worth a frame.
  EXPECT_FALSE(ProgressAlong(m, {5.075, 0}, 0.5).changed);
  // 1 % on (0.15 m of 15 m): sent.
  EXPECT_TRUE(ProgressAlong(m, {5.16, 0}, 0.5).changed);
}

TEST(MissionBookkeepingTest, TheEtaUsesTheRobotsOwnPaceOnceItIsKnown) {
  Mission m = Driving();
  EXPECT_DOUBLE_EQ(EtaSpeedMps(m, 0.4), 0.4);
  m.driving_s = 4;  // Too short to tell.
  m.driven_m = 4;
  EXPECT_DOUBLE_EQ(EtaSpeedMps(m, 0.4), 0.4);
  m.driving_s = 10;
  m.driven_m = 8;
  EXPECT_DOUBLE_EQ(EtaSpeedMps(m, 0.4), 0.8);
  m.driven_m = 0.2;  // Pushed against something: not a pace.
  EXPECT_DOUBLE_EQ(EtaSpeedMps(m, 0.4), 0.4);
}

TEST(MissionBookkeepingTest, FailedGoalsAreCountedByPlaceAndGivenUp) {
  Mission m;
  m.mode = MissionMode::kExplore;
  CountFailedGoal(m, {5, 5});
  CountFailedGoal(m, {5.5, 5});  // The same goal, seen again.
  ASSERT_EQ(m.failed_goals.size(), 1u);
  EXPECT_EQ(m.failed_goals[0].second, 2);
  CountFailedGoal(m, {9, 9});
  ASSERT_EQ(m.failed_goals.size(), 2u);
  EXPECT_EQ(GivenUpGoals(m, 2).size(), 1u);
  // Given up outright: raised to the limit, not lowered.
  GiveUpGoal(m, {9.2, 9}, 2);
  GiveUpGoal(m, {5, 5}, 1);
  EXPECT_EQ(m.failed_goals[0].second, 2);
  EXPECT_EQ(m.failed_goals[1].second, 2);
  EXPECT_EQ(GivenUpGoals(m, 2).size(), 2u);
  GiveUpGoal(m, {-20, 0}, 2);  // New: remembered at the limit.
  EXPECT_EQ(GivenUpGoals(m, 2).size(), 3u);
  // Memory is bounded.
  for (int i = 0; i < 2000; ++i) RememberGoal(m, {100.0 + 3 * i, 0}, 2);
  EXPECT_EQ(m.failed_goals.size(), kMaxFailedGoals);
}

// 20 m x 20 m of free space at 0.1 m, origin at (0, 0), with a wall along
// x = 5 from y = -10 up to y = 2 (a corner to go round).
mapping::ClearanceRaster OpenSpaceWithAWall() {
  mapping::ClearanceRaster r;
  r.ix0 = -100;
  r.iy0 = -100;
  r.width = r.height = 200;
  r.resolution_m = 0.1;
  r.clearance_m.assign(200 * 200, 5.0f);
  r.known_free.assign(200 * 200, 1);
  r.observed.assign(200 * 200, 1);
  for (int64_t iy = -100; iy < 20; ++iy) {
    for (int64_t ix = 40; ix < 60; ++ix) {
      const double d = std::abs((ix + 0.5) * 0.1 - 5.0);
      r.clearance_m[r.Index(ix, iy)] = static_cast<float>(d);
      if (d < 0.1) r.known_free[r.Index(ix, iy)] = 0;
    }
  }
  return r;
}

TEST(MissionBookkeepingTest,
     AReplannedRouteStartsWhereTheRobotIsNowIfThatLegIsClear) {
  const auto raster = OpenSpaceWithAWall();
  mapping::GridPlannerOptions grid;
  grid.robot_radius_m = 0.3;
  grid.margin_m = 0.1;
  const std::vector<Point2D> route = {{0, 0}, {2, 0}, {2, 5}, {8, 5}};
  // Hardly moved: the route as planned.
  EXPECT_EQ(RouteFromHere(route, {0.05, 0}, raster, grid).size(), 4u);
  // Drove on towards (2, 0): straight to the third point.
  auto r = RouteFromHere(route, {1.5, 0.5}, raster, grid);
  ASSERT_EQ(r.size(), 3u);
  EXPECT_DOUBLE_EQ(r[0].x_m, 1.5);
  EXPECT_DOUBLE_EQ(r[1].y_m, 5);
  // Behind the wall from the third point: the second, if it is clear.
  const std::vector<Point2D> round = {{0, 0}, {4, 4}, {6, 4}, {6, -5}};
  r = RouteFromHere(round, {3, -5}, raster, grid);
  ASSERT_EQ(r.size(), 4u);
  EXPECT_DOUBLE_EQ(r[0].x_m, 3);
  EXPECT_DOUBLE_EQ(r[1].x_m, 4);
  // Neither leg clear (the robot is on the wall's far side): as planned.
  const std::vector<Point2D> west = {{0, 0}, {2, 0}, {3, 0}, {4, 0}};
  r = RouteFromHere(west, {8, -5}, raster, grid);
  ASSERT_EQ(r.size(), 4u);
  EXPECT_DOUBLE_EQ(r[0].x_m, 0);
}

TEST(MissionBookkeepingTest, TheRobotIsSentItsRouteInItsOwnOdometryFrame) {
  const std::vector<Point2D> route = {{1, 0}, {1.0004, 2}};
  // No correction known: site coordinates, to the millimetre.
  auto out = RouteInOdometryFrame(route, std::nullopt);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_DOUBLE_EQ(out[1][0], 1.0);
  // The odometry frame is the site frame turned 90 degrees and moved by
  // (10, 0): site (1, 0) is odometry (10, 1).
  const mapping::Pose2D odometry_from_site{10, 0, M_PI / 2};
  out = RouteInOdometryFrame(route, odometry_from_site);
  EXPECT_NEAR(out[0][0], 10, 1e-9);
  EXPECT_NEAR(out[0][1], 1, 1e-9);
  EXPECT_NEAR(out[1][0], 8, 1e-9);
  EXPECT_NEAR(out[1][1], 1, 1e-9);
}

}  // namespace
}  // namespace canary::server
