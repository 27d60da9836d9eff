// The rigid motion between two sets of corresponding 3D points, robust to
// wrong correspondences: RANSAC over minimal 3-point samples solved by
// least squares (Umeyama, PAMI 1991, without scale: SVD of the
// cross-covariance with the reflection fix), then refits on the inliers,
// each pair weighted by 1 / tolerance^2, recounting them each time, until
// the set is stable: the papers' "estimate the displacement with a RANSAC
// variant, exclude outliers, iterate". Seeded, so a run is reproducible.
// Frames: dst_T_src maps src's coordinates into dst's. Metres.
#ifndef CANARY_MAPPING_FEATURES_RIGID_RANSAC_H_
#define CANARY_MAPPING_FEATURES_RIGID_RANSAC_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "common/result.h"

namespace canary::mapping {

struct RigidRansacOptions {
  // A pair is an inlier when |T src - dst| is within its tolerance (the
  // caller's per-pair tolerances, or this one for all).
  double inlier_threshold_m = 0.05;
  int max_iterations = 2000;
  // Stop once an all-inlier sample has been drawn with this probability,
  // given the best inlier fraction so far.
  double success_probability = 0.999;
  int min_inliers = 6;
  int max_refinements = 10;
  // Samples whose triangle is smaller than this (m^2) are degenerate.
  double min_sample_area_m2 = 1e-4;
  uint64_t seed = 1;
};

struct RigidRansacResult {
  Eigen::Isometry3d dst_T_src = Eigen::Isometry3d::Identity();
  std::vector<uint8_t> inliers;  // One per pair.
  int inlier_count = 0;
  int iterations = 0;   // Hypotheses drawn.
  int refinements = 0;  // Refits on the inliers.
  double rms_m = 0;     // Of the inliers, after the last refit.
};

// Fails with too_few_points (under 3 pairs or under min_inliers), bad_input
// (sizes differ, non-finite points) or no_consensus (no hypothesis with
// min_inliers). tolerance_m is empty or one per pair.
Result<RigidRansacResult> EstimateRigidRansac(
    std::span<const Eigen::Vector3d> src, std::span<const Eigen::Vector3d> dst,
    std::span<const double> tolerance_m = {},
    const RigidRansacOptions& options = {});

// Least-squares rigid motion of all pairs (no outlier handling); nullopt
// for under 3 pairs or a degenerate (collinear) set.
std::optional<Eigen::Isometry3d> FitRigid(std::span<const Eigen::Vector3d> src,
                                          std::span<const Eigen::Vector3d> dst);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_FEATURES_RIGID_RANSAC_H_
