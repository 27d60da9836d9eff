// The global 3D visual feature map of the papers: each stereo frame's
// triangulated SURF features are moved into the map frame by the robot's
// pose (from laser SLAM) and the camera's mounting, those already in the
// map are recognised by descriptor and merged, the rest added; and a robot
// is localised against the map by matching its current features to the
// landmarks by descriptor, then RANSAC over 3-point rigid hypotheses with
// refits on the inliers (rigid_ransac.h).
//
// De-duplication looks only at landmarks near the new point (a voxel hash
// of merge_radius_m cells), and among those takes the nearest descriptor
// under merge_descriptor_distance: two similar corners metres apart stay
// two landmarks. Localisation has no prior, so it compares descriptors with
// every landmark of the same Laplacian sign: O(features x landmarks x 64),
// about 0.5 s for 900 features against 25 000 landmarks; with a prior
// position only the landmarks near it.
// Frames: the map frame (the site frame, z up), metres; the camera frame
// is OpenCV's (x right, y down, z forward).
#ifndef CANARY_MAPPING_FEATURES_FEATURE_MAP_H_
#define CANARY_MAPPING_FEATURES_FEATURE_MAP_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <istream>
#include <optional>
#include <ostream>
#include <unordered_map>
#include <vector>

#include "common/result.h"
#include "mapping/features/feature_extractor.h"
#include "mapping/features/rigid_ransac.h"
#include "mapping/features/stereo.h"

namespace canary::mapping {

struct Landmark {
  Eigen::Vector3d position_in_map = Eigen::Vector3d::Zero();
  std::array<float, 64> descriptor{};  // SURF-64, unit length.
  int laplacian_sign = 0;
  double sigma_m = 0;    // Of the position (isotropic summary).
  int observations = 1;  // Frames that saw it.
  int64_t first_frame = 0;
  int64_t last_frame = 0;
};

struct FeatureMapOptions {
  double merge_radius_m = 0.25;
  float merge_descriptor_distance = 0.3f;
  double max_depth_m = 8;  // Farther stereo points are too vague.
  double max_depth_sigma_m = 0.3;
  size_t max_landmarks = 200'000;  // Beyond this, new points are dropped.
};

struct AddFrameResult {
  int added = 0;
  int merged = 0;
  int skipped = 0;  // Too far, too vague, not finite or the map is full.
};

struct LocalizationOptions {
  double max_descriptor_ratio = 0.8;
  // Rival matches closer than this to the best are the same place.
  double same_place_radius_m = 0;  // 0: a plain ratio test.
  float max_descriptor_distance = 0.35f;
  RigidRansacOptions ransac;
  // Per-pair tolerance: max(ransac.inlier_threshold_m, sigma_factor x the
  // point's combined position sigma).
  double sigma_factor = 3;
  int min_inliers = 12;
  // With a prior (the robot's pose from laser SLAM): only landmarks within
  // near_radius_m of near_m are candidates, which keeps a large map fast.
  std::optional<Eigen::Vector3d> near_m;
  double near_radius_m = 10;
  // Landmarks first seen in this frame are not candidates (a frame is not
  // localised against itself); -1: none excluded.
  int64_t exclude_first_frame = -1;
};

struct Localization {
  Eigen::Isometry3d map_T_camera = Eigen::Isometry3d::Identity();
  int matches = 0;  // Descriptor matches tried.
  int inliers = 0;
  double rms_m = 0;
  // inlier fraction x (1 - exp(-inliers / 10)): near 1 for many inliers
  // that are most of the matches, near 0 for a handful.
  double confidence = 0;
  int iterations = 0;
};

class FeatureMap3D {
 public:
  explicit FeatureMap3D(FeatureMapOptions options = {});

  // Adds one stereo frame: `stereo` from MatchStereo on `left` (whose
  // descriptors are kept), seen from map_T_camera. O(features x nearby
  // landmarks).
  AddFrameResult AddFrame(const FeatureSet& left,
                          const std::vector<StereoFeature>& stereo,
                          const Eigen::Isometry3d& map_T_camera,
                          int64_t frame_id);

  // Where the camera that saw `stereo` (features of `left`) is in the map;
  // too_few_points or no_consensus when it cannot tell.
  Result<Localization> Localize(const FeatureSet& left,
                                const std::vector<StereoFeature>& stereo,
                                const LocalizationOptions& options = {}) const;

  const std::vector<Landmark>& landmarks() const { return landmarks_; }
  size_t size() const { return landmarks_.size(); }

  // ASCII PLY of the landmark positions (x y z, observations as a
  // property), for MeshLab, CloudCompare or PCL.
  void WritePly(std::ostream& out) const;
  // ASCII PCD v0.7 (x y z observations), PCL's own format.
  void WritePcd(std::ostream& out) const;
  // Canary's own text form, everything kept, for storage and round trips.
  void Write(std::ostream& out) const;
  static Result<FeatureMap3D> Read(std::istream& in,
                                   FeatureMapOptions options = {});

 private:
  int64_t VoxelKey(const Eigen::Vector3d& p) const;
  void Index(size_t landmark);
  void Unindex(size_t landmark, int64_t key);

  FeatureMapOptions options_;
  std::vector<Landmark> landmarks_;
  std::unordered_map<int64_t, std::vector<uint32_t>> voxels_;
};

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_FEATURES_FEATURE_MAP_H_
