// Feature extractors by name: Canary's "surf" and "usurf" (surf.h), and
// OpenCV 4.6's "sift", "orb" and "akaze" to compare against. A separate
// library (canary_features_opencv), so canary_mapping itself does without
// OpenCV.
#ifndef CANARY_MAPPING_FEATURES_OPENCV_EXTRACTORS_H_
#define CANARY_MAPPING_FEATURES_OPENCV_EXTRACTORS_H_

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "common/result.h"
#include "mapping/features/feature_extractor.h"
#include "mapping/features/surf.h"

namespace canary::mapping {

struct FeatureExtractorOptions {
  SurfOptions surf;  // For surf and usurf (upright is set by the name).
  // Keep at most this many of the strongest points (0: the detector's own
  // default; ORB's is 500, so it gets 2000 here unless set).
  int max_keypoints = 0;
};

// "surf", "usurf", "sift", "orb", "akaze"; anything else is an
// unknown_detector error naming the choices.
Result<std::unique_ptr<FeatureExtractor>> MakeFeatureExtractor(
    std::string_view name, const FeatureExtractorOptions& options = {});

std::vector<std::string> FeatureExtractorNames();

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_FEATURES_OPENCV_EXTRACTORS_H_
