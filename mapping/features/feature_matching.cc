#include "mapping/features/feature_matching.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace canary::mapping {
namespace {

float SquaredL2(const float* a, const float* b, int n) {
  float sum = 0;
  for (int k = 0; k < n; ++k) {
    const float d = a[k] - b[k];
    sum += d * d;
  }
  return sum;
}

int Hamming(const uint8_t* a, const uint8_t* b, int n) {
  int bits = 0;
  int k = 0;
  for (; k + 8 <= n; k += 8) {
    uint64_t x = 0, y = 0;
    std::memcpy(&x, a + k, 8);
    std::memcpy(&y, b + k, 8);
    bits += std::popcount(x ^ y);
  }
  for (; k < n; ++k) bits += std::popcount(static_cast<unsigned>(a[k] ^ b[k]));
  return bits;
}

// Comparable distance: squared L2 or Hamming.
float RawDistance(const FeatureSet& a, size_t i, const FeatureSet& b,
                  size_t j) {
  if (a.kind == DescriptorKind::kFloatL2) {
    return SquaredL2(a.FloatRow(i), b.FloatRow(j), a.descriptor_length);
  }
  return static_cast<float>(
      Hamming(a.BinaryRow(i), b.BinaryRow(j), a.descriptor_length));
}

float ToDistance(const FeatureSet& a, float raw) {
  return a.kind == DescriptorKind::kFloatL2 ? std::sqrt(raw) : raw;
}

bool SignsDisagree(const Keypoint& p, const Keypoint& q) {
  return p.laplacian_sign != 0 && q.laplacian_sign != 0 &&
         p.laplacian_sign != q.laplacian_sign;
}

struct Nearest {
  size_t index = 0;
  float best = std::numeric_limits<float>::infinity();
  float second = std::numeric_limits<float>::infinity();
};

Nearest FindNearest(const FeatureSet& from, size_t i, const FeatureSet& in,
                    bool use_sign) {
  Nearest n;
  for (size_t j = 0; j < in.size(); ++j) {
    if (use_sign && SignsDisagree(from.keypoints[i], in.keypoints[j])) {
      continue;
    }
    const float d = RawDistance(from, i, in, j);
    if (d < n.best) {
      n.second = n.best;
      n.best = d;
      n.index = j;
    } else if (d < n.second) {
      n.second = d;
    }
  }
  return n;
}

bool Compatible(const FeatureSet& a, const FeatureSet& b) {
  if (a.kind != b.kind || a.descriptor_length != b.descriptor_length ||
      a.descriptor_length <= 0) {
    return false;
  }
  const size_t na = a.kind == DescriptorKind::kFloatL2
                        ? a.float_descriptors.size()
                        : a.binary_descriptors.size();
  const size_t nb = b.kind == DescriptorKind::kFloatL2
                        ? b.float_descriptors.size()
                        : b.binary_descriptors.size();
  return na == a.size() * a.descriptor_length &&
         nb == b.size() * b.descriptor_length;
}

}  // namespace

float DescriptorDistance(const FeatureSet& a, size_t i, const FeatureSet& b,
                         size_t j) {
  return ToDistance(a, RawDistance(a, i, b, j));
}

std::vector<DescriptorMatch> MatchDescriptors(const FeatureSet& a,
                                              const FeatureSet& b,
                                              const MatchOptions& options) {
  std::vector<DescriptorMatch> matches;
  if (!Compatible(a, b) || b.size() == 0) return matches;
  // The ratio test compares distances, not squared ones.
  const double ratio = options.max_ratio;
  for (size_t i = 0; i < a.size(); ++i) {
    const Nearest n = FindNearest(a, i, b, options.same_laplacian_sign);
    if (!std::isfinite(n.best)) continue;
    const float best = ToDistance(a, n.best);
    if (best > options.max_distance) continue;
    if (ratio < 1 && std::isfinite(n.second) &&
        !(best < ratio * ToDistance(a, n.second))) {
      continue;
    }
    if (options.cross_check) {
      const Nearest back =
          FindNearest(b, n.index, a, options.same_laplacian_sign);
      if (back.index != i) continue;
    }
    matches.push_back({i, n.index, best});
  }
  return matches;
}

}  // namespace canary::mapping
