#include "mapping/evaluation/feature_repeatability.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "mapping/features/feature_matching.h"

namespace canary::mapping {
namespace {

Eigen::Vector2d Apply(const Eigen::Matrix3d& h, const Eigen::Vector2d& p) {
  const Eigen::Vector3d q = h * p.homogeneous();
  return q.hnormalized();
}

// Jacobian of x -> H(x) at p.
Eigen::Matrix2d Jacobian(const Eigen::Matrix3d& h, const Eigen::Vector2d& p) {
  const Eigen::Vector3d q = h * p.homogeneous();
  const double w = q.z();
  Eigen::Matrix2d j;
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 2; ++c) {
      j(r, c) = (h(r, c) * w - q(r) * h(2, c)) / (w * w);
    }
  }
  return j;
}

bool Inside(const Eigen::Vector2d& p, int width, int height) {
  return p.x() >= 0 && p.y() >= 0 && p.x() <= width - 1 && p.y() <= height - 1;
}

// Half-extents of the ellipse's bounding box: sqrt of the diagonal of E^-1.
Eigen::Vector2d HalfExtent(const Eigen::Matrix2d& shape) {
  const Eigen::Matrix2d inv = shape.inverse();
  return {std::sqrt(std::max(0.0, inv(0, 0))),
          std::sqrt(std::max(0.0, inv(1, 1)))};
}

double Area(const Eigen::Matrix2d& shape) {
  return M_PI / std::sqrt(std::max(1e-300, shape.determinant()));
}

struct Region {
  size_t index = 0;        // In its feature set.
  Eigen::Vector2d centre;  // In A's frame.
  Eigen::Matrix2d shape;   // In A's frame.
  double radius_px = 0;    // A's own radius (A regions only).
};

}  // namespace

double EllipseOverlapError(const Eigen::Vector2d& centre_a,
                           const Eigen::Matrix2d& shape_a,
                           const Eigen::Vector2d& centre_b,
                           const Eigen::Matrix2d& shape_b, double grid_px) {
  const Eigen::Vector2d ea = HalfExtent(shape_a), eb = HalfExtent(shape_b);
  const Eigen::Vector2d lo = (centre_a - ea).cwiseMin(centre_b - eb);
  const Eigen::Vector2d hi = (centre_a + ea).cwiseMax(centre_b + eb);
  int64_t both = 0, either = 0;
  for (double y = lo.y() + grid_px / 2; y < hi.y(); y += grid_px) {
    for (double x = lo.x() + grid_px / 2; x < hi.x(); x += grid_px) {
      const Eigen::Vector2d da(x - centre_a.x(), y - centre_a.y());
      const Eigen::Vector2d db(x - centre_b.x(), y - centre_b.y());
      const bool in_a = da.dot(shape_a * da) <= 1;
      const bool in_b = db.dot(shape_b * db) <= 1;
      both += in_a && in_b;
      either += in_a || in_b;
    }
  }
  if (either == 0) return 1;
  return 1 - static_cast<double>(both) / static_cast<double>(either);
}

RepeatabilityResult EvaluateFeatures(const FeatureSet& a, const FeatureSet& b,
                                     const Eigen::Matrix3d& h_a_to_b,
                                     int width_a, int height_a, int width_b,
                                     int height_b,
                                     const RepeatabilityOptions& options) {
  RepeatabilityResult result;
  const Eigen::Matrix3d h_b_to_a = h_a_to_b.inverse();
  std::vector<Region> regions_a, regions_b;
  for (size_t i = 0; i < a.size(); ++i) {
    const Keypoint& k = a.keypoints[i];
    const Eigen::Vector2d p(k.x_px, k.y_px);
    const double r = k.size_px / 2;
    if (!(r > 0) || !Inside(Apply(h_a_to_b, p), width_b, height_b)) continue;
    regions_a.push_back({i, p, Eigen::Matrix2d::Identity() / (r * r), r});
  }
  for (size_t i = 0; i < b.size(); ++i) {
    const Keypoint& k = b.keypoints[i];
    const Eigen::Vector2d p(k.x_px, k.y_px);
    const double r = k.size_px / 2;
    if (!(r > 0)) continue;
    const Eigen::Vector2d c = Apply(h_b_to_a, p);
    if (!Inside(c, width_a, height_a)) continue;
    // The circle in B pulled back into A: (x - c)^T Jh^T E_B Jh (x - c).
    const Eigen::Matrix2d jh = Jacobian(h_a_to_b, c);
    const Eigen::Matrix2d shape = jh.transpose() * jh / (r * r);
    regions_b.push_back({i, c, shape, 0});
  }
  result.keypoints_a = static_cast<int>(regions_a.size());
  result.keypoints_b = static_cast<int>(regions_b.size());
  const int denominator = std::min(result.keypoints_a, result.keypoints_b);
  if (denominator == 0) return result;

  // Overlap error of region pair (ia, ib), or > max when clearly apart.
  auto overlap_error = [&](const Region& ra, const Region& rb) {
    const double f = options.normalised_radius_px / ra.radius_px;
    const Eigen::Matrix2d sa = ra.shape / (f * f), sb = rb.shape / (f * f);
    const double area_a = Area(sa), area_b = Area(sb);
    // |A n B| / |A u B| <= min / max area.
    if (1 - std::min(area_a, area_b) / std::max(area_a, area_b) >
        options.max_overlap_error) {
      return 1.0;
    }
    const Eigen::Vector2d ea = HalfExtent(sa), eb = HalfExtent(sb);
    const Eigen::Vector2d d = (ra.centre - rb.centre).cwiseAbs();
    if (d.x() > ea.x() + eb.x() || d.y() > ea.y() + eb.y()) return 1.0;
    return EllipseOverlapError(ra.centre, sa, rb.centre, sb,
                               options.overlap_grid_px);
  };

  struct Candidate {
    double error;
    int ia, ib;
  };
  std::vector<Candidate> candidates;
  for (size_t ia = 0; ia < regions_a.size(); ++ia) {
    const Region& ra = regions_a[ia];
    for (size_t ib = 0; ib < regions_b.size(); ++ib) {
      const Region& rb = regions_b[ib];
      // Scaled regions overlap only within the sum of their reaches.
      const double f = options.normalised_radius_px / ra.radius_px;
      const double reach =
          options.normalised_radius_px + f * HalfExtent(rb.shape).maxCoeff();
      if ((ra.centre - rb.centre).squaredNorm() > reach * reach) continue;
      const double e = overlap_error(ra, rb);
      if (e < options.max_overlap_error) {
        candidates.push_back({e, static_cast<int>(ia), static_cast<int>(ib)});
      }
    }
  }
  std::sort(
      candidates.begin(), candidates.end(),
      [](const Candidate& x, const Candidate& y) { return x.error < y.error; });
  std::vector<char> used_a(regions_a.size(), 0), used_b(regions_b.size(), 0);
  for (const Candidate& c : candidates) {
    if (used_a[c.ia] || used_b[c.ib]) continue;
    used_a[c.ia] = used_b[c.ib] = 1;
    ++result.correspondences;
  }
  result.repeatability =
      static_cast<double>(result.correspondences) / denominator;

  // Descriptor matches between the cropped sets.
  FeatureSet sub_a, sub_b;
  auto subset = [](const FeatureSet& from, const std::vector<Region>& regions,
                   FeatureSet* out) {
    out->kind = from.kind;
    out->descriptor_length = from.descriptor_length;
    const size_t n = static_cast<size_t>(from.descriptor_length);
    for (const Region& r : regions) {
      out->keypoints.push_back(from.keypoints[r.index]);
      if (from.kind == DescriptorKind::kFloatL2) {
        const float* row = from.FloatRow(r.index);
        out->float_descriptors.insert(out->float_descriptors.end(), row,
                                      row + n);
      } else {
        const uint8_t* row = from.BinaryRow(r.index);
        out->binary_descriptors.insert(out->binary_descriptors.end(), row,
                                       row + n);
      }
    }
  };
  subset(a, regions_a, &sub_a);
  subset(b, regions_b, &sub_b);
  MatchOptions match;
  match.max_ratio = 1;
  match.cross_check = true;
  const std::vector<DescriptorMatch> matches =
      MatchDescriptors(sub_a, sub_b, match);
  result.descriptor_matches = static_cast<int>(matches.size());
  for (const DescriptorMatch& m : matches) {
    if (overlap_error(regions_a[m.query], regions_b[m.train]) <
        options.max_overlap_error) {
      ++result.correct_matches;
    }
  }
  result.matching_score =
      static_cast<double>(result.correct_matches) / denominator;
  return result;
}

}  // namespace canary::mapping
