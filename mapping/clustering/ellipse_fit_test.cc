#include "mapping/clustering/ellipse_fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

namespace canary::mapping {
namespace {

// Points on an ellipse over [t0, t1], with Gaussian noise.
std::vector<Point2D> OnEllipse(const Ellipse& e, int n, double t0, double t1,
                               double noise_m, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, noise_m);
  std::vector<Point2D> out;
  for (int i = 0; i < n; ++i) {
    Point2D p = e.At(t0 + (t1 - t0) * i / (n - 1));
    p.x_m += noise_m > 0 ? noise(rng) : 0;
    p.y_m += noise_m > 0 ? noise(rng) : 0;
    out.push_back(p);
  }
  return out;
}

// The conic of a known ellipse, expanded by hand from
// ((x' cos + y' sin) / A)^2 + ((-x' sin + y' cos) / B)^2 = 1.
Conic ConicOf(const Ellipse& e) {
  const double ct = std::cos(e.angle_rad), st = std::sin(e.angle_rad);
  const double ia = 1 / (e.semi_major_m * e.semi_major_m);
  const double ib = 1 / (e.semi_minor_m * e.semi_minor_m);
  const double A = ct * ct * ia + st * st * ib;
  const double B = ct * st * (ia - ib);  // Half the xy coefficient.
  const double C = st * st * ia + ct * ct * ib;
  const double x0 = e.centre_x_m, y0 = e.centre_y_m;
  return {A,
          B,
          C,
          -(A * x0 + B * y0),
          -(B * x0 + C * y0),
          A * x0 * x0 + 2 * B * x0 * y0 + C * y0 * y0 - 1};
}

double AngleDiff(double a, double b) {
  const double d = std::fmod(std::abs(a - b), std::numbers::pi);
  return std::min(d, std::numbers::pi - d);
}

TEST(EllipseFitTest, ThePapersFormulasRecoverAKnownConic) {
  for (double angle : {0.0, 0.3, 1.2, std::numbers::pi / 2, 2.9}) {
    const Ellipse truth{120.5, -40.25, 3.0, 1.2, angle};
    for (double factor : {1.0, -3.0, 1e-4}) {  // Any non-zero multiple.
      Conic q = ConicOf(truth);
      for (double* k : {&q.a, &q.b, &q.c, &q.d, &q.f, &q.g}) *k *= factor;
      ASSERT_TRUE(q.IsEllipse()) << angle << " " << factor;
      auto e = EllipseFromConic(q);
      ASSERT_TRUE(e) << e.error().message;
      EXPECT_NEAR(e->centre_x_m, 120.5, 1e-7);
      EXPECT_NEAR(e->centre_y_m, -40.25, 1e-7);
      EXPECT_NEAR(e->semi_major_m, 3.0, 1e-7);
      EXPECT_NEAR(e->semi_minor_m, 1.2, 1e-7);
      EXPECT_LT(AngleDiff(e->angle_rad, angle), 1e-7) << angle;
      EXPECT_GE(e->angle_rad, 0);
      EXPECT_LT(e->angle_rad, std::numbers::pi);
    }
  }
}

TEST(EllipseFitTest, OtherConicsAreNotEllipses) {
  EXPECT_FALSE((Conic{1, 0, -1, 0, 0, -1}).IsEllipse());   // Hyperbola.
  EXPECT_FALSE((Conic{0, 0, 1, -0.5, 0, 0}).IsEllipse());  // Parabola.
  EXPECT_FALSE((Conic{1, 0, 1, 0, 0, 0}).IsEllipse());     // A point.
  EXPECT_FALSE((Conic{1, 0, 1, 0, 0, 1}).IsEllipse());     // Imaginary.
  auto none = EllipseFromConic({1, 0, -1, 0, 0, -1});
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().code, "not_an_ellipse");
}

TEST(EllipseFitTest, FitsNoisyPointsOnAWholeAndAPartialEllipse) {
  for (double angle : {0.0, 0.7, 2.2}) {
    const Ellipse truth{35.0, 12.0, 2.5, 1.0, angle};
    for (double arc :
         {2 * std::numbers::pi, std::numbers::pi}) {  // A laser sees one side.
      SCOPED_TRACE(::testing::Message() << "angle " << angle << " arc " << arc);
      const auto points = OnEllipse(truth, 80, 0.2, 0.2 + arc, 0.01, 3);
      auto conic = FitEllipseDirect(points);
      ASSERT_TRUE(conic) << conic.error().message;
      auto e = EllipseFromConic(*conic);
      ASSERT_TRUE(e) << e.error().message;
      const double tol = arc < std::numbers::pi + 0.1 ? 0.1 : 0.03;
      EXPECT_NEAR(e->centre_x_m, 35.0, tol);
      EXPECT_NEAR(e->centre_y_m, 12.0, tol);
      EXPECT_NEAR(e->semi_major_m, 2.5, 2.5 * tol);
      EXPECT_NEAR(e->semi_minor_m, 1.0, 2.5 * tol);
      EXPECT_LT(AngleDiff(e->angle_rad, angle), 2 * std::numbers::pi / 180);
    }
  }
}

// OpenCV's fitEllipseDirect solves the same problem: the same ellipse.
TEST(EllipseFitTest, AgreesWithOpenCvsDirectFit) {
  const Ellipse truth{-7.0, 3.5, 1.8, 0.9, 0.4};
  const auto points = OnEllipse(truth, 60, 0, 2 * std::numbers::pi, 0.02, 5);
  std::vector<cv::Point2f> cv_points;
  for (const auto& p : points) {
    cv_points.emplace_back(static_cast<float>(p.x_m),
                           static_cast<float>(p.y_m));
  }
  const cv::RotatedRect direct = cv::fitEllipseDirect(cv_points);
  const cv::RotatedRect general = cv::fitEllipse(cv_points);
  auto e = EllipseFromConic(*FitEllipseDirect(points));
  ASSERT_TRUE(e);
  for (const cv::RotatedRect& r : {direct, general}) {
    const double major = std::max(r.size.width, r.size.height) / 2;
    const double minor = std::min(r.size.width, r.size.height) / 2;
    const double major_angle =
        (r.size.width >= r.size.height ? r.angle : r.angle + 90) *
        std::numbers::pi / 180;
    EXPECT_NEAR(e->centre_x_m, r.center.x, 0.01);
    EXPECT_NEAR(e->centre_y_m, r.center.y, 0.01);
    EXPECT_NEAR(e->semi_major_m, major, 0.01);
    EXPECT_NEAR(e->semi_minor_m, minor, 0.01);
    EXPECT_LT(AngleDiff(e->angle_rad, major_angle),
              1.0 * std::numbers::pi / 180);
  }
}

TEST(EllipseFitTest, DegenerateObjectsGetAFiniteShapeNeverNan) {
  // A straight wall.
  std::vector<Point2D> wall;
  for (int i = 0; i < 40; ++i) wall.push_back({10 + 0.1 * i, 5 + 0.05 * i});
  EXPECT_FALSE(FitEllipseDirect(wall));
  auto segment = FitObjectShape(wall);
  ASSERT_TRUE(segment);
  EXPECT_EQ(segment->kind, ObjectShape::Kind::kSegment);
  EXPECT_NEAR(segment->half_length_m, 0.5 * std::hypot(3.9, 1.95), 1e-9);
  EXPECT_NEAR(segment->angle_rad, std::atan2(0.05, 0.1), 1e-9);
  EXPECT_NEAR(segment->centre_x_m, 11.95, 1e-9);
  // Three points: too few for a conic, a box around them.
  std::vector<Point2D> three = {{0, 0}, {1, 0}, {0.5, 0.5}};
  EXPECT_FALSE(FitEllipseDirect(three));
  auto box = FitObjectShape(three);
  ASSERT_TRUE(box);
  EXPECT_EQ(box->kind, ObjectShape::Kind::kBox);
  EXPECT_GT(box->half_width_m, 0);
  // Two points, one point.
  auto two = FitObjectShape(std::vector<Point2D>{{1, 1}, {3, 1}});
  ASSERT_TRUE(two);
  EXPECT_EQ(two->kind, ObjectShape::Kind::kPoint);
  EXPECT_NEAR(two->half_length_m, 1, 1e-12);
  EXPECT_NEAR(two->centre_x_m, 2, 1e-12);
  auto one = FitObjectShape(std::vector<Point2D>{{4, 4}});
  ASSERT_TRUE(one);
  EXPECT_EQ(one->kind, ObjectShape::Kind::kPoint);
  EXPECT_EQ(one->half_length_m, 0);
  // A pillar's corner (two walls at right angles): a shape covering both.
  std::vector<Point2D> corner;
  for (int i = 0; i <= 20; ++i) corner.push_back({0.1 * i, 0});
  for (int i = 1; i <= 20; ++i) corner.push_back({0, 0.1 * i});
  auto l = FitObjectShape(corner);
  ASSERT_TRUE(l);
  for (double v : {l->centre_x_m, l->centre_y_m, l->half_length_m,
                   l->half_width_m, l->angle_rad}) {
    EXPECT_TRUE(std::isfinite(v));
  }
  EXPECT_GT(l->half_width_m, 0.2);
  // Bad input is an error, not a shape.
  EXPECT_FALSE(FitObjectShape({}));
  EXPECT_FALSE(FitObjectShape(std::vector<Point2D>{{1, std::nan("")}}));
  // A round pillar seen from one side is an ellipse.
  const auto arc =
      OnEllipse({5, 5, 1.0, 0.98, 0}, 40, 0, std::numbers::pi, 0.005, 9);
  auto pillar = FitObjectShape(arc);
  ASSERT_TRUE(pillar);
  EXPECT_EQ(pillar->kind, ObjectShape::Kind::kEllipse);
  EXPECT_NEAR(pillar->centre_x_m, 5, 0.1);
}

}  // namespace
}  // namespace canary::mapping
