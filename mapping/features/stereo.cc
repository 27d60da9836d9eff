#include "mapping/features/stereo.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "mapping/features/feature_matching.h"

namespace canary::mapping {

Eigen::Vector2d PinholeCamera::Distort(const Eigen::Vector2d& n) const {
  const double x = n.x(), y = n.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + k1 * r2 + k2 * r2 * r2;
  const double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
  const double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
  return {fx * xd + cx, fy * yd + cy};
}

std::optional<Eigen::Vector2d> PinholeCamera::Undistort(
    const Eigen::Vector2d& pixel) const {
  if (!(fx > 0) || !(fy > 0) || !pixel.allFinite()) return std::nullopt;
  const Eigen::Vector2d distorted((pixel.x() - cx) / fx, (pixel.y() - cy) / fy);
  Eigen::Vector2d n = distorted;
  for (int iteration = 0; iteration < 30; ++iteration) {
    const double x = n.x(), y = n.y();
    const double r2 = x * x + y * y;
    const double radial = 1 + k1 * r2 + k2 * r2 * r2;
    if (!(radial > 0.1)) return std::nullopt;
    const double dx = 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
    const double dy = p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
    n = Eigen::Vector2d((distorted.x() - dx) / radial,
                        (distorted.y() - dy) / radial);
  }
  if (!n.allFinite() || (Distort(n) - pixel).norm() > 0.05) {
    return std::nullopt;
  }
  return n;
}

std::optional<Eigen::Vector2d> PinholeCamera::Project(
    const Eigen::Vector3d& p) const {
  if (!(p.z() > 1e-9)) return std::nullopt;
  return Distort(Eigen::Vector2d(p.x() / p.z(), p.y() / p.z()));
}

Result<StereoRectification> RectifyStereo(const StereoRig& rig) {
  const PinholeCamera* cams[] = {&rig.left, &rig.right};
  for (const PinholeCamera* c : cams) {
    if (!(c->fx > 0) || !(c->fy > 0) || !std::isfinite(c->cx) ||
        !std::isfinite(c->cy) || !std::isfinite(c->k1) ||
        !std::isfinite(c->k2) || !std::isfinite(c->p1) ||
        !std::isfinite(c->p2)) {
      return MakeError("bad_calibration",
                       "a camera's focal lengths must be positive and its "
                       "parameters finite");
    }
  }
  const Eigen::Isometry3d right_T_left =
      rig.body_T_right.inverse() * rig.body_T_left;
  if (!right_T_left.matrix().allFinite()) {
    return MakeError("bad_calibration", "the extrinsics are not finite");
  }
  const Eigen::Matrix3d right_R_left = right_T_left.linear();
  // The right camera's centre in the left frame.
  const Eigen::Vector3d centre_right =
      -right_R_left.transpose() * right_T_left.translation();
  const double baseline = centre_right.norm();
  if (!(baseline > 1e-4)) {
    return MakeError("bad_calibration",
                     "the cameras are at the same place: no baseline");
  }
  const Eigen::Vector3d e1 = centre_right / baseline;
  Eigen::Vector3d e2 = Eigen::Vector3d::UnitZ().cross(e1);
  if (e2.norm() < 1e-6) {
    return MakeError("bad_calibration",
                     "the baseline runs along the optical axis");
  }
  e2.normalize();
  const Eigen::Vector3d e3 = e1.cross(e2);
  StereoRectification rect;
  rect.rect_R_left.row(0) = e1.transpose();
  rect.rect_R_left.row(1) = e2.transpose();
  rect.rect_R_left.row(2) = e3.transpose();
  rect.rect_R_right = rect.rect_R_left * right_R_left.transpose();
  rect.focal_px = (rig.left.fx + rig.left.fy + rig.right.fx + rig.right.fy) / 4;
  rect.cx = rig.left.cx;
  rect.cy = rig.left.cy;
  rect.baseline_m = baseline;
  return rect;
}

double DepthFromDisparity(const StereoRectification& rect,
                          double disparity_px) {
  return rect.focal_px * rect.baseline_m / disparity_px;
}

double DepthSigma(const StereoRectification& rect, double depth_m,
                  double disparity_sigma_px) {
  return depth_m * depth_m * disparity_sigma_px /
         (rect.focal_px * rect.baseline_m);
}

namespace {

std::optional<Eigen::Vector2d> RectifiedPixel(const PinholeCamera& camera,
                                              const Eigen::Matrix3d& rect_R,
                                              const StereoRectification& rect,
                                              const Keypoint& k) {
  const std::optional<Eigen::Vector2d> n =
      camera.Undistort(Eigen::Vector2d(k.x_px, k.y_px));
  if (!n) return std::nullopt;
  const Eigen::Vector3d ray = rect_R * Eigen::Vector3d(n->x(), n->y(), 1);
  if (!(ray.z() > 1e-6)) return std::nullopt;
  return Eigen::Vector2d(rect.focal_px * ray.x() / ray.z() + rect.cx,
                         rect.focal_px * ray.y() / ray.z() + rect.cy);
}

}  // namespace

std::vector<StereoFeature> MatchStereo(const FeatureSet& left,
                                       const FeatureSet& right,
                                       const StereoRig& rig,
                                       const StereoRectification& rect,
                                       const StereoOptions& options) {
  std::vector<StereoFeature> out;
  if (left.kind != DescriptorKind::kFloatL2 ||
      right.kind != DescriptorKind::kFloatL2 ||
      left.descriptor_length != right.descriptor_length ||
      left.descriptor_length <= 0 || !(rect.focal_px > 0) ||
      !(rect.baseline_m > 0)) {
    return out;
  }
  struct Rectified {
    size_t index;
    Eigen::Vector2d pixel;
  };
  std::vector<Rectified> right_points;
  right_points.reserve(right.size());
  for (size_t j = 0; j < right.size(); ++j) {
    if (auto p = RectifiedPixel(rig.right, rect.rect_R_right, rect,
                                right.keypoints[j])) {
      right_points.push_back({j, *p});
    }
  }
  std::sort(right_points.begin(), right_points.end(),
            [](const Rectified& a, const Rectified& b) {
              return a.pixel.y() < b.pixel.y();
            });
  // Best left match per right point, so each right point is used once.
  std::vector<int64_t> owner(right.size(), -1);
  std::vector<StereoFeature> candidates;
  for (size_t i = 0; i < left.size(); ++i) {
    const Keypoint& kl = left.keypoints[i];
    const std::optional<Eigen::Vector2d> pl =
        RectifiedPixel(rig.left, rect.rect_R_left, rect, kl);
    if (!pl) continue;
    auto first = std::lower_bound(
        right_points.begin(), right_points.end(),
        pl->y() - options.max_row_difference_px,
        [](const Rectified& r, double y) { return r.pixel.y() < y; });
    float best = std::numeric_limits<float>::infinity(), second = best;
    const Rectified* best_point = nullptr;
    for (auto it = first;
         it != right_points.end() &&
         it->pixel.y() <= pl->y() + options.max_row_difference_px;
         ++it) {
      const Keypoint& kr = right.keypoints[it->index];
      const double disparity = pl->x() - it->pixel.x();
      if (disparity < options.min_disparity_px ||
          disparity > options.max_disparity_px) {
        continue;
      }
      if (kl.laplacian_sign != 0 && kr.laplacian_sign != 0 &&
          kl.laplacian_sign != kr.laplacian_sign) {
        continue;
      }
      const double size_ratio =
          std::max(kl.size_px, kr.size_px) /
          std::max(1e-9, std::min(kl.size_px, kr.size_px));
      if (size_ratio > options.max_size_ratio) continue;
      const float d = DescriptorDistance(left, i, right, it->index);
      if (d < best) {
        second = best;
        best = d;
        best_point = &*it;
      } else if (d < second) {
        second = d;
      }
    }
    if (!best_point || best > options.max_descriptor_distance) continue;
    if (std::isfinite(second) && !(best < options.max_ratio * second)) {
      continue;
    }
    // Triangulate in the rectified frame.
    const double d = pl->x() - best_point->pixel.x();
    const double y = (pl->y() + best_point->pixel.y()) / 2;
    const double b = rect.baseline_m, f = rect.focal_px;
    const double z = f * b / d;
    const Eigen::Vector3d p_rect((pl->x() - rect.cx) * b / d,
                                 (y - rect.cy) * b / d, z);
    Eigen::Matrix3d jacobian = Eigen::Matrix3d::Zero();  // d(X,Y,Z)/d(x,y,d)
    jacobian(0, 0) = b / d;
    jacobian(0, 2) = -(pl->x() - rect.cx) * b / (d * d);
    jacobian(1, 1) = b / d;
    jacobian(1, 2) = -(y - rect.cy) * b / (d * d);
    jacobian(2, 2) = -f * b / (d * d);
    const Eigen::Vector3d input_sigma(
        options.row_sigma_px, options.row_sigma_px, options.disparity_sigma_px);
    const Eigen::Matrix3d cov_rect =
        jacobian * input_sigma.cwiseAbs2().asDiagonal() * jacobian.transpose();
    StereoFeature feature;
    feature.point_in_left = rect.rect_R_left.transpose() * p_rect;
    feature.covariance_in_left =
        rect.rect_R_left.transpose() * cov_rect * rect.rect_R_left;
    feature.depth_sigma_m = DepthSigma(rect, z, options.disparity_sigma_px);
    feature.left_index = i;
    feature.right_index = best_point->index;
    feature.descriptor_distance = best;
    feature.disparity_px = d;
    const int64_t previous = owner[best_point->index];
    if (previous >= 0) {
      if (candidates[previous].descriptor_distance <= best) continue;
      candidates[previous].descriptor_distance = -1;  // Displaced.
    }
    owner[best_point->index] = static_cast<int64_t>(candidates.size());
    candidates.push_back(feature);
  }
  for (const StereoFeature& c : candidates) {
    if (c.descriptor_distance >= 0) out.push_back(c);
  }
  return out;
}

Result<StereoFrame> ProcessStereoFrame(const FeatureExtractor& extractor,
                                       const GrayImage& left,
                                       const GrayImage& right,
                                       const StereoRig& rig,
                                       const StereoRectification& rect,
                                       const StereoOptions& options) {
  auto left_features = extractor.Extract(left);
  if (!left_features) return Unexpected{left_features.error()};
  auto right_features = extractor.Extract(right);
  if (!right_features) return Unexpected{right_features.error()};
  StereoFrame frame;
  frame.left = std::move(*left_features);
  frame.right = std::move(*right_features);
  frame.features = MatchStereo(frame.left, frame.right, rig, rect, options);
  return frame;
}

}  // namespace canary::mapping
