// Descriptor matching between two feature sets: brute-force nearest
// neighbours (L2 for float descriptors, Hamming for binary), with Lowe's
// ratio test, a cross-check and SURF's Laplacian-sign filter. Cost
// O(|a| |b| descriptor_length); the map uses a k-d tree instead.
#ifndef CANARY_MAPPING_FEATURES_FEATURE_MATCHING_H_
#define CANARY_MAPPING_FEATURES_FEATURE_MATCHING_H_

#include <cstddef>
#include <vector>

#include "mapping/features/feature_extractor.h"

namespace canary::mapping {

struct DescriptorMatch {
  size_t query = 0;  // Index in a.
  size_t train = 0;  // Index in b.
  float distance = 0;
};

struct MatchOptions {
  // Keep a match when best < ratio * second best (1: no ratio test).
  double max_ratio = 0.8;
  bool cross_check = true;  // a's best in b must have a as its best.
  // Only compare points whose Laplacian signs agree (both non-zero).
  bool same_laplacian_sign = true;
  float max_distance = 1e30f;
};

// Distance between a's row i and b's row j: Euclidean or Hamming. Both sets
// must be of the same kind and length.
float DescriptorDistance(const FeatureSet& a, size_t i, const FeatureSet& b,
                         size_t j);

// Matches of a's points in b. Sets of different kinds or lengths give none.
std::vector<DescriptorMatch> MatchDescriptors(const FeatureSet& a,
                                              const FeatureSet& b,
                                              const MatchOptions& options = {});

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_FEATURES_FEATURE_MATCHING_H_
