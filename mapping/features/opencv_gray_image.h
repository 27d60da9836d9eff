// GrayImage from an 8-bit single-channel cv::Mat and back, for the code
// that reads images with OpenCV (tools, tests, the station's stereo
// decoder). Header-only, and only for files that use OpenCV anyway: it
// keeps OpenCV out of canary_mapping.
#ifndef CANARY_MAPPING_FEATURES_OPENCV_GRAY_IMAGE_H_
#define CANARY_MAPPING_FEATURES_OPENCV_GRAY_IMAGE_H_

#include <algorithm>
#include <cstdint>
#include <opencv2/core.hpp>

#include "mapping/features/gray_image.h"

namespace canary::mapping {

// 'mat' must be CV_8UC1 (cv::IMREAD_GRAYSCALE); copied row by row, so any
// stride is fine. O(pixels).
inline GrayImage GrayImageFromMat(const cv::Mat& mat) {
  GrayImage image(mat.cols, mat.rows);
  for (int y = 0; y < mat.rows; ++y) {
    std::copy_n(mat.ptr<uint8_t>(y), mat.cols,
                &image.pixels[static_cast<size_t>(y) * mat.cols]);
  }
  return image;
}

// A CV_8UC1 copy of the image. O(pixels).
inline cv::Mat MatFromGrayImage(const GrayImage& image) {
  cv::Mat mat(image.height, image.width, CV_8UC1);
  for (int y = 0; y < image.height; ++y) {
    std::copy_n(&image.pixels[static_cast<size_t>(y) * image.width],
                image.width, mat.ptr<uint8_t>(y));
  }
  return mat;
}

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_FEATURES_OPENCV_GRAY_IMAGE_H_
