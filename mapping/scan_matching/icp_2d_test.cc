#include "mapping/scan_matching/icp_2d.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <random>

#include "mapping/scan_matching/kd_tree_2d.h"
#include "mapping/testing/synthetic_world.h"

namespace canary::mapping {
namespace {

using testing::Segment;

// A 10 x 8 m room with a pillar and a box: enough structure in every
// direction.
std::vector<Segment> Room() {
  return {{0, 0, 10, 0},      {10, 0, 10, 8},    {10, 8, 0, 8}, {0, 8, 0, 0},
          {6, 3, 7, 3},       {7, 3, 7, 4},      {7, 4, 6, 4},  {6, 4, 6, 3},
          {2, 5.5, 3.5, 6.2}, {3.5, 6.2, 3, 7.0}};
}

// Two parallel walls 3 m apart running along x far beyond the laser.
std::vector<Segment> Corridor() {
  return {{-100, -1.5, 100, -1.5}, {-100, 1.5, 100, 1.5}};
}

// A 360-beam, 360-degree scan from 'pose' (laser frame = pose), 30 m range,
// with Gaussian range noise of 'noise_m', as points.
std::vector<Point2D> Scan(const std::vector<Segment>& world, const Pose2D& pose,
                          double noise_m = 0, uint32_t seed = 1) {
  testing::ScanSpec spec;
  spec.noise_m = noise_m;
  return ScanToPoints(testing::CastScan(world, pose, spec, seed));
}

IcpOptions Options(IcpMethod method) {
  IcpOptions o;
  o.method = method;
  return o;
}

void ExpectPoseNear(const Pose2D& got, const Pose2D& want, double tol_m,
                    double tol_rad) {
  EXPECT_NEAR(got.x_m, want.x_m, tol_m);
  EXPECT_NEAR(got.y_m, want.y_m, tol_m);
  EXPECT_NEAR(NormalizeAngle(got.yaw_rad - want.yaw_rad), 0, tol_rad);
}

TEST(KdTree2DTest, AgreesWithBruteForce) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> coord(-20, 20);
  std::vector<Point2D> points(2000);
  for (auto& p : points) p = {coord(rng), coord(rng)};
  points.push_back({NAN, 1});  // Left out.
  const KdTree2D tree(points);
  EXPECT_EQ(tree.size(), 2000u);
  for (int q = 0; q < 300; ++q) {
    const Point2D query{coord(rng), coord(rng)};
    std::vector<std::pair<double, std::size_t>> brute;
    for (std::size_t i = 0; i < 2000; ++i) {
      const double dx = points[i].x_m - query.x_m,
                   dy = points[i].y_m - query.y_m;
      brute.push_back({dx * dx + dy * dy, i});
    }
    std::sort(brute.begin(), brute.end());
    const auto near = tree.KNearest(query, 5, 100);
    ASSERT_EQ(near.size(), 5u);
    for (std::size_t k = 0; k < 5; ++k)
      EXPECT_DOUBLE_EQ(near[k].distance_sq_m2, brute[k].first) << q << " " << k;
    KdTree2D::Neighbour one;
    ASSERT_TRUE(tree.Nearest(query, 100, &one));
    EXPECT_EQ(one.index, brute[0].second);
    // Within a radius: only what is within it.
    const double r = std::sqrt(brute[2].first) + 1e-9;
    EXPECT_EQ(tree.KNearest(query, 10, r).size(), 3u);
  }
  EXPECT_TRUE(tree.KNearest({NAN, 0}, 3, 10).empty());
  EXPECT_TRUE(KdTree2D().KNearest({0, 0}, 3, 10).empty());
}

TEST(Pose2DTest, ComposeAndInverse) {
  const Pose2D a{1.5, -2, 0.7}, b{0.3, 0.4, -2.9};
  ExpectPoseNear(Compose(a, Inverse(a)), {0, 0, 0}, 1e-12, 1e-12);
  ExpectPoseNear(Compose(Inverse(a), Compose(a, b)), b, 1e-12, 1e-12);
  double x, y;
  a.Transform(1, 0, &x, &y);
  EXPECT_NEAR(x, 1.5 + std::cos(0.7), 1e-12);
  EXPECT_NEAR(y, -2 + std::sin(0.7), 1e-12);
}

class IcpMethodTest : public ::testing::TestWithParam<IcpMethod> {
 protected:
  bool ToLine() const { return GetParam() == IcpMethod::kPointToLine; }
};

TEST_P(IcpMethodTest, RecoversAKnownDisplacementFromOdometryOff) {
  const Pose2D at_ref{4, 2, 0.3};
  const Pose2D delta{0.35, -0.2, 0.12};  // The truth: reference_from_current.
  const auto reference = Scan(Room(), at_ref);
  const auto current = Scan(Room(), Compose(at_ref, delta));
  const IcpReference ref(reference, Options(GetParam()));
  // Odometry off by 10 cm and 3 degrees.
  const Pose2D guess{delta.x_m + 0.08, delta.y_m - 0.06, delta.yaw_rad - 0.05};
  auto r = MatchScans(ref, current, guess, Options(GetParam()));
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_TRUE(r->converged);
  ExpectPoseNear(r->reference_from_current, delta, 0.01, 0.003);
  // Point to point measures to the nearest sampled point, a few centimetres
  // away on walls seen at a slant; point to line to the wall itself.
  EXPECT_LT(r->rms_residual_m, ToLine() ? 0.002 : 0.05);
  EXPECT_GT(r->inlier_fraction, 0.8);
  EXPECT_FALSE(r->degenerate);
  // A believable covariance: small, positive definite.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(r->covariance);
  EXPECT_GT(eig.eigenvalues().minCoeff(), 0);
  EXPECT_LT(std::sqrt(r->covariance(0, 0)), 0.01);
}

TEST_P(IcpMethodTest, NoisyRangesStillGiveCentimetres) {
  const Pose2D at_ref{3, 4, -1.0};
  const Pose2D delta{0.25, 0.1, -0.08};
  const auto reference = Scan(Room(), at_ref, 0.01, 1);
  const auto current = Scan(Room(), Compose(at_ref, delta), 0.01, 2);
  const IcpReference ref(reference, Options(GetParam()));
  auto r = MatchScans(ref, current, {0, 0, 0}, Options(GetParam()));
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ExpectPoseNear(r->reference_from_current, delta, 0.02, 0.01);
  if (ToLine()) {
    EXPECT_NEAR(r->rms_residual_m, 0.014, 0.005);  // About sqrt(2) x noise.
  } else {
    EXPECT_LT(r->rms_residual_m, 0.06);
  }
}

TEST_P(IcpMethodTest, OutliersAreHeldOffByTheRobustKernel) {
  const Pose2D at_ref{5, 5, 0.0};
  const Pose2D delta{-0.2, 0.3, 0.1};
  const auto reference = Scan(Room(), at_ref);
  auto current = Scan(Room(), Compose(at_ref, delta));
  // 15 % clutter (people, dust) near the walls the scan sees.
  std::mt19937 rng(3);
  std::uniform_int_distribution<std::size_t> pick(0, current.size() - 1);
  std::normal_distribution<double> offset(0, 0.2);
  const std::size_t clutter = current.size() * 15 / 100;
  for (std::size_t i = 0; i < clutter; ++i) {
    const Point2D p = current[pick(rng)];
    current.push_back({p.x_m + offset(rng), p.y_m + offset(rng)});
  }
  const IcpReference ref(reference, Options(GetParam()));
  auto r = MatchScans(ref, current, {0, 0, 0}, Options(GetParam()));
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ExpectPoseNear(r->reference_from_current, delta, 0.02, 0.006);
}

INSTANTIATE_TEST_SUITE_P(Methods, IcpMethodTest,
                         ::testing::Values(IcpMethod::kPointToPoint,
                                           IcpMethod::kPointToLine),
                         [](const auto& param_info) {
                           return std::string(IcpMethodName(param_info.param));
                         });

TEST(IcpTest, PointToLineNeedsFewerIterationsThanPointToPoint) {
  const Pose2D at_ref{4, 2, 0.3};
  const Pose2D delta{0.3, 0.15, 0.1};
  const auto reference = Scan(Room(), at_ref);
  const auto current = Scan(Room(), Compose(at_ref, delta));
  int iterations[2];
  for (IcpMethod m : {IcpMethod::kPointToPoint, IcpMethod::kPointToLine}) {
    const IcpReference ref(reference, Options(m));
    auto r = MatchScans(ref, current, {0, 0, 0}, Options(m));
    ASSERT_TRUE(r.has_value());
    ASSERT_TRUE(r->converged) << IcpMethodName(m);
    iterations[m == IcpMethod::kPointToLine] = r->iterations;
  }
  EXPECT_LT(iterations[1] * 2, iterations[0])
      << "point to line " << iterations[1] << ", point to point "
      << iterations[0];
}

// A corridor fixes the robot across it and in heading, never along it: the
// match must say so and leave that direction to odometry.
TEST(IcpTest, ACorridorIsDegenerateAlongItsAxis) {
  const Pose2D at_ref{0, 0.2, 0.0};
  const Pose2D delta{0.5, -0.1, 0.05};
  const auto reference = Scan(Corridor(), at_ref);
  const auto current = Scan(Corridor(), Compose(at_ref, delta));
  const IcpOptions options = Options(IcpMethod::kPointToLine);
  const IcpReference ref(reference, options);
  const Pose2D guess{0.42, -0.04, 0.02};  // Odometry: 8 cm short along x.
  auto r = MatchScans(ref, current, guess, options);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_TRUE(r->degenerate);
  EXPECT_GT(std::abs(r->weak_direction.x_m), 0.99);
  EXPECT_GT(r->covariance(0, 0), 1000 * r->covariance(1, 1));
  // Across and in heading the walls decide; along, the guess stays.
  EXPECT_NEAR(r->reference_from_current.y_m, delta.y_m, 0.01);
  EXPECT_NEAR(r->reference_from_current.yaw_rad, delta.yaw_rad, 0.003);
  EXPECT_NEAR(r->reference_from_current.x_m, guess.x_m, 0.02);
}

TEST(IcpTest, BadInputIsAnErrorNotACrash) {
  const auto reference = Scan(Room(), {4, 4, 0});
  const IcpOptions options;
  const IcpReference ref(reference, options);
  auto nan_guess = MatchScans(ref, reference, {NAN, 0, 0}, options);
  ASSERT_FALSE(nan_guess.has_value());
  EXPECT_EQ(nan_guess.error().code, "bad_input");
  auto empty = MatchScans(ref, {}, {0, 0, 0}, options);
  ASSERT_FALSE(empty.has_value());
  EXPECT_EQ(empty.error().code, "too_few_matches");
  // Far off: nothing within max_correspondence_m.
  auto far = MatchScans(ref, reference, {50, 50, 0}, options);
  ASSERT_FALSE(far.has_value());
  EXPECT_EQ(far.error().code, "too_few_matches");
  // NaN points in the current scan are skipped.
  auto with_nan = reference;
  with_nan.push_back({NAN, NAN});
  EXPECT_TRUE(MatchScans(ref, with_nan, {0, 0, 0}, options).has_value());
  const IcpReference empty_ref({}, options);
  EXPECT_FALSE(
      MatchScans(empty_ref, reference, {0, 0, 0}, options).has_value());
  int calls = 0;
  auto cancelled = MatchScans(ref, reference, {0.1, 0, 0}, options,
                              [&] { return ++calls > 1; });
  ASSERT_FALSE(cancelled.has_value());
  EXPECT_EQ(cancelled.error().code, "cancelled");
  EXPECT_TRUE(ParseIcpMethod("point_to_line") == IcpMethod::kPointToLine);
  EXPECT_TRUE(ParseIcpMethod("point_to_point") == IcpMethod::kPointToPoint);
  EXPECT_FALSE(ParseIcpMethod("pcl").has_value());
}

}  // namespace
}  // namespace canary::mapping
