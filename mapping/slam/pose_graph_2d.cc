#include "mapping/slam/pose_graph_2d.h"

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <cmath>

namespace canary::mapping {
namespace {

// e = [R_from' (t_to - t_from) - t_z; yaw_to - yaw_from - yaw_z], with its
// Jacobians with respect to both nodes.
struct Linearised {
  Eigen::Vector3d error;
  Eigen::Matrix3d d_from;
  Eigen::Matrix3d d_to;
};

Linearised Linearise(const PoseGraphEdge& edge, const Pose2D& from,
                     const Pose2D& to) {
  const double c = std::cos(from.yaw_rad), s = std::sin(from.yaw_rad);
  const double dx = to.x_m - from.x_m, dy = to.y_m - from.y_m;
  Linearised l;
  l.error << c * dx + s * dy - edge.to_in_from.x_m,
      -s * dx + c * dy - edge.to_in_from.y_m,
      NormalizeAngle(to.yaw_rad - from.yaw_rad - edge.to_in_from.yaw_rad);
  l.d_from << -c, -s, -s * dx + c * dy,  //
      s, -c, -c * dx - s * dy,           //
      0, 0, -1;
  l.d_to << c, s, 0,  //
      -s, c, 0,       //
      0, 0, 1;
  return l;
}

// The Huber cost of a squared Mahalanobis error and its weight (the
// derivative), which scales the edge's information in the normal equations.
double RobustCost(double squared, bool robust, double k, double* weight) {
  const double norm = std::sqrt(squared);
  if (!robust || norm <= k) {
    if (weight != nullptr) *weight = 1;
    return squared;
  }
  if (weight != nullptr) *weight = k / norm;
  return 2 * k * norm - k * k;
}

double TotalCost(const std::vector<PoseGraphEdge>& edges,
                 const std::vector<Pose2D>& poses, double k) {
  double cost = 0;
  for (const PoseGraphEdge& e : edges)
    cost += RobustCost(EdgeSquaredError(e, poses), e.robust, k, nullptr);
  return cost;
}

bool FiniteEdge(const PoseGraphEdge& e) {
  return IsFinite(e.to_in_from) && e.information.allFinite();
}

}  // namespace

double EdgeSquaredError(const PoseGraphEdge& edge,
                        const std::vector<Pose2D>& poses) {
  const Linearised l = Linearise(edge, poses[edge.from], poses[edge.to]);
  return l.error.dot(edge.information * l.error);
}

Result<PoseGraphSummary> OptimizePoseGraph(
    const std::vector<PoseGraphEdge>& edges, const PoseGraphOptions& options,
    std::vector<Pose2D>* poses) {
  const std::size_t n = poses->size();
  for (const Pose2D& p : *poses)
    if (!IsFinite(p))
      return MakeError("bad_input", "a node pose is not finite");
  for (const PoseGraphEdge& e : edges) {
    if (e.from >= n || e.to >= n || e.from == e.to)
      return MakeError("bad_input",
                       "an edge joins a node that does not exist "
                       "or a node to itself");
    if (!FiniteEdge(e))
      return MakeError("bad_input",
                       "an edge's measurement or information is "
                       "not finite");
  }
  PoseGraphSummary summary;
  const double k = options.huber_threshold;
  summary.initial_cost = summary.final_cost = TotalCost(edges, *poses, k);
  if (n < 2 || edges.empty()) {
    summary.converged = true;
    return summary;
  }
  // Node 0 is fixed: node i > 0 has unknowns 3 (i - 1) .. 3 (i - 1) + 2.
  const auto unknowns = static_cast<Eigen::Index>(3 * (n - 1));
  std::vector<Pose2D> current = *poses;
  double cost = summary.initial_cost;
  double lambda = 1e-4;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
  bool analysed = false;
  for (int it = 0; it < options.max_iterations; ++it) {
    summary.iterations = it + 1;
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(edges.size() * 36 + static_cast<std::size_t>(unknowns));
    Eigen::VectorXd b = Eigen::VectorXd::Zero(unknowns);
    Eigen::VectorXd diagonal = Eigen::VectorXd::Zero(unknowns);
    for (const PoseGraphEdge& e : edges) {
      const Linearised l = Linearise(e, current[e.from], current[e.to]);
      double w = 1;
      RobustCost(l.error.dot(e.information * l.error), e.robust, k, &w);
      const Eigen::Matrix3d omega = w * e.information;
      const std::size_t nodes[2] = {e.from, e.to};
      const Eigen::Matrix3d* jac[2] = {&l.d_from, &l.d_to};
      for (int a = 0; a < 2; ++a) {
        if (nodes[a] == 0) continue;
        const auto ia = static_cast<Eigen::Index>(3 * (nodes[a] - 1));
        b.segment<3>(ia) += jac[a]->transpose() * omega * l.error;
        for (int c = 0; c < 2; ++c) {
          if (nodes[c] == 0) continue;
          const auto ic = static_cast<Eigen::Index>(3 * (nodes[c] - 1));
          const Eigen::Matrix3d block = jac[a]->transpose() * omega * *jac[c];
          for (int r = 0; r < 3; ++r) {
            for (int q = 0; q < 3; ++q) {
              // Lower triangle only: SimplicialLDLT reads that half.
              if (ia + r < ic + q) continue;
              triplets.emplace_back(ia + r, ic + q, block(r, q));
            }
            if (ia == ic) diagonal(ia + r) += block(r, r);
          }
        }
      }
    }
    // Levenberg-Marquardt: retry with more damping until the cost falls.
    bool improved = false;
    for (int attempt = 0; attempt < 10 && !improved; ++attempt) {
      std::vector<Eigen::Triplet<double>> damped = triplets;
      for (Eigen::Index i = 0; i < unknowns; ++i)
        damped.emplace_back(i, i, lambda * diagonal(i) + 1e-9);
      Eigen::SparseMatrix<double> h(unknowns, unknowns);
      h.setFromTriplets(damped.begin(), damped.end());
      if (!analysed) {
        solver.analyzePattern(h);
        analysed = true;
      }
      solver.factorize(h);
      if (solver.info() != Eigen::Success)
        return MakeError("not_solvable",
                         "the pose graph's system could not "
                         "be factorised");
      const Eigen::VectorXd step = solver.solve(-b);
      std::vector<Pose2D> trial = current;
      for (std::size_t i = 1; i < n; ++i) {
        const auto o = static_cast<Eigen::Index>(3 * (i - 1));
        trial[i].x_m += step(o);
        trial[i].y_m += step(o + 1);
        trial[i].yaw_rad = NormalizeAngle(trial[i].yaw_rad + step(o + 2));
      }
      const double trial_cost = TotalCost(edges, trial, k);
      if (std::isfinite(trial_cost) && trial_cost <= cost) {
        const double decrease = cost - trial_cost;
        current = std::move(trial);
        improved = true;
        lambda = std::max(lambda / 10, 1e-9);
        if (decrease <= options.min_relative_decrease * cost) {
          summary.converged = true;
        }
        cost = trial_cost;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) summary.converged = true;  // No step lowers the cost.
    if (summary.converged) break;
  }
  summary.final_cost = cost;
  *poses = std::move(current);
  return summary;
}

}  // namespace canary::mapping
