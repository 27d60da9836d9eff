#include "mapping/slam/rbpf_slam.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "mapping/testing/synthetic_world.h"

namespace canary::mapping {
namespace {

using testing::Segment;

// A ring corridor 3 m wide around a 20 x 8 m block, with alcoves and
// pillars so that no stretch is a featureless tube: the loop a robot must
// close after 66 m.
std::vector<Segment> Ring() {
  std::vector<Segment> w = {
      // Outer wall, 26 x 14 m.
      {0, 0, 26, 0},
      {26, 0, 26, 14},
      {26, 14, 0, 14},
      {0, 14, 0, 0},
      // Inner block.
      {3, 3, 23, 3},
      {23, 3, 23, 11},
      {23, 11, 3, 11},
      {3, 11, 3, 3},
  };
  // Pillars along the corridors (0.4 m boxes).
  auto box = [&w](double x, double y) {
    w.push_back({x, y, x + 0.4, y});
    w.push_back({x + 0.4, y, x + 0.4, y + 0.4});
    w.push_back({x + 0.4, y + 0.4, x, y + 0.4});
    w.push_back({x, y + 0.4, x, y});
  };
  for (double x : {6.0, 11.0, 17.0, 21.0}) box(x, 0.4);
  for (double x : {5.0, 9.5, 15.0, 20.0}) box(x, 13.2);
  box(0.4, 7.0);
  box(25.2, 5.0);
  box(25.2, 9.0);
  return w;
}

struct Drive {
  std::vector<Pose2D> truth;
  std::vector<Pose2D> odometry;
};

// Once around the ring's centre line, counter-clockwise, and 6 m beyond the
// start: 0.1 m steps. The odometry over-reads distance by 2 % and drifts in
// heading by 1 degree per metre, plus noise.
Drive DriveTheRing(uint32_t seed) {
  const std::vector<std::pair<double, double>> corners = {
      {1.5, 1.5},  {24.5, 1.5}, {24.5, 12.5},
      {1.5, 12.5}, {1.5, 1.5},  {7.5, 1.5}};
  Drive d;
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  Pose2D odom{1.5, 1.5, 0};
  Pose2D prev{1.5, 1.5, 0};
  d.truth.push_back(prev);
  d.odometry.push_back(odom);
  for (std::size_t c = 1; c < corners.size(); ++c) {
    const double x0 = corners[c - 1].first, y0 = corners[c - 1].second;
    const double x1 = corners[c].first, y1 = corners[c].second;
    const double heading = std::atan2(y1 - y0, x1 - x0);
    const int steps = static_cast<int>(std::hypot(x1 - x0, y1 - y0) / 0.1);
    for (int i = 1; i <= steps; ++i) {
      const double t = static_cast<double>(i) / steps;
      // Turn at the corner over the first metre.
      const double turn = NormalizeAngle(heading - prev.yaw_rad);
      const Pose2D now{
          x0 + t * (x1 - x0), y0 + t * (y1 - y0),
          NormalizeAngle(prev.yaw_rad + std::clamp(turn, -0.16, 0.16))};
      const Pose2D step = Compose(Inverse(prev), now);
      const double dist = std::hypot(step.x_m, step.y_m);
      const Pose2D noisy{step.x_m * 1.02 + 0.002 * n(rng),
                         step.y_m + 0.002 * n(rng),
                         step.yaw_rad + dist * (M_PI / 180) + 0.002 * n(rng)};
      odom = Compose(odom, noisy);
      d.truth.push_back(now);
      d.odometry.push_back(odom);
      prev = now;
    }
  }
  return d;
}

struct SlamRun {
  double max_error_m = 0;
  double final_error_m = 0;
  double odometry_final_error_m = 0;
  std::vector<StampedPose> trajectory;
  double walls_on_walls = 0;  // Occupied cells within 0.15 m of a wall.
  RbpfStats stats;
};

// A SICK LMS: 181 beams over 180 degrees ahead, 20 m used.
testing::ScanSpec SickSpec() {
  testing::ScanSpec spec;
  spec.beams = 181;
  spec.fov_rad = M_PI;
  spec.max_range_m = 20;
  return spec;
}

SlamRun RunSlam(uint64_t seed, int particles, bool sample_around_mode = false) {
  const auto world = Ring();
  const Drive drive = DriveTheRing(7);
  RbpfOptions options;
  options.particles = particles;
  options.seed = seed;
  options.sample_around_mode = sample_around_mode;
  testing::ScanSpec spec = SickSpec();
  spec.noise_m = 0.01;
  RbpfSlam slam(options);
  SlamRun run;
  for (std::size_t i = 0; i < drive.truth.size(); ++i) {
    const LaserScan scan =
        CastScan(world, drive.truth[i], spec, static_cast<uint32_t>(i + 1));
    auto pose = slam.AddScan(scan, drive.odometry[i], static_cast<double>(i));
    EXPECT_TRUE(pose.has_value()) << pose.error().message;
  }
  run.trajectory = slam.BestTrajectory();
  for (const StampedPose& p : run.trajectory) {
    const Pose2D& t = drive.truth[static_cast<std::size_t>(p.t_s)];
    run.max_error_m = std::max(
        run.max_error_m, std::hypot(p.pose.x_m - t.x_m, p.pose.y_m - t.y_m));
  }
  const StampedPose& last = run.trajectory.back();
  const Pose2D& t = drive.truth[static_cast<std::size_t>(last.t_s)];
  run.final_error_m = std::hypot(last.pose.x_m - t.x_m, last.pose.y_m - t.y_m);
  run.odometry_final_error_m =
      std::hypot(drive.odometry.back().x_m - drive.truth.back().x_m,
                 drive.odometry.back().y_m - drive.truth.back().y_m);
  std::size_t occupied = 0, on_walls = 0;
  const OccupancyGrid& map = slam.BestMap();
  map.ForEachOccupied(
      map.CellOf(-2, -2), map.CellOf(28, 16), 0.6, [&](const CellIndex& c) {
        const double x = (c.x + 0.5) * 0.05, y = (c.y + 0.5) * 0.05;
        occupied++;
        on_walls += testing::DistanceToWalls(world, x, y) < 0.15;
      });
  run.walls_on_walls =
      occupied ? static_cast<double>(on_walls) / static_cast<double>(occupied)
               : 0;
  run.stats = slam.stats();
  return run;
}

TEST(RbpfSlamTest, ClosesTheLoopThatOdometryCannot) {
  const SlamRun run = RunSlam(1, 15);
  // The test is only worth something if odometry alone is far off.
  EXPECT_GT(run.odometry_final_error_m, 2.0);
  EXPECT_LT(run.max_error_m, 0.3) << "final " << run.final_error_m;
  EXPECT_LT(run.final_error_m, 0.15);
  EXPECT_GT(run.walls_on_walls, 0.95);
  EXPECT_GT(run.stats.processed, 100u);
  EXPECT_EQ(run.stats.icp_failures, 0u);
  EXPECT_EQ(run.stats.icp_refused, 0u);  // Odometry drifts, but not so far.
}

// ICP steps that contradict odometry by far more than wheels err are
// disputed and counted (with no scans in between to chain through,
// odometry is used); with the gates off the same step is used.
TEST(RbpfSlamTest, AnIcpStepFarFromOdometryIsRefused) {
  const auto world = Ring();
  const testing::ScanSpec spec = SickSpec();
  auto run = [&](bool gates) {
    RbpfOptions options;
    options.particles = 3;
    if (!gates) {
      options.icp_max_turn_disagreement_rad = 0;
      options.icp_max_shift_disagreement_m = 0;
    }
    RbpfSlam slam(options);
    // The robot drives 0.6 m along the south corridor, twice. The first
    // time the odometry claims a 0.25 rad turn the scans do not show; the
    // second time it claims 0.35 m more than the scans show.
    const Pose2D start{1.5, 1.5, 0}, one{2.1, 1.5, 0}, two{2.7, 1.5, 0};
    EXPECT_TRUE(slam.AddScan(CastScan(world, start, spec), start, 0));
    EXPECT_TRUE(slam.AddScan(CastScan(world, one, spec), {2.1, 1.5, 0.25}, 1));
    EXPECT_TRUE(slam.AddScan(CastScan(world, two, spec), {3.05, 1.5, 0.25}, 2));
    return slam.stats();
  };
  const RbpfStats gated = run(true);
  EXPECT_EQ(gated.processed, 3u);
  EXPECT_EQ(gated.icp_refused, 2u);
  const RbpfStats open = run(false);
  EXPECT_EQ(open.icp_refused, 0u);
  EXPECT_EQ(open.icp_failures, 0u);
}

// The wheels slip through a turn on the spot: odometry reads half of it.
// One ICP across the whole turn starts too far off to find it; registered
// again scan by scan, the disputed step comes out right.
TEST(RbpfSlamTest, ADisputedStepIsRegisteredAgainScanByScan) {
  const auto world = Ring();
  const testing::ScanSpec spec = SickSpec();
  struct Outcome {
    RbpfStats stats;
    double yaw_rad = 0;
  };
  // The robot turns 0.72 rad on the spot in nine scans; odometry reads
  // 0.27. 'pause_scans' scans standing still before the last one overflow
  // the store of skipped scans.
  auto run = [&](bool rechain, bool split = false, int particles = 1,
                 int pause_scans = 0) {
    RbpfOptions options;
    options.particles = particles;
    options.motion = {0, 0, 0, 0};
    options.icp_rechain_disputed = rechain;
    options.icp_dispute_split = split;
    // No correction from the map: the pose is the motion estimate.
    options.climb.max_evaluations = 0;
    // ICP finds a 0.05 rad error of its guess, not a 0.1 rad one.
    options.icp.max_correspondence_m = 0.1;
    RbpfSlam slam(options);
    Outcome out;
    auto add = [&](int k, double t) {
      const Pose2D truth{1.5, 1.5, 0.08 * k}, odometry{1.5, 1.5, 0.03 * k};
      auto pose = slam.AddScan(CastScan(world, truth, spec), odometry, t);
      EXPECT_TRUE(pose.has_value());
      if (pose) out.yaw_rad = pose->yaw_rad;
    };
    for (int k = 0; k <= 8; ++k) add(k, k);
    for (int i = 0; i < pause_scans; ++i) add(8, 9 + i);
    add(9, 9 + pause_scans);
    out.stats = slam.stats();
    return out;
  };
  const Outcome rechained = run(true);
  EXPECT_EQ(rechained.stats.processed, 2u);
  EXPECT_EQ(rechained.stats.icp_refused + rechained.stats.icp_failures, 1u);
  EXPECT_EQ(rechained.stats.icp_rechained, 1u);
  EXPECT_NEAR(rechained.yaw_rad, 0.72, 0.02);
  const Outcome gap = run(false);
  EXPECT_EQ(gap.stats.icp_refused + gap.stats.icp_failures, 1u);
  EXPECT_EQ(gap.stats.icp_rechained, 0u);
  EXPECT_NEAR(gap.yaw_rad, 0.27, 0.02);  // Odometry's.
  // 200 scans of standing still in the middle: the turn before them is
  // still in the chain.
  const Outcome paused = run(true, false, 1, 200);
  EXPECT_EQ(paused.stats.processed, 2u);
  EXPECT_EQ(paused.stats.icp_rechained, 1u);
  EXPECT_NEAR(paused.yaw_rad, 0.72, 0.02);
  // The chain disagrees with odometry too: two particles follow one each;
  // a single particle cannot split.
  EXPECT_EQ(run(true, true, 2).stats.icp_split, 1u);
  EXPECT_EQ(run(true, true, 1).stats.icp_split, 0u);
}

TEST(RbpfSlamTest, DeterministicForASeed) {
  const SlamRun a = RunSlam(3, 5);
  const SlamRun b = RunSlam(3, 5);
  ASSERT_EQ(a.trajectory.size(), b.trajectory.size());
  for (std::size_t i = 0; i < a.trajectory.size(); ++i) {
    ASSERT_EQ(a.trajectory[i].pose.x_m, b.trajectory[i].pose.x_m) << i;
    ASSERT_EQ(a.trajectory[i].pose.yaw_rad, b.trajectory[i].pose.yaw_rad) << i;
  }
}

// Drawing each pose around its match's mode spreads the particles by what
// the scans cannot tell: on the ring the loop still closes as tightly and a
// seed still fixes the run, but the poses are not the modes' any more and
// the map comes out blurred (86-96 % of its wall cells within 15 cm of a
// wall, by the standard library's normal draws, against over 95 % without;
// that blur is why it is off by default).
TEST(RbpfSlamTest, SamplingAroundTheModeStillClosesTheLoop) {
  const SlamRun modes = RunSlam(1, 15);
  const SlamRun sampled = RunSlam(1, 15, true);
  EXPECT_LT(sampled.max_error_m, 0.3) << "final " << sampled.final_error_m;
  EXPECT_LT(sampled.final_error_m, 0.15);
  EXPECT_GT(sampled.walls_on_walls, 0.8);
  EXPECT_GT(modes.walls_on_walls, 0.95);
  ASSERT_EQ(modes.trajectory.size(), sampled.trajectory.size());
  double largest_difference_m = 0;
  for (std::size_t i = 0; i < modes.trajectory.size(); ++i) {
    largest_difference_m = std::max(
        largest_difference_m,
        std::hypot(
            modes.trajectory[i].pose.x_m - sampled.trajectory[i].pose.x_m,
            modes.trajectory[i].pose.y_m - sampled.trajectory[i].pose.y_m));
  }
  EXPECT_GT(largest_difference_m, 0.001);
  const SlamRun again = RunSlam(1, 15, true);
  ASSERT_EQ(again.trajectory.size(), sampled.trajectory.size());
  for (std::size_t i = 0; i < again.trajectory.size(); ++i)
    ASSERT_EQ(again.trajectory[i].pose.x_m, sampled.trajectory[i].pose.x_m);
}

// A filter started in another filter's map goes on in that map's frame
// from the pose it is given, whatever its own odometry's origin; StartIn
// refuses once scans came, a NaN pose and a map of other cells.
TEST(RbpfSlamTest, StartInContinuesAnotherFiltersMap) {
  const auto world = Ring();
  const Drive drive = DriveTheRing(7);
  testing::ScanSpec spec = SickSpec();
  spec.noise_m = 0.01;
  RbpfOptions options;
  options.particles = 5;
  const std::size_t half = drive.truth.size() / 2;
  RbpfSlam first(options);
  for (std::size_t i = 0; i < half; ++i) {
    ASSERT_TRUE(first.AddScan(
        CastScan(world, drive.truth[i], spec, static_cast<uint32_t>(i + 1)),
        drive.odometry[i], static_cast<double>(i)));
  }
  RbpfSlam second(options);
  OccupancyGridOptions coarse = options.grid;
  coarse.resolution_m = 0.1;
  EXPECT_FALSE(second.StartIn(OccupancyGrid(coarse), drive.truth[half]));
  EXPECT_FALSE(second.StartIn(first.BestMap(), {NAN, 0, 0}));
  // The filter's map frame is the truth's here (odometry starts there).
  ASSERT_TRUE(second.StartIn(first.BestMap(), drive.truth[half]));
  const Pose2D origin = drive.odometry[half];
  Pose2D last;
  for (std::size_t i = half; i < drive.truth.size(); ++i) {
    const auto pose = second.AddScan(
        CastScan(world, drive.truth[i], spec, static_cast<uint32_t>(i + 1)),
        Compose(Inverse(origin), drive.odometry[i]), static_cast<double>(i));
    ASSERT_TRUE(pose.has_value());
    last = *pose;
  }
  EXPECT_FALSE(second.StartIn(first.BestMap(), drive.truth[half]));
  EXPECT_LT(std::hypot(last.x_m - drive.truth.back().x_m,
                       last.y_m - drive.truth.back().y_m),
            0.3);
  EXPECT_EQ(second.BestTrajectory().front().pose.x_m, drive.truth[half].x_m);
}

TEST(RbpfSlamTest, BadInputChangesNothing) {
  RbpfSlam slam({});
  LaserScan empty;
  EXPECT_FALSE(slam.AddScan(empty, {0, 0, 0}, 0).has_value());
  testing::ScanSpec spec;
  const LaserScan scan = CastScan(Ring(), {1.5, 1.5, 0}, spec);
  EXPECT_FALSE(slam.AddScan(scan, {NAN, 0, 0}, 0).has_value());
  EXPECT_FALSE(slam.AddScan(scan, {0, 0, 0}, NAN).has_value());
  EXPECT_EQ(slam.stats().scans, 0u);
  EXPECT_TRUE(slam.BestTrajectory().empty());
  ASSERT_TRUE(slam.AddScan(scan, {0, 0, 0}, 0).has_value());
  EXPECT_EQ(slam.BestTrajectory().size(), 1u);
  // One map shared by all particles at the start.
  EXPECT_EQ(slam.UniqueTiles(), slam.BestMap().tile_count());
}

}  // namespace
}  // namespace canary::mapping
