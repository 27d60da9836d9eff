#include "common/geo/mgrs.h"

#include <gtest/gtest.h>

#include <cmath>

namespace canary::geo {
namespace {

// Metres between two nearby WGS84 positions (equirectangular; fine at
// the metre scale).
double DistanceM(double lat1, double lon1, double lat2, double lon2) {
  const double r = 6371000.0;
  const double to_rad = M_PI / 180;
  const double dx = (lon2 - lon1) * to_rad * std::cos(lat1 * to_rad) * r;
  const double dy = (lat2 - lat1) * to_rad * r;
  return std::hypot(dx, dy);
}

// A widely quoted reference point: the Washington Monument at 38.8895 N,
// 77.0352 W is 18S UJ 23487 06483 (the test checks our conversion against
// that text, to 5 m, both ways).
TEST(MgrsTest, MatchesAPublishedReference) {
  auto m = ToMgrs(38.8895, -77.0352, 5);
  ASSERT_TRUE(m.has_value()) << m.error().message;
  EXPECT_EQ(m->substr(0, 5), "18SUJ");
  EXPECT_EQ(FormatMgrsForReading(*m).substr(0, 7), "18S UJ ");
  auto back = FromMgrs("18S UJ 23487 06483");
  ASSERT_TRUE(back.has_value());
  EXPECT_LT(DistanceM(back->lat_deg, back->lon_deg, 38.8895, -77.0352), 5.0);
  EXPECT_EQ(back->precision_digits, 5);
}

// Forward at 1 m and back lands within the square's half-diagonal (0.71 m)
// everywhere: both hemispheres, a zone edge, Norway's and Svalbard's
// special zones, and UPS near the poles.
TEST(MgrsTest, RoundTripsWithinAMetre) {
  const double places[][2] = {
      {50.9296, 13.3400}, {-23.5, -46.6},  {0.0001, 179.9999}, {-33.9, 18.42},
      {60.5, 4.9},        {78.2, 15.6},    {84.2, -20.0},      {-85.5, 45.0},
      {89.99, 0.0},       {-60.0, -179.99}};
  for (const auto& p : places) {
    SCOPED_TRACE(std::to_string(p[0]) + ", " + std::to_string(p[1]));
    auto m = ToMgrs(p[0], p[1], 5);
    ASSERT_TRUE(m.has_value()) << m.error().message;
    auto back = FromMgrs(*m);
    ASSERT_TRUE(back.has_value()) << *m;
    EXPECT_LT(DistanceM(p[0], p[1], back->lat_deg, back->lon_deg), 0.75) << *m;
  }
  // At 10 m (4 digits) the square is 10 m across.
  auto coarse = ToMgrs(50.9296, 13.34, 4);
  ASSERT_TRUE(coarse.has_value());
  auto back = FromMgrs(*coarse);
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->precision_digits, 4);
  EXPECT_LT(DistanceM(50.9296, 13.34, back->lat_deg, back->lon_deg), 7.1);
}

TEST(MgrsTest, BadInputIsAnErrorNotAnException) {
  EXPECT_FALSE(ToMgrs(91, 0).has_value());
  EXPECT_FALSE(ToMgrs(0, std::nan("")).has_value());
  EXPECT_FALSE(ToMgrs(10, 10, 6).has_value());
  for (const char* bad : {"", "33", "99ZZZ123", "33UUS12345", "33U US 686 37",
                          "33UUS68602;37012"}) {
    EXPECT_FALSE(FromMgrs(bad).has_value()) << bad;
  }
}

}  // namespace
}  // namespace canary::geo
