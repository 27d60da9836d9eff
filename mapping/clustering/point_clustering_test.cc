#include "mapping/clustering/point_clustering.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <set>
#include <vector>

namespace canary::mapping {
namespace {

struct Labelled {
  std::vector<Point2D> points;
  std::vector<int> truth;
};

void AddBlob(Labelled* l, double x, double y, double sigma, int n, int label,
             std::mt19937* rng) {
  std::normal_distribution<double> d(0, sigma);
  for (int i = 0; i < n; ++i) {
    l->points.push_back({x + d(*rng), y + d(*rng)});
    l->truth.push_back(label);
  }
}

void AddWall(Labelled* l, double x0, double y0, double x1, double y1, int n,
             int label, std::mt19937* rng) {
  std::normal_distribution<double> d(0, 0.01);  // Laser noise.
  for (int i = 0; i < n; ++i) {
    const double f = static_cast<double>(i) / (n - 1);
    l->points.push_back(
        {x0 + f * (x1 - x0) + d(*rng), y0 + f * (y1 - y0) + d(*rng)});
    l->truth.push_back(label);
  }
}

// Every true object in one cluster and every cluster one object.
bool SamePartition(const std::vector<int>& a, const std::vector<int>& b) {
  std::map<int, int> ab, ba;
  for (std::size_t i = 0; i < a.size(); ++i) {
    auto [x, new_a] = ab.try_emplace(a[i], b[i]);
    auto [y, new_b] = ba.try_emplace(b[i], a[i]);
    if (x->second != b[i] || y->second != a[i]) return false;
  }
  return true;
}

TEST(PointClusteringTest, ThreeObjectsAreFoundByBothMethods) {
  std::mt19937 rng(1);
  Labelled l;
  AddBlob(&l, 0, 0, 0.2, 100, 0, &rng);
  AddBlob(&l, 5, 0, 0.3, 80, 1, &rng);
  AddBlob(&l, 2, 4, 0.2, 120, 2, &rng);
  auto km = KMeans(l.points, 3);
  auto em = GaussianMixtureEm(l.points, 3);
  ASSERT_TRUE(km && em);
  EXPECT_TRUE(SamePartition(km->labels, l.truth));
  EXPECT_TRUE(SamePartition(em->labels, l.truth));
  auto best = ClusterObjects(l.points);
  ASSERT_TRUE(best);
  EXPECT_EQ(best->clusters.size(), 3u) << best->method;
  EXPECT_TRUE(SamePartition(best->labels, l.truth));
  EXPECT_GT(best->gap_m, 2.0);
  // The means are the blobs'.
  std::set<int> near;
  for (const auto& c : best->clusters) {
    for (auto [x, y, id] :
         {std::tuple{0.0, 0.0, 0}, {5.0, 0.0, 1}, {2.0, 4.0, 2}}) {
      if (std::hypot(c.mean_x_m - x, c.mean_y_m - y) < 0.1) near.insert(id);
    }
  }
  EXPECT_EQ(near.size(), 3u);
}

// Two parallel walls 10 m long, 1 m apart: isotropic K-means cuts them
// across, the full-covariance mixture follows them; the gap decides.
TEST(PointClusteringTest, ParallelWallsAreTwoObjectsNotFourBlobs) {
  std::mt19937 rng(2);
  Labelled l;
  AddWall(&l, 0, 0, 10, 0, 200, 0, &rng);
  AddWall(&l, 0, 1, 10, 1, 200, 1, &rng);
  auto best = ClusterObjects(l.points);
  ASSERT_TRUE(best);
  EXPECT_EQ(best->method, "em");
  EXPECT_EQ(best->clusters.size(), 2u);
  EXPECT_TRUE(SamePartition(best->labels, l.truth));
  EXPECT_NEAR(best->gap_m, 1.0, 0.06);
  // Each wall's cluster is long and thin along x.
  for (const auto& c : best->clusters) {
    EXPECT_GT(c.cov_xx, 50 * c.cov_yy);
  }
}

TEST(PointClusteringTest, OneObjectIsOneCluster) {
  std::mt19937 rng(3);
  Labelled l;
  AddBlob(&l, 3, 3, 0.3, 200, 0, &rng);
  auto best = ClusterObjects(l.points);
  ASSERT_TRUE(best);
  EXPECT_EQ(best->clusters.size(), 1u) << best->method;
  EXPECT_TRUE(std::isinf(best->gap_m));
}

TEST(PointClusteringTest, DeterministicBoundedCancellableAndCheckedInput) {
  std::mt19937 rng(4);
  Labelled l;
  AddBlob(&l, 0, 0, 1.0, 150, 0, &rng);
  AddBlob(&l, 2, 1, 1.0, 150, 1, &rng);
  ClusteringOptions o;
  o.seed = 9;
  o.tolerance = 1e-13;  // Run to the end.
  auto a = GaussianMixtureEm(l.points, 2, o);
  auto b = GaussianMixtureEm(l.points, 2, o);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->labels, b->labels);
  EXPECT_EQ(a->log_likelihood, b->log_likelihood);
  o.max_iterations = 1;
  auto short_run = GaussianMixtureEm(l.points, 2, o);
  ASSERT_TRUE(short_run);
  EXPECT_EQ(short_run->iterations, 1);
  // Stopped early: EM's likelihood only rises, so it is below the end's.
  EXPECT_GT(a->iterations, 2);
  EXPECT_LT(short_run->log_likelihood, a->log_likelihood);
  o.min_variance_m2 = 0;
  EXPECT_FALSE(GaussianMixtureEm(l.points, 2, o));
  int asked = 0;
  auto cancelled = ClusterObjects(l.points, {}, [&] { return ++asked > 3; });
  ASSERT_FALSE(cancelled);
  EXPECT_EQ(cancelled.error().code, "cancelled");
  EXPECT_FALSE(KMeans(l.points, 0));
  EXPECT_FALSE(KMeans(l.points, 301));
  std::vector<Point2D> bad = {{0, 0}, {1, std::nan("")}};
  auto nan = KMeans(bad, 1);
  ASSERT_FALSE(nan);
  EXPECT_EQ(nan.error().code, "bad_point");
  EXPECT_FALSE(ClusterObjects({}));
  // Fewer points than max_k: k stops at the points.
  std::vector<Point2D> two = {{0, 0}, {3, 0}};
  auto tiny = ClusterObjects(two);
  ASSERT_TRUE(tiny);
  ASSERT_EQ(tiny->labels.size(), 2u);
  for (int label : tiny->labels) {
    EXPECT_LT(static_cast<std::size_t>(label), tiny->clusters.size());
  }
}

TEST(PointClusteringTest, SeparationGapIsTheClosestCrossPair) {
  std::vector<Point2D> p = {{0, 0}, {0.5, 0}, {2, 0}, {2.2, 0.1}};
  EXPECT_NEAR(SeparationGap(p, {0, 0, 1, 1}), 1.5, 1e-12);
  EXPECT_NEAR(SeparationGap(p, {0, 1, 1, 0}), std::hypot(0.2, 0.1), 1e-12);
  EXPECT_TRUE(std::isinf(SeparationGap(p, {0, 0, 0, 0})));
}

}  // namespace
}  // namespace canary::mapping
