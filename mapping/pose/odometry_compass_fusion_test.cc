#include "mapping/pose/odometry_compass_fusion.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace canary::mapping {
namespace {

TEST(OdometryCompassFusionTest, WithoutCompassItIsOdometry) {
  OdometryCompassFusion f({0.0});
  f.AddOdometry({1, 2, 0.3});
  f.AddOdometry({2, 2.5, 0.5});
  f.AddCompass(2.0);  // Gain 0: ignored.
  const Pose2D p = f.AddOdometry({3, 3, 0.7});
  EXPECT_NEAR(p.x_m, 3, 1e-9);
  EXPECT_NEAR(p.y_m, 3, 1e-9);
  EXPECT_NEAR(p.yaw_rad, 0.7, 1e-9);
}

TEST(OdometryCompassFusionTest, CompassRemovesHeadingDrift) {
  // The robot drives straight east at 1 m per step; its odometry believes it
  // turns 0.1 degrees left per metre. The compass (noisy, 2 degrees) says east.
  std::mt19937 rng(3);
  std::normal_distribution<double> compass_noise(0.0, 0.035);
  OdometryCompassFusion fused({0.05});
  Pose2D odom{0, 0, 0};
  Pose2D out;
  for (int i = 0; i < 200; ++i) {
    // Odometry integrates its own (drifting) heading.
    odom.x_m += std::cos(odom.yaw_rad);
    odom.y_m += std::sin(odom.yaw_rad);
    odom.yaw_rad += 0.1 * M_PI / 180;
    out = fused.AddOdometry(odom);
    fused.AddCompass(compass_noise(rng));
  }
  // Pure odometry ends up 20 degrees off, 35 m from the true (200, 0). The
  // filter lags a constant drift by drift (1 - gain) / gain = 1.9 degrees.
  EXPECT_GT(std::abs(odom.y_m), 30);
  EXPECT_NEAR(out.yaw_rad, 0.0, 0.06);
  EXPECT_NEAR(out.x_m, 200, 2);
  EXPECT_NEAR(out.y_m, 0, 8);
}

TEST(OdometryCompassFusionTest, HeadingWrapsAroundPi) {
  OdometryCompassFusion f({0.5});
  f.AddOdometry({0, 0, M_PI - 0.05});
  f.AddCompass(-M_PI + 0.05);  // 0.1 rad away across the wrap, not 6.18.
  const auto p = f.pose();
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(std::abs(p->yaw_rad), M_PI, 0.051);
}

TEST(OdometryCompassFusionTest, CompassBeforeOdometryIsIgnoredAndNanRejected) {
  OdometryCompassFusion f({0.05});
  f.AddCompass(1.0);
  EXPECT_FALSE(f.pose().has_value());
  f.AddOdometry({0, 0, 0});
  f.AddCompass(std::nan(""));
  EXPECT_DOUBLE_EQ(f.pose()->yaw_rad, 0.0);
}

// After a station restart the fusion goes on from the boot's correction:
// the compass that made it agrees with it, so it is not applied twice.
TEST(OdometryCompassFusionTest, StartWithGoesOnFromACorrection) {
  OdometryCompassFusion f({});
  // Odometry heads along +x; the compass (and so the correction) says 0.3.
  const Pose2D correction{1.0, -2.0, 0.3};
  f.StartWith(correction);
  const Pose2D first = f.AddOdometry({10, 5, 0});
  const Pose2D expected = Compose(correction, {10, 5, 0});
  EXPECT_NEAR(first.x_m, expected.x_m, 1e-12);
  EXPECT_NEAR(first.y_m, expected.y_m, 1e-12);
  EXPECT_NEAR(first.yaw_rad, 0.3, 1e-12);
  // Driving on 2 m with the compass at 0.3: along the corrected heading,
  // and the compass changes nothing.
  Pose2D p;
  for (int i = 1; i <= 20; ++i) {
    p = f.AddOdometry({10 + 0.1 * i, 5, 0});
    f.AddCompass(0.3);
  }
  const Pose2D end = Compose(correction, {12, 5, 0});
  EXPECT_NEAR(p.x_m, end.x_m, 1e-9);
  EXPECT_NEAR(p.y_m, end.y_m, 1e-9);
  EXPECT_NEAR(f.pose()->yaw_rad, 0.3, 1e-9);
  // Reset forgets it.
  f.Reset();
  EXPECT_NEAR(f.AddOdometry({10, 5, 0}).x_m, 10, 1e-12);
}

}  // namespace
}  // namespace canary::mapping
