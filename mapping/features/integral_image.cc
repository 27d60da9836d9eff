#include "mapping/features/integral_image.h"

namespace canary::mapping {

IntegralImage::IntegralImage(const GrayImage& image) {
  if (!image.Valid()) {
    sums_.assign(1, 0);
    return;
  }
  width_ = image.width;
  height_ = image.height;
  stride_ = width_ + 1;
  sums_.assign(static_cast<size_t>(stride_) * (height_ + 1), 0);
  for (int y = 0; y < height_; ++y) {
    const uint8_t* in = &image.pixels[static_cast<size_t>(y) * width_];
    const uint32_t* above = &sums_[static_cast<size_t>(y) * stride_];
    uint32_t* out = &sums_[static_cast<size_t>(y + 1) * stride_];
    uint32_t row_sum = 0;
    for (int x = 0; x < width_; ++x) {
      row_sum += in[x];
      out[x + 1] = above[x + 1] + row_sum;
    }
  }
}

}  // namespace canary::mapping
