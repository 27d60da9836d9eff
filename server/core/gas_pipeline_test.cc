#include "server/core/gas_pipeline.h"

#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "mapping/gas/gas_alarm_rules.h"
#include "mapping/gas/sensor_health.h"
#include "server/core/testing/sensor_records.h"
#include "server/core/testing/temp_store.h"

namespace canary::server {
namespace {

constexpr double kT0 = 1.8e9;
const geo::LocalFrame kPipelineFrame =
    geo::LocalFrame::Create({{50.9296, 13.3400, 400.0}, 0.3}).value();

// Readings of one robot through the real services: sensors, maps, alarm
// rules and book, the recorder, on a real database.
class GasPipelineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto sensors = storage::SensorStore::Open(db_.path());
    ASSERT_TRUE(sensors.has_value()) << sensors.error().message;
    sensor_store_.emplace(std::move(*sensors));
    recorder_.set_readings_store(&*sensor_store_);
    // A calibrated CO cell, so that a raw signal can be converted.
    sensors_.SetRecords(
        {testing::LinearCoCalibration(FromUnixSeconds(kT0 - 86400))}, {}, {});
    pipeline_ = std::make_unique<GasPipeline>(
        GasPipelineOptions{}, &sensors_, &maps_, &rules_, &book_, &recorder_,
        GasPipeline::Hooks{[this](const GasShown& g) { shown_.push_back(g); },
                           [this](const std::string&, const std::string& gas,
                                  const std::string& unit, const Pose3& where,
                                  double value, double) {
                             in_3d_.push_back({gas, unit, where, value});
                           }});
  }

  GasReadingIn Reading(const std::string& gas, double value,
                       const std::string& unit, double t_s,
                       std::optional<Pose3> where, std::string how) {
    GasReadingIn in;
    in.from.robot = "ugv1";
    in.from.boot_id = "boot-1";
    in.from.seq = ++seq_;
    in.from.robot_stamp = FromUnixSeconds(kT0 + t_s);
    in.from.station_time =
        FromUnixSeconds(kT0 + t_s + 0.25);  // A clock offset.
    in.from.received = FromUnixSeconds(kT0 + t_s + 0.3);
    in.reading = robot_link::GasReading{"mox", gas, value, unit, "mox"};
    in.placed.where = where;
    in.placed.how = std::move(how);
    in.placed.tracked = in.placed.how == "robot_pose";
    return in;
  }
  std::vector<storage::GasReadingRecord> Stored() {
    recorder_.Flush();
    storage::GasReadingQuery q;
    q.limit = 1000;
    auto rows = sensor_store_->ListReadings(q);
    EXPECT_TRUE(rows.has_value());
    return rows.value_or(std::vector<storage::GasReadingRecord>{});
  }
  std::vector<storage::AlarmRecord> Alarms() {
    auto rows = db_->ListAlarms(100, 0);
    EXPECT_TRUE(rows.has_value());
    return rows.value_or(std::vector<storage::AlarmRecord>{});
  }
  std::optional<GasMapSummary> Map(const std::string& gas) {
    for (const auto& m : maps_.List()) {
      if (m.gas == gas) return m;
    }
    return std::nullopt;
  }

  struct In3d {
    std::string gas, unit;
    Pose3 where;
    double value;
  };
  testing::TempStore db_;
  ManualClock clock_;
  StorageHealth health_{"station.db", &clock_};
  std::optional<storage::SensorStore> sensor_store_;
  GasSensors sensors_;
  GasMaps maps_;
  AlarmBook book_{AlarmBookOptions{}, &db_.store(), &health_,
                  AlarmBook::Hooks{nullptr, nullptr}};
  GasAlarms rules_{mapping::DefaultGasThresholds(), &book_, &db_.store(),
                   &health_};
  ReadingsRecorder recorder_{ReadingsRecorderOptions{}, &db_.store(), &health_};
  std::unique_ptr<GasPipeline> pipeline_;
  RobotGasState robot_;
  std::vector<GasShown> shown_;
  std::vector<In3d> in_3d_;
  uint64_t seq_ = 0;
};

// A reading in ppm of a gas whose thresholds are in %vol: shown and stored
// in its own unit, mapped and judged in the thresholds' unit, converted
// once; its station time is the one the link worked out.
TEST_F(GasPipelineTest, AReadingIsShownStoredMappedAndJudgedOnce) {
  const auto out = pipeline_->Accept(
      Reading("CH4", 16000, "ppm", 0, Pose3{2, 3, 0.4, 0}, "odometry"), robot_,
      kPipelineFrame);
  ASSERT_TRUE(out.shown);
  EXPECT_FALSE(out.refused);
  ASSERT_EQ(shown_.size(), 1u);
  EXPECT_EQ(shown_[0].gas, "CH4");
  EXPECT_DOUBLE_EQ(shown_[0].value, 16000);
  EXPECT_EQ(shown_[0].unit, "ppm");
  EXPECT_EQ(shown_[0].placement, "odometry");
  EXPECT_EQ(shown_[0].stamp, FromUnixSeconds(kT0));
  // A plain value from a sensor the station has no record of: flagged.
  EXPECT_NE(shown_[0].flags.find("no_calibration"), std::string::npos);
  EXPECT_EQ(pipeline_->counters().flagged_readings, 1u);
  EXPECT_EQ(pipeline_->counters().placed_by_odometry, 1u);

  const auto map = Map("CH4");
  ASSERT_TRUE(map);
  EXPECT_EQ(map->unit, "%vol");
  EXPECT_EQ(map->readings, 1u);
  EXPECT_EQ(map->flagged_readings, 1u);
  ASSERT_EQ(in_3d_.size(), 1u);
  EXPECT_EQ(in_3d_[0].unit, "%vol");
  EXPECT_NEAR(in_3d_[0].value, 1.6, 1e-9);

  const auto stored = Stored();
  ASSERT_EQ(stored.size(), 1u);
  EXPECT_EQ(stored[0].unit, "ppm");
  EXPECT_DOUBLE_EQ(stored[0].value, 16000);
  EXPECT_EQ(stored[0].time, FromUnixSeconds(kT0 + 0.25));
  EXPECT_TRUE(stored[0].position_known);
  EXPECT_DOUBLE_EQ(stored[0].x_m, 2);

  // 1.6 %vol is over the 1.5 %vol alarm limit: raised where it was taken.
  const auto alarms = Alarms();
  ASSERT_EQ(alarms.size(), 1u);
  EXPECT_EQ(alarms[0].gas, "CH4");
  EXPECT_EQ(alarms[0].level, "A2");
  EXPECT_DOUBLE_EQ(alarms[0].x_m, 2);
  EXPECT_EQ(alarms[0].time, FromUnixSeconds(kT0 + 0.25));
}

// A raw signal the calibration cannot take is refused, and nothing of it
// is kept, shown or mapped; a calibrated one is converted.
TEST_F(GasPipelineTest, ARefusedConversionLeavesNoTrace) {
  auto in = Reading("CO", 0, "ppm", 0, Pose3{1, 1, 0.3, 0}, "odometry");
  in.reading.sensor_id = "co";
  in.reading.has_value = false;
  in.reading.raw = robot_link::RawGasSignal{1e6, "uA", 22.0, std::nullopt, 900};
  const auto refused = pipeline_->Accept(in, robot_, kPipelineFrame);
  EXPECT_FALSE(refused.shown);
  ASSERT_TRUE(refused.refused);
  EXPECT_EQ(refused.refused->code, "signal_out_of_range");
  EXPECT_TRUE(shown_.empty());
  EXPECT_TRUE(in_3d_.empty());
  EXPECT_FALSE(Map("CO"));
  EXPECT_TRUE(Stored().empty());
  EXPECT_TRUE(robot_.sensor_flags.empty());

  in.reading.raw =
      robot_link::RawGasSignal{0.4 + 0.07 * 12, "uA", 22.0, std::nullopt, 900};
  const auto accepted = pipeline_->Accept(in, robot_, kPipelineFrame);
  ASSERT_TRUE(accepted.shown);
  EXPECT_NEAR(accepted.shown->value, 12, 1e-9);
  EXPECT_EQ(accepted.shown->calibration_id, 7);
  EXPECT_EQ(robot_.sensor_flags.at("co").second, 7);
  const auto stored = Stored();
  ASSERT_EQ(stored.size(), 1u);
  ASSERT_TRUE(stored[0].raw_value);
  EXPECT_NEAR(*stored[0].raw_value, 0.4 + 0.07 * 12, 1e-12);
}

// A reading of unknown position keeps its value (stored, and it alarms)
// but stays out of the maps; one taken at height goes to the 3D map only.
TEST_F(GasPipelineTest, UnplacedReadingsAlarmButAreNotMapped) {
  const auto out =
      pipeline_->Accept(Reading("CH4", 2.0, "%vol", 0, std::nullopt, "unknown"),
                        robot_, kPipelineFrame);
  ASSERT_TRUE(out.shown);
  EXPECT_FALSE(shown_[0].where);
  EXPECT_FALSE(Map("CH4"));
  EXPECT_TRUE(in_3d_.empty());
  EXPECT_EQ(pipeline_->counters().unplaced, 1u);
  EXPECT_TRUE(robot_.warned_no_pose);
  const auto stored = Stored();
  ASSERT_EQ(stored.size(), 1u);
  EXPECT_FALSE(stored[0].position_known);
  EXPECT_EQ(stored[0].placement, "unknown");
  const auto alarms = Alarms();
  ASSERT_EQ(alarms.size(), 1u);
  EXPECT_FALSE(alarms[0].position_known);

  pipeline_->Accept(Reading("CH4", 0.2, "%vol", 1, Pose3{4, 4, 6.0, 0}, "gps"),
                    robot_, kPipelineFrame);
  EXPECT_EQ(pipeline_->counters().placed_by_gps, 1u);
  EXPECT_EQ(pipeline_->counters().at_height, 1u);
  EXPECT_EQ(in_3d_.size(), 1u);
  EXPECT_FALSE(Map("CH4"));
}

// A reading whose unit the thresholds cannot take is kept and mapped in its
// own unit, and the robot is told it was not judged.
TEST_F(GasPipelineTest, AUnitTheThresholdsCannotTakeIsKeptButNotJudged) {
  const auto out = pipeline_->Accept(
      Reading("CH4", 3, "mg/m3", 0, Pose3{1, 1, 0.3, 0}, "odometry"), robot_,
      kPipelineFrame);
  ASSERT_TRUE(out.shown);
  ASSERT_TRUE(out.refused);
  EXPECT_EQ(out.refused->code, "unit_mismatch");
  EXPECT_EQ(Stored().size(), 1u);
  EXPECT_TRUE(Alarms().empty());
}

// SLAM moves the readings the robot's pose placed, from a minute before the
// change on; a strict one only where the trajectory has nodes close by.
TEST_F(GasPipelineTest, ReadingsPlacedByThePoseMoveWithTheTrajectory) {
  for (int i = 0; i < 4; ++i) {
    auto in = Reading("CO2", 800, "ppm", 100.0 * i, Pose3{1.0 * i, 0, 0.3, 0},
                      "robot_pose");
    in.placed.strict = i == 3;
    pipeline_->Accept(in, robot_, kPipelineFrame);
  }
  // Not placed by its pose: never moved.
  pipeline_->Accept(
      Reading("CO2", 800, "ppm", 250, Pose3{9, 0, 0.3, 0}, "odometry"), robot_,
      kPipelineFrame);
  ASSERT_EQ(robot_.placed.size(), 4u);
  std::vector<std::pair<double, double>> asked;
  pipeline_->MoveAlongTrajectory(
      robot_, kT0 + 200, [&](double t_s, double max_gap_s) {
        asked.push_back({t_s - kT0, max_gap_s});
        if (max_gap_s < 10) return std::optional<mapping::Pose2D>{};
        return std::optional<mapping::Pose2D>(
            mapping::Pose2D{(t_s - kT0) / 100, 5, 0});
      });
  // The readings at 200 s and 300 s (not those at 0 and 100 s).
  ASSERT_EQ(asked.size(), 2u);
  EXPECT_DOUBLE_EQ(asked[0].first, 200);
  EXPECT_DOUBLE_EQ(asked[1].first, 300);
  EXPECT_DOUBLE_EQ(asked[1].second, GasPipelineOptions{}.strict_max_gap_s);
  EXPECT_EQ(pipeline_->counters().readings_moved, 1u);
  const auto map = Map("CO2");
  ASSERT_TRUE(map);
  EXPECT_DOUBLE_EQ(map->max_y_m, 5);

  robot_.Forget();
  EXPECT_TRUE(robot_.placed.empty());
}

// A robot's own warning: stored once, at its corrected pose when the
// station knows the correction, with the robot's GPS position when it sent
// one.
TEST_F(GasPipelineTest, AWarningIsStoredOnceWhereTheRobotWas) {
  WarningIn in;
  in.from.robot = "ugv1";
  in.from.boot_id = "boot-1";
  in.from.seq = 40;
  in.from.robot_stamp = FromUnixSeconds(kT0);
  in.from.station_time = FromUnixSeconds(kT0 + 0.5);
  in.from.received = FromUnixSeconds(kT0 + 0.6);
  in.warning.sensor_id = "mox";
  in.warning.gas = "CH4";
  in.warning.value = 2.0;
  in.warning.unit = "%vol";
  in.warning.level = "A2";
  in.warning.threshold = 1.5;
  in.warning.x_m = 7;
  in.warning.y_m = 8;
  in.corrected_pose = Pose3{1, 2, 0.5, 0};
  const auto id = pipeline_->AcceptWarning(in, kPipelineFrame);
  ASSERT_TRUE(id);
  EXPECT_GT(*id, 0);
  EXPECT_EQ(pipeline_->counters().warnings_placed_by_robot_pose, 1u);
  EXPECT_FALSE(pipeline_->AcceptWarning(in, kPipelineFrame));  // A resend.

  in.from.seq = 41;
  in.corrected_pose.reset();
  in.warning.lat_deg = 50.93;
  in.warning.lon_deg = 13.34;
  ASSERT_TRUE(pipeline_->AcceptWarning(in, kPipelineFrame));
  const auto alarms = Alarms();
  ASSERT_EQ(alarms.size(), 2u);
  for (const auto& a : alarms) {
    EXPECT_EQ(a.source, "robot");
    EXPECT_EQ(a.time, FromUnixSeconds(kT0 + 0.5));
    if (a.seq == 40) {
      EXPECT_DOUBLE_EQ(a.x_m, 1);
      EXPECT_NE(a.georef, "robot_gps");
    } else {
      EXPECT_DOUBLE_EQ(a.x_m, 7);
      EXPECT_EQ(a.georef, "robot_gps");
      EXPECT_DOUBLE_EQ(a.lat_deg, 50.93);
    }
  }
}

}  // namespace
}  // namespace canary::server
