#include "mapping/features/rigid_ransac.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <optional>
#include <random>

namespace canary::mapping {
namespace {

// Weighted least-squares rigid motion (Kabsch / Umeyama without scale,
// with the reflection fix): weights w_i on the squared residuals.
std::optional<Eigen::Isometry3d> FitIndices(
    std::span<const Eigen::Vector3d> src, std::span<const Eigen::Vector3d> dst,
    const std::vector<int>& indices, std::span<const double> weights = {}) {
  const int n = static_cast<int>(indices.size());
  if (n < 3) return std::nullopt;
  double total = 0;
  Eigen::Vector3d mean_src = Eigen::Vector3d::Zero(),
                  mean_dst = Eigen::Vector3d::Zero();
  for (int i : indices) {
    const double w = weights.empty() ? 1.0 : weights[i];
    total += w;
    mean_src += w * src[i];
    mean_dst += w * dst[i];
  }
  if (!(total > 0)) return std::nullopt;
  mean_src /= total;
  mean_dst /= total;
  Eigen::Matrix3d cross = Eigen::Matrix3d::Zero(),
                  scatter = Eigen::Matrix3d::Zero();
  for (int i : indices) {
    const double w = weights.empty() ? 1.0 : weights[i];
    const Eigen::Vector3d a = src[i] - mean_src, b = dst[i] - mean_dst;
    cross += w * b * a.transpose();
    scatter += w * a * a.transpose();
  }
  // Collinear sets leave the rotation about their line free.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  if (!(eig.eigenvalues()(1) > 1e-12 * std::max(1.0, eig.eigenvalues()(2)))) {
    return std::nullopt;
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(
      cross, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) {
    d(2, 2) = -1;
  }
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = svd.matrixU() * d * svd.matrixV().transpose();
  out.translation() = mean_dst - out.linear() * mean_src;
  if (!out.matrix().allFinite()) return std::nullopt;
  return out;
}

double TriangleArea(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                    const Eigen::Vector3d& c) {
  return 0.5 * (b - a).cross(c - a).norm();
}

}  // namespace

std::optional<Eigen::Isometry3d> FitRigid(
    std::span<const Eigen::Vector3d> src,
    std::span<const Eigen::Vector3d> dst) {
  if (src.size() != dst.size()) return std::nullopt;
  std::vector<int> all(src.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  return FitIndices(src, dst, all);
}

Result<RigidRansacResult> EstimateRigidRansac(
    std::span<const Eigen::Vector3d> src, std::span<const Eigen::Vector3d> dst,
    std::span<const double> tolerance_m, const RigidRansacOptions& options) {
  const size_t n = src.size();
  if (dst.size() != n || (!tolerance_m.empty() && tolerance_m.size() != n)) {
    return MakeError("bad_input", "point and tolerance counts differ");
  }
  const size_t needed = std::max<size_t>(
      3, static_cast<size_t>(std::max(0, options.min_inliers)));
  if (n < needed) {
    return MakeError("too_few_points", std::to_string(n) + " pairs; at least " +
                                           std::to_string(needed) +
                                           " are needed");
  }
  for (size_t i = 0; i < n; ++i) {
    if (!src[i].allFinite() || !dst[i].allFinite() ||
        (!tolerance_m.empty() && !(tolerance_m[i] > 0))) {
      return MakeError("bad_input", "pair " + std::to_string(i) +
                                        " is not finite or has no tolerance");
    }
  }
  auto tolerance = [&](size_t i) {
    return tolerance_m.empty() ? options.inlier_threshold_m : tolerance_m[i];
  };
  auto count_inliers = [&](const Eigen::Isometry3d& t,
                           std::vector<int>* inliers) {
    inliers->clear();
    for (size_t i = 0; i < n; ++i) {
      const double tol = tolerance(i);
      if ((t * src[i] - dst[i]).squaredNorm() <= tol * tol) {
        inliers->push_back(static_cast<int>(i));
      }
    }
  };

  std::mt19937_64 rng(options.seed);
  std::uniform_int_distribution<size_t> pick(0, n - 1);
  RigidRansacResult result;
  std::vector<int> best_inliers, inliers;
  std::optional<Eigen::Isometry3d> best;
  int64_t needed_iterations = options.max_iterations;
  for (int it = 0; it < options.max_iterations && it < needed_iterations;
       ++it) {
    ++result.iterations;
    const size_t i0 = pick(rng), i1 = pick(rng), i2 = pick(rng);
    if (i0 == i1 || i1 == i2 || i0 == i2) continue;
    // A rigid motion keeps distances: a sample that does not is wrong
    // before any fit.
    bool consistent = true;
    const size_t pairs[3][2] = {{i0, i1}, {i1, i2}, {i0, i2}};
    for (const auto& p : pairs) {
      const double ds = (src[p[0]] - src[p[1]]).norm();
      const double dd = (dst[p[0]] - dst[p[1]]).norm();
      if (std::abs(ds - dd) > tolerance(p[0]) + tolerance(p[1])) {
        consistent = false;
      }
    }
    if (!consistent ||
        TriangleArea(src[i0], src[i1], src[i2]) < options.min_sample_area_m2 ||
        TriangleArea(dst[i0], dst[i1], dst[i2]) < options.min_sample_area_m2) {
      continue;
    }
    const std::optional<Eigen::Isometry3d> t = FitIndices(
        src, dst,
        {static_cast<int>(i0), static_cast<int>(i1), static_cast<int>(i2)});
    if (!t) continue;
    count_inliers(*t, &inliers);
    if (inliers.size() > best_inliers.size()) {
      best_inliers = inliers;
      best = t;
      const double w = static_cast<double>(best_inliers.size()) / n;
      const double miss = 1 - w * w * w;
      if (miss <= 1e-12) {
        needed_iterations = 0;
      } else {
        needed_iterations = static_cast<int64_t>(std::ceil(
            std::log(1 - options.success_probability) / std::log(miss)));
      }
    }
  }
  if (!best || best_inliers.size() < needed) {
    return MakeError("no_consensus",
                     "no motion agrees with " + std::to_string(needed) +
                         " pairs (best " + std::to_string(best_inliers.size()) +
                         " of " + std::to_string(n) + ")");
  }
  // Refit on the inliers and recount until the set stops changing. Each
  // pair weighs 1 / tolerance^2, so a vague far point counts for less.
  std::vector<double> weights;
  if (!tolerance_m.empty()) {
    weights.resize(n);
    for (size_t i = 0; i < n; ++i)
      weights[i] = 1 / (tolerance(i) * tolerance(i));
  }
  for (int r = 0; r < options.max_refinements; ++r) {
    const std::optional<Eigen::Isometry3d> t =
        FitIndices(src, dst, best_inliers, weights);
    if (!t) break;
    ++result.refinements;
    count_inliers(*t, &inliers);
    // A refit may drop a few pairs the minimal sample happened to fit; it
    // is still the better estimate, unless it lost its support.
    if (inliers.size() < needed) break;
    best = t;
    const bool same = inliers == best_inliers;
    best_inliers = inliers;
    if (same) break;
  }
  result.dst_T_src = *best;
  result.inliers.assign(n, 0);
  double sum2 = 0;
  for (int i : best_inliers) {
    result.inliers[i] = 1;
    sum2 += (*best * src[i] - dst[i]).squaredNorm();
  }
  result.inlier_count = static_cast<int>(best_inliers.size());
  result.rms_m = std::sqrt(sum2 / std::max<size_t>(1, best_inliers.size()));
  return result;
}

}  // namespace canary::mapping
