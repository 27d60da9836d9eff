// Stereo SURF -> feature map -> RANSAC localisation on real EuRoC V1_01
// stereo pairs with ground truth (../shared/datasets/vision/euroc_v1_01/
// lcd_pairs): the map is built from one pair at its true pose, the other
// pair is localised against it, and the estimate is compared with the
// truth. Pairs 0 -> 1 (0.41 m, 37.5 degrees apart) and 2 -> 3 (0.32 m,
// 15.6 degrees).
#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>

#include "mapping/features/camera_calibration.h"
#include "mapping/features/feature_map.h"
#include "mapping/features/known_rigs.h"
#include "mapping/features/opencv_gray_image.h"
#include "mapping/features/stereo.h"
#include "mapping/features/surf.h"

namespace canary::mapping {
namespace {

std::string DataDir() {
  return std::string(CANARY_TEST_SOURCE_DIR) +
         "/../shared/datasets/vision/euroc_v1_01/lcd_pairs/";
}

std::optional<GrayImage> Load(const std::string& path) {
  const cv::Mat mat = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (mat.empty()) return std::nullopt;
  return GrayImageFromMat(mat);
}

class EurocLocalizationTest
    : public ::testing::TestWithParam<std::pair<int, int>> {};

TEST_P(EurocLocalizationTest, RecoversTheTruePoseWithinCentimetres) {
  const std::string dir = DataDir();
  std::ifstream left_yaml(dir + "sensorLeft.yaml"),
      right_yaml(dir + "sensorRight.yaml");
  if (!left_yaml)
    GTEST_SKIP() << "../shared/datasets is not next to the checkout";
  const auto rig = ReadEurocStereoRig(left_yaml, right_yaml);
  ASSERT_TRUE(rig) << rig.error().message;
  const auto rect = RectifyStereo(*rig);
  ASSERT_TRUE(rect);
  EXPECT_NEAR(rect->baseline_m, 0.1101, 0.0005);
  std::ifstream csv(dir + "gt_poses.csv");
  const auto poses = ReadPoseCsv(csv);
  ASSERT_TRUE(poses) << poses.error().message;
  const std::vector<Eigen::Isometry3d>& truth = *poses;
  ASSERT_EQ(truth.size(), 4u);

  const auto [map_index, query_index] = GetParam();
  const SurfExtractor surf;
  auto frame = [&](int i) {
    const auto left = Load(dir + "left_img_" + std::to_string(i) + ".png");
    const auto right = Load(dir + "right_img_" + std::to_string(i) + ".png");
    EXPECT_TRUE(left && right);
    return ProcessStereoFrame(surf, *left, *right, *rig, *rect);
  };
  const auto map_frame = frame(map_index);
  const auto query_frame = frame(query_index);
  ASSERT_TRUE(map_frame && query_frame);
  EXPECT_GT(map_frame->features.size(), 150u);
  EXPECT_GT(query_frame->features.size(), 150u);

  FeatureMap3D map;
  const Eigen::Isometry3d world_T_map_camera =
      truth[map_index] * rig->body_T_left;
  map.AddFrame(map_frame->left, map_frame->features, world_T_map_camera, 1);
  const auto located = map.Localize(query_frame->left, query_frame->features);
  ASSERT_TRUE(located) << located.error().message;
  const Eigen::Isometry3d world_T_body =
      located->map_T_camera * rig->body_T_left.inverse();
  const double translation_error_m =
      (world_T_body.translation() - truth[query_index].translation()).norm();
  const double rotation_error_deg =
      Eigen::AngleAxisd(world_T_body.linear().transpose() *
                        truth[query_index].linear())
          .angle() *
      180 / M_PI;
  RecordProperty("translation_error_cm",
                 std::to_string(100 * translation_error_m));
  RecordProperty("rotation_error_deg", std::to_string(rotation_error_deg));
  std::cout << "pair " << map_index << "->" << query_index << ": "
            << located->inliers << " inliers of " << located->matches
            << " matches, confidence " << located->confidence << ", error "
            << 100 * translation_error_m << " cm, " << rotation_error_deg
            << " deg\n";
  EXPECT_LT(translation_error_m, 0.08);
  EXPECT_LT(rotation_error_deg, 3.0);
  EXPECT_GE(located->inliers, 20);
}

// The station's built-in EuRoC rig (for stereo frames named euroc_v1_01)
// is the dataset's calibration.
TEST(KnownRigsTest, TheBuiltInEurocRigIsTheDatasetsCalibration) {
  std::ifstream left_yaml(DataDir() + "sensorLeft.yaml"),
      right_yaml(DataDir() + "sensorRight.yaml");
  if (!left_yaml)
    GTEST_SKIP() << "../shared/datasets is not next to the checkout";
  const auto rig = ReadEurocStereoRig(left_yaml, right_yaml);
  ASSERT_TRUE(rig);
  const auto known = KnownStereoRig("euroc_v1_01");
  ASSERT_TRUE(known);
  for (const auto& [a, b] : {std::pair{rig->left, known->left},
                             std::pair{rig->right, known->right}}) {
    EXPECT_EQ(a.width_px, b.width_px);
    EXPECT_DOUBLE_EQ(a.fx, b.fx);
    EXPECT_DOUBLE_EQ(a.fy, b.fy);
    EXPECT_DOUBLE_EQ(a.cx, b.cx);
    EXPECT_DOUBLE_EQ(a.cy, b.cy);
    EXPECT_DOUBLE_EQ(a.k1, b.k1);
    EXPECT_DOUBLE_EQ(a.p2, b.p2);
  }
  EXPECT_LT((rig->body_T_left.matrix() - known->body_T_left.matrix()).norm(),
            1e-6);
  EXPECT_LT((rig->body_T_right.matrix() - known->body_T_right.matrix()).norm(),
            1e-6);
  EXPECT_FALSE(KnownStereoRig("no-such-rig"));
  // The simulator's rig: 12 cm, level, looking along the base's x axis.
  const auto sim = RectifyStereo(SimStereoRig());
  ASSERT_TRUE(sim);
  EXPECT_NEAR(sim->baseline_m, 0.12, 1e-12);
  EXPECT_NEAR((SimStereoRig().body_T_left.linear() * Eigen::Vector3d::UnitZ() -
               Eigen::Vector3d::UnitX())
                  .norm(),
              0, 1e-12);
}

INSTANTIATE_TEST_SUITE_P(LoopClosurePairs, EurocLocalizationTest,
                         ::testing::Values(std::pair{0, 1}, std::pair{2, 3}));

}  // namespace
}  // namespace canary::mapping
