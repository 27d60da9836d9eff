#include "mapping/sensor/carmen_log.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>

namespace canary::mapping {
namespace {

std::string Flaser(int n, const std::string& range, const std::string& tail) {
  std::string s = "FLASER " + std::to_string(n);
  for (int i = 0; i < n; ++i) s += " " + range;
  return s + " " + tail;
}

TEST(CarmenLogTest, ParsesFlaserWithConventionalFieldOfView) {
  auto r = ParseCarmenLine(
      Flaser(361, "1.50",
             "576.5 0.1 -2.25 576.4 0.2 -2.2 1134864629.895182 b21 0.086295"));
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_TRUE(r->has_value());
  const auto& laser = std::get<CarmenLaser>(**r);
  ASSERT_EQ(laser.scan.ranges_m.size(), 361u);
  EXPECT_NEAR(laser.scan.angle_min_rad, -M_PI / 2, 1e-12);
  EXPECT_NEAR(laser.scan.angle_max_rad, M_PI / 2,
              1e-9);  // Odd count: both ends.
  EXPECT_NEAR(laser.scan.angle_increment_rad, M_PI / 360, 1e-12);
  EXPECT_FLOAT_EQ(laser.scan.ranges_m[0], 1.5f);
  EXPECT_DOUBLE_EQ(laser.laser_pose.x_m, 576.5);
  EXPECT_DOUBLE_EQ(laser.odometry_pose.yaw_rad, -2.2);
  EXPECT_DOUBLE_EQ(laser.logger_timestamp_s, 0.086295);

  auto even =
      ParseCarmenLine(Flaser(180, "2", "0 0 0 0 0 0 5.000000 x1smsm 5.000000"));
  ASSERT_TRUE(even.has_value());
  const auto& s = std::get<CarmenLaser>(**even).scan;
  EXPECT_NEAR(s.angle_increment_rad, M_PI / 180, 1e-12);  // 1 degree steps.
  EXPECT_NEAR(s.angle_max_rad, M_PI / 2 - M_PI / 180, 1e-9);
}

TEST(CarmenLogTest, MaxRangeReadingsAreNoReturn) {
  auto r = ParseCarmenLine(Flaser(3, "81.91", "0 0 0 0 0 0 1 h 1"));
  ASSERT_TRUE(r.has_value());
  const auto& scan = std::get<CarmenLaser>(**r).scan;
  EXPECT_TRUE(std::isinf(scan.ranges_m[0]));
  EXPECT_FALSE(scan.IsValidReturn(scan.ranges_m[0]));
}

TEST(CarmenLogTest, ParsesOdomAndRobotLaser) {
  auto odom =
      ParseCarmenLine("ODOM 1.5 -2.0 0.25 0.3 0.01 0 1134864629.9 host 12.5");
  ASSERT_TRUE(odom.has_value());
  const auto& o = std::get<CarmenOdometry>(**odom);
  EXPECT_DOUBLE_EQ(o.pose.y_m, -2.0);
  EXPECT_DOUBLE_EQ(o.logger_timestamp_s, 12.5);
  auto rl = ParseCarmenLine(
      "ROBOTLASER1 0 -1.5708 3.14159 0.0174533 81.9 0.01 0 3 1.0 2.0 81.9 0 "
      "0.1 0.2 0.3 0.0 0.1 0.3 0 0 0 0 0 1.0 host 7.25");
  ASSERT_TRUE(rl.has_value()) << rl.error().message;
  const auto& l = std::get<CarmenLaser>(**rl);
  EXPECT_EQ(l.scan.ranges_m.size(), 3u);
  EXPECT_DOUBLE_EQ(l.scan.angle_min_rad, -1.5708);
  EXPECT_TRUE(std::isinf(l.scan.ranges_m[2]));
  EXPECT_DOUBLE_EQ(l.laser_pose.x_m, 0.1);
  EXPECT_DOUBLE_EQ(l.logger_timestamp_s, 7.25);
}

TEST(CarmenLogTest, SkipsCommentsAndOtherRecords) {
  for (const char* line :
       {"", "   ", "# comment", "PARAM robot_width 0.5 host 0", "SYNC x"}) {
    auto r = ParseCarmenLine(line);
    ASSERT_TRUE(r.has_value()) << line;
    EXPECT_FALSE(r->has_value()) << line;
  }
}

TEST(CarmenLogTest, MalformedLinesAreErrorsNotCrashes) {
  EXPECT_FALSE(ParseCarmenLine("FLASER 3 1 2").has_value());  // Truncated.
  EXPECT_FALSE(
      ParseCarmenLine("FLASER 1000000000 1").has_value());  // Absurd count.
  EXPECT_FALSE(ParseCarmenLine("FLASER -4 1 2 3").has_value());
  EXPECT_FALSE(
      ParseCarmenLine(Flaser(2, "nan", "0 0 0 0 0 0 1 h 1")).has_value());
  EXPECT_FALSE(ParseCarmenLine("ODOM 1 2 x 0 0 0 1 h 1").has_value());
  const auto r = ParseCarmenLine("ODOM 1 2");
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, "bad_carmen_line");
  EXPECT_NE(r.error().message.find("truncated"), std::string::npos);
}

TEST(CarmenLogTest, ReadsTheWholeMitCsailLog) {
  const char* env = std::getenv("CANARY_SOURCE_DIR");
  const std::string src = env != nullptr ? env : CANARY_TEST_SOURCE_DIR;
  std::ifstream in(src +
                   "/../shared/datasets/slam/mit-csail/mit-csail.flaser.clf");
  if (!in) GTEST_SKIP() << "../shared/datasets is not next to the checkout";
  std::string line;
  int lasers = 0, errors = 0;
  double last_t = -1;
  bool monotonic = true;
  while (std::getline(in, line)) {
    auto r = ParseCarmenLine(line);
    if (!r) {
      ++errors;
      continue;
    }
    if (!r->has_value()) continue;
    const auto& l = std::get<CarmenLaser>(**r);
    EXPECT_EQ(l.scan.ranges_m.size(), 361u);
    monotonic = monotonic && l.logger_timestamp_s >= last_t;
    last_t = l.logger_timestamp_s;
    ++lasers;
  }
  EXPECT_EQ(errors, 0);
  EXPECT_EQ(lasers, 1988);  // As the dataset README counts.
  EXPECT_TRUE(monotonic);
  EXPECT_NEAR(last_t, 424.077, 0.01);
}

}  // namespace
}  // namespace canary::mapping
