#include "mapping/evaluation/feature_repeatability.h"

#include <gtest/gtest.h>

#include <random>

namespace canary::mapping {
namespace {

TEST(EllipseOverlapTest, KnownOverlaps) {
  const Eigen::Matrix2d unit = Eigen::Matrix2d::Identity() / (10.0 * 10.0);
  const Eigen::Vector2d o(0, 0);
  EXPECT_NEAR(EllipseOverlapError(o, unit, o, unit, 0.25), 0, 1e-9);
  EXPECT_NEAR(EllipseOverlapError(o, unit, {25, 0}, unit, 0.25), 1, 1e-9);
  // Radius 10 inside radius 20: 1 - 1/4.
  const Eigen::Matrix2d twice = Eigen::Matrix2d::Identity() / (20.0 * 20.0);
  EXPECT_NEAR(EllipseOverlapError(o, unit, o, twice, 0.25), 0.75, 0.01);
  // Two unit circles a radius apart: lens area / union area.
  const double r = 10, d = 10;
  const double lens =
      2 * r * r * std::acos(d / (2 * r)) - d / 2 * std::sqrt(4 * r * r - d * d);
  const double expected = 1 - lens / (2 * M_PI * r * r - lens);
  EXPECT_NEAR(EllipseOverlapError(o, unit, {d, 0}, unit, 0.1), expected, 0.01);
}

FeatureSet RandomSet(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> pos(20, 480), size(8, 40);
  FeatureSet set;
  set.kind = DescriptorKind::kFloatL2;
  set.descriptor_length = 8;
  for (int i = 0; i < n; ++i) {
    Keypoint k;
    k.x_px = pos(rng);
    k.y_px = pos(rng);
    k.size_px = size(rng);
    set.keypoints.push_back(k);
    for (int d = 0; d < 8; ++d) {
      set.float_descriptors.push_back(static_cast<float>(pos(rng)));
    }
  }
  return set;
}

TEST(FeatureRepeatabilityTest, MovedPointsAreAllRepeatedAndMatched) {
  const FeatureSet a = RandomSet(200, 1);
  // B: A shifted by (30, -20) and scaled 1.5 about the origin.
  Eigen::Matrix3d h;
  h << 1.5, 0, 30, 0, 1.5, -20, 0, 0, 1;
  FeatureSet b = a;
  for (Keypoint& k : b.keypoints) {
    k.x_px = 1.5 * k.x_px + 30;
    k.y_px = 1.5 * k.y_px - 20;
    k.size_px *= 1.5;
  }
  const RepeatabilityResult r = EvaluateFeatures(a, b, h, 500, 500, 800, 800);
  EXPECT_GT(r.keypoints_a, 150);
  EXPECT_EQ(r.keypoints_a, r.keypoints_b);
  EXPECT_EQ(r.correspondences, r.keypoints_a);
  EXPECT_DOUBLE_EQ(r.repeatability, 1.0);
  EXPECT_DOUBLE_EQ(r.matching_score, 1.0);

  // Sizes off by a factor 2: the overlap error is 0.75 > 0.4.
  FeatureSet wrong_size = b;
  for (Keypoint& k : wrong_size.keypoints) k.size_px *= 2;
  EXPECT_LT(
      EvaluateFeatures(a, wrong_size, h, 500, 500, 800, 800).repeatability,
      0.05);
  // Shuffled descriptors: repeated, but not matched.
  FeatureSet shuffled = b;
  std::mt19937 rng(3);
  std::shuffle(shuffled.float_descriptors.begin(),
               shuffled.float_descriptors.end(), rng);
  const RepeatabilityResult s =
      EvaluateFeatures(a, shuffled, h, 500, 500, 800, 800);
  EXPECT_DOUBLE_EQ(s.repeatability, 1.0);
  EXPECT_LT(s.matching_score, 0.1);
}

TEST(FeatureRepeatabilityTest, PointsOutsideTheOtherImageDoNotCount) {
  const FeatureSet a = RandomSet(100, 4);
  Eigen::Matrix3d h = Eigen::Matrix3d::Identity();
  h(0, 2) = -250;  // Half of A falls off B's left edge.
  FeatureSet b = a;
  for (Keypoint& k : b.keypoints) k.x_px -= 250;
  const RepeatabilityResult r = EvaluateFeatures(a, b, h, 500, 500, 500, 500);
  EXPECT_LT(r.keypoints_a, 70);
  EXPECT_GT(r.keypoints_a, 30);
  EXPECT_DOUBLE_EQ(r.repeatability, 1.0);
}

}  // namespace
}  // namespace canary::mapping
