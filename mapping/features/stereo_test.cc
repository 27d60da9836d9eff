#include "mapping/features/stereo.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>
#include <sstream>

#include "mapping/features/camera_calibration.h"

namespace canary::mapping {
namespace {

PinholeCamera EurocLikeCamera() {
  PinholeCamera c;
  c.width_px = 752;
  c.height_px = 480;
  c.fx = 458.654;
  c.fy = 457.296;
  c.cx = 367.215;
  c.cy = 248.375;
  c.k1 = -0.28340811;
  c.k2 = 0.07395907;
  c.p1 = 0.00019359;
  c.p2 = 1.76187114e-05;
  return c;
}

StereoRig TestRig() {
  StereoRig rig;
  rig.left = EurocLikeCamera();
  rig.right = EurocLikeCamera();
  rig.right.fx = 457.587;
  rig.right.cx = 379.999;
  rig.right.cy = 255.238;
  // Right camera 11 cm to the right, turned by about a degree.
  rig.body_T_right.translation() = Eigen::Vector3d(0.11, 0.001, -0.0005);
  rig.body_T_right.linear() =
      (Eigen::AngleAxisd(0.012, Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(-0.004, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  return rig;
}

TEST(PinholeCameraTest, UndistortInvertsDistort) {
  const PinholeCamera c = EurocLikeCamera();
  for (double u = 10; u < 752; u += 61) {
    for (double v = 10; v < 480; v += 47) {
      const auto n = c.Undistort({u, v});
      ASSERT_TRUE(n) << u << "," << v;
      EXPECT_LT((c.Distort(*n) - Eigen::Vector2d(u, v)).norm(), 1e-3);
    }
  }
  EXPECT_FALSE(c.Project({0, 0, -1}));
  EXPECT_FALSE(c.Undistort({std::nan(""), 3}));
}

TEST(StereoRectificationTest, RowsAgreeAndDepthFollowsDisparity) {
  const StereoRig rig = TestRig();
  const auto rect = RectifyStereo(rig);
  ASSERT_TRUE(rect);
  EXPECT_NEAR(rect->baseline_m, 0.11, 0.001);
  // A point's rectified rows agree and its disparity gives its depth.
  const Eigen::Vector3d p_left(0.4, -0.2, 3.0);
  const Eigen::Vector3d p_right =
      (rig.body_T_right.inverse() * rig.body_T_left) * p_left;
  const Eigen::Vector3d rl = rect->rect_R_left * p_left;
  const Eigen::Vector3d rr = rect->rect_R_right * p_right;
  EXPECT_NEAR(rl.y() / rl.z(), rr.y() / rr.z(), 1e-9);
  const double disparity = rect->focal_px * (rl.x() / rl.z() - rr.x() / rr.z());
  EXPECT_NEAR(DepthFromDisparity(*rect, disparity), rl.z(), 1e-6);
  // sigma_z = z^2 sigma_d / (f B).
  EXPECT_NEAR(DepthSigma(*rect, 4.0, 0.5),
              16 * 0.5 / (rect->focal_px * rect->baseline_m), 1e-12);

  StereoRig same = rig;
  same.body_T_right = same.body_T_left;
  EXPECT_EQ(RectifyStereo(same).error().code, "bad_calibration");
  StereoRig bad = rig;
  bad.left.fx = 0;
  EXPECT_FALSE(RectifyStereo(bad));
}

// Random points seen by both cameras, with random descriptors (the same
// one left and right, plus noise), and clutter seen by one camera only.
TEST(StereoMatchTest, MatchesAndTriangulatesSyntheticPoints) {
  const StereoRig rig = TestRig();
  const auto rect = RectifyStereo(rig);
  ASSERT_TRUE(rect);
  const Eigen::Isometry3d right_T_left =
      rig.body_T_right.inverse() * rig.body_T_left;
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> ux(-3, 3), uy(-1.5, 1.5), uz(1, 8);
  std::normal_distribution<float> noise(0, 1);
  std::normal_distribution<double> pixel_noise(0, 0.2);
  FeatureSet left, right;
  left.kind = right.kind = DescriptorKind::kFloatL2;
  left.descriptor_length = right.descriptor_length = 64;
  auto random_descriptor = [&]() {
    std::vector<float> d(64);
    float n2 = 0;
    for (float& v : d) {
      v = noise(rng);
      n2 += v * v;
    }
    for (float& v : d) v /= std::sqrt(n2);
    return d;
  };
  auto add = [](FeatureSet* set, const Eigen::Vector2d& px,
                const std::vector<float>& d, int sign) {
    Keypoint k;
    k.x_px = px.x();
    k.y_px = px.y();
    k.size_px = 15;
    k.laplacian_sign = sign;
    set->keypoints.push_back(k);
    set->float_descriptors.insert(set->float_descriptors.end(), d.begin(),
                                  d.end());
  };
  std::vector<Eigen::Vector3d> truth;
  std::vector<size_t> right_of_left;
  while (truth.size() < 300) {
    const Eigen::Vector3d p(ux(rng), uy(rng), uz(rng));
    const auto pl = rig.left.Project(p);
    const auto pr = rig.right.Project(right_T_left * p);
    if (!pl || !pr || pl->x() < 0 || pl->x() > 751 || pl->y() < 0 ||
        pl->y() > 479 || pr->x() < 0 || pr->x() > 751 || pr->y() < 0 ||
        pr->y() > 479) {
      continue;
    }
    const std::vector<float> d = random_descriptor();
    std::vector<float> d_right = d;
    for (float& v : d_right) v += 0.01f * noise(rng);
    const int sign = rng() % 2 ? 1 : -1;
    add(&left, *pl + Eigen::Vector2d(pixel_noise(rng), pixel_noise(rng)), d,
        sign);
    right_of_left.push_back(right.size());
    add(&right, *pr + Eigen::Vector2d(pixel_noise(rng), pixel_noise(rng)),
        d_right, sign);
    truth.push_back(p);
  }
  for (int i = 0; i < 100; ++i) {  // Clutter.
    add(&right, {ux(rng) * 100 + 376, uy(rng) * 100 + 240}, random_descriptor(),
        1);
  }
  const std::vector<StereoFeature> features =
      MatchStereo(left, right, rig, *rect);
  EXPECT_GT(features.size(), 280u);
  int right_pair = 0, within_3_sigma = 0;
  for (const StereoFeature& f : features) {
    right_pair += right_of_left[f.left_index] == f.right_index;
    const Eigen::Vector3d error = f.point_in_left - truth[f.left_index];
    const double m2 =
        error.dot(f.covariance_in_left.inverse() * error);  // Mahalanobis^2.
    within_3_sigma += m2 < 3 * 3 * 3;
    // sigma_z of the measured depth, and near that of the true one (the
    // measured depth is off by the noise).
    EXPECT_NEAR(
        f.depth_sigma_m,
        DepthSigma(*rect, DepthFromDisparity(*rect, f.disparity_px), 0.5),
        1e-9);
    EXPECT_NEAR(f.depth_sigma_m,
                DepthSigma(*rect, truth[f.left_index].z(), 0.5),
                0.35 * f.depth_sigma_m + 1e-3);
  }
  EXPECT_EQ(right_pair, static_cast<int>(features.size()));
  EXPECT_GT(within_3_sigma, static_cast<int>(features.size()) * 95 / 100);

  // Binary descriptors cannot be triangulated here: no output, no crash.
  FeatureSet binary = left;
  binary.kind = DescriptorKind::kBinaryHamming;
  EXPECT_TRUE(MatchStereo(binary, right, rig, *rect).empty());
}

TEST(CameraCalibrationTest, ReadsEurocYamlAndNamesBadFields) {
  const std::string yaml = R"(%YAML:1.0
camera_id: camera
T_BS:
  cols: 4
  rows: 4
  data: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
         0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,
        -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
         0.0, 0.0, 0.0, 1.0]
rate_hz: 20
resolution: [752, 480]
camera_model: pinhole
intrinsics: [458.654, 457.296, 367.215, 248.375] #fu, fv, cu, cv
distortion_model: radial-tangential
distortion_coefficients: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
)";
  std::istringstream in(yaml);
  const auto sensor = ReadEurocCamera(in);
  ASSERT_TRUE(sensor) << sensor.error().message;
  EXPECT_EQ(sensor->camera.width_px, 752);
  EXPECT_DOUBLE_EQ(sensor->camera.fy, 457.296);
  EXPECT_DOUBLE_EQ(sensor->camera.p2, 1.76187114e-05);
  EXPECT_NEAR(sensor->body_T_camera.translation().y(), -0.064676986768, 1e-12);
  EXPECT_NEAR(sensor->body_T_camera.linear()(1, 0), 0.999557249008, 1e-6);

  std::string short_list = yaml;
  short_list.replace(short_list.find("[752, 480]"), 10, "[752]");
  std::istringstream in2(short_list);
  const auto bad = ReadEurocCamera(in2);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("resolution"), std::string::npos);
  std::string fisheye = yaml;
  fisheye.replace(fisheye.find("pinhole"), 7, "omni");
  std::istringstream in3(fisheye);
  EXPECT_EQ(ReadEurocCamera(in3).error().code, "bad_calibration");
}

}  // namespace
}  // namespace canary::mapping
