#include "server/core/gas_sensors.h"

#include <gtest/gtest.h>

#include <limits>

#include "server/core/testing/sensor_records.h"

namespace canary::server {
namespace {

constexpr double kNow = 1.8e9;

storage::CalibrationRecord CoCalibration() {
  return testing::LinearCoCalibration(FromUnixSeconds(kNow - 10 * 86400));
}

storage::SensorEventRecord Event(const std::string& sensor,
                                 const std::string& type, bool passed,
                                 double t_s) {
  storage::SensorEventRecord e;
  e.robot = "ugv1";
  e.sensor_id = sensor;
  e.type = type;
  e.passed = passed;
  e.time = FromUnixSeconds(t_s);
  e.gas = "CO";
  e.applied_concentration = 100;
  e.response = passed ? 97 : 55;
  return e;
}

robot_link::GasReading Raw(double ua, double uptime_s = 900) {
  robot_link::GasReading r{"co", "CO", 0, "ppm", "electrochemical"};
  r.has_value = false;
  r.raw = robot_link::RawGasSignal{ua, "uA", 22.0, std::nullopt, uptime_s};
  return r;
}

class GasSensorsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    sensors_.SetRecords({CoCalibration()},
                        {Event("co", "bump", true, kNow - 3600)},
                        {Event("co", "calibration", true, kNow - 10 * 86400)});
  }
  GasSensors sensors_;
};

TEST_F(GasSensorsTest, ARawSignalBecomesAConcentrationThroughItsCalibration) {
  const auto r = sensors_.Accept("ugv1", Raw(0.4 + 0.07 * 35), kNow);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_NEAR(r->value, 35, 1e-9);
  EXPECT_EQ(r->unit, "ppm");
  EXPECT_EQ(r->calibration_id, 7);
  EXPECT_EQ(r->flags, 0u);
  // Over the sensor's 500 ppm range: kept, flagged.
  const auto over = sensors_.Accept("ugv1", Raw(0.4 + 0.07 * 800), kNow + 1);
  ASSERT_TRUE(over);
  EXPECT_EQ(over->flags, mapping::kOverRange);
  // Warming up.
  const auto cold = sensors_.Accept("ugv1", Raw(0.5, 20), kNow + 2);
  EXPECT_EQ(cold->flags, mapping::kWarmingUp);
}

TEST_F(GasSensorsTest, BadSignalsAreRefused) {
  EXPECT_EQ(sensors_.Accept("ugv1", Raw(150), kNow).error().code,
            "signal_out_of_range");
  auto volts = Raw(3);
  volts.raw->unit = "mV";
  EXPECT_EQ(sensors_.Accept("ugv1", volts, kNow).error().code,
            "signal_unit_mismatch");
  auto other = Raw(3);
  other.sensor_id = "h2s";
  other.gas = "H2S";
  EXPECT_EQ(sensors_.Accept("ugv1", other, kNow).error().code,
            "uncalibrated_signal");
  // An open-ended signal range: a huge signal converts to more than any
  // gas reads, and is refused rather than mapped.
  storage::CalibrationRecord open = CoCalibration();
  open.model.signal_max = std::numeric_limits<double>::infinity();
  GasSensors unbounded;
  unbounded.SetRecords({open}, {}, {});
  EXPECT_EQ(unbounded.Accept("ugv1", Raw(1e9), kNow).error().code,
            "signal_out_of_range");
  auto wrong_gas = Raw(3);
  wrong_gas.gas = "H2S";
  EXPECT_EQ(sensors_.Accept("ugv1", wrong_gas, kNow).error().code,
            "calibration_gas_mismatch");
  // A refused reading leaves no trace on the panel.
  EXPECT_FALSE(sensors_.RobotSensors("ugv1", kNow)[0].latest);
}

// The CO cell's calibration says it reads 0.2 ppm per ppm of H2: with the
// robot's H2 sensor reading 100 ppm, 20 ppm of the CO reading is H2.
TEST_F(GasSensorsTest, CrossSensitivityIsTakenOut) {
  robot_link::GasReading h2{"h2", "H2", 100, "ppm", "electrochemical"};
  ASSERT_TRUE(sensors_.Accept("ugv1", h2, kNow));
  const auto co = sensors_.Accept("ugv1", Raw(0.4 + 0.07 * 45), kNow + 2);
  ASSERT_TRUE(co);
  EXPECT_NEAR(co->apparent, 45, 1e-9);
  EXPECT_NEAR(co->value, 25, 1e-9);
  // An H2 reading older than 10 s is not used.
  const auto later = sensors_.Accept("ugv1", Raw(0.4 + 0.07 * 45), kNow + 30);
  EXPECT_NEAR(later->value, 45, 1e-9);

  // A new calibration with another factor: the next reading is corrected
  // with it (the robot's matrix is rebuilt after the records change).
  storage::CalibrationRecord again = CoCalibration();
  again.id = 8;
  again.cross_sensitivity = {{"H2", 0.1}};
  sensors_.SetRecords({again}, {}, {});
  ASSERT_TRUE(sensors_.Accept("ugv1", h2, kNow + 40));
  const auto recal = sensors_.Accept("ugv1", Raw(0.4 + 0.07 * 45), kNow + 41);
  ASSERT_TRUE(recal);
  EXPECT_EQ(recal->calibration_id, 8);
  EXPECT_NEAR(recal->value, 35, 1e-9);
  // No factor left: nothing is taken out.
  again.cross_sensitivity.clear();
  sensors_.SetRecords({again}, {}, {});
  EXPECT_NEAR(sensors_.Accept("ugv1", Raw(0.4 + 0.07 * 45), kNow + 42)->value,
              45, 1e-9);
}

TEST_F(GasSensorsTest, AFailedBumpAndMissionsSinceABumpFlagTheSensor) {
  sensors_.SetRecords({CoCalibration()},
                      {Event("co", "bump", false, kNow - 600)},
                      {Event("co", "calibration", true, kNow - 10 * 86400)});
  auto r = sensors_.Accept("ugv1", Raw(1), kNow);
  EXPECT_EQ(r->flags, mapping::kBumpFailed);
  sensors_.SetRecords({CoCalibration()},
                      {Event("co", "bump", true, kNow - 600)},
                      {Event("co", "calibration", true, kNow - 10 * 86400)});
  sensors_.MissionStarted("ugv1", kNow - 300);
  EXPECT_EQ(sensors_.Flags("ugv1", "co", kNow), 0u);  // This mission's bump.
  sensors_.MissionEnded("ugv1");
  EXPECT_EQ(sensors_.Flags("ugv1", "co", kNow), mapping::kBumpOverdue);
  EXPECT_TRUE(sensors_.MissionBlockers("ugv1", kNow).empty());  // Not set.

  GasSensorOptions strict;
  strict.refuse_mission_when_flagged = true;
  GasSensors refusing(strict);
  refusing.SetRecords({CoCalibration()},
                      {Event("co", "bump", true, kNow - 600)},
                      {Event("co", "calibration", true, kNow - 10 * 86400)});
  EXPECT_TRUE(refusing.MissionBlockers("ugv1", kNow).empty());
  refusing.MissionStarted("ugv1", kNow - 300);
  refusing.MissionEnded("ugv1");
  const auto blockers = refusing.MissionBlockers("ugv1", kNow);
  ASSERT_EQ(blockers.size(), 1u);
  EXPECT_EQ(blockers[0], "co (CO): bump_overdue");
}

// A restarted station reads the mission starts back from the database:
// the bump before a mission that has run is still used up.
TEST_F(GasSensorsTest, MissionStartsOnRecordUseUpTheBump) {
  sensors_.SetRecords({CoCalibration()},
                      {Event("co", "bump", true, kNow - 600)},
                      {Event("co", "calibration", true, kNow - 10 * 86400)});
  EXPECT_EQ(sensors_.Flags("ugv1", "co", kNow), 0u);
  // Before the bump: it does not count. Another robot's: neither.
  sensors_.AddMissionStarts({{"ugv1", kNow - 900}, {"ugv2", kNow - 300}});
  EXPECT_EQ(sensors_.Flags("ugv1", "co", kNow), 0u);
  sensors_.AddMissionStarts({{"ugv1", kNow - 300}});
  EXPECT_EQ(sensors_.Flags("ugv1", "co", kNow), mapping::kBumpOverdue);

  // The start this station remembers and the same one read back (rounded
  // to nanoseconds) are one mission: while it runs, the bump covers it.
  GasSensors fresh;
  fresh.SetRecords({CoCalibration()}, {Event("co", "bump", true, kNow - 600)},
                   {Event("co", "calibration", true, kNow - 10 * 86400)});
  fresh.MissionStarted("ugv1", kNow - 300.123456789);
  fresh.AddMissionStarts({{"ugv1", kNow - 300.1234568}});
  EXPECT_EQ(fresh.Flags("ugv1", "co", kNow), 0u);
  fresh.AddMissionStarts({{"ugv1", kNow - 100}});  // A second mission.
  EXPECT_EQ(fresh.Flags("ugv1", "co", kNow), mapping::kBumpOverdue);
}

TEST_F(GasSensorsTest, TheRobotPanelShowsCalibrationBumpAndDueDates) {
  ASSERT_TRUE(sensors_.Accept("ugv1", Raw(0.4 + 0.07 * 12), kNow));
  const auto panel = sensors_.RobotSensors("ugv1", kNow);
  ASSERT_EQ(panel.size(), 1u);
  const SensorPanel& co = panel[0];
  EXPECT_EQ(co.sensor_id, "co");
  EXPECT_TRUE(mapping::IsTrusted(co.health.flags));  // "ok"
  ASSERT_TRUE(co.calibration);
  EXPECT_EQ(co.calibration->version, 2);
  EXPECT_EQ(co.calibration->model.kind, mapping::CalibrationKind::kLinear);
  EXPECT_EQ(co.calibration->created_by, "maria");
  ASSERT_TRUE(co.last_bump);
  EXPECT_TRUE(co.last_bump->passed);
  ASSERT_TRUE(co.health.calibration_due_s);
  EXPECT_NEAR(*co.health.calibration_due_s, kNow + 170 * 86400, 1e-3);
  ASSERT_TRUE(co.latest);
  EXPECT_NEAR(co.latest->value, 12, 1e-3);
  ASSERT_TRUE(co.latest->raw);
  EXPECT_EQ(co.latest->raw->unit, "uA");
  // A robot's own value from a sensor the station knows nothing of.
  robot_link::GasReading ch4{"ch4", "CH4", 0.4, "%vol", "catalytic"};
  const auto r = sensors_.Accept("ugv1", ch4, kNow);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->flags, mapping::kNoCalibration | mapping::kCalibrationOverdue |
                          mapping::kBumpOverdue);
  EXPECT_FALSE(
      mapping::IsTrusted(sensors_.RobotSensors("ugv1", kNow)[0].health.flags));
}

// A commercial unit that calibrates itself and says so in its hello: its
// readings are the robot's own values, marked calibrated_on_robot, and
// trusted; its declared dates count; without the declaration the same
// readings are flagged no_calibration.
TEST(GasSensorsOnboardTest, ADeclaredOnboardCalibrationIsTrustedButSaysSo) {
  GasSensors sensors;
  robot_link::SensorInfo h2s{"h2s", "gas", "H2S", "ppm", "electrochemical"};
  h2s.onboard_calibration =
      robot_link::OnboardCalibration{kNow - 10 * 86400, kNow - 3600, true};
  robot_link::SensorInfo ch4{"ch4", "gas", "CH4", "%LEL", "catalytic"};
  robot_link::SensorInfo laser{"laser0", "laser", "", "", ""};
  laser.onboard_calibration = robot_link::OnboardCalibration{};  // Ignored.
  sensors.DeclareSensors("vendor1", {h2s, ch4, laser});
  const auto declared =
      sensors.Accept("vendor1", {"h2s", "H2S", 3.5, "ppm", ""}, kNow);
  ASSERT_TRUE(declared) << declared.error().message;
  EXPECT_EQ(declared->flags, mapping::kCalibratedOnRobot);
  EXPECT_TRUE(mapping::IsTrusted(declared->flags));
  EXPECT_EQ(declared->calibration_id, 0);  // The robot's value.
  EXPECT_NEAR(declared->value, 3.5, 1e-12);
  const auto plain =
      sensors.Accept("vendor1", {"ch4", "CH4", 2, "%LEL", ""}, kNow);
  ASSERT_TRUE(plain);
  EXPECT_TRUE(plain->flags & mapping::kNoCalibration);
  EXPECT_TRUE(plain->flags & mapping::kBumpOverdue);
  EXPECT_FALSE(mapping::IsTrusted(plain->flags));
  // The declared dates show, and a station-recorded bump that is newer
  // wins over the robot's: here one that failed.
  bool seen = false;
  for (const SensorPanel& p : sensors.RobotSensors("vendor1", kNow)) {
    if (p.sensor_id != "h2s") continue;
    seen = true;
    EXPECT_TRUE(mapping::IsTrusted(p.health.flags));
    EXPECT_TRUE(p.onboard);
    EXPECT_EQ(p.health.flags, mapping::kCalibratedOnRobot);
  }
  EXPECT_TRUE(seen);
  storage::SensorEventRecord bump;
  bump.robot = "vendor1";
  bump.sensor_id = "h2s";
  bump.type = "bump";
  bump.passed = false;
  bump.time = FromUnixSeconds(kNow - 60);
  sensors.SetRecords({}, {bump}, {});
  EXPECT_EQ(sensors.Flags("vendor1", "h2s", kNow),
            mapping::kCalibratedOnRobot | mapping::kBumpFailed);
  // Declared overdue: as overdue as any other calibration.
  h2s.onboard_calibration->calibrated_at_s = kNow - 400 * 86400;
  sensors.SetRecords({}, {}, {});
  sensors.DeclareSensors("vendor1", {h2s});
  EXPECT_EQ(sensors.Flags("vendor1", "h2s", kNow),
            mapping::kCalibratedOnRobot | mapping::kCalibrationOverdue);
  // A later hello without the declaration takes it back.
  sensors.DeclareSensors("vendor1", {ch4});
  EXPECT_TRUE(sensors.Flags("vendor1", "h2s", kNow) & mapping::kNoCalibration);
}

}  // namespace
}  // namespace canary::server
