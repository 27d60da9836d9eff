#include "mapping/gas/sensor_health.h"

#include <gtest/gtest.h>

namespace canary::mapping {
namespace {

constexpr double kDay = 86400;

SensorRecordSummary Good(double now_s) {
  SensorRecordSummary s;
  s.has_calibration = true;
  s.calibrated_s = now_s - 30 * kDay;
  s.bumped_s = now_s - 3600;
  s.uptime_s = 600;
  return s;
}

TEST(SensorHealthTest, AGoodSensorHasNoFlagsAndItsDueDates) {
  const double now = 1.8e9;
  const SensorHealth h = EvaluateSensorHealth({}, Good(now), now);
  EXPECT_EQ(h.flags, 0u);
  EXPECT_DOUBLE_EQ(*h.calibration_due_s, now + 150 * kDay);
  EXPECT_DOUBLE_EQ(*h.bump_due_s, now + 23 * 3600);
  EXPECT_FALSE(h.bump_due_before_next_mission);
}

TEST(SensorHealthTest, EachReasonRaisesItsFlag) {
  const double now = 1.8e9;
  const SensorPolicy policy;
  auto flags = [&](auto change) {
    SensorRecordSummary s = Good(now);
    change(s);
    return EvaluateSensorHealth(policy, s, now).flags;
  };
  EXPECT_EQ(flags([](auto& s) { s.has_calibration = false; }), kNoCalibration);
  EXPECT_EQ(flags([&](auto& s) { s.calibrated_s = now - 181 * kDay; }),
            kCalibrationOverdue);
  EXPECT_EQ(flags([](auto& s) { s.calibrated_s.reset(); }),
            kCalibrationOverdue);
  EXPECT_EQ(flags([](auto& s) { s.calibration_passed = false; }),
            kCalibrationFailed);
  EXPECT_EQ(flags([&](auto& s) { s.bumped_s = now - 25 * 3600; }),
            kBumpOverdue);
  EXPECT_EQ(flags([](auto& s) { s.bumped_s.reset(); }), kBumpOverdue);
  EXPECT_EQ(flags([](auto& s) { s.bump_passed = false; }), kBumpFailed);
  EXPECT_EQ(flags([](auto& s) { s.uptime_s = 20; }), kWarmingUp);
  EXPECT_EQ(flags([](auto& s) { s.uptime_s.reset(); }), 0u);
  EXPECT_EQ(flags([](auto& s) { s.over_range = true; }), kOverRange);
  EXPECT_EQ(flags([](auto& s) { s.below_zero = true; }), kZeroDrift);
}

// Bump before each mission: the bump covers the mission after it, and
// is due again once that mission is over.
TEST(SensorHealthTest, ABumpCoversOneMission) {
  const double now = 1.8e9;
  SensorRecordSummary s = Good(now);
  s.missions_since_bump = 1;
  s.mission_active = true;
  SensorHealth h = EvaluateSensorHealth({}, s, now);
  EXPECT_EQ(h.flags, 0u);
  EXPECT_TRUE(h.bump_due_before_next_mission);
  s.mission_active = false;
  EXPECT_EQ(EvaluateSensorHealth({}, s, now).flags, kBumpOverdue);
  s.missions_since_bump = 2;
  s.mission_active = true;
  EXPECT_EQ(EvaluateSensorHealth({}, s, now).flags, kBumpOverdue);
  SensorPolicy interval_only;
  interval_only.bump_before_mission = false;
  EXPECT_EQ(EvaluateSensorHealth(interval_only, s, now).flags, 0u);
}

TEST(SensorHealthTest, FlagsRoundTripThroughTheirNames) {
  const uint32_t flags = kBumpFailed | kCalibrationOverdue | kZeroDrift;
  EXPECT_EQ(FormatSensorFlags(flags),
            "calibration_overdue|bump_failed|zero_drift");
  EXPECT_EQ(ParseSensorFlags(FormatSensorFlags(flags)), flags);
  EXPECT_EQ(ParseSensorFlags(""), 0u);
  EXPECT_EQ(ParseSensorFlags("bump_failed|nonsense"), kBumpFailed);
  EXPECT_EQ(FormatSensorFlags(0), "");
  EXPECT_EQ(kMissionBlockingFlags & (kOverRange | kZeroDrift), 0u);
}

// A commercial unit calibrated on the robot: no station calibration is
// expected, which the advisory flag says; its declared dates still count.
TEST(SensorHealthTest, ASensorCalibratedOnTheRobotIsTrustedButSaysSo) {
  const double now = 1.8e9;
  SensorRecordSummary s;
  s.calibrated_on_robot = true;
  s.bumped_s = now - 3600;
  SensorHealth h = EvaluateSensorHealth({}, s, now);
  EXPECT_EQ(h.flags, kCalibratedOnRobot);  // No date: not called overdue.
  EXPECT_TRUE(IsTrusted(h.flags));
  EXPECT_EQ(FormatSensorFlags(h.flags), "calibrated_on_robot");
  EXPECT_TRUE(FlagsTrusted(FormatSensorFlags(h.flags)));
  EXPECT_EQ(h.flags & kMissionBlockingFlags, 0u);
  s.calibrated_s = now - 200 * kDay;  // Declared, and past its interval.
  h = EvaluateSensorHealth({}, s, now);
  EXPECT_EQ(h.flags, kCalibratedOnRobot | kCalibrationOverdue);
  EXPECT_FALSE(IsTrusted(h.flags));
  EXPECT_FALSE(FlagsTrusted("calibrated_on_robot|calibration_overdue"));
  s.calibrated_s = now - 10 * kDay;
  s.bumped_s.reset();  // No bump known: still due, on the robot or not.
  EXPECT_EQ(EvaluateSensorHealth({}, s, now).flags,
            kCalibratedOnRobot | kBumpOverdue);
  // Without the declaration the same record is uncalibrated.
  s.calibrated_on_robot = false;
  s.calibrated_s.reset();
  s.bumped_s = now - 3600;
  EXPECT_EQ(EvaluateSensorHealth({}, s, now).flags,
            kNoCalibration | kCalibrationOverdue);
}

}  // namespace
}  // namespace canary::mapping
