#include "mapping/scan_matching/icp_2d.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>

namespace canary::mapping {

std::optional<IcpMethod> ParseIcpMethod(std::string_view name) {
  if (name == "point_to_point") return IcpMethod::kPointToPoint;
  if (name == "point_to_line") return IcpMethod::kPointToLine;
  return std::nullopt;
}

std::string_view IcpMethodName(IcpMethod method) {
  return method == IcpMethod::kPointToPoint ? "point_to_point"
                                            : "point_to_line";
}

IcpReference::IcpReference(std::vector<Point2D> points,
                           const IcpOptions& options)
    : tree_(std::move(points)) {
  const auto& pts = tree_.points();
  normals_.resize(pts.size());
  if (options.method != IcpMethod::kPointToLine) return;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const auto near = tree_.KNearest(pts[i], options.normal_neighbours,
                                     options.normal_radius_m);
    if (near.size() < 3) continue;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& n : near)
      mean += Eigen::Vector2d(pts[n.index].x_m, pts[n.index].y_m);
    mean /= static_cast<double>(near.size());
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (const auto& n : near) {
      const Eigen::Vector2d d =
          Eigen::Vector2d(pts[n.index].x_m, pts[n.index].y_m) - mean;
      cov += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
    const Eigen::Vector2d values = eig.eigenvalues();  // Ascending.
    // A line: the spread across it is small next to the spread along it.
    if (!(values(1) > 0) || values(0) > 0.1 * values(1)) continue;
    const Eigen::Vector2d normal = eig.eigenvectors().col(0);
    normals_[i] = Point2D{normal.x(), normal.y()};
  }
}

namespace {

// Eigen directions of the point-to-line normal equations with less than
// this share of the largest eigenvalue are treated as unconstrained. A real
// corridor with a few cross features sits near 1e-3; float rounding on
// perfectly straight walls near 1e-11.
constexpr double kRelativeInformationFloor = 1e-7;

// Huber weight for a residual of size |r|.
double HuberWeight(double abs_r, double scale) {
  return scale <= 0 || abs_r <= scale ? 1.0 : scale / abs_r;
}

struct Match {
  Eigen::Vector2d current;    // In the current sensor frame.
  Eigen::Vector2d reference;  // Its reference point.
  Eigen::Vector2d normal;     // Point to line only.
};

// Pairs each current point, moved by 'estimate', with its nearest reference
// point (with a normal, for point to line).
std::vector<Match> FindMatches(const IcpReference& reference,
                               const std::vector<Point2D>& current,
                               const Pose2D& estimate,
                               const IcpOptions& options) {
  std::vector<Match> matches;
  matches.reserve(current.size());
  const double c = std::cos(estimate.yaw_rad), s = std::sin(estimate.yaw_rad);
  const bool to_line = options.method == IcpMethod::kPointToLine;
  for (const Point2D& p : current) {
    const Point2D moved{estimate.x_m + c * p.x_m - s * p.y_m,
                        estimate.y_m + s * p.x_m + c * p.y_m};
    KdTree2D::Neighbour near;
    if (!reference.tree().Nearest(moved, options.max_correspondence_m, &near))
      continue;
    const Point2D& q = reference.points()[near.index];
    Match m{{p.x_m, p.y_m}, {q.x_m, q.y_m}, {0, 0}};
    if (to_line) {
      const auto& n = reference.normal(near.index);
      if (!n) continue;
      m.normal = {n->x_m, n->y_m};
    }
    matches.push_back(m);
  }
  return matches;
}

// d(R(yaw) p)/d(yaw).
Eigen::Vector2d RotatedDerivative(double c, double s,
                                  const Eigen::Vector2d& p) {
  return {-s * p.x() - c * p.y(), c * p.x() - s * p.y()};
}

// The residuals of 'matches' under 'estimate': their rows of the Jacobian
// (x, y, yaw) go into 'hessian' (J^T W J) and 'gradient' (J^T W e); returns
// the weighted sum of squared residuals.
double Linearize(const std::vector<Match>& matches, const Pose2D& estimate,
                 const IcpOptions& options, Eigen::Matrix3d* hessian,
                 Eigen::Vector3d* gradient, double* sum_sq_unweighted) {
  hessian->setZero();
  gradient->setZero();
  double cost = 0;
  *sum_sq_unweighted = 0;
  const double c = std::cos(estimate.yaw_rad), s = std::sin(estimate.yaw_rad);
  const Eigen::Vector2d t(estimate.x_m, estimate.y_m);
  Eigen::Matrix2d rot;
  rot << c, -s, s, c;
  for (const Match& m : matches) {
    const Eigen::Vector2d moved = rot * m.current + t;
    const Eigen::Vector2d d_yaw = RotatedDerivative(c, s, m.current);
    if (options.method == IcpMethod::kPointToLine) {
      const double e = m.normal.dot(moved - m.reference);
      const double w = HuberWeight(std::abs(e), options.huber_m);
      const Eigen::Vector3d j(m.normal.x(), m.normal.y(), m.normal.dot(d_yaw));
      *hessian += w * j * j.transpose();
      *gradient += w * j * e;
      cost += w * e * e;
      *sum_sq_unweighted += e * e;
    } else {
      const Eigen::Vector2d e = moved - m.reference;
      const double w = HuberWeight(e.norm(), options.huber_m);
      Eigen::Matrix<double, 2, 3> j;
      j << 1, 0, d_yaw.x(), 0, 1, d_yaw.y();
      *hessian += w * j.transpose() * j;
      *gradient += w * j.transpose() * e;
      cost += w * e.squaredNorm();
      *sum_sq_unweighted += e.squaredNorm();
    }
  }
  return cost;
}

// Besl & McKay: the weighted rigid motion that best maps the matches'
// current points onto their reference points, in closed form.
Pose2D AlignPoints(const std::vector<Match>& matches, const Pose2D& estimate,
                   double huber_m) {
  const double c = std::cos(estimate.yaw_rad), s = std::sin(estimate.yaw_rad);
  std::vector<double> weights(matches.size());
  double total = 0;
  Eigen::Vector2d mean_cur = Eigen::Vector2d::Zero();
  Eigen::Vector2d mean_ref = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < matches.size(); ++i) {
    const Match& m = matches[i];
    const Eigen::Vector2d moved(
        estimate.x_m + c * m.current.x() - s * m.current.y(),
        estimate.y_m + s * m.current.x() + c * m.current.y());
    weights[i] = HuberWeight((moved - m.reference).norm(), huber_m);
    total += weights[i];
    mean_cur += weights[i] * m.current;
    mean_ref += weights[i] * m.reference;
  }
  mean_cur /= total;
  mean_ref /= total;
  double sxx = 0, sxy = 0, syx = 0, syy = 0;
  for (std::size_t i = 0; i < matches.size(); ++i) {
    const Eigen::Vector2d a = matches[i].current - mean_cur;
    const Eigen::Vector2d b = matches[i].reference - mean_ref;
    sxx += weights[i] * a.x() * b.x();
    sxy += weights[i] * a.x() * b.y();
    syx += weights[i] * a.y() * b.x();
    syy += weights[i] * a.y() * b.y();
  }
  const double yaw = std::atan2(sxy - syx, sxx + syy);
  const double cy = std::cos(yaw), sy = std::sin(yaw);
  return {mean_ref.x() - (cy * mean_cur.x() - sy * mean_cur.y()),
          mean_ref.y() - (sy * mean_cur.x() + cy * mean_cur.y()), yaw};
}

}  // namespace

Result<IcpResult> MatchScans(const IcpReference& reference,
                             const std::vector<Point2D>& current,
                             const Pose2D& initial_guess,
                             const IcpOptions& options,
                             const CancelFn& cancel) {
  if (!IsFinite(initial_guess))
    return MakeError("bad_input", "the initial guess is not finite");
  IcpResult result;
  Pose2D estimate = initial_guess;
  std::vector<Match> matches;
  for (int it = 0; it < options.max_iterations; ++it) {
    if (cancel && cancel()) return MakeError("cancelled", "ICP cancelled");
    matches = FindMatches(reference, current, estimate, options);
    if (matches.size() < options.min_correspondences) {
      return MakeError(
          "too_few_matches",
          std::to_string(matches.size()) + " correspondences within " +
              std::to_string(options.max_correspondence_m) + " m (need " +
              std::to_string(options.min_correspondences) + ")");
    }
    Pose2D next;
    if (options.method == IcpMethod::kPointToPoint) {
      next = AlignPoints(matches, estimate, options.huber_m);
    } else {
      Eigen::Matrix3d h;
      Eigen::Vector3d g;
      double unused;
      Linearize(matches, estimate, options, &h, &g, &unused);
      // A direction the lines do not constrain (along a corridor) stays
      // where the guess put it: the step is solved only in the eigen
      // directions of H that carry information. Float ranges tilt a
      // corridor's normals by about 1e-5, enough to send an undamped or
      // lightly damped solve metres along the free axis.
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(h);
      const Eigen::Vector3d lambda = eig.eigenvalues();
      const double floor = kRelativeInformationFloor * lambda.maxCoeff();
      Eigen::Vector3d step = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) {
        if (!(lambda(k) > floor)) continue;
        const Eigen::Vector3d v = eig.eigenvectors().col(k);
        step -= v * (v.dot(g) / lambda(k));
      }
      if (!step.allFinite() || !(lambda.maxCoeff() > 0))
        return MakeError("too_few_matches",
                         "the normal equations are singular");
      next = {estimate.x_m + step.x(), estimate.y_m + step.y(),
              NormalizeAngle(estimate.yaw_rad + step.z())};
    }
    const double moved =
        std::hypot(next.x_m - estimate.x_m, next.y_m - estimate.y_m);
    const double turned =
        std::abs(NormalizeAngle(next.yaw_rad - estimate.yaw_rad));
    estimate = next;
    result.iterations = it + 1;
    if (moved < options.epsilon_translation_m &&
        turned < options.epsilon_rotation_rad) {
      result.converged = true;
      break;
    }
  }
  // The final correspondences, residual and covariance at the estimate.
  matches = FindMatches(reference, current, estimate, options);
  if (matches.size() < options.min_correspondences) {
    return MakeError("too_few_matches",
                     "the estimate left too few correspondences");
  }
  Eigen::Matrix3d h;
  Eigen::Vector3d g;
  double sum_sq = 0;
  Linearize(matches, estimate, options, &h, &g, &sum_sq);
  const double dof =
      std::max<double>(1.0, static_cast<double>(matches.size()) - 3);
  const double variance = std::max(sum_sq / dof, 1e-8);
  // Clamped eigenvalues: an unconstrained direction gets a huge but finite
  // variance instead of a division by zero.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(h);
  const Eigen::Vector3d info = eig.eigenvalues().cwiseMax(1e-9);
  result.covariance = variance * eig.eigenvectors() *
                      info.cwiseInverse().asDiagonal() *
                      eig.eigenvectors().transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> translation(
      h.topLeftCorner<2, 2>());
  const Eigen::Vector2d t_info = translation.eigenvalues();
  result.degenerate = !(t_info(0) >= 0.01 * t_info(1));
  result.weak_direction = {translation.eigenvectors()(0, 0),
                           translation.eigenvectors()(1, 0)};
  result.reference_from_current = estimate;
  result.correspondences = matches.size();
  result.inlier_fraction = current.empty()
                               ? 0
                               : static_cast<double>(matches.size()) /
                                     static_cast<double>(current.size());
  result.rms_residual_m =
      std::sqrt(sum_sq / static_cast<double>(matches.size()));
  return result;
}

}  // namespace canary::mapping
