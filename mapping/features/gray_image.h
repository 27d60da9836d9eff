// An 8-bit grey image in memory: what the feature detectors take. Row-major,
// row 0 at the top, pixel (x, y) at pixels[y * width + x]; pixel centres at
// integer coordinates (x to the right, y down), as in OpenCV.
#ifndef CANARY_MAPPING_FEATURES_GRAY_IMAGE_H_
#define CANARY_MAPPING_FEATURES_GRAY_IMAGE_H_

#include <cstddef>
#include <cstdint>
#include <vector>

namespace canary::mapping {

struct GrayImage {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> pixels;

  GrayImage() = default;
  GrayImage(int w, int h, uint8_t fill = 0)
      : width(w),
        height(h),
        pixels(static_cast<size_t>(w > 0 && h > 0 ? w : 0) *
                   static_cast<size_t>(w > 0 && h > 0 ? h : 0),
               fill) {}

  bool Valid() const {
    return width > 0 && height > 0 &&
           pixels.size() ==
               static_cast<size_t>(width) * static_cast<size_t>(height);
  }
  uint8_t at(int x, int y) const {
    return pixels[static_cast<size_t>(y) * width + x];
  }
  uint8_t& at(int x, int y) {
    return pixels[static_cast<size_t>(y) * width + x];
  }
};

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_FEATURES_GRAY_IMAGE_H_
