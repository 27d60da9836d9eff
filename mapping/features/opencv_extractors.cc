#include "mapping/features/opencv_extractors.h"

#include <algorithm>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

namespace canary::mapping {
namespace {

class OpenCvExtractor : public FeatureExtractor {
 public:
  OpenCvExtractor(std::string name, cv::Ptr<cv::Feature2D> detector,
                  int max_keypoints)
      : name_(std::move(name)),
        detector_(std::move(detector)),
        max_keypoints_(max_keypoints) {}

  std::string Name() const override { return name_; }

  Result<FeatureSet> Extract(const GrayImage& image) const override {
    if (!image.Valid()) {
      return MakeError("bad_image",
                       "the image is empty or its size does not "
                       "match its pixels");
    }
    // A view of the pixels; OpenCV does not write to its input.
    const cv::Mat mat(image.height, image.width, CV_8UC1,
                      const_cast<uint8_t*>(image.pixels.data()));
    std::vector<cv::KeyPoint> cv_keypoints;
    cv::Mat descriptors;
    try {
      detector_->detect(mat, cv_keypoints);
      if (max_keypoints_ > 0) {
        cv::KeyPointsFilter::retainBest(cv_keypoints, max_keypoints_);
      }
      detector_->compute(mat, cv_keypoints, descriptors);
    } catch (const cv::Exception& e) {
      return MakeError("detector_failed", name_ + ": " + e.what());
    }
    FeatureSet set;
    set.keypoints.reserve(cv_keypoints.size());
    for (const cv::KeyPoint& k : cv_keypoints) {
      Keypoint kp;
      kp.x_px = k.pt.x;
      kp.y_px = k.pt.y;
      kp.size_px = k.size;
      kp.angle_deg = k.angle < 0 ? 0 : k.angle;
      kp.response = k.response;
      kp.octave = k.octave;
      set.keypoints.push_back(kp);
    }
    if (descriptors.empty()) {
      set.keypoints.clear();
      return set;
    }
    set.descriptor_length = descriptors.cols;
    if (descriptors.type() == CV_32F) {
      set.kind = DescriptorKind::kFloatL2;
      set.float_descriptors.resize(descriptors.total());
      for (int r = 0; r < descriptors.rows; ++r) {
        std::copy_n(
            descriptors.ptr<float>(r), descriptors.cols,
            &set.float_descriptors[static_cast<size_t>(r) * descriptors.cols]);
      }
    } else {
      set.kind = DescriptorKind::kBinaryHamming;
      set.binary_descriptors.resize(descriptors.total());
      for (int r = 0; r < descriptors.rows; ++r) {
        std::copy_n(
            descriptors.ptr<uint8_t>(r), descriptors.cols,
            &set.binary_descriptors[static_cast<size_t>(r) * descriptors.cols]);
      }
    }
    return set;
  }

 private:
  std::string name_;
  cv::Ptr<cv::Feature2D> detector_;
  int max_keypoints_;
};

}  // namespace

std::vector<std::string> FeatureExtractorNames() {
  return {"surf", "usurf", "sift", "orb", "akaze"};
}

Result<std::unique_ptr<FeatureExtractor>> MakeFeatureExtractor(
    std::string_view name, const FeatureExtractorOptions& options) {
  std::unique_ptr<FeatureExtractor> out;
  if (name == "surf" || name == "usurf") {
    SurfOptions surf = options.surf;
    surf.upright = name == "usurf";
    if (options.max_keypoints > 0) surf.max_keypoints = options.max_keypoints;
    out = std::make_unique<SurfExtractor>(surf);
  } else if (name == "sift") {
    out = std::make_unique<OpenCvExtractor>("sift", cv::SIFT::create(),
                                            options.max_keypoints);
  } else if (name == "orb") {
    const int n = options.max_keypoints > 0 ? options.max_keypoints : 2000;
    out = std::make_unique<OpenCvExtractor>("orb", cv::ORB::create(n), 0);
  } else if (name == "akaze") {
    out = std::make_unique<OpenCvExtractor>("akaze", cv::AKAZE::create(),
                                            options.max_keypoints);
  } else {
    return MakeError("unknown_detector",
                     "unknown detector '" + std::string(name) +
                         "'; choose surf, usurf, sift, orb or akaze");
  }
  return out;
}

}  // namespace canary::mapping
