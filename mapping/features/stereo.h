// Stereo 3D features, the papers' first step of the visual map: SURF points
// of the left and right images are matched by descriptor under the
// epipolar and disparity constraints of a rectified rig, and triangulated
// with their depth uncertainty.
//
// Rectification is done on the keypoints, not the images: each keypoint is
// undistorted (radial-tangential, inverted by fixed-point iteration),
// turned by its camera's rectifying rotation and projected with the common
// rectified intrinsics. Matched rows then agree in y and disparity
// x_left - x_right is positive, and depth z = f B / disparity. This is what
// cv::stereoRectify + remap give, without warping whole images.
//
// Frames: camera frames are x right, y down, z forward (OpenCV); body_T_x
// maps x's coordinates into the body (robot) frame. Metres, pixels.
#ifndef CANARY_MAPPING_FEATURES_STEREO_H_
#define CANARY_MAPPING_FEATURES_STEREO_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <vector>

#include "common/result.h"
#include "mapping/features/feature_extractor.h"

namespace canary::mapping {

// Pinhole with radial-tangential distortion (k1, k2, p1, p2), as EuRoC and
// OpenCV define them.
struct PinholeCamera {
  int width_px = 0, height_px = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0;

  // Normalised image coordinates (x/z, y/z) -> pixel, with distortion.
  Eigen::Vector2d Distort(const Eigen::Vector2d& normalised) const;
  // Pixel -> normalised undistorted coordinates; nullopt if the iteration
  // does not settle (a pixel far outside the calibrated field).
  std::optional<Eigen::Vector2d> Undistort(const Eigen::Vector2d& pixel) const;
  // A point in this camera's frame -> pixel (nullopt behind the camera).
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& p) const;
};

struct StereoRig {
  PinholeCamera left, right;
  Eigen::Isometry3d body_T_left = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d body_T_right = Eigen::Isometry3d::Identity();
};

// The rectified rig: both cameras turned to look the same way, x along the
// baseline; the left rectified frame is the stereo frame of the points.
struct StereoRectification {
  Eigen::Matrix3d rect_R_left = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d rect_R_right = Eigen::Matrix3d::Identity();
  double focal_px = 0, cx = 0, cy = 0;
  double baseline_m = 0;
};

// Fails (bad_calibration) on a zero baseline, non-positive focal lengths or
// non-finite numbers.
Result<StereoRectification> RectifyStereo(const StereoRig& rig);

struct StereoOptions {
  double max_row_difference_px = 2.0;    // |y_left - y_right| once rectified.
  double min_disparity_px = 1.0;         // About 50 m for EuRoC's 11 cm rig.
  double max_disparity_px = 200;         // About 0.25 m.
  double max_size_ratio = 1.6;           // Left and right scales must agree.
  double max_ratio = 0.8;                // Lowe's ratio test among candidates.
  float max_descriptor_distance = 0.4f;  // SURF-64, unit vectors.
  double disparity_sigma_px = 0.5;
  double row_sigma_px = 0.5;  // Of x and y.
};

struct StereoFeature {
  Eigen::Vector3d point_in_left = Eigen::Vector3d::Zero();  // Metres.
  Eigen::Matrix3d covariance_in_left = Eigen::Matrix3d::Identity();
  double depth_sigma_m = 0;
  size_t left_index = 0;  // Into the left feature set.
  size_t right_index = 0;
  float descriptor_distance = 0;
  double disparity_px = 0;
};

// Matches left to right and triangulates. Each right point is used at most
// once (the better match keeps it). Float descriptors only (SURF, SIFT).
// Cost O(|left| x candidates); candidates are found by rectified row.
std::vector<StereoFeature> MatchStereo(const FeatureSet& left,
                                       const FeatureSet& right,
                                       const StereoRig& rig,
                                       const StereoRectification& rect,
                                       const StereoOptions& options = {});

// One stereo frame: both images' features and the triangulated matches.
struct StereoFrame {
  FeatureSet left, right;
  std::vector<StereoFeature> features;
};

// Extracts features from both images with `extractor` and matches them.
// Errors come from the extractor (bad or mismatched images).
Result<StereoFrame> ProcessStereoFrame(const FeatureExtractor& extractor,
                                       const GrayImage& left,
                                       const GrayImage& right,
                                       const StereoRig& rig,
                                       const StereoRectification& rect,
                                       const StereoOptions& options = {});

// Depth of a disparity and its standard deviation:
// z = f B / d, sigma_z = z^2 sigma_d / (f B).
double DepthFromDisparity(const StereoRectification& rect, double disparity_px);
double DepthSigma(const StereoRectification& rect, double depth_m,
                  double disparity_sigma_px);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_FEATURES_STEREO_H_
