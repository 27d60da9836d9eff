// Ellipses for the obstacles of a laser map (the papers' path planner,
// ../shared/seeds/multi-robot-gas-mapping-prototype.txt, "Ellipse
// Fitting"): a direct least-squares fit of the conic
//   a x^2 + 2 b x y + c y^2 + 2 d x + 2 f y + g = 0            (eq. 8)
// to an object's points, then the ellipse's centre, semi-axes and angle
// from the coefficients (eqs. 9-17).
//
// The fit is Fitzgibbon, Pilu & Fisher's ellipse-specific direct fit
// (PAMI 1999) in Halir & Flusser's numerically stable form (WSCG 1998),
// on points centred and scaled first. The paper's printed formulas have
// typos; these follow the standard derivation (Weisstein, "Ellipse",
// MathWorld, eqs. 19-23): the semi-axes are
//   sqrt(2 (a f^2 + c d^2 + g b^2 - 2 b d f - a c g) /
//        ((b^2 - a c) (+-sqrt((a - c)^2 + 4 b^2) - (a + c))))
// (the paper's (14) reads a^2 for a f^2 and drops the second factor), and
// eq. 16's angle (pi/2, not 1/(2 pi), for b = 0 and a > c) is computed as
// one atan2 of the quadratic form's principal axis.
//
// Objects are not always ellipses: a wall is a line, a pillar corner two.
// FitObjectShape gives a segment for collinear points, a box when the
// conic is no ellipse (or an absurd one), a point for one or two points:
// always a finite shape the planner can inflate, never NaN.
// Frames: whatever the points are in (the site frame), metres, radians.
#ifndef CANARY_MAPPING_CLUSTERING_ELLIPSE_FIT_H_
#define CANARY_MAPPING_CLUSTERING_ELLIPSE_FIT_H_

#include <span>

#include "common/result.h"
#include "mapping/scan_matching/point_2d.h"

namespace canary::mapping {

// The paper's form of a conic (eq. 8), defined up to a non-zero factor.
struct Conic {
  double a = 0, b = 0, c = 0, d = 0, f = 0, g = 0;

  double Evaluate(double x, double y) const {
    return a * x * x + 2 * b * x * y + c * y * y + 2 * d * x + 2 * f * y + g;
  }
  double Delta() const;                       // Eq. 9.
  double J() const { return a * c - b * b; }  // Eq. 10.
  double I() const { return a + c; }
  // Eq. 11: Delta != 0, J > 0 and Delta / I < 0.
  bool IsEllipse() const;
};

struct Ellipse {
  double centre_x_m = 0, centre_y_m = 0;
  double semi_major_m = 0, semi_minor_m = 0;  // semi_major >= semi_minor.
  // The major axis from +x, counter-clockwise, in [0, pi).
  double angle_rad = 0;

  // Eq. 17: the point at parameter t.
  Point2D At(double t) const;
};

// Least-squares ellipse through the points (at least 5, not all on one
// line or conic that is no ellipse). Errors "too_few_points",
// "degenerate" (no ellipse-specific solution: collinear or a non-finite
// point). Cost O(n).
Result<Conic> FitEllipseDirect(std::span<const Point2D> points);

// Eqs. 13-16 (corrected, see above). Error "not_an_ellipse" when eq. 11
// fails or the axes come out non-finite.
Result<Ellipse> EllipseFromConic(const Conic& conic);

// What an object's points look like, for the planner.
struct ObjectShape {
  enum class Kind { kEllipse, kSegment, kBox, kPoint };
  Kind kind = Kind::kPoint;
  double centre_x_m = 0, centre_y_m = 0;
  // Ellipse: the semi-axes. Box: half its length and width. Segment: half
  // its length and 0. Point: 0 and 0 (two points: half their distance).
  double half_length_m = 0, half_width_m = 0;
  double angle_rad = 0;  // Of the long axis, [0, pi).
  Ellipse ellipse;       // Valid for kEllipse.
};

struct ObjectShapeOptions {
  // Points whose spread across their main axis is under this are a line.
  double min_thickness_m = 0.02;
  // An ellipse whose semi-major axis is more than this times the points'
  // own half extent is the fit of a nearly straight arc: use the box.
  double max_axis_to_extent = 3.0;
};

// The shape of one object's points. Error only for no points or a
// non-finite one. Cost O(n).
Result<ObjectShape> FitObjectShape(std::span<const Point2D> points,
                                   const ObjectShapeOptions& options = {});

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_CLUSTERING_ELLIPSE_FIT_H_
