#include "mapping/features/feature_map.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>
#include <string>

namespace canary::mapping {
namespace {

constexpr int64_t kVoxelBias = int64_t{1} << 20;
constexpr const char* kMagic = "canary-feature-map";
constexpr int kFormatVersion = 1;

float Distance64(const float* a, const float* b) {
  float sum = 0;
  for (int k = 0; k < 64; ++k) {
    const float d = a[k] - b[k];
    sum += d * d;
  }
  return std::sqrt(sum);
}

bool SignsAgree(int a, int b) { return a == 0 || b == 0 || a == b; }

double PointSigma(const StereoFeature& f) {
  return std::sqrt(std::max(0.0, f.covariance_in_left.trace()));
}

}  // namespace

FeatureMap3D::FeatureMap3D(FeatureMapOptions options) : options_(options) {
  options_.merge_radius_m = std::max(1e-3, options_.merge_radius_m);
}

int64_t FeatureMap3D::VoxelKey(const Eigen::Vector3d& p) const {
  auto cell = [&](double v) {
    // Clamped as a double: casting an absurd (or NaN) coordinate first is
    // undefined.
    double c = std::floor(v / options_.merge_radius_m);
    if (!(c == c)) c = 0;
    c = std::clamp<double>(c, -kVoxelBias + 1, kVoxelBias - 1);
    return static_cast<int64_t>(c) + kVoxelBias;
  };
  return (cell(p.x()) << 42) | (cell(p.y()) << 21) | cell(p.z());
}

void FeatureMap3D::Index(size_t landmark) {
  voxels_[VoxelKey(landmarks_[landmark].position_in_map)].push_back(
      static_cast<uint32_t>(landmark));
}

void FeatureMap3D::Unindex(size_t landmark, int64_t key) {
  auto it = voxels_.find(key);
  if (it == voxels_.end()) return;
  auto& v = it->second;
  v.erase(std::remove(v.begin(), v.end(), static_cast<uint32_t>(landmark)),
          v.end());
  if (v.empty()) voxels_.erase(it);
}

AddFrameResult FeatureMap3D::AddFrame(const FeatureSet& left,
                                      const std::vector<StereoFeature>& stereo,
                                      const Eigen::Isometry3d& map_T_camera,
                                      int64_t frame_id) {
  AddFrameResult result;
  if (left.kind != DescriptorKind::kFloatL2 || left.descriptor_length != 64 ||
      !map_T_camera.matrix().allFinite()) {
    result.skipped = static_cast<int>(stereo.size());
    return result;
  }
  const double r2 = options_.merge_radius_m * options_.merge_radius_m;
  for (const StereoFeature& f : stereo) {
    const double sigma = PointSigma(f);
    if (f.left_index >= left.size() || !f.point_in_left.allFinite() ||
        !(f.point_in_left.z() > 0) ||
        f.point_in_left.z() > options_.max_depth_m ||
        !(f.depth_sigma_m <= options_.max_depth_sigma_m) ||
        !std::isfinite(sigma)) {
      ++result.skipped;
      continue;
    }
    const Eigen::Vector3d p = map_T_camera * f.point_in_left;
    const float* descriptor = left.FloatRow(f.left_index);
    const int sign = left.keypoints[f.left_index].laplacian_sign;
    // The nearest descriptor among the landmarks close by.
    int64_t best = -1;
    float best_distance = options_.merge_descriptor_distance;
    const double inv = 1 / options_.merge_radius_m;
    const int64_t cx = static_cast<int64_t>(std::floor(p.x() * inv));
    const int64_t cy = static_cast<int64_t>(std::floor(p.y() * inv));
    const int64_t cz = static_cast<int64_t>(std::floor(p.z() * inv));
    for (int64_t dx = -1; dx <= 1; ++dx) {
      for (int64_t dy = -1; dy <= 1; ++dy) {
        for (int64_t dz = -1; dz <= 1; ++dz) {
          const Eigen::Vector3d probe(
              (cx + dx + 0.5) * options_.merge_radius_m,
              (cy + dy + 0.5) * options_.merge_radius_m,
              (cz + dz + 0.5) * options_.merge_radius_m);
          auto it = voxels_.find(VoxelKey(probe));
          if (it == voxels_.end()) continue;
          for (uint32_t id : it->second) {
            const Landmark& l = landmarks_[id];
            // Two points of one frame are two things.
            if (l.last_frame == frame_id) continue;
            if (!SignsAgree(l.laplacian_sign, sign)) continue;
            if ((l.position_in_map - p).squaredNorm() > r2) continue;
            const float d = Distance64(l.descriptor.data(), descriptor);
            if (d < best_distance) {
              best_distance = d;
              best = id;
            }
          }
        }
      }
    }
    if (best >= 0) {
      Landmark& l = landmarks_[best];
      const int64_t old_key = VoxelKey(l.position_in_map);
      // Inverse-variance mean of the position; the descriptor's running
      // mean, kept at unit length.
      const double wa = 1 / std::max(1e-6, l.sigma_m * l.sigma_m);
      const double wb = 1 / std::max(1e-6, sigma * sigma);
      l.position_in_map = (wa * l.position_in_map + wb * p) / (wa + wb);
      l.sigma_m = 1 / std::sqrt(wa + wb);
      const float n = static_cast<float>(l.observations);
      double norm2 = 0;
      for (int k = 0; k < 64; ++k) {
        l.descriptor[k] = (n * l.descriptor[k] + descriptor[k]) / (n + 1);
        norm2 += static_cast<double>(l.descriptor[k]) * l.descriptor[k];
      }
      if (norm2 > 0) {
        const float s = static_cast<float>(1 / std::sqrt(norm2));
        for (float& v : l.descriptor) v *= s;
      }
      ++l.observations;
      l.last_frame = frame_id;
      if (VoxelKey(l.position_in_map) != old_key) {
        Unindex(best, old_key);
        Index(best);
      }
      ++result.merged;
      continue;
    }
    if (landmarks_.size() >= options_.max_landmarks) {
      ++result.skipped;
      continue;
    }
    Landmark l;
    l.position_in_map = p;
    std::copy_n(descriptor, 64, l.descriptor.begin());
    l.laplacian_sign = sign;
    l.sigma_m = sigma;
    l.first_frame = l.last_frame = frame_id;
    landmarks_.push_back(l);
    Index(landmarks_.size() - 1);
    ++result.added;
  }
  return result;
}

Result<Localization> FeatureMap3D::Localize(
    const FeatureSet& left, const std::vector<StereoFeature>& stereo,
    const LocalizationOptions& options) const {
  if (left.kind != DescriptorKind::kFloatL2 || left.descriptor_length != 64) {
    return MakeError("bad_input", "localisation needs SURF-64 descriptors");
  }
  // The candidate landmarks.
  std::vector<uint32_t> candidates;
  candidates.reserve(landmarks_.size());
  const double near2 = options.near_radius_m * options.near_radius_m;
  for (size_t id = 0; id < landmarks_.size(); ++id) {
    const Landmark& l = landmarks_[id];
    if (options.exclude_first_frame >= 0 &&
        l.first_frame == options.exclude_first_frame) {
      continue;
    }
    if (options.near_m &&
        (l.position_in_map - *options.near_m).squaredNorm() > near2) {
      continue;
    }
    candidates.push_back(static_cast<uint32_t>(id));
  }
  std::vector<Eigen::Vector3d> src, dst;
  std::vector<double> tolerance;
  for (const StereoFeature& f : stereo) {
    if (f.left_index >= left.size() || !f.point_in_left.allFinite() ||
        !(f.point_in_left.z() > 0) ||
        f.point_in_left.z() > options_.max_depth_m) {
      continue;
    }
    const float* descriptor = left.FloatRow(f.left_index);
    const int sign = left.keypoints[f.left_index].laplacian_sign;
    // The nearest few descriptors: the ratio test compares the best with
    // the best one elsewhere (a landmark seen twice, not merged, is the
    // same evidence, not a rival).
    constexpr int kTop = 4;
    std::array<std::pair<float, uint32_t>, kTop> top;
    top.fill({std::numeric_limits<float>::infinity(), 0});
    for (uint32_t id : candidates) {
      const Landmark& l = landmarks_[id];
      if (!SignsAgree(l.laplacian_sign, sign)) continue;
      const float d = Distance64(l.descriptor.data(), descriptor);
      if (d >= top[kTop - 1].first) continue;
      int k = kTop - 1;
      while (k > 0 && top[k - 1].first > d) {
        top[k] = top[k - 1];
        --k;
      }
      top[k] = {d, id};
    }
    const float best = top[0].first;
    if (!(best <= options.max_descriptor_distance)) continue;
    const Landmark& l = landmarks_[top[0].second];
    float second = std::numeric_limits<float>::infinity();
    const double same2 =
        options.same_place_radius_m * options.same_place_radius_m;
    for (int k = 1; k < kTop; ++k) {
      if (!std::isfinite(top[k].first)) break;
      if ((landmarks_[top[k].second].position_in_map - l.position_in_map)
              .squaredNorm() > same2) {
        second = top[k].first;
        break;
      }
    }
    if (std::isfinite(second) &&
        !(best < options.max_descriptor_ratio * second)) {
      continue;
    }
    src.push_back(f.point_in_left);
    dst.push_back(l.position_in_map);
    const double sigma =
        std::sqrt(PointSigma(f) * PointSigma(f) + l.sigma_m * l.sigma_m);
    tolerance.push_back(std::max(options.ransac.inlier_threshold_m,
                                 options.sigma_factor * sigma));
  }
  RigidRansacOptions ransac = options.ransac;
  ransac.min_inliers = std::max(ransac.min_inliers, options.min_inliers);
  const Result<RigidRansacResult> fit =
      EstimateRigidRansac(src, dst, tolerance, ransac);
  if (!fit)
    return fit.error().code == "bad_input"
               ? Result<Localization>(
                     MakeError(fit.error().code, fit.error().message))
               : Result<Localization>(
                     MakeError(fit.error().code,
                               "cannot localise: " + fit.error().message));
  Localization out;
  out.map_T_camera = fit->dst_T_src;
  out.matches = static_cast<int>(src.size());
  out.inliers = fit->inlier_count;
  out.rms_m = fit->rms_m;
  out.iterations = fit->iterations;
  const double fraction = static_cast<double>(out.inliers) / out.matches;
  out.confidence = fraction * (1 - std::exp(-out.inliers / 10.0));
  return out;
}

void FeatureMap3D::WritePly(std::ostream& out) const {
  out << "ply\nformat ascii 1.0\ncomment Canary visual feature map, map "
         "frame, metres\nelement vertex "
      << landmarks_.size()
      << "\nproperty float x\nproperty float y\nproperty float z\n"
         "property int observations\nend_header\n";
  out << std::setprecision(7);
  for (const Landmark& l : landmarks_) {
    out << l.position_in_map.x() << ' ' << l.position_in_map.y() << ' '
        << l.position_in_map.z() << ' ' << l.observations << '\n';
  }
}

void FeatureMap3D::WritePcd(std::ostream& out) const {
  out << "# .PCD v0.7 - Canary visual feature map, map frame, metres\n"
         "VERSION 0.7\nFIELDS x y z observations\nSIZE 4 4 4 4\n"
         "TYPE F F F I\nCOUNT 1 1 1 1\nWIDTH "
      << landmarks_.size() << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS "
      << landmarks_.size() << "\nDATA ascii\n";
  out << std::setprecision(7);
  for (const Landmark& l : landmarks_) {
    out << l.position_in_map.x() << ' ' << l.position_in_map.y() << ' '
        << l.position_in_map.z() << ' ' << l.observations << '\n';
  }
}

void FeatureMap3D::Write(std::ostream& out) const {
  out << kMagic << ' ' << kFormatVersion << '\n' << landmarks_.size() << '\n';
  out << std::setprecision(9);
  for (const Landmark& l : landmarks_) {
    out << l.position_in_map.x() << ' ' << l.position_in_map.y() << ' '
        << l.position_in_map.z() << ' ' << l.sigma_m << ' ' << l.observations
        << ' ' << l.first_frame << ' ' << l.last_frame << ' '
        << l.laplacian_sign;
    for (float v : l.descriptor) out << ' ' << v;
    out << '\n';
  }
}

Result<FeatureMap3D> FeatureMap3D::Read(std::istream& in,
                                        FeatureMapOptions options) {
  std::string magic;
  int version = 0;
  size_t count = 0;
  if (!(in >> magic >> version) || magic != kMagic) {
    return MakeError("bad_feature_map", "not a Canary feature map");
  }
  if (version != kFormatVersion) {
    return MakeError("bad_feature_map",
                     "feature map version " + std::to_string(version) +
                         " is not supported (this build reads " +
                         std::to_string(kFormatVersion) + ")");
  }
  if (!(in >> count) || count > options.max_landmarks) {
    return MakeError("bad_feature_map",
                     "the landmark count is missing or over the limit of " +
                         std::to_string(options.max_landmarks));
  }
  FeatureMap3D map(options);
  map.landmarks_.reserve(count);
  for (size_t i = 0; i < count; ++i) {
    Landmark l;
    double x, y, z;
    if (!(in >> x >> y >> z >> l.sigma_m >> l.observations >> l.first_frame >>
          l.last_frame >> l.laplacian_sign)) {
      return MakeError("bad_feature_map",
                       "landmark " + std::to_string(i) + " is truncated");
    }
    for (float& v : l.descriptor) {
      if (!(in >> v)) {
        return MakeError("bad_feature_map", "landmark " + std::to_string(i) +
                                                " has a short descriptor");
      }
    }
    l.position_in_map = {x, y, z};
    if (!l.position_in_map.allFinite() || !std::isfinite(l.sigma_m) ||
        l.observations < 1 || std::abs(l.laplacian_sign) > 1) {
      return MakeError("bad_feature_map",
                       "landmark " + std::to_string(i) + " is out of range");
    }
    map.landmarks_.push_back(l);
    map.Index(map.landmarks_.size() - 1);
  }
  return map;
}

}  // namespace canary::mapping
