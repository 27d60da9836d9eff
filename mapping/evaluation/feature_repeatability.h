// The standard detector/descriptor evaluation on image pairs related by a
// homography (Mikolajczyk et al., IJCV 2005; Mikolajczyk & Schmid, PAMI
// 2005), as vlbenchmarks implements it:
//  - each keypoint is a circle of radius size_px / 2; B's circles are
//    mapped into A by the local affine approximation of H^-1;
//  - only points whose centre falls inside the other image count;
//  - both regions of a candidate pair are scaled about their centres so
//    that A's has a radius of 30 px (centre distances are not scaled), and
//    the overlap error 1 - |A n B| / |A u B| is measured on a pixel grid;
//  - correspondences are the pairs under 40 % error, one-to-one, taken in
//    order of overlap (greedy); repeatability = correspondences / min(nA,
//    nB);
//  - matching score = descriptor matches (mutual nearest neighbours) that
//    are also under 40 % error, / min(nA, nB).
// Differences from vlbenchmarks: a region is kept when its centre (not all
// of it) is inside the other image, and descriptor matches are mutual
// nearest neighbours instead of a greedy assignment over all distances.
#ifndef CANARY_MAPPING_EVALUATION_FEATURE_REPEATABILITY_H_
#define CANARY_MAPPING_EVALUATION_FEATURE_REPEATABILITY_H_

#include <Eigen/Core>

#include "mapping/features/feature_extractor.h"

namespace canary::mapping {

struct RepeatabilityOptions {
  double max_overlap_error = 0.4;
  double normalised_radius_px = 30;
  // Grid spacing of the overlap measurement at the normalised size.
  double overlap_grid_px = 1.0;
};

struct RepeatabilityResult {
  int keypoints_a = 0;  // Inside the common part.
  int keypoints_b = 0;
  int correspondences = 0;
  double repeatability = 0;  // 0..1.
  int descriptor_matches = 0;
  int correct_matches = 0;
  double matching_score = 0;  // 0..1.
};

// h_a_to_b maps homogeneous pixels of image A (width_a x height_a) to image
// B. Cost O(nA nB) for the descriptor matches, O(candidate pairs x grid
// cells) for the overlaps.
RepeatabilityResult EvaluateFeatures(const FeatureSet& a, const FeatureSet& b,
                                     const Eigen::Matrix3d& h_a_to_b,
                                     int width_a, int height_a, int width_b,
                                     int height_b,
                                     const RepeatabilityOptions& options = {});

// Overlap error of two ellipses {x : (x - c)^T E (x - c) <= 1}, measured on
// a grid of spacing grid_px. Exposed for tests.
double EllipseOverlapError(const Eigen::Vector2d& centre_a,
                           const Eigen::Matrix2d& shape_a,
                           const Eigen::Vector2d& centre_b,
                           const Eigen::Matrix2d& shape_b, double grid_px);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_EVALUATION_FEATURE_REPEATABILITY_H_
