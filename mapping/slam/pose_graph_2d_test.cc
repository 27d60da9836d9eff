#include "mapping/slam/pose_graph_2d.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace canary::mapping {
namespace {

// A 10 x 10 m square driven in 1 m steps, back to the start: 40 nodes, the
// last at the first's place.
std::vector<Pose2D> Square() {
  std::vector<Pose2D> truth;
  Pose2D p{0, 0, 0};
  for (int side = 0; side < 4; ++side) {
    for (int i = 0; i < 10; ++i) {
      truth.push_back(p);
      p = Compose(p, {1, 0, i == 9 ? M_PI / 2 : 0});
    }
  }
  truth.push_back(p);
  return truth;
}

Eigen::Matrix3d Information(double sigma_m, double sigma_rad) {
  return Eigen::Vector3d(1 / (sigma_m * sigma_m), 1 / (sigma_m * sigma_m),
                         1 / (sigma_rad * sigma_rad))
      .asDiagonal();
}

// Odometry edges that turn 0.01 rad too far each step, and the poses they
// compose to.
struct Drifted {
  std::vector<PoseGraphEdge> edges;
  std::vector<Pose2D> poses;
};

Drifted DriftedSquare(const std::vector<Pose2D>& truth) {
  Drifted d;
  d.poses.push_back(truth[0]);
  for (std::size_t i = 1; i < truth.size(); ++i) {
    PoseGraphEdge e;
    e.from = i - 1;
    e.to = i;
    e.to_in_from = Compose(Inverse(truth[i - 1]), truth[i]);
    e.to_in_from.yaw_rad += 0.01;
    e.information = Information(0.05, 0.01);
    d.edges.push_back(e);
    d.poses.push_back(Compose(d.poses.back(), e.to_in_from));
  }
  return d;
}

double MaxError(const std::vector<Pose2D>& a, const std::vector<Pose2D>& b) {
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    m = std::max(m, std::hypot(a[i].x_m - b[i].x_m, a[i].y_m - b[i].y_m));
  return m;
}

PoseGraphEdge TrueLoop(const std::vector<Pose2D>& truth, std::size_t from,
                       std::size_t to) {
  PoseGraphEdge e;
  e.from = from;
  e.to = to;
  e.to_in_from = Compose(Inverse(truth[from]), truth[to]);
  e.information = Information(0.05, 0.01);
  e.robust = true;
  return e;
}

// One loop edge pulls a drifted square back into shape.
TEST(PoseGraphTest, ALoopEdgeUndoesTheDrift) {
  const std::vector<Pose2D> truth = Square();
  Drifted d = DriftedSquare(truth);
  const double before = MaxError(d.poses, truth);
  EXPECT_GT(before, 2.0);
  d.edges.push_back(TrueLoop(truth, 0, truth.size() - 1));
  const auto summary = OptimizePoseGraph(d.edges, {}, &d.poses);
  ASSERT_TRUE(summary) << summary.error().message;
  EXPECT_TRUE(summary->converged);
  // About one sigma per edge is left: the odometry edges are all biased.
  EXPECT_LT(summary->final_cost, 1.5 * static_cast<double>(d.edges.size()));
  EXPECT_LT(MaxError(d.poses, truth), 0.3);
  // Node 0 anchors the frame.
  EXPECT_EQ(d.poses[0].x_m, 0);
  EXPECT_EQ(d.poses[0].yaw_rad, 0);
}

// A false loop edge (two corners 10 m apart said to be one place) beside
// true ones: with the Huber kernel the square keeps its shape and the false
// edge is left with an error far above the true ones', which is how the
// loop closer finds and drops it; without the kernel it bends the square.
TEST(PoseGraphTest, TheKernelKeepsAFalseLoopEdgeFromBendingTheGraph) {
  const std::vector<Pose2D> truth = Square();
  auto solve = [&](bool robust, std::vector<PoseGraphEdge>* edges) {
    Drifted d = DriftedSquare(truth);
    for (std::size_t from : {0, 5, 10, 15})
      d.edges.push_back(TrueLoop(truth, from, from + 20));
    d.edges.push_back(TrueLoop(truth, 0, truth.size() - 1));
    PoseGraphEdge lie = TrueLoop(truth, 10, 30);
    lie.to_in_from = {0, 0, M_PI};
    lie.robust = robust;
    d.edges.push_back(lie);
    EXPECT_TRUE(OptimizePoseGraph(d.edges, {}, &d.poses));
    *edges = d.edges;
    return d.poses;
  };
  std::vector<PoseGraphEdge> edges;
  const std::vector<Pose2D> robust = solve(true, &edges);
  EXPECT_LT(MaxError(robust, truth), 0.3);
  EXPECT_GT(EdgeSquaredError(edges.back(), robust), 25 * 25);
  for (std::size_t k = edges.size() - 6; k + 1 < edges.size(); ++k)
    EXPECT_LT(EdgeSquaredError(edges[k], robust), 25) << k;
  const std::vector<Pose2D> plain = solve(false, &edges);
  EXPECT_GT(MaxError(plain, truth), 1.0);
}

TEST(PoseGraphTest, AConsistentGraphStaysPut) {
  const std::vector<Pose2D> truth = Square();
  std::vector<PoseGraphEdge> edges;
  for (std::size_t i = 1; i < truth.size(); ++i)
    edges.push_back(TrueLoop(truth, i - 1, i));
  edges.push_back(TrueLoop(truth, 0, truth.size() - 1));
  std::vector<Pose2D> poses = truth;
  const auto summary = OptimizePoseGraph(edges, {}, &poses);
  ASSERT_TRUE(summary);
  EXPECT_TRUE(summary->converged);
  EXPECT_LT(summary->final_cost, 1e-12);
  EXPECT_LT(MaxError(poses, truth), 1e-9);
}

TEST(PoseGraphTest, BadInputIsRefusedAndChangesNothing) {
  const std::vector<Pose2D> truth = Square();
  Drifted d = DriftedSquare(truth);
  const std::vector<Pose2D> start = d.poses;
  auto refused = [&](const PoseGraphEdge& bad) {
    std::vector<PoseGraphEdge> edges = d.edges;
    edges.push_back(bad);
    const auto r = OptimizePoseGraph(edges, {}, &d.poses);
    EXPECT_FALSE(r);
    if (!r) {
      EXPECT_EQ(r.error().code, "bad_input");
    }
    EXPECT_EQ(MaxError(d.poses, start), 0);
  };
  PoseGraphEdge bad = TrueLoop(truth, 0, 3);
  bad.to = 400;
  refused(bad);
  bad = TrueLoop(truth, 3, 3);
  refused(bad);
  bad = TrueLoop(truth, 0, 3);
  bad.to_in_from.x_m = NAN;
  refused(bad);
  bad = TrueLoop(truth, 0, 3);
  bad.information(1, 1) = INFINITY;
  refused(bad);
  // No edges: nothing to do, nothing moves.
  std::vector<Pose2D> poses = d.poses;
  EXPECT_TRUE(OptimizePoseGraph({}, {}, &poses));
  EXPECT_EQ(MaxError(poses, start), 0);
}

}  // namespace
}  // namespace canary::mapping
