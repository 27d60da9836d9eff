// The summed-area table SURF's box filters run on (Viola & Jones 2001): any
// axis-aligned box sum in four lookups, whatever its size.
#ifndef CANARY_MAPPING_FEATURES_INTEGRAL_IMAGE_H_
#define CANARY_MAPPING_FEATURES_INTEGRAL_IMAGE_H_

#include <algorithm>
#include <cstdint>
#include <vector>

#include "mapping/features/gray_image.h"

namespace canary::mapping {

class IntegralImage {
 public:
  // Cost O(pixels). An invalid image gives an empty table (0 x 0).
  explicit IntegralImage(const GrayImage& image);

  int width() const { return width_; }
  int height() const { return height_; }

  // Sum of the pixels with x in [x0, x1) and y in [y0, y1), the box clipped
  // to the image (outside counts as 0). O(1).
  float BoxSum(int x0, int y0, int x1, int y1) const {
    x0 = std::clamp(x0, 0, width_);
    x1 = std::clamp(x1, 0, width_);
    y0 = std::clamp(y0, 0, height_);
    y1 = std::clamp(y1, 0, height_);
    if (x1 <= x0 || y1 <= y0) return 0.f;
    return UncheckedBoxSum(x0, y0, x1, y1);
  }

  // The same for a box known to lie inside the image: 0 <= x0 <= x1 <=
  // width, 0 <= y0 <= y1 <= height.
  float UncheckedBoxSum(int x0, int y0, int x1, int y1) const {
    const uint32_t* row0 = &sums_[static_cast<size_t>(y0) * stride_];
    const uint32_t* row1 = &sums_[static_cast<size_t>(y1) * stride_];
    // Modular arithmetic: the table may wrap past 2^32 on a large image,
    // but a box of the sizes SURF uses sums to far less than that, and the
    // wrapped differences are exact.
    const uint32_t sum = row1[x1] - row1[x0] - row0[x1] + row0[x0];
    return static_cast<float>(sum);
  }

  // Row y of the table (0..height): Row(y)[x] is the sum over [0, x) x
  // [0, y), modulo 2^32. For inner loops that reuse rows.
  const uint32_t* Row(int y) const {
    return &sums_[static_cast<size_t>(y) * stride_];
  }

 private:
  int width_ = 0;
  int height_ = 0;
  int stride_ = 1;
  std::vector<uint32_t> sums_;  // (height + 1) rows of (width + 1).
};

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_FEATURES_INTEGRAL_IMAGE_H_
