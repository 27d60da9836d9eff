// Iterative closest point for planar scans: finds the rigid motion that
// brings a 'current' scan onto a 'reference' one (consecutive scans, or a
// scan and a local map). Two methods, picked by name:
//  - "point_to_point": Besl & McKay 1992, the papers' ICP (closed-form
//    alignment of matched points each iteration); the yardstick.
//  - "point_to_line": Censi's metric (PL-ICP, 2008) with Gauss-Newton:
//    each current point is pulled onto the line through its reference
//    neighbours. Converges in far fewer iterations on walls, and leaves the
//    unobservable direction of a corridor where the initial guess put it.
// Both use a k-d tree for correspondences, a Huber kernel against outliers
// and an initial guess (odometry); both report convergence, iterations,
// residual and a covariance.
//
// Frames: points are in their own sensor frames; the result is the pose of
// the current sensor frame in the reference sensor frame
// (reference_from_current), so TransformPoints(result, current) lies on the
// reference. Units: metres, radians.
#ifndef CANARY_MAPPING_SCAN_MATCHING_ICP_2D_H_
#define CANARY_MAPPING_SCAN_MATCHING_ICP_2D_H_

#include <Eigen/Core>
#include <functional>
#include <optional>
#include <string_view>
#include <vector>

#include "common/result.h"
#include "mapping/scan_matching/kd_tree_2d.h"
#include "mapping/scan_matching/point_2d.h"
#include "mapping/sensor/pose_2d.h"

namespace canary::mapping {

enum class IcpMethod { kPointToPoint, kPointToLine };

// "point_to_point" or "point_to_line"; nullopt for anything else.
std::optional<IcpMethod> ParseIcpMethod(std::string_view name);
std::string_view IcpMethodName(IcpMethod method);

struct IcpOptions {
  IcpMethod method = IcpMethod::kPointToLine;
  int max_iterations = 50;
  // Pairs farther apart than this (after applying the current estimate) are
  // not correspondences. Must cover the error of the initial guess.
  double max_correspondence_m = 0.5;
  // Huber kernel scale on the residual; 0 for plain least squares.
  double huber_m = 0.05;
  // Converged when an iteration moves the estimate by less than both.
  double epsilon_translation_m = 1e-5;
  double epsilon_rotation_rad = 1e-6;
  // Fewer correspondences than this is a failure ("too_few_matches").
  std::size_t min_correspondences = 10;
  // Point to line: the line at a reference point is fitted to its
  // 'normal_neighbours' nearest points within 'normal_radius_m'; points
  // whose neighbourhood is not line-like are not used.
  std::size_t normal_neighbours = 6;
  double normal_radius_m = 0.25;
};

// The reference side, prepared once (k-d tree, line normals) and matched
// against many current scans (every particle of a filter, for instance).
class IcpReference {
 public:
  // Cost: O(n log n) for the tree, plus O(n k log n) for the normals.
  IcpReference(std::vector<Point2D> points, const IcpOptions& options);

  const KdTree2D& tree() const { return tree_; }
  const std::vector<Point2D>& points() const { return tree_.points(); }
  // Unit normal of the line at point i, or nullopt where there is none.
  const std::optional<Point2D>& normal(std::size_t i) const {
    return normals_[i];
  }

 private:
  KdTree2D tree_;
  std::vector<std::optional<Point2D>> normals_;
};

struct IcpResult {
  Pose2D reference_from_current;
  bool converged = false;  // False: max_iterations ran out (still usable).
  int iterations = 0;
  std::size_t correspondences = 0;  // In the final iteration.
  double inlier_fraction = 0;       // Correspondences / current points.
  double rms_residual_m = 0;        // Over the final correspondences.
  // Of (x_m, y_m, yaw_rad), from the Gauss-Newton Hessian scaled by the
  // residual variance (the usual approximation; Censi 2007 derives the
  // exact one). Large along directions the scans do not constrain.
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();
  // The translation is poorly constrained in one direction (a corridor, a
  // single wall): its smallest information eigenvalue is under 1 % of the
  // largest. Trust odometry along 'weak_direction' then.
  bool degenerate = false;
  Point2D weak_direction;  // Unit vector in the reference frame.
};

// Returns true to stop (the match then fails with "cancelled").
using CancelFn = std::function<bool()>;

// Aligns 'current' to 'reference' starting from 'initial_guess'
// (reference_from_current, e.g. from odometry). Cost per iteration:
// O(m log n) for m current and n reference points. Errors: "bad_input"
// (non-finite guess), "too_few_matches", "cancelled".
Result<IcpResult> MatchScans(const IcpReference& reference,
                             const std::vector<Point2D>& current,
                             const Pose2D& initial_guess,
                             const IcpOptions& options,
                             const CancelFn& cancel = {});

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_SCAN_MATCHING_ICP_2D_H_
