#include "mapping/pose/odometry_corrections.h"

#include <gtest/gtest.h>

#include <cmath>

namespace canary::mapping {
namespace {

TEST(OdometryCorrectionsTest, KeepsOnlyChangesAndInterpolatesBetweenThem) {
  OdometryCorrections c;
  EXPECT_FALSE(c.At(5).has_value());  // Nothing known yet.
  EXPECT_TRUE(c.Record(10, {0, 0, 0}));
  // Within 1 cm and 2 mrad of the last one kept: nothing new.
  EXPECT_FALSE(c.Record(11, {0.005, 0, 0.001}));
  EXPECT_EQ(c.size(), 1u);
  EXPECT_TRUE(c.Record(12, {0.5, -0.25, 0.1}));
  EXPECT_TRUE(c.Record(12, {0.5, -0.25, 0.2}));  // Same time, turned.
  EXPECT_FALSE(c.Record(11.5, {3, 3, 0}));       // Back in time.
  EXPECT_FALSE(c.Record(NAN, {3, 3, 0}));
  EXPECT_FALSE(c.Record(13, {INFINITY, 3, 0}));
  // The one not kept at 11 went in before the jump at 12.
  ASSERT_EQ(c.size(), 4u);
  EXPECT_EQ(c.samples()[1].t_s, 11);
  // Between 10 and 11 the correction barely moved; the jump lies between
  // 11 and 12 only.
  EXPECT_NEAR(c.At(10.5)->x_m, 0.0025, 1e-12);
  const auto mid = c.At(11.5);
  ASSERT_TRUE(mid);
  EXPECT_NEAR(mid->x_m, 0.2525, 1e-12);
  EXPECT_NEAR(mid->y_m, -0.125, 1e-12);
  EXPECT_NEAR(mid->yaw_rad, 0.0505, 1e-12);
  // Before the first and after the last: the nearest one.
  EXPECT_EQ(c.At(0)->x_m, 0);
  EXPECT_NEAR(c.At(100)->yaw_rad, 0.2, 1e-12);
  // What is new goes to the database once.
  EXPECT_EQ(c.TakeNew().size(), 4u);
  EXPECT_TRUE(c.TakeNew().empty());
}

// A correction steady for a minute, then a jump (a loop closed): a moment
// in the steady stretch gets the steady value, not a blend with the jump.
TEST(OdometryCorrectionsTest, ASteadyStretchBeforeAJumpKeepsItsValue) {
  OdometryCorrections c;
  c.Record(40, {1, 2, 0});
  for (double t = 40.1; t < 100; t += 0.1) c.Record(t, {1.001, 2, 0});
  c.Record(100, {1.5, 2, 0});
  EXPECT_NEAR(c.At(70)->x_m, 1.0, 0.002);
  EXPECT_NEAR(c.At(99.9)->x_m, 1.001, 0.01);
  EXPECT_LE(c.size(), 3u);  // Steady: next to nothing kept.
}

TEST(OdometryCorrectionsTest, InterpolatesHeadingAcrossPlusMinusPi) {
  OdometryCorrections c;
  c.Record(0, {0, 0, M_PI - 0.1});
  c.Record(2, {0, 0, -M_PI + 0.1});
  EXPECT_NEAR(std::abs(c.At(1)->yaw_rad), M_PI, 1e-9);
}

TEST(OdometryCorrectionsTest, AssignSortsDropsBadSamplesAndIsNotNew) {
  OdometryCorrections c;
  c.Assign(
      {{5, {1, 0, 0}}, {1, {0, 0, 0}}, {3, {NAN, 0, 0}}, {4, {0.8, 0, 0}}});
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c.samples().front().t_s, 1);
  EXPECT_EQ(c.samples().back().t_s, 5);
  EXPECT_TRUE(c.TakeNew().empty());
  EXPECT_NEAR(c.At(4.5)->x_m, 0.9, 1e-12);
  // Recording goes on after what was loaded, not before it.
  EXPECT_FALSE(c.Record(4.9, {7, 7, 0}));
  EXPECT_TRUE(c.Record(6, {7, 7, 0}));
}

TEST(OdometryCorrectionsTest, ThinsTheOlderHalfBeyondItsBound) {
  OdometryCorrectionOptions o;
  o.max_samples = 100;
  OdometryCorrections c(o);
  for (int i = 0; i < 1000; ++i) c.Record(i, {0.02 * i, 0, 0});
  EXPECT_LE(c.size(), 100u);
  EXPECT_EQ(c.samples().front().t_s, 0);  // The span held stays.
  EXPECT_EQ(c.samples().back().t_s, 999);
  // Thinned samples still interpolate to the (linear) truth.
  EXPECT_NEAR(c.At(123.5)->x_m, 0.02 * 123.5, 1e-9);
  for (std::size_t i = 1; i < c.size(); ++i)
    EXPECT_LT(c.samples()[i - 1].t_s, c.samples()[i].t_s);
}

}  // namespace
}  // namespace canary::mapping
