#include "mapping/features/rigid_ransac.h"

#include <gtest/gtest.h>

#include <random>

namespace canary::mapping {
namespace {

Eigen::Isometry3d TruePose() {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = (Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  t.translation() = Eigen::Vector3d(1.5, -0.4, 0.3);
  return t;
}

double AngleBetween(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

// n pairs, a fraction of them replaced by random points.
void MakePairs(int n, double outlier_fraction, uint32_t seed,
               std::vector<Eigen::Vector3d>* src,
               std::vector<Eigen::Vector3d>* dst, std::vector<bool>* good) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-4, 4);
  std::normal_distribution<double> noise(0, 0.005);
  const Eigen::Isometry3d t = TruePose();
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng) / 2 + 4);
    src->push_back(p);
    const bool outlier = i < static_cast<int>(outlier_fraction * n);
    good->push_back(!outlier);
    dst->push_back(outlier ? Eigen::Vector3d(u(rng), u(rng), u(rng))
                           : Eigen::Vector3d(
                                 t * p + Eigen::Vector3d(noise(rng), noise(rng),
                                                         noise(rng))));
  }
}

TEST(RigidRansacTest, RecoversTheMotionUnderHalfOutliers) {
  for (double fraction : {0.5, 0.7}) {
    std::vector<Eigen::Vector3d> src, dst;
    std::vector<bool> good;
    MakePairs(200, fraction, 5, &src, &dst, &good);
    const auto fit = EstimateRigidRansac(src, dst);
    ASSERT_TRUE(fit) << fit.error().message;
    EXPECT_LT((fit->dst_T_src.translation() - TruePose().translation()).norm(),
              0.01);
    EXPECT_LT(AngleBetween(fit->dst_T_src, TruePose()), 0.003);
    int right = 0, wrong = 0;
    for (size_t i = 0; i < good.size(); ++i) {
      if (fit->inliers[i]) (good[i] ? right : wrong)++;
    }
    const int true_inliers = static_cast<int>((1 - fraction) * 200);
    EXPECT_GE(right, true_inliers * 95 / 100) << fraction;
    EXPECT_LE(wrong, 2) << fraction;
    EXPECT_GT(fit->refinements, 0);
    EXPECT_LT(fit->rms_m, 0.015);
    // Seeded: the same answer twice.
    const auto again = EstimateRigidRansac(src, dst);
    EXPECT_EQ(again->inliers, fit->inliers);
  }
}

TEST(RigidRansacTest, PerPairTolerancesWidenFarPoints) {
  std::vector<Eigen::Vector3d> src, dst;
  std::vector<bool> good;
  MakePairs(60, 0.3, 9, &src, &dst, &good);
  // Inliers pushed 8 cm off: outside the default 5 cm, inside 10 cm.
  for (size_t i = 0; i < dst.size(); ++i) {
    if (good[i]) dst[i].x() += (i % 2 ? 0.08 : -0.08);
  }
  std::vector<double> loose(src.size(), 0.2);
  const auto fit = EstimateRigidRansac(src, dst, loose);
  ASSERT_TRUE(fit);
  EXPECT_GE(fit->inlier_count, 40);
}

TEST(RigidRansacTest, BadAndDegenerateInputAreErrors) {
  std::vector<Eigen::Vector3d> src = {{0, 0, 0}, {1, 0, 0}};
  EXPECT_EQ(EstimateRigidRansac(src, src).error().code, "too_few_points");
  std::vector<Eigen::Vector3d> line, nan_points;
  for (int i = 0; i < 20; ++i) line.push_back({i * 0.1, 0, 0});
  EXPECT_EQ(EstimateRigidRansac(line, line).error().code, "no_consensus");
  nan_points = line;
  nan_points[3].y() = std::nan("");
  EXPECT_EQ(EstimateRigidRansac(line, nan_points).error().code, "bad_input");
  std::vector<Eigen::Vector3d> shorter(line.begin(), line.end() - 1);
  EXPECT_EQ(EstimateRigidRansac(line, shorter).error().code, "bad_input");
  EXPECT_FALSE(FitRigid(line, line));
}

}  // namespace
}  // namespace canary::mapping
