#include "mapping/features/feature_matching.h"

#include <gtest/gtest.h>

namespace canary::mapping {
namespace {

FeatureSet FloatSet(const std::vector<std::vector<float>>& rows,
                    const std::vector<int>& signs = {}) {
  FeatureSet set;
  set.kind = DescriptorKind::kFloatL2;
  set.descriptor_length = static_cast<int>(rows.front().size());
  for (size_t i = 0; i < rows.size(); ++i) {
    Keypoint k;
    k.laplacian_sign = signs.empty() ? 1 : signs[i];
    set.keypoints.push_back(k);
    set.float_descriptors.insert(set.float_descriptors.end(), rows[i].begin(),
                                 rows[i].end());
  }
  return set;
}

TEST(FeatureMatchingTest, NearestNeighboursWithRatioAndCrossCheck) {
  const FeatureSet a = FloatSet({{0, 0}, {10, 0}, {5, 5}});
  // b: a close match for a0, a close one for a1, and two equally far
  // candidates for a2.
  const FeatureSet b = FloatSet({{0.1f, 0}, {10, 0.2f}, {4, 5}, {6, 5}});
  MatchOptions options;
  options.max_ratio = 0.8;
  const auto matches = MatchDescriptors(a, b, options);
  ASSERT_EQ(matches.size(), 2u);  // a2 fails the ratio test.
  EXPECT_EQ(matches[0].query, 0u);
  EXPECT_EQ(matches[0].train, 0u);
  EXPECT_NEAR(matches[0].distance, 0.1f, 1e-6);
  EXPECT_EQ(matches[1].train, 1u);
  options.max_ratio = 1;
  options.cross_check = false;
  EXPECT_EQ(MatchDescriptors(a, b, options).size(), 3u);
}

TEST(FeatureMatchingTest, OppositeLaplacianSignsAreNotCompared) {
  const FeatureSet a = FloatSet({{0, 0}}, {1});
  const FeatureSet b = FloatSet({{0, 0}, {3, 0}}, {-1, 1});
  MatchOptions options;
  options.max_ratio = 1;
  const auto matches = MatchDescriptors(a, b, options);
  ASSERT_EQ(matches.size(), 1u);
  EXPECT_EQ(matches[0].train, 1u);
  options.same_laplacian_sign = false;
  EXPECT_EQ(MatchDescriptors(a, b, options)[0].train, 0u);
}

TEST(FeatureMatchingTest, HammingForBinaryAndNothingForMixedSets) {
  FeatureSet a, b;
  a.kind = b.kind = DescriptorKind::kBinaryHamming;
  a.descriptor_length = b.descriptor_length = 9;
  a.keypoints.resize(1);
  b.keypoints.resize(2);
  a.binary_descriptors = {0xFF, 0, 0, 0, 0, 0, 0, 0, 0x0F};
  b.binary_descriptors = {0xFF, 0, 0, 0, 0, 0, 0, 0, 0x00,   // 4 bits off.
                          0x00, 0, 0, 0, 0, 0, 0, 0, 0x0F};  // 8 bits off.
  EXPECT_EQ(DescriptorDistance(a, 0, b, 0), 4);
  EXPECT_EQ(DescriptorDistance(a, 0, b, 1), 8);
  MatchOptions options;
  options.max_ratio = 1;
  const auto matches = MatchDescriptors(a, b, options);
  ASSERT_EQ(matches.size(), 1u);
  EXPECT_EQ(matches[0].train, 0u);
  const FeatureSet f = FloatSet({{0, 0}});
  EXPECT_TRUE(MatchDescriptors(a, f).empty());
}

}  // namespace
}  // namespace canary::mapping
