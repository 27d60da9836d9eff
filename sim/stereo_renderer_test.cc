#include "sim/stereo_renderer.h"

#include <gtest/gtest.h>

#include <cmath>

#include "mapping/features/feature_map.h"
#include "mapping/features/known_rigs.h"
#include "mapping/features/stereo.h"
#include "mapping/features/surf.h"

namespace canary::sim {
namespace {

Eigen::Isometry3d BasePose(double x, double y, double yaw) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() =
      Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(x, y, 0);
  return t;
}

TEST(StereoRendererTest, TheTextureIsFixedToTheWorld) {
  EXPECT_DOUBLE_EQ(SurfaceTexture(1.25, 0.5, 3, 3.0),
                   SurfaceTexture(1.25, 0.5, 3, 3.0));
  EXPECT_NE(SurfaceTexture(1.25, 0.5, 3, 3.0),
            SurfaceTexture(1.25, 0.5, 4, 3.0));
  double lo = 1, hi = 0;
  for (double u = 0; u < 5; u += 0.01) {
    const double t = SurfaceTexture(u, 0.3 * u, 9, 3.0);
    lo = std::min(lo, t);
    hi = std::max(hi, t);
  }
  EXPECT_GE(lo, 0.0);
  EXPECT_LE(hi, 1.0);
  EXPECT_GT(hi - lo, 0.4);  // Contrast for the detector.
}

// The whole visual chain on rendered images: the stereo points SURF finds
// lie on the mine's true walls, floor and roof, and a second view is
// localised against the first within centimetres.
TEST(StereoRendererTest, StereoPointsLieOnTheTrueSurfacesAndLocalise) {
  const Scenario mine = MineScenario();
  const mapping::StereoRig rig = mapping::SimStereoRig();
  const auto rect = mapping::RectifyStereo(rig);
  ASSERT_TRUE(rect);
  EXPECT_NEAR(rect->baseline_m, 0.12, 1e-9);
  StereoRenderer renderer(mine, rig);
  const mapping::SurfExtractor surf;
  // In the north entry (y 26..31) looking east along it.
  const Eigen::Isometry3d first = BasePose(15.0, 28.5, 0.15);
  auto [left, right] = renderer.Render(15.0, 28.5, 0, 0.15);
  ASSERT_EQ(left.width, 640);
  const auto frame = mapping::ProcessStereoFrame(surf, left, right, rig, *rect);
  ASSERT_TRUE(frame);
  ASSERT_GT(frame->features.size(), 100u);
  const auto walls = WallSegments(mine);
  size_t on_surface = 0;
  for (const auto& f : frame->features) {
    const Eigen::Vector3d p = first * rig.body_T_left * f.point_in_left;
    const double to_wall = DistanceToNearestWall(walls, {p.x(), p.y()});
    const double tolerance = 0.05 + 2 * f.depth_sigma_m;
    if (to_wall < tolerance || std::abs(p.z()) < tolerance ||
        std::abs(p.z() - mine.roof_height_m) < tolerance) {
      ++on_surface;
    }
  }
  EXPECT_GT(on_surface, frame->features.size() * 9 / 10)
      << on_surface << " of " << frame->features.size();

  mapping::FeatureMap3D map;
  map.AddFrame(frame->left, frame->features, first * rig.body_T_left, 1);
  // Half a metre on, turned by 8 degrees.
  const Eigen::Isometry3d second = BasePose(15.5, 28.3, 0.15 + 0.14);
  auto [left2, right2] = renderer.Render(15.5, 28.3, 0, 0.15 + 0.14);
  const auto frame2 =
      mapping::ProcessStereoFrame(surf, left2, right2, rig, *rect);
  ASSERT_TRUE(frame2);
  const auto located = map.Localize(frame2->left, frame2->features);
  ASSERT_TRUE(located) << located.error().message;
  const Eigen::Isometry3d base =
      located->map_T_camera * rig.body_T_left.inverse();
  EXPECT_LT((base.translation() - second.translation()).norm(), 0.05);
  EXPECT_LT(
      Eigen::AngleAxisd(base.linear().transpose() * second.linear()).angle(),
      1.0 * M_PI / 180);
  EXPECT_GT(located->inliers, 40);
}

}  // namespace
}  // namespace canary::sim
