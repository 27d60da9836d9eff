// Local image features and the interface every detector/descriptor sits
// behind: Canary's SURF and U-SURF (surf.h), and OpenCV's SIFT, ORB and AKAZE
// (opencv_extractors.h), picked by name.
// Frames: image pixels, x to the right, y down, (0, 0) the centre of the
// top-left pixel.
#ifndef CANARY_MAPPING_FEATURES_FEATURE_EXTRACTOR_H_
#define CANARY_MAPPING_FEATURES_FEATURE_EXTRACTOR_H_

#include <cstdint>
#include <string>
#include <vector>

#include "common/result.h"
#include "mapping/features/gray_image.h"

namespace canary::mapping {

struct Keypoint {
  double x_px = 0;
  double y_px = 0;
  // Diameter of the region the feature describes, OpenCV's KeyPoint::size
  // convention (SURF: the filter side, 9 px at scale 1.2).
  double size_px = 0;
  // Dominant orientation in degrees, [0, 360), measured from the x axis
  // towards y (clockwise on screen, OpenCV's convention); 0 for upright
  // detectors.
  double angle_deg = 0;
  double response = 0;     // Detector strength; larger is stronger.
  int laplacian_sign = 0;  // SURF: +1 dark blob on bright, -1 bright, 0 n/a.
  int octave = 0;
};

enum class DescriptorKind {
  kFloatL2,        // Compared by Euclidean distance (SURF, SIFT).
  kBinaryHamming,  // Bit strings compared by Hamming distance (ORB, AKAZE).
};

struct FeatureSet {
  std::vector<Keypoint> keypoints;
  DescriptorKind kind = DescriptorKind::kFloatL2;
  // Floats (kFloatL2) or bytes (kBinaryHamming) per descriptor.
  int descriptor_length = 0;
  // Row i belongs to keypoints[i]; only the vector of `kind` is filled.
  std::vector<float> float_descriptors;
  std::vector<uint8_t> binary_descriptors;

  size_t size() const { return keypoints.size(); }
  const float* FloatRow(size_t i) const {
    return &float_descriptors[i * static_cast<size_t>(descriptor_length)];
  }
  const uint8_t* BinaryRow(size_t i) const {
    return &binary_descriptors[i * static_cast<size_t>(descriptor_length)];
  }
};

class FeatureExtractor {
 public:
  virtual ~FeatureExtractor() = default;
  virtual std::string Name() const = 0;
  // Detects and describes. An empty or malformed image is an error, never a
  // crash.
  virtual Result<FeatureSet> Extract(const GrayImage& image) const = 0;
};

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_FEATURES_FEATURE_EXTRACTOR_H_
