#include "mapping/slam/likelihood_field.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "mapping/testing/synthetic_world.h"

namespace canary::mapping {
namespace {

using testing::Segment;

// A 10 x 8 m room with a box in it. The east wall, x = 10.01, runs through
// the middle of a column of 5 cm cells, [10.00, 10.05).
std::vector<Segment> Room() {
  return {{0, 0, 10.01, 0}, {10.01, 0, 10.01, 8}, {10.01, 8, 0, 8},
          {0, 8, 0, 0},     {6, 3, 7, 3},         {7, 3, 7, 4},
          {7, 4, 6, 4},     {6, 4, 6, 3}};
}

// The room's map as the filter would have it after a few scans from 'at'.
OccupancyGrid RoomMap(const Pose2D& at) {
  OccupancyGrid map{OccupancyGridOptions{}};
  testing::ScanSpec spec;
  spec.beams = 3600;  // Every 5 cm cell of the walls gets hits.
  for (int i = 0; i < 3; ++i)
    map.InsertScan(at, testing::CastScan(Room(), at, spec));
  return map;
}

TEST(LikelihoodFieldTest, PeaksOnWallsAndFadesWithinThreeSigma) {
  const OccupancyGrid map = RoomMap({3, 4, 0});
  LikelihoodFieldOptions options;
  const LikelihoodField field(map, -1, -1, 11, 9, options);
  ASSERT_FALSE(field.empty());
  // On the wall cell's centre, and one cell (one sigma) off it (y = 6: the
  // box hides the wall at y 3..4 from the sensor).
  EXPECT_NEAR(field.At(10.025, 6.0), 1.0, 1e-3);
  EXPECT_NEAR(field.At(10.025 - options.sigma_m, 6.0), std::exp(-0.5), 1e-3);
  // Open floor and the far side of the window: nothing.
  EXPECT_NEAR(field.At(5.0, 6.0), 0.0, 1e-6);
  EXPECT_NEAR(field.LogAt(50.0, 4.0), std::log(options.z_rand), 1e-6);
  EXPECT_NEAR(field.LogAt(NAN, 4.0), std::log(options.z_rand), 1e-6);
  // Monotonic away from the wall.
  double previous = 2;
  for (double d = 0.0; d <= 0.2; d += 0.02) {
    const double f = field.At(10.025 - d, 6.0);
    EXPECT_LE(f, previous + 1e-9) << d;
    previous = f;
  }
}

TEST(LikelihoodFieldTest, AnEmptyWindowIsEmpty) {
  const OccupancyGrid map = RoomMap({3, 4, 0});
  const LikelihoodField far_away(map, 100, 100, 110, 110, {});
  EXPECT_TRUE(far_away.empty());
  const LikelihoodField inverted(map, 5, 5, 1, 1, {});
  EXPECT_TRUE(inverted.empty());
  EXPECT_NEAR(inverted.LogAt(3, 3), std::log(LikelihoodFieldOptions{}.z_rand),
              1e-6);
}

// Built around a scan's end points, the field is the whole-box field there
// and nothing far from them.
TEST(LikelihoodFieldTest, AroundPointsItIsTheBoxFieldNearThem) {
  const OccupancyGrid map = RoomMap({3, 4, 0});
  const LikelihoodField box(map, -1, -1, 11, 9, {});
  const std::vector<Point2D> points = {{10.0, 6.0}, {10.0, 6.5}, {5.0, 0.0}};
  const LikelihoodField near(map, points, 0.5, LikelihoodFieldOptions{});
  ASSERT_FALSE(near.empty());
  // (Within a cell of the margin: interpolation reaches one cell out.)
  for (double dx = -0.45; dx <= 0.45; dx += 0.05) {
    for (double dy = -0.45; dy <= 0.45; dy += 0.05) {
      EXPECT_NEAR(near.At(10.0 + dx, 6.0 + dy), box.At(10.0 + dx, 6.0 + dy),
                  1e-6);
      EXPECT_NEAR(near.At(5.0 + dx, 0.0 + dy), box.At(5.0 + dx, 0.0 + dy),
                  1e-6);
    }
  }
  // The west wall is far from every point: not computed.
  EXPECT_GT(box.At(0.025, 4.0), 0.5);
  EXPECT_EQ(near.At(0.025, 4.0), 0.0);
  // No finite point: an empty field.
  const LikelihoodField none(map, {{NAN, 1.0}}, 0.5, LikelihoodFieldOptions{});
  EXPECT_TRUE(none.empty());
}

// A model shared between fields (as the filter shares one between its
// particles) gives what a field's own model gives, and its kernel of logs
// is log(z_hit f + z_rand).
TEST(LikelihoodFieldTest, ASharedModelGivesTheSameField) {
  const OccupancyGrid map = RoomMap({3, 4, 0});
  LikelihoodFieldOptions options;
  options.sigma_m = 0.08;
  options.z_rand = 0.1;
  options.z_hit = 0.9;
  const auto model = std::make_shared<const LikelihoodModel>(
      map.options().resolution_m, options);
  const std::vector<Point2D> points = {{10.0, 6.0}, {6.5, 3.0}, {0.0, 2.0}};
  const LikelihoodField own(map, points, 0.5, options);
  const LikelihoodField first(map, points, 0.5, model);
  const LikelihoodField second(map, {{10.0, 6.0}}, 0.5, model);
  for (double x = 9.5; x <= 10.5; x += 0.07) {
    for (double y = 5.5; y <= 6.5; y += 0.07) {
      EXPECT_EQ(first.At(x, y), own.At(x, y));
      EXPECT_EQ(second.At(x, y), own.At(x, y));
      EXPECT_EQ(first.LogAt(x, y), own.LogAt(x, y));
    }
  }
  for (int64_t dy = -model->reach(); dy <= model->reach(); ++dy) {
    for (int64_t dx = -model->reach(); dx <= model->reach(); ++dx) {
      EXPECT_NEAR(model->LogKernelRow(dy)[dx],
                  std::log(0.9 * model->KernelRow(dy)[dx] + 0.1), 1e-6);
    }
  }
  EXPECT_FLOAT_EQ(model->log_floor(), std::log(0.1f));
  // 8 cm sigma on 5 cm cells: the kernel reaches ceil(0.24 / 0.05) cells.
  EXPECT_EQ(model->reach(), 5);
  EXPECT_FLOAT_EQ(model->KernelRow(0)[0], 1.0f);
  EXPECT_NEAR(model->KernelRow(0)[2], std::exp(-0.01 / (2 * 0.0064)), 1e-6);
}

// The scan seen from the true pose scores best, and the hill climb gets
// there from a guess 12 cm and 2 degrees off.
TEST(LikelihoodFieldTest, HillClimbFindsThePoseTheScanWasTakenFrom) {
  const OccupancyGrid map = RoomMap({3, 4, 0});
  const Pose2D truth{4.2, 3.1, 0.3};
  testing::ScanSpec spec;
  spec.noise_m = 0.01;
  const auto points = ScanToPoints(testing::CastScan(Room(), truth, spec, 7));
  const LikelihoodField field(map, -1, -1, 11, 9, {});
  const double at_truth = field.LogLikelihood(truth, points);
  for (const Pose2D& off :
       {Pose2D{0.1, 0, 0}, Pose2D{0, -0.1, 0}, Pose2D{0, 0, 0.05}}) {
    const Pose2D p{truth.x_m + off.x_m, truth.y_m + off.y_m,
                   truth.yaw_rad + off.yaw_rad};
    EXPECT_LT(field.LogLikelihood(p, points), at_truth);
  }
  const Pose2D guess{truth.x_m + 0.08, truth.y_m - 0.09, truth.yaw_rad - 0.035};
  const HillClimbResult r = HillClimb(field, guess, points, {});
  EXPECT_NEAR(r.pose.x_m, truth.x_m, 0.015);
  EXPECT_NEAR(r.pose.y_m, truth.y_m, 0.015);
  EXPECT_NEAR(r.pose.yaw_rad, truth.yaw_rad, 0.005);
  EXPECT_GE(r.log_likelihood, field.LogLikelihood(guess, points));
  EXPECT_LE(r.evaluations, HillClimbOptions{}.max_evaluations + 6);
}

// The prior pulls towards the start pose: a scan that clearly says
// otherwise still wins at the default strength, and a prior much tighter
// than the error holds the pose near its start.
TEST(LikelihoodFieldTest, ThePriorYieldsToTheScanOnlyAsMuchAsItsSigmas) {
  const OccupancyGrid map = RoomMap({3, 4, 0});
  const Pose2D truth{4.2, 3.1, 0.3};
  testing::ScanSpec spec;
  spec.noise_m = 0.01;
  const auto points = ScanToPoints(testing::CastScan(Room(), truth, spec, 7));
  const LikelihoodField field(map, -1, -1, 11, 9, {});
  const Pose2D guess{truth.x_m + 0.08, truth.y_m - 0.09, truth.yaw_rad - 0.035};
  HillClimbOptions moderate;
  moderate.prior_sigma_m = 0.05;
  moderate.prior_sigma_rad = 0.05;
  const HillClimbResult r = HillClimb(field, guess, points, moderate);
  EXPECT_NEAR(r.pose.x_m, truth.x_m, 0.02);
  EXPECT_NEAR(r.pose.y_m, truth.y_m, 0.02);
  EXPECT_NEAR(r.pose.yaw_rad, truth.yaw_rad, 0.01);
  EXPECT_LT(r.objective, r.log_likelihood);  // Away from the start: a cost.
  EXPECT_NEAR(r.log_likelihood, field.LogLikelihood(r.pose, points), 1e-9);
  HillClimbOptions tight = moderate;
  tight.prior_sigma_m = 0.002;
  tight.prior_sigma_rad = 0.0005;
  const HillClimbResult held = HillClimb(field, guess, points, tight);
  EXPECT_LT(std::hypot(held.pose.x_m - guess.x_m, held.pose.y_m - guess.y_m),
            0.03);
  EXPECT_NEAR(held.pose.yaw_rad, guess.yaw_rad, 0.005);
  EXPECT_GE(held.objective, field.LogLikelihood(guess, points));
}

// The proposal's spread fits what the scan can tell: in a room every axis
// is pinned to a centimetre or so; down a featureless corridor the along
// axis is left to the prior (never wider than it), the across axis and the
// heading are not; with no prior and no walls there is no spread to tell.
TEST(LikelihoodFieldTest, TheClimbCovarianceIsWideOnlyWhereTheScanIsBlind) {
  HillClimbOptions climb;
  climb.prior_sigma_m = 0.05;
  climb.prior_sigma_rad = 0.05;
  testing::ScanSpec spec;
  spec.noise_m = 0.005;
  const auto sigma = [](const Eigen::Matrix3d& c, int i) {
    return std::sqrt(c(i, i));
  };

  const Pose2D in_room{4.2, 3.1, 0.3};
  const auto room_points =
      ScanToPoints(testing::CastScan(Room(), in_room, spec, 7));
  const OccupancyGrid room = RoomMap({3, 4, 0});
  const LikelihoodField room_field(room, -1, -1, 11, 9, {});
  const HillClimbResult room_mode =
      HillClimb(room_field, in_room, room_points, climb);
  const auto room_cov =
      ClimbCovariance(room_field, in_room, room_mode, room_points, climb, 3.0);
  ASSERT_TRUE(room_cov.has_value());
  EXPECT_LT(sigma(*room_cov, 0), 0.02);
  EXPECT_LT(sigma(*room_cov, 1), 0.02);
  EXPECT_LT(sigma(*room_cov, 2), 0.01);
  EXPECT_GT(sigma(*room_cov, 0), 0.0);

  // 60 m of corridor, 2 m wide, along x; the scan reaches 10 m each way.
  const std::vector<Segment> corridor = {{-30, 0, 30, 0}, {-30, 2, 30, 2}};
  const Pose2D in_corridor{0, 1, 0};
  spec.max_range_m = 10;
  // Mapped from all along it, so its walls run on past the scan's reach
  // (where the map ends, moving along would show).
  OccupancyGrid corridor_map{OccupancyGridOptions{}};
  for (double x = -10; x <= 10; x += 1) {
    corridor_map.InsertScan({x, 1, 0},
                            testing::CastScan(corridor, {x, 1, 0}, spec));
  }
  const auto corridor_points =
      ScanToPoints(testing::CastScan(corridor, in_corridor, spec, 9), 10.0);
  const LikelihoodField corridor_field(corridor_map, -12, -2, 12, 4, {});
  const HillClimbResult corridor_mode =
      HillClimb(corridor_field, in_corridor, corridor_points, climb);
  const auto corridor_cov = ClimbCovariance(
      corridor_field, in_corridor, corridor_mode, corridor_points, climb, 3.0);
  ASSERT_TRUE(corridor_cov.has_value());
  EXPECT_GT(sigma(*corridor_cov, 0), 0.04);  // Along: the prior's 5 cm.
  EXPECT_LT(sigma(*corridor_cov, 0), 0.0501);
  EXPECT_LT(sigma(*corridor_cov, 1), 0.02);
  EXPECT_LT(sigma(*corridor_cov, 2), 0.01);
  EXPECT_GT(sigma(*corridor_cov, 0), 3 * sigma(*corridor_cov, 1));

  const LikelihoodField empty(room, 100, 100, 110, 110, {});
  HillClimbResult nowhere{{105, 105, 0}, 0, 0, 1};
  nowhere.objective = ClimbObjective(empty, nowhere.pose, nowhere.pose,
                                     room_points, HillClimbOptions{});
  EXPECT_FALSE(ClimbCovariance(empty, nowhere.pose, nowhere, room_points,
                               HillClimbOptions{}, 3.0)
                   .has_value());
  EXPECT_FALSE(
      ClimbCovariance(room_field, in_room, room_mode, room_points, climb, 0.0)
          .has_value());
}

}  // namespace
}  // namespace canary::mapping
