// A 2D pose graph and its least-squares optimisation (Lu & Milios 1997;
// Grisetti et al. 2010, "A tutorial on graph-based SLAM"): nodes are poses,
// edges are measured relative poses with an information matrix, and the
// optimiser finds the node poses that disagree least with all edges
// (Levenberg-Marquardt on a sparse Cholesky factorisation). Edges that may
// be false (loop closures) take a Huber kernel, so one wrong edge bends the
// graph instead of breaking it.
//
// Frames: node poses in the graph's (map) frame; an edge's measurement is
// the pose of node 'to' in the frame of node 'from', and its information is
// of that measurement's (x_m, y_m, yaw_rad) in the 'from' frame (what ICP's
// covariance is of). Node 0 is held fixed (it anchors the frame).
#ifndef CANARY_MAPPING_SLAM_POSE_GRAPH_2D_H_
#define CANARY_MAPPING_SLAM_POSE_GRAPH_2D_H_

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "common/result.h"
#include "mapping/sensor/pose_2d.h"

namespace canary::mapping {

struct PoseGraphEdge {
  std::size_t from = 0;
  std::size_t to = 0;
  Pose2D to_in_from;  // The measurement.
  // Symmetric positive semi-definite, 1 / variance on the diagonal.
  Eigen::Matrix3d information = Eigen::Matrix3d::Identity();
  bool robust = false;  // Huber kernel on this edge's error.
};

struct PoseGraphOptions {
  int max_iterations = 30;
  // Huber threshold on an edge's Mahalanobis error sqrt(e' Ω e): within it
  // the cost is quadratic, beyond it linear (3: "three sigma").
  double huber_threshold = 3.0;
  // Stops when an iteration lowers the cost by less than this fraction.
  double min_relative_decrease = 1e-6;
};

struct PoseGraphSummary {
  int iterations = 0;
  double initial_cost = 0;  // Sum over edges of the (robust) squared error.
  double final_cost = 0;
  bool converged = false;  // False: max_iterations ran out (still usable).
};

// The Mahalanobis squared error e' Ω e of 'edge' at 'poses' (no kernel).
double EdgeSquaredError(const PoseGraphEdge& edge,
                        const std::vector<Pose2D>& poses);

// Optimises '*poses' (node i = poses[i]) against 'edges', node 0 fixed.
// Nodes no edge reaches keep their pose. Errors: "bad_input" (an edge to a
// node that does not exist or to itself, a non-finite pose, measurement or
// information), "not_solvable" (the factorisation failed); '*poses' is
// unchanged on error. Cost per iteration: one sparse Cholesky of a 3n x 3n
// system with 9 entries per edge (about linear in n for a trajectory with
// a few loops).
Result<PoseGraphSummary> OptimizePoseGraph(
    const std::vector<PoseGraphEdge>& edges, const PoseGraphOptions& options,
    std::vector<Pose2D>* poses);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_SLAM_POSE_GRAPH_2D_H_
