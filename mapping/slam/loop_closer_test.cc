#include "mapping/slam/loop_closer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "mapping/testing/synthetic_world.h"

namespace canary::mapping {
namespace {

using testing::Segment;

// A ring corridor 3 m wide around a 30 x 10 m block with a few doors and
// pillars: a loop of 80 m.
std::vector<Segment> Ring() {
  std::vector<Segment> w = {
      {0, 0, 36, 0},    {36, 0, 36, 16},   {36, 16, 0, 16}, {0, 16, 0, 0},
      {3, 3, 33, 3},    {33, 3, 33, 13},   {33, 13, 3, 13}, {3, 13, 3, 3},
      {10, 0, 10, 1},   {22, 16, 22, 15},  {36, 8, 35, 8},  {0, 5, 1, 5},
      {27, 0, 27, 0.8}, {14, 16, 14, 15.3}};
  for (double x : {6.0, 17.0, 29.0}) {
    w.push_back({x, 0.5, x + 0.4, 0.5});
    w.push_back({x + 0.4, 0.5, x + 0.4, 0.9});
    w.push_back({x + 0.4, 0.9, x, 0.9});
    w.push_back({x, 0.9, x, 0.5});
  }
  return w;
}

// Through 'corners' in 0.5 m steps, turning on the spot at each in
// 0.25 rad steps (the filter's processed scans).
std::vector<Pose2D> Path(
    const std::vector<std::pair<double, double>>& corners) {
  std::vector<Pose2D> out = {{corners[0].first, corners[0].second, 0}};
  for (std::size_t c = 1; c < corners.size(); ++c) {
    const auto [x0, y0] = corners[c - 1];
    const auto [x1, y1] = corners[c];
    const double yaw = std::atan2(y1 - y0, x1 - x0);
    while (std::abs(NormalizeAngle(yaw - out.back().yaw_rad)) > 1e-9) {
      const double turn =
          std::clamp(NormalizeAngle(yaw - out.back().yaw_rad), -0.25, 0.25);
      out.push_back({x0, y0, NormalizeAngle(out.back().yaw_rad + turn)});
    }
    const int steps = static_cast<int>(std::hypot(x1 - x0, y1 - y0) / 0.5);
    for (int i = 1; i <= steps; ++i) {
      const double t = static_cast<double>(i) / steps;
      out.push_back({x0 + t * (x1 - x0), y0 + t * (y1 - y0), yaw});
    }
  }
  return out;
}

// The ring's centre line, counter-clockwise, once round and 8 m on.
std::vector<Pose2D> Truth() {
  return Path({{1.5, 1.5},
               {34.5, 1.5},
               {34.5, 14.5},
               {1.5, 14.5},
               {1.5, 1.5},
               {9.5, 1.5}});
}

// A front end whose heading drifts by 0.2 degrees per metre driven: 18
// degrees and metres off when the loop comes round.
std::vector<StampedPose> Drifted(const std::vector<Pose2D>& truth) {
  std::vector<StampedPose> out = {{0, truth[0]}};
  for (std::size_t i = 1; i < truth.size(); ++i) {
    Pose2D step = Compose(Inverse(truth[i - 1]), truth[i]);
    step.yaw_rad += 0.2 * M_PI / 180 * std::hypot(step.x_m, step.y_m);
    out.push_back({static_cast<double>(i), Compose(out.back().pose, step)});
  }
  return out;
}

testing::ScanSpec Sick() {
  testing::ScanSpec spec;
  spec.beams = 181;
  spec.fov_rad = M_PI;
  spec.max_range_m = 20;
  spec.noise_m = 0.01;
  return spec;
}

double MaxError(const std::vector<StampedPose>& a,
                const std::vector<Pose2D>& truth) {
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    m = std::max(m, std::hypot(a[i].pose.x_m - truth[i].x_m,
                               a[i].pose.y_m - truth[i].y_m));
  return m;
}

double WallsOnWalls(const OccupancyGrid& map,
                    const std::vector<Segment>& world) {
  std::size_t occupied = 0, on = 0;
  map.ForEachOccupied(
      map.CellOf(-2, -2), map.CellOf(38, 18), 0.6, [&](const CellIndex& c) {
        const double x = (c.x + 0.5) * 0.05, y = (c.y + 0.5) * 0.05;
        occupied++;
        on += testing::DistanceToWalls(world, x, y) < 0.15;
      });
  return occupied ? static_cast<double>(on) / static_cast<double>(occupied) : 0;
}

// The front end comes round the loop 20 degrees and metres off; the loop
// closer finds the start again and pulls the whole trajectory back.
TEST(LoopCloserTest, ClosesALoopTheFrontEndMissed) {
  const auto world = Ring();
  const std::vector<Pose2D> truth = Truth();
  const std::vector<StampedPose> front_end = Drifted(truth);
  LoopCloser closer{LoopCloserOptions{}};
  std::vector<StampedPose> so_far;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    so_far.push_back(front_end[i]);
    const Status added = closer.AddNode(
        testing::CastScan(world, truth[i], Sick(), static_cast<uint32_t>(i)),
        so_far);
    ASSERT_TRUE(added) << added.error().message;
  }
  ASSERT_TRUE(closer.Finish(front_end));
  EXPECT_GT(MaxError(front_end, truth), 4.0);  // Worth closing.
  const std::vector<StampedPose> closed = closer.Trajectory();
  ASSERT_EQ(closed.size(), truth.size());
  EXPECT_LT(MaxError(closed, truth), 0.45);
  // The last stretch runs over the start: there the error is small.
  EXPECT_LT(std::hypot(closed.back().pose.x_m - truth.back().x_m,
                       closed.back().pose.y_m - truth.back().y_m),
            0.15);
  const LoopCloserStats& st = closer.stats();
  EXPECT_GT(st.closures, 3u) << st.searches << " searches, " << st.matches
                             << " matches, " << st.refused << " refused";
  EXPECT_EQ(st.submaps, truth.size() / 20);
  // The front end's heading error is a bias, which least squares only
  // spreads out: a degree or so is left, which smears walls 20 m away.
  OccupancyGrid drifted{OccupancyGridOptions{}};
  for (std::size_t i = 0; i < truth.size(); ++i)
    drifted.InsertScan(
        front_end[i].pose,
        testing::CastScan(world, truth[i], Sick(), static_cast<uint32_t>(i)));
  EXPECT_LT(WallsOnWalls(drifted, world), 0.35);
  EXPECT_GT(WallsOnWalls(closer.RenderMap(), world), 0.6);
}

// Out along one corridor and never back: no submap is old and near at
// once, so nothing is searched and nothing moves.
TEST(LoopCloserTest, NoLoopNoSearch) {
  const auto world = Ring();
  std::vector<Pose2D> truth = Truth();
  truth.resize(60);  // 30 m along the south corridor.
  const std::vector<StampedPose> front_end = Drifted(truth);
  LoopCloser closer{LoopCloserOptions{}};
  std::vector<StampedPose> so_far;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    so_far.push_back(front_end[i]);
    ASSERT_TRUE(
        closer.AddNode(testing::CastScan(world, truth[i], Sick()), so_far));
  }
  EXPECT_EQ(closer.stats().searches, 0u);
  EXPECT_EQ(closer.stats().closures, 0u);
  const std::vector<StampedPose> out = closer.Trajectory();
  for (std::size_t i = 0; i < out.size(); ++i)
    EXPECT_NEAR(out[i].pose.x_m, front_end[i].pose.x_m, 1e-9);
}

// A ring of bare corridors, 60 x 14 m: along its straights every place
// looks the same. The robot starts in the middle of the south one, goes
// round and back along it; its odometry over-counted the first straight by
// 5 %, so it comes back 1.7 m off along the corridor. Nothing it sees on the
// way back tells the old places apart, so the closer must not close: any
// edge would be a guess. Without the ambiguity test it does.
TEST(LoopCloserTest, ABareCorridorIsNotClosedOnAGuess) {
  const std::vector<Segment> world = {
      {0, 0, 60, 0}, {60, 0, 60, 14}, {60, 14, 0, 14}, {0, 14, 0, 0},
      {3, 3, 57, 3}, {57, 3, 57, 11}, {57, 11, 3, 11}, {3, 11, 3, 3}};
  // Back no further than where the scans of the start saw no corner.
  const std::vector<Pose2D> truth = Path({{25, 1.5},
                                          {58.5, 1.5},
                                          {58.5, 12.5},
                                          {1.5, 12.5},
                                          {1.5, 1.5},
                                          {35, 1.5}});
  std::vector<StampedPose> front_end = {{0, truth[0]}};
  bool first_straight = true;
  for (std::size_t i = 1; i < truth.size(); ++i) {
    Pose2D step = Compose(Inverse(truth[i - 1]), truth[i]);
    if (std::abs(step.yaw_rad) > 1e-9) first_straight = false;
    if (first_straight) step.x_m *= 1.05;
    front_end.push_back(
        {static_cast<double>(i), Compose(front_end.back().pose, step)});
  }
  const auto run = [&](const LoopCloserOptions& options) {
    auto closer = std::make_unique<LoopCloser>(options);
    std::vector<StampedPose> so_far;
    for (std::size_t i = 0; i < truth.size(); ++i) {
      so_far.push_back(front_end[i]);
      EXPECT_TRUE(closer->AddNode(
          testing::CastScan(world, truth[i], Sick(), static_cast<uint32_t>(i)),
          so_far));
    }
    EXPECT_TRUE(closer->Finish(front_end));
    return closer;
  };
  const auto careful = run(LoopCloserOptions{});
  const LoopCloserStats& st = careful->stats();
  EXPECT_GT(st.ambiguous, 10u) << st.matches << " matches";
  EXPECT_EQ(st.closures, 0u);
  const std::vector<StampedPose> out = careful->Trajectory();
  for (std::size_t i = 0; i < out.size(); ++i)
    ASSERT_NEAR(std::hypot(out[i].pose.x_m - front_end[i].pose.x_m,
                           out[i].pose.y_m - front_end[i].pose.y_m),
                0, 1e-9)
        << i;

  LoopCloserOptions guessing;
  guessing.matcher.ambiguity_radius_m = 0;
  EXPECT_GT(run(guessing)->stats().closures, 0u);
}

TEST(LoopCloserTest, BadInputIsRefused) {
  const auto world = Ring();
  LoopCloser closer{LoopCloserOptions{}};
  const LaserScan scan = testing::CastScan(world, {1.5, 1.5, 0}, Sick());
  // The trajectory must have one pose per node plus the new one.
  auto r = closer.AddNode(scan, {});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "bad_input");
  EXPECT_FALSE(closer.AddNode(scan, {{0, {NAN, 0, 0}}}));
  EXPECT_EQ(closer.stats().nodes, 0u);
  EXPECT_TRUE(closer.AddNode(scan, {{0, {1.5, 1.5, 0}}}));
  EXPECT_FALSE(closer.AddNode(scan, {{0, {1.5, 1.5, 0}}}));
  EXPECT_EQ(closer.stats().nodes, 1u);
  EXPECT_FALSE(closer.Finish({}));
}

}  // namespace
}  // namespace canary::mapping
