// SensorRecords on a real station database: its own connection, as the
// station's, and a second one writing beside it, as canary-calibrate does.
#include "server/core/sensor_records.h"

#include <gtest/gtest.h>

#include <optional>

#include "server/core/testing/sensor_records.h"
#include "server/core/testing/temp_store.h"

namespace canary::server {
namespace {

constexpr double kRecordsT0 = 1.8e9;

class SensorRecordsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto station = storage::SensorStore::Open(db_.path());
    auto tool = storage::SensorStore::Open(db_.path());
    ASSERT_TRUE(station && tool);
    station_.emplace(std::move(*station));
    tool_.emplace(std::move(*tool));
    records_.emplace(&*station_, &sensors_, &health_);
  }
  std::optional<storage::CalibrationRecord> Calibration(
      const GasSensors& sensors) const {
    for (const auto& p : sensors.RobotSensors("ugv1", kRecordsT0)) {
      if (p.sensor_id == "co") return p.calibration;
    }
    return std::nullopt;
  }

  testing::TempStore db_;
  ManualClock clock_;
  StorageHealth health_{"station.db", &clock_};
  GasSensors sensors_;
  std::optional<storage::SensorStore> station_, tool_;
  std::optional<SensorRecords> records_;
};

TEST_F(SensorRecordsTest, RecordsAreReadWhenTheyChangedAndOnlyThen) {
  EXPECT_TRUE(records_->Reload());  // The first read, even of nothing.
  EXPECT_FALSE(Calibration(sensors_));
  EXPECT_FALSE(records_->Reload());
  EXPECT_EQ(records_->reloads(), 1u);

  // canary-calibrate writes beside the station.
  auto c = testing::LinearCoCalibration(FromUnixSeconds(kRecordsT0 - 3600));
  c.id = 0;
  ASSERT_TRUE(tool_->InsertCalibration(c));
  EXPECT_TRUE(records_->Reload());
  const auto known = Calibration(sensors_);
  ASSERT_TRUE(known);
  EXPECT_EQ(known->created_by, "maria");
  EXPECT_FALSE(records_->Reload());
  EXPECT_EQ(records_->reloads(), 2u);
}

// A mission's start is on record: a restarted station (new GasSensors, new
// SensorRecords) still knows the bump before it is used up.
TEST_F(SensorRecordsTest, MissionStartsOutliveARestart) {
  auto c = testing::LinearCoCalibration(FromUnixSeconds(kRecordsT0 - 7200));
  c.id = 0;
  ASSERT_TRUE(tool_->InsertCalibration(c));
  storage::SensorEventRecord bump;
  bump.robot = "ugv1";
  bump.sensor_id = "co";
  bump.type = "bump";
  bump.time = FromUnixSeconds(kRecordsT0 - 3600);
  bump.passed = true;
  bump.gas = "CO";
  bump.by = "maria";
  ASSERT_TRUE(tool_->InsertEvent(bump));
  ASSERT_TRUE(records_->Reload());
  records_->MissionStarted("ugv1", FromUnixSeconds(kRecordsT0 - 60));
  records_->MissionStarted("ugv1", FromUnixSeconds(kRecordsT0 - 30));
  auto starts = station_->RecentMissionStarts(10);
  ASSERT_TRUE(starts);
  EXPECT_EQ(starts->size(), 2u);

  GasSensors after_restart;
  SensorRecords reloaded(&*station_, &after_restart, &health_);
  EXPECT_TRUE(reloaded.Reload());
  const auto panels = after_restart.RobotSensors("ugv1", kRecordsT0);
  ASSERT_EQ(panels.size(), 1u);
  // Two missions since the bump: the next needs a new one.
  EXPECT_TRUE(panels[0].health.bump_due_before_next_mission);
  EXPECT_NE(panels[0].health.flags & mapping::kBumpOverdue, 0u);
  EXPECT_EQ(health_.view().errors, 0u);
}

}  // namespace
}  // namespace canary::server
