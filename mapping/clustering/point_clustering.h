// Clustering a laser map's obstacle points into objects (the papers'
// planner: K-means and EM in equal rectangles, the clearer separation
// kept). Pure and deterministic: a seed, bounded iterations, a cancel
// callback asked between iterations.
//
// K-means: Lloyd's iterations from k-means++ seeding (Arthur & Vassilvitskii
// 2007), the best of 'restarts' seeds by within-cluster squared distance.
// EM: a Gaussian mixture with full covariances (Dempster, Laird & Rubin
// 1977), started from the K-means partition and from the single-linkage
// one (the minimum spanning tree cut at its k - 1 longest edges: objects
// apart across free space, however long and thin; not when it cuts off
// fewer than max(5, n / 10k) points, which would seed a degenerate
// component), the likelier result kept; covariances stay above min_variance_m2
// so a cluster on a straight wall does not collapse. The number of clusters:
// the k in 1..max_k with the lowest BIC (Schwarz 1978), -2 log L + p ln n, with
// K-means scored as a mixture of isotropic Gaussians of one shared variance (p
// = 3k) and EM as a full mixture (p = 6k - 1). "Clearer separation" (the papers
// do not define it): the gap, the smallest distance between two points of
// different clusters. Objects stand apart across free space while a split
// through one object leaves neighbouring points on both sides, so when both
// methods chose the same k the larger gap wins (K-means on a tie); with
// different k the gaps do not compare and the lower BIC does. Frames: the
// points' own (site frame), metres.
#ifndef CANARY_MAPPING_CLUSTERING_POINT_CLUSTERING_H_
#define CANARY_MAPPING_CLUSTERING_POINT_CLUSTERING_H_

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "common/result.h"
#include "mapping/scan_matching/point_2d.h"

namespace canary::mapping {

struct ClusteringOptions {
  int max_k = 6;
  int max_iterations = 100;
  int restarts = 3;               // K-means seedings tried.
  double tolerance = 1e-6;        // Relative change that ends the iterations.
  double min_variance_m2 = 1e-4;  // EM's floor on each axis (1 cm).
  uint32_t seed = 1;
};

struct PointCluster {
  double mean_x_m = 0, mean_y_m = 0;
  double cov_xx = 0, cov_xy = 0, cov_yy = 0;  // m^2.
  double weight = 0;                          // Share of the points.
  int size = 0;                               // Points labelled with it.
};

struct Clustering {
  std::string method;       // "kmeans" or "em".
  std::vector<int> labels;  // Per point, 0..k-1.
  std::vector<PointCluster> clusters;
  double log_likelihood = 0;
  double bic = 0;
  double gap_m = 0;  // Smallest distance across clusters; inf for k = 1.
  int iterations = 0;
};

using CancelFn = std::function<bool()>;

// k clusters (1 <= k <= points). Errors "bad_argument", "bad_point",
// "cancelled". Cost O(restarts x iterations x n k).
Result<Clustering> KMeans(std::span<const Point2D> points, int k,
                          const ClusteringOptions& options = {},
                          const CancelFn& cancel = {});
// Cost O(iterations x n k) after the K-means start.
Result<Clustering> GaussianMixtureEm(std::span<const Point2D> points, int k,
                                     const ClusteringOptions& options = {},
                                     const CancelFn& cancel = {});
// Each method at its BIC-best k, then the clearer separation of the two
// (or the lower BIC when their k differ).
// Cost: both methods for every k up to max_k, plus O(n log n) per gap.
Result<Clustering> ClusterObjects(std::span<const Point2D> points,
                                  const ClusteringOptions& options = {},
                                  const CancelFn& cancel = {});

// The smallest distance between points with different labels. Cost
// O(n log n) to sort, up to O(n^2) when clusters overlap in x.
double SeparationGap(std::span<const Point2D> points,
                     const std::vector<int>& labels);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_CLUSTERING_POINT_CLUSTERING_H_
