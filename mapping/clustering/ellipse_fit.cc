#include "mapping/clustering/ellipse_fit.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace canary::mapping {
namespace {

bool Finite(const Point2D& p) {
  return std::isfinite(p.x_m) && std::isfinite(p.y_m);
}

double NormalizeHalfTurn(double angle) {
  double a = std::fmod(angle, std::numbers::pi);
  if (a < 0) a += std::numbers::pi;
  if (a >= std::numbers::pi) a -= std::numbers::pi;
  return a;
}

// Mean, covariance and its principal axes of the points.
struct Spread {
  double mx = 0, my = 0;
  double major_var = 0, minor_var = 0;
  double angle_rad = 0;  // Of the major axis.
};
Spread SpreadOf(std::span<const Point2D> points) {
  Spread s;
  const double n = static_cast<double>(points.size());
  for (const auto& p : points) {
    s.mx += p.x_m;
    s.my += p.y_m;
  }
  s.mx /= n;
  s.my /= n;
  double sxx = 0, sxy = 0, syy = 0;
  for (const auto& p : points) {
    const double dx = p.x_m - s.mx, dy = p.y_m - s.my;
    sxx += dx * dx;
    sxy += dx * dy;
    syy += dy * dy;
  }
  sxx /= n;
  sxy /= n;
  syy /= n;
  const double mean = 0.5 * (sxx + syy);
  const double diff = std::sqrt(0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy);
  s.major_var = mean + diff;
  s.minor_var = std::max(0.0, mean - diff);
  s.angle_rad = NormalizeHalfTurn(0.5 * std::atan2(2 * sxy, sxx - syy));
  return s;
}

}  // namespace

double Conic::Delta() const {
  return a * (c * g - f * f) - b * (b * g - f * d) + d * (b * f - c * d);
}

bool Conic::IsEllipse() const {
  const double delta = Delta();
  const double i = I();
  return std::isfinite(delta) && delta != 0 && J() > 0 && i != 0 &&
         delta / i < 0;
}

Point2D Ellipse::At(double t) const {
  const double ct = std::cos(angle_rad), st = std::sin(angle_rad);
  const double u = semi_major_m * std::cos(t), v = semi_minor_m * std::sin(t);
  return {centre_x_m + ct * u - st * v, centre_y_m + st * u + ct * v};
}

Result<Conic> FitEllipseDirect(std::span<const Point2D> points) {
  if (points.size() < 5) {
    return MakeError("too_few_points", "an ellipse needs at least 5 points");
  }
  for (const auto& p : points) {
    if (!Finite(p)) return MakeError("degenerate", "a point is not finite");
  }
  // Centred and scaled to unit RMS distance: the scatter matrices of raw
  // site coordinates (hundreds of metres) would be ill-conditioned.
  const Spread s = SpreadOf(points);
  const double scale = std::sqrt(s.major_var + s.minor_var);
  if (!(scale > 0)) return MakeError("degenerate", "all points coincide");
  Eigen::Matrix3d s1 = Eigen::Matrix3d::Zero(), s2 = Eigen::Matrix3d::Zero(),
                  s3 = Eigen::Matrix3d::Zero();
  for (const auto& p : points) {
    const double x = (p.x_m - s.mx) / scale, y = (p.y_m - s.my) / scale;
    const Eigen::Vector3d d1(x * x, x * y, y * y);
    const Eigen::Vector3d d2(x, y, 1);
    s1 += d1 * d1.transpose();
    s2 += d1 * d2.transpose();
    s3 += d2 * d2.transpose();
  }
  // Halir & Flusser: reduce to the 3x3 eigenproblem of the quadratic part.
  const Eigen::FullPivLU<Eigen::Matrix3d> s3_lu(s3);
  if (!s3_lu.isInvertible()) {
    return MakeError("degenerate", "the points lie on a line");
  }
  const Eigen::Matrix3d t = -s3_lu.solve(s2.transpose());
  const Eigen::Matrix3d m = s1 + s2 * t;
  Eigen::Matrix3d reduced;  // C1^-1 M, C1 the ellipse constraint 4ac - b^2.
  reduced.row(0) = m.row(2) / 2;
  reduced.row(1) = -m.row(1);
  reduced.row(2) = m.row(0) / 2;
  const Eigen::EigenSolver<Eigen::Matrix3d> eig(reduced);
  if (eig.info() != Eigen::Success) {
    return MakeError("degenerate", "no eigen decomposition");
  }
  int best = -1;
  double best_constraint = 0;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d v = eig.eigenvectors().col(k).real();
    const double constraint = 4 * v(0) * v(2) - v(1) * v(1);
    if (constraint > best_constraint) {
      best_constraint = constraint;
      best = k;
    }
  }
  if (best < 0) {
    return MakeError("degenerate", "no ellipse fits these points");
  }
  const Eigen::Vector3d a1 = eig.eigenvectors().col(best).real();
  const Eigen::Vector3d a2 = t * a1;
  // A x^2 + B x y + C y^2 + D x + E y + F in the scaled frame, back to the
  // points' frame (x' = (x - mx) / scale).
  const double k2 = 1 / (scale * scale), k1 = 1 / scale;
  const double A = a1(0) * k2, B = a1(1) * k2, C = a1(2) * k2;
  const double D0 = a2(0) * k1, E0 = a2(1) * k1, F0 = a2(2);
  const double mx = s.mx, my = s.my;
  const double D = D0 - 2 * A * mx - B * my;
  const double E = E0 - 2 * C * my - B * mx;
  const double F =
      A * mx * mx + B * mx * my + C * my * my - D0 * mx - E0 * my + F0;
  Conic conic{A, B / 2, C, D / 2, E / 2, F};
  return conic;
}

Result<Ellipse> EllipseFromConic(const Conic& q) {
  if (!q.IsEllipse()) {
    return MakeError("not_an_ellipse",
                     "the conic fails Delta != 0, J > 0, Delta / I < 0");
  }
  const double den = q.b * q.b - q.a * q.c;  // < 0 for an ellipse.
  Ellipse e;
  e.centre_x_m = (q.c * q.d - q.b * q.f) / den;  // Eq. 13.
  e.centre_y_m = (q.a * q.f - q.b * q.d) / den;
  const double num = 2 * (q.a * q.f * q.f + q.c * q.d * q.d + q.g * q.b * q.b -
                          2 * q.b * q.d * q.f - q.a * q.c * q.g);
  const double root = std::sqrt((q.a - q.c) * (q.a - q.c) + 4 * q.b * q.b);
  const double axis1 = std::sqrt(num / (den * (root - (q.a + q.c))));
  const double axis2 = std::sqrt(num / (den * (-root - (q.a + q.c))));
  if (!std::isfinite(axis1) || !std::isfinite(axis2) ||
      !std::isfinite(e.centre_x_m) || !std::isfinite(e.centre_y_m)) {
    return MakeError("not_an_ellipse", "the axes are not finite");
  }
  e.semi_major_m = std::max(axis1, axis2);
  e.semi_minor_m = std::min(axis1, axis2);
  // Eq. 16's four cases in one expression: the major axis lies along the
  // eigenvector of [[a, b], [b, c]] with the smaller eigenvalue once the
  // form is made positive (a + c > 0).
  const double sign = q.I() > 0 ? 1 : -1;
  e.angle_rad =
      NormalizeHalfTurn(0.5 * std::atan2(2 * sign * q.b, sign * (q.a - q.c)) +
                        std::numbers::pi / 2);
  return e;
}

Result<ObjectShape> FitObjectShape(std::span<const Point2D> points,
                                   const ObjectShapeOptions& options) {
  if (points.empty()) return MakeError("no_points", "an object needs points");
  for (const auto& p : points) {
    if (!Finite(p)) return MakeError("bad_point", "a point is not finite");
  }
  ObjectShape shape;
  const Spread s = SpreadOf(points);
  shape.centre_x_m = s.mx;
  shape.centre_y_m = s.my;
  shape.angle_rad = s.angle_rad;
  // Extent along and across the main axis.
  const double ca = std::cos(s.angle_rad), sa = std::sin(s.angle_rad);
  double u0 = std::numeric_limits<double>::infinity(), u1 = -u0, v0 = u0,
         v1 = -u0;
  for (const auto& p : points) {
    const double dx = p.x_m - s.mx, dy = p.y_m - s.my;
    const double u = ca * dx + sa * dy, v = -sa * dx + ca * dy;
    u0 = std::min(u0, u);
    u1 = std::max(u1, u);
    v0 = std::min(v0, v);
    v1 = std::max(v1, v);
  }
  const double mid_u = 0.5 * (u0 + u1), mid_v = 0.5 * (v0 + v1);
  const double box_cx = s.mx + ca * mid_u - sa * mid_v;
  const double box_cy = s.my + sa * mid_u + ca * mid_v;
  const double half_len = 0.5 * (u1 - u0), half_wid = 0.5 * (v1 - v0);
  if (points.size() <= 2 || half_len <= 0) {
    shape.kind = ObjectShape::Kind::kPoint;
    shape.centre_x_m = box_cx;
    shape.centre_y_m = box_cy;
    shape.half_length_m = half_len;
    return shape;
  }
  if (2 * half_wid < options.min_thickness_m || points.size() < 5) {
    shape.kind = ObjectShape::Kind::kSegment;
    shape.centre_x_m = box_cx;
    shape.centre_y_m = box_cy;
    shape.half_length_m = half_len;
    shape.half_width_m = 2 * half_wid < options.min_thickness_m ? 0 : half_wid;
    if (shape.half_width_m > 0) shape.kind = ObjectShape::Kind::kBox;
    return shape;
  }
  auto conic = FitEllipseDirect(points);
  auto ellipse = conic ? EllipseFromConic(*conic)
                       : Result<Ellipse>(Unexpected{conic.error()});
  if (ellipse &&
      ellipse->semi_major_m <= options.max_axis_to_extent * half_len) {
    shape.kind = ObjectShape::Kind::kEllipse;
    shape.ellipse = *ellipse;
    shape.centre_x_m = ellipse->centre_x_m;
    shape.centre_y_m = ellipse->centre_y_m;
    shape.half_length_m = ellipse->semi_major_m;
    shape.half_width_m = ellipse->semi_minor_m;
    shape.angle_rad = ellipse->angle_rad;
    return shape;
  }
  shape.kind = ObjectShape::Kind::kBox;
  shape.centre_x_m = box_cx;
  shape.centre_y_m = box_cy;
  shape.half_length_m = half_len;
  shape.half_width_m = half_wid;
  return shape;
}

}  // namespace canary::mapping
