#include "mapping/features/feature_map.h"

#include <gtest/gtest.h>

#include <random>
#include <sstream>

namespace canary::mapping {
namespace {

// A scene of landmarks with distinct descriptors, and stereo "frames" of it
// seen from a camera pose, with noise: the map's input without images.
class Scene {
 public:
  explicit Scene(int n, uint32_t seed) : rng_(seed) {
    std::uniform_real_distribution<double> u(-5, 5), h(0, 2.5);
    std::normal_distribution<float> g(0, 1);
    for (int i = 0; i < n; ++i) {
      points_.emplace_back(u(rng_), u(rng_), h(rng_));
      std::vector<float> d(64);
      float n2 = 0;
      for (float& v : d) {
        v = g(rng_);
        n2 += v * v;
      }
      for (float& v : d) v /= std::sqrt(n2);
      descriptors_.push_back(d);
      signs_.push_back(i % 3 ? 1 : -1);
    }
  }

  // The landmarks within 6 m in front of a camera at map_T_camera.
  // wrong_matches extra features copy a landmark's descriptor at a wrong
  // place (the outliers RANSAC must reject).
  void Frame(const Eigen::Isometry3d& map_T_camera, int wrong_matches,
             FeatureSet* left, std::vector<StereoFeature>* stereo) {
    std::normal_distribution<double> noise(0, 0.01);
    std::normal_distribution<float> dnoise(0, 0.02f);
    std::uniform_int_distribution<size_t> any(0, points_.size() - 1);
    std::uniform_real_distribution<double> u(-2, 2);
    left->kind = DescriptorKind::kFloatL2;
    left->descriptor_length = 64;
    auto add = [&](const Eigen::Vector3d& in_camera, size_t id) {
      Keypoint k;
      k.laplacian_sign = signs_[id];
      left->keypoints.push_back(k);
      for (float v : descriptors_[id]) {
        left->float_descriptors.push_back(v + dnoise(rng_));
      }
      StereoFeature f;
      f.point_in_left =
          in_camera + Eigen::Vector3d(noise(rng_), noise(rng_), noise(rng_));
      f.covariance_in_left = Eigen::Matrix3d::Identity() * 1e-4;
      f.depth_sigma_m = 0.01;
      f.left_index = left->keypoints.size() - 1;
      stereo->push_back(f);
    };
    const Eigen::Isometry3d camera_T_map = map_T_camera.inverse();
    for (size_t id = 0; id < points_.size(); ++id) {
      const Eigen::Vector3d c = camera_T_map * points_[id];
      if (c.z() > 0.5 && c.z() < 6 && std::abs(c.x()) < c.z() &&
          std::abs(c.y()) < c.z()) {
        add(c, id);
      }
    }
    for (int i = 0; i < wrong_matches; ++i) {
      add(Eigen::Vector3d(u(rng_), u(rng_), 3 + u(rng_)), any(rng_));
    }
  }

  const std::vector<Eigen::Vector3d>& points() const { return points_; }

 private:
  std::mt19937 rng_;
  std::vector<Eigen::Vector3d> points_;
  std::vector<std::vector<float>> descriptors_;
  std::vector<int> signs_;
};

// A camera at (x, y, 1.2) looking along the map's yaw, z forward.
Eigen::Isometry3d CameraPose(double x, double y, double yaw) {
  Eigen::Matrix3d map_R_optical;  // Optical z forward = map x, x = -map y.
  map_R_optical << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() =
      Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
      map_R_optical;
  t.translation() = Eigen::Vector3d(x, y, 1.2);
  return t;
}

TEST(FeatureMapTest, SeenAgainMergesNewIsAdded) {
  Scene scene(1500, 1);
  FeatureMap3D map;
  FeatureSet left1, left2;
  std::vector<StereoFeature> s1, s2;
  scene.Frame(CameraPose(-4, 0, 0), 0, &left1, &s1);
  ASSERT_GT(s1.size(), 100u);
  const AddFrameResult first = map.AddFrame(left1, s1, CameraPose(-4, 0, 0), 1);
  EXPECT_EQ(first.added, static_cast<int>(s1.size()));
  EXPECT_EQ(first.merged, 0);
  // The same view again: all merged, none added.
  const AddFrameResult again = map.AddFrame(left1, s1, CameraPose(-4, 0, 0), 2);
  EXPECT_EQ(again.added, 0);
  EXPECT_EQ(again.merged, static_cast<int>(s1.size()));
  EXPECT_EQ(map.size(), s1.size());
  // Turned by 40 degrees: what is seen again merges, the rest is new.
  scene.Frame(CameraPose(-4, 0, 0.7), 0, &left2, &s2);
  const AddFrameResult turned =
      map.AddFrame(left2, s2, CameraPose(-4, 0, 0.7), 3);
  EXPECT_GT(turned.merged, 20);
  EXPECT_GT(turned.added, 20);
  EXPECT_EQ(turned.merged + turned.added, static_cast<int>(s2.size()))
      << turned.skipped << " skipped";
  // Positions are in the map frame, near the truth.
  int near = 0;
  for (const Landmark& l : map.landmarks()) {
    for (const Eigen::Vector3d& p : scene.points()) {
      if ((p - l.position_in_map).norm() < 0.06) {  // 1 cm noise per axis.
        ++near;
        break;
      }
    }
  }
  EXPECT_EQ(near, static_cast<int>(map.size()));
  // Too far away, or too vague: skipped.
  std::vector<StereoFeature> far = s1;
  far[0].point_in_left.z() = 50;
  far[1].depth_sigma_m = 2;
  far[2].point_in_left.x() = std::nan("");
  FeatureMap3D fresh;
  EXPECT_EQ(fresh.AddFrame(left1, far, CameraPose(-4, 0, 0), 1).skipped, 3);
}

TEST(FeatureMapTest, LocalisesUnderHalfWrongMatches) {
  Scene scene(1500, 2);
  FeatureMap3D map;
  int64_t frame = 0;
  for (double yaw = -1.0; yaw <= 1.0; yaw += 0.25) {
    FeatureSet left;
    std::vector<StereoFeature> stereo;
    scene.Frame(CameraPose(-4.5, 0, yaw), 0, &left, &stereo);
    map.AddFrame(left, stereo, CameraPose(-4.5, 0, yaw), ++frame);
  }
  // The robot, somewhere else now, sees part of the scene; half of what
  // it matches is wrong.
  const Eigen::Isometry3d truth = CameraPose(-3.2, 0.7, 0.3);
  FeatureSet left;
  std::vector<StereoFeature> stereo;
  scene.Frame(truth, 0, &left, &stereo);
  const int n = static_cast<int>(stereo.size());
  FeatureSet with_outliers;
  std::vector<StereoFeature> stereo_with_outliers;
  Scene(1500, 2).Frame(truth, n, &with_outliers, &stereo_with_outliers);
  ASSERT_GT(n, 60);
  const auto result = map.Localize(with_outliers, stereo_with_outliers);
  ASSERT_TRUE(result) << result.error().message;
  EXPECT_LT((result->map_T_camera.translation() - truth.translation()).norm(),
            0.02);
  EXPECT_LT(Eigen::AngleAxisd(result->map_T_camera.linear().transpose() *
                              truth.linear())
                .angle(),
            0.01);
  EXPECT_GE(result->inliers, n * 9 / 10);
  EXPECT_LE(result->inliers, n + n / 20);
  EXPECT_GT(result->confidence, 0.3);
  EXPECT_LT(result->confidence, 0.7);

  // With a prior near the truth the same answer; far off, no candidates.
  LocalizationOptions near;
  near.near_m = truth.translation();
  const auto with_prior =
      map.Localize(with_outliers, stereo_with_outliers, near);
  ASSERT_TRUE(with_prior);
  EXPECT_LT(
      (with_prior->map_T_camera.translation() - truth.translation()).norm(),
      0.02);
  near.near_m = Eigen::Vector3d(100, 100, 0);
  EXPECT_FALSE(map.Localize(with_outliers, stereo_with_outliers, near));
  // The frames that built the map are 1..9: excluding the landmarks first
  // seen in frame 1 leaves the rest to localise with.
  LocalizationOptions without_first;
  without_first.exclude_first_frame = 1;
  EXPECT_TRUE(map.Localize(with_outliers, stereo_with_outliers, without_first));

  // Nothing in common with the map: an error, not a guess.
  Scene other(300, 99);
  FeatureSet unknown;
  std::vector<StereoFeature> unknown_stereo;
  other.Frame(truth, 0, &unknown, &unknown_stereo);
  EXPECT_FALSE(map.Localize(unknown, unknown_stereo));
}

TEST(FeatureMapTest, RoundTripsThroughItsTextFormAndExports) {
  Scene scene(400, 3);
  FeatureMap3D map;
  FeatureSet left;
  std::vector<StereoFeature> stereo;
  scene.Frame(CameraPose(-4, 0, 0), 0, &left, &stereo);
  map.AddFrame(left, stereo, CameraPose(-4, 0, 0), 7);
  std::stringstream text;
  map.Write(text);
  const auto read = FeatureMap3D::Read(text);
  ASSERT_TRUE(read) << read.error().message;
  ASSERT_EQ(read->size(), map.size());
  for (size_t i = 0; i < map.size(); ++i) {
    const Landmark& a = map.landmarks()[i];
    const Landmark& b = read->landmarks()[i];
    EXPECT_LT((a.position_in_map - b.position_in_map).norm(), 1e-7);
    EXPECT_EQ(a.observations, b.observations);
    EXPECT_EQ(a.first_frame, b.first_frame);
    EXPECT_EQ(a.laplacian_sign, b.laplacian_sign);
    for (int k = 0; k < 64; ++k)
      EXPECT_NEAR(a.descriptor[k], b.descriptor[k], 1e-7);
  }
  // The read map still de-duplicates (its index was rebuilt).
  FeatureMap3D copy = *read;
  EXPECT_EQ(copy.AddFrame(left, stereo, CameraPose(-4, 0, 0), 8).added, 0);

  std::string truncated = text.str().substr(0, text.str().size() / 2);
  std::istringstream bad(truncated);
  EXPECT_EQ(FeatureMap3D::Read(bad).error().code, "bad_feature_map");
  std::istringstream wrong("something else");
  EXPECT_EQ(FeatureMap3D::Read(wrong).error().code, "bad_feature_map");

  std::ostringstream ply, pcd;
  map.WritePly(ply);
  map.WritePcd(pcd);
  EXPECT_NE(ply.str().find("element vertex " + std::to_string(map.size())),
            std::string::npos);
  EXPECT_NE(pcd.str().find("POINTS " + std::to_string(map.size())),
            std::string::npos);
  // One line per landmark after the headers.
  const std::string body =
      ply.str().substr(ply.str().find("end_header\n") + 11);
  EXPECT_EQ(static_cast<size_t>(std::count(body.begin(), body.end(), '\n')),
            map.size());
}

}  // namespace
}  // namespace canary::mapping
