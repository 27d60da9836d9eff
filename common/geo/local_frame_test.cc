#include "common/geo/local_frame.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace canary::geo {
namespace {

SiteOrigin Freiberg() {  // A real mine site (Reiche Zeche, Freiberg, Saxony).
  return SiteOrigin{{50.9296, 13.3400, 400.0}, 0.0};
}

TEST(LocalFrameTest, OriginMapsToOrigin) {
  auto frame = LocalFrame::Create(Freiberg());
  ASSERT_TRUE(frame.has_value());
  const auto p = frame->ToGeodetic(0, 0, 0);
  EXPECT_NEAR(p.lat_deg, 50.9296, 1e-9);
  EXPECT_NEAR(p.lon_deg, 13.3400, 1e-9);
  EXPECT_NEAR(p.alt_m, 400.0, 1e-6);
}

TEST(LocalFrameTest, NorthAndEastOffsetsHaveTheRightLength) {
  auto frame = LocalFrame::Create(Freiberg());
  ASSERT_TRUE(frame.has_value());
  // 1 km north: about 1/111.2 degrees of latitude at 51 deg N.
  const auto north = frame->ToGeodetic(0, 1000, 0);
  EXPECT_NEAR((north.lat_deg - 50.9296) * 111'250.0, 1000.0, 5.0);
  EXPECT_NEAR(north.lon_deg, 13.34, 1e-9);
  // 1 km east: 1/(111.3 cos(lat)) degrees of longitude.
  const auto east = frame->ToGeodetic(1000, 0, 0);
  EXPECT_NEAR(
      (east.lon_deg - 13.34) * 111'320.0 * std::cos(50.9296 * M_PI / 180),
      1000.0, 5.0);
}

TEST(LocalFrameTest, RoundTripIsExactToMillimetres) {
  SiteOrigin site = Freiberg();
  site.x_axis_from_east_rad = 0.7;
  auto frame = LocalFrame::Create(site);
  ASSERT_TRUE(frame.has_value());
  for (double x : {-350.0, 0.0, 12.5, 900.0}) {
    for (double y : {-40.0, 3.0, 600.0}) {
      const auto g = frame->ToGeodetic(x, y, -25.0);
      double bx, by, bz;
      frame->ToLocal(g, &bx, &by, &bz);
      EXPECT_NEAR(bx, x, 1e-3);
      EXPECT_NEAR(by, y, 1e-3);
      EXPECT_NEAR(bz, -25.0, 1e-3);
    }
  }
}

TEST(LocalFrameTest, HeadingRotatesTheSiteAxes) {
  SiteOrigin site = Freiberg();
  site.x_axis_from_east_rad = M_PI / 2;  // Site x points north.
  auto frame = LocalFrame::Create(site);
  ASSERT_TRUE(frame.has_value());
  const auto g = frame->ToGeodetic(1000, 0, 0);
  EXPECT_GT(g.lat_deg, 50.9296 + 0.008);
  EXPECT_NEAR(g.lon_deg, 13.34, 1e-6);
}

TEST(LocalFrameTest, RejectsBadOrigins) {
  EXPECT_FALSE(LocalFrame::Create({{91, 0, 0}, 0}).has_value());
  EXPECT_FALSE(LocalFrame::Create({{0, 181, 0}, 0}).has_value());
  EXPECT_FALSE(
      LocalFrame::Create({{std::numeric_limits<double>::quiet_NaN(), 0, 0}, 0})
          .has_value());
  EXPECT_EQ(LocalFrame::Create({{91, 0, 0}, 0}).error().code,
            "bad_site_origin");
}

}  // namespace
}  // namespace canary::geo
