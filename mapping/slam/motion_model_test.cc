#include "mapping/slam/motion_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace canary::mapping {
namespace {

TEST(OdometryMotionTest, WithoutNoiseItIsTheOdometry) {
  const OdometryMotionOptions exact{0, 0, 0, 0};
  std::mt19937_64 rng(1);
  const Pose2D start{2, -1, 0.4};
  for (const Pose2D step : {Pose2D{0.5, 0.1, 0.2}, Pose2D{-0.4, 0.05, -0.1},
                            Pose2D{0, 0, 1.2}, Pose2D{0.3, -0.3, -3.0}}) {
    const Pose2D want = Compose(start, step);
    const Pose2D got = SampleOdometryMotion(start, step, exact, rng);
    EXPECT_NEAR(got.x_m, want.x_m, 1e-12);
    EXPECT_NEAR(got.y_m, want.y_m, 1e-12);
    EXPECT_NEAR(NormalizeAngle(got.yaw_rad - want.yaw_rad), 0, 1e-12);
  }
}

struct Spread {
  double mean_along = 0, sd_along = 0, sd_yaw = 0;
};

Spread Sample(const Pose2D& step, const OdometryMotionOptions& options,
              uint64_t seed) {
  std::mt19937_64 rng(seed);
  const int n = 20000;
  double s = 0, s2 = 0, y2 = 0;
  for (int i = 0; i < n; ++i) {
    const Pose2D p = SampleOdometryMotion({0, 0, 0}, step, options, rng);
    s += p.x_m;
    s2 += p.x_m * p.x_m;
    const double dy = NormalizeAngle(p.yaw_rad - step.yaw_rad);
    y2 += dy * dy;
  }
  const double mean = s / n;
  return {mean, std::sqrt(s2 / n - mean * mean), std::sqrt(y2 / n)};
}

TEST(OdometryMotionTest, SpreadGrowsWithTheMotionAsTheAlphasSay) {
  OdometryMotionOptions o;  // alpha3 0.05: sd of a 1 m move about 0.22 m.
  const Spread one = Sample({1, 0, 0}, o, 5);
  EXPECT_NEAR(one.mean_along, 1.0, 0.015);  // Heading noise shortens it a bit.
  EXPECT_NEAR(one.sd_along, std::sqrt(o.alpha3), 0.01);
  // Half the motion, half the spread (the sd is proportional to it).
  const Spread half = Sample({0.5, 0, 0}, o, 6);
  EXPECT_NEAR(half.sd_along, one.sd_along / 2, 0.01);
  // Heading noise from translation: alpha2 on both rotations.
  EXPECT_NEAR(one.sd_yaw, std::sqrt(2 * o.alpha2), 0.01);
  // Reversing 1 m is as uncertain as driving 1 m, not a half turn.
  const Spread back = Sample({-1, 0, 0}, o, 7);
  EXPECT_NEAR(back.mean_along, -1.0, 0.015);
  EXPECT_NEAR(back.sd_yaw, one.sd_yaw, 0.01);
}

TEST(OdometryMotionTest, DeterministicForASeed) {
  std::mt19937_64 a(42), b(42);
  const OdometryMotionOptions o;
  for (int i = 0; i < 100; ++i) {
    const Pose2D pa = SampleOdometryMotion({0, 0, 0}, {0.2, 0.01, 0.05}, o, a);
    const Pose2D pb = SampleOdometryMotion({0, 0, 0}, {0.2, 0.01, 0.05}, o, b);
    ASSERT_EQ(pa.x_m, pb.x_m);
    ASSERT_EQ(pa.yaw_rad, pb.yaw_rad);
  }
}

}  // namespace
}  // namespace canary::mapping
