// CoreServices as the station joins them, on a real database: a reading
// over its limit reaches the dashboards, the maps, the record and the alarm
// rules through one wiring; the database's refusals, of any service, are on
// one health; a held alarm stored late goes on with its lifecycle.
#include "server/core/core_services.h"

#include <gtest/gtest.h>

#include <memory>
#include <sstream>
#include <vector>

#include "mapping/features/feature_map.h"
#include "mapping/gas/gas_alarm_rules.h"
#include "server/core/testing/quiet_services.h"
#include "server/core/testing/recording_display.h"
#include "server/core/testing/temp_store.h"

namespace canary::server {
namespace {

constexpr double kCoreT0 = 1.8e9;

class CoreServicesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto store = storage::StationStore::Open(db_.path());
    ASSERT_TRUE(store.has_value()) << store.error().message;
    CoreOptions options;
    options.db_path = db_.path();
    options.thresholds = mapping::DefaultGasThresholds();
    CoreServices::Hooks hooks;
    hooks.slam_pose_at = [](const std::string&, double) {
      return std::optional<mapping::Pose2D>{};
    };
    hooks.later = [this](std::function<void()> work) {
      later_.push_back(std::move(work));
    };
    hooks.send_command = [this](const storage::CommandRecord& c) {
      sent_.push_back(c.id);
      return true;
    };
    hooks.command_changed = [this](const storage::CommandRecord& c) {
      // Shown before mission control hears of it.
      EXPECT_EQ(display_.commands.size(), changed_.size() + 1);
      changed_.push_back(c.id);
    };
    core_ = std::make_unique<CoreServices>(
        options, std::move(*store), testing::TestSiteFrame(), &clock_,
        &display_, &site3d_, &vision_, hooks);
    hooks_ = std::move(hooks);
  }

  GasReadingIn Methane(double percent_vol, uint64_t seq) {
    GasReadingIn in;
    in.from.robot = "ugv1";
    in.from.boot_id = "boot-1";
    in.from.seq = seq;
    in.from.robot_stamp = FromUnixSeconds(kCoreT0 + seq);
    in.from.station_time = FromUnixSeconds(kCoreT0 + seq);
    in.from.received = FromUnixSeconds(kCoreT0 + seq);
    in.reading =
        robot_link::GasReading{"mox", "CH4", percent_vol, "%vol", "mox"};
    in.placed.where = Pose3{4, 2, 0.3, 0};
    in.placed.how = "odometry";
    return in;
  }
  std::vector<storage::AlarmRecord> StoredAlarms() {
    auto rows = db_->ListAlarms(100, 0);
    EXPECT_TRUE(rows.has_value());
    return rows.value_or(std::vector<storage::AlarmRecord>{});
  }

  testing::TempStore db_;
  ManualClock clock_{FromUnixSeconds(kCoreT0)};
  // Another run's services on the same file, as a restarted station
  // makes them.
  std::unique_ptr<CoreServices> Restarted() {
    auto store = storage::StationStore::Open(db_.path());
    EXPECT_TRUE(store.has_value());
    CoreOptions options;
    options.db_path = db_.path();
    return std::make_unique<CoreServices>(
        options, std::move(*store), testing::TestSiteFrame(), &clock_,
        &display_, &site3d_, &vision_, hooks_);
  }

  testing::RecordingDisplay display_;
  Site3d site3d_;
  VisionWorker vision_;
  CoreServices::Hooks hooks_;
  std::unique_ptr<CoreServices> core_;
  RobotGasState robot_;
  std::vector<std::function<void()>> later_;
  std::vector<int64_t> sent_;
  std::vector<int64_t> changed_;
};

TEST_F(CoreServicesTest, AReadingOverItsLimitIsShownMappedRecordedAndRaised) {
  const auto out =
      core_->gas.Accept(Methane(1.8, 1), robot_, testing::TestSiteFrame());
  ASSERT_TRUE(out.shown);
  ASSERT_EQ(display_.gas.size(), 1u);
  EXPECT_EQ(display_.gas[0].gas, "CH4");
  ASSERT_EQ(site3d_.Scene().gas_readings.size(), 1u);  // And in 3D.
  EXPECT_EQ(site3d_.Scene().gas_readings[0].gas, "CH4");
  ASSERT_EQ(core_->gas_maps.List().size(), 1u);
  EXPECT_EQ(core_->gas_maps.List()[0].readings, 1u);
  // 1.8 %vol is over the 1.5 %vol A2 limit: raised, stored, shown.
  ASSERT_EQ(display_.alarms.size(), 1u);
  EXPECT_EQ(display_.alarms[0].how, "raised");
  EXPECT_TRUE(display_.alarms[0].stored);
  EXPECT_TRUE(display_.alarms[0].must_deliver);  // An alarm is never shed.
  const auto stored = StoredAlarms();
  ASSERT_EQ(stored.size(), 1u);
  EXPECT_EQ(stored[0].level, "A2");
  EXPECT_DOUBLE_EQ(stored[0].x_m, 4);
  EXPECT_FALSE(core_->health.view().failing);
}

TEST_F(CoreServicesTest, RefusalsOfEveryServiceAreOnOneHealth) {
  db_.Refuse("commands");
  auto c = core_->commands.Issue("ugv1", robot_link::Stop{}, "alice");
  ASSERT_FALSE(c.has_value());
  EXPECT_TRUE(sent_.empty());  // Not recorded: not sent either.
  EXPECT_TRUE(core_->health.view().failing);
  EXPECT_NE(core_->health.view().last_error.find("disk on fire"),
            std::string::npos);
  db_.Allow("commands");
  c = core_->commands.Issue("ugv1", robot_link::Stop{}, "alice");
  ASSERT_TRUE(c.has_value()) << c.error().message;
  EXPECT_EQ(sent_, std::vector<int64_t>{c->id});
  // Unanswered: it times out, shown first, then the hook.
  clock_.Advance(std::chrono::minutes(10));
  core_->commands.Expire([](const std::string&) { return true; });
  ASSERT_EQ(display_.commands.size(), 1u);
  EXPECT_EQ(display_.commands[0].state, CommandState::kTimeout);
  EXPECT_EQ(changed_, std::vector<int64_t>{c->id});

  db_.Refuse("alarms");
  core_->gas.Accept(Methane(2.0, 2), robot_, testing::TestSiteFrame());
  ASSERT_EQ(display_.alarms.size(), 1u);
  EXPECT_FALSE(display_.alarms[0].stored);  // Held: shown, flagged.
  EXPECT_TRUE(core_->health.view().failing);
  EXPECT_EQ(core_->health.view().errors, 2u);
}

TEST_F(CoreServicesTest, AHeldAlarmStoredLateGoesOnWithItsLifecycle) {
  db_.Refuse("alarms");
  core_->gas.Accept(Methane(1.2, 1), robot_, testing::TestSiteFrame());  // A1.
  ASSERT_EQ(display_.alarms.size(), 1u);
  EXPECT_FALSE(display_.alarms[0].stored);
  db_.Allow("alarms");
  core_->alarms.RetryUnstored();
  auto stored = StoredAlarms();
  ASSERT_EQ(stored.size(), 1u);
  EXPECT_EQ(stored[0].state, storage::AlarmState::kActive);
  // The rules follow it under its new id: the gas gone for 5 s, it clears.
  core_->gas.Accept(Methane(0.5, 2), robot_, testing::TestSiteFrame());
  core_->gas.Accept(Methane(0.5, 9), robot_, testing::TestSiteFrame());
  stored = StoredAlarms();
  ASSERT_EQ(stored.size(), 1u);
  EXPECT_EQ(stored[0].state, storage::AlarmState::kCleared);
}

TEST_F(CoreServicesTest, LoadOpensTheSensorRecordsAndEndsTheLastRunsCommands) {
  auto c = core_->commands.Issue("ugv1", robot_link::Stop{}, "alice");
  ASSERT_TRUE(c.has_value()) << c.error().message;
  EXPECT_FALSE(core_->sensor_store);  // Not before Load.
  EXPECT_FALSE(core_->ReloadSensorRecords());
  core_.reset();  // The station stops before the robot answers.

  auto next = Restarted();
  ASSERT_TRUE(next->Load());
  ASSERT_TRUE(next->sensor_store);
  EXPECT_EQ(next->sensor_record_reloads(), 1u);  // Read once at load.
  EXPECT_FALSE(next->ReloadSensorRecords());     // Unchanged since.
  auto stored = db_->ListCommands("ugv1", 10);
  ASSERT_TRUE(stored.has_value());
  ASSERT_EQ(stored->size(), 1u);
  EXPECT_EQ((*stored)[0].id, c->id);
  EXPECT_EQ((*stored)[0].state, CommandState::kTimeout);
  // A mission's start is on record now: the next run still knows it.
  next->MissionStarted("ugv1", clock_.Now());
  EXPECT_FALSE(next->health.view().failing);
  auto starts = next->sensor_store->RecentMissionStarts(10);
  ASSERT_TRUE(starts.has_value()) << starts.error().message;
  ASSERT_EQ(starts->size(), 1u);
  EXPECT_EQ((*starts)[0].first, "ugv1");
}

TEST_F(CoreServicesTest, TheFeatureMapIsSavedAndARefusedSaveIsOfferedAgain) {
  std::ostringstream empty;
  mapping::FeatureMap3D().Write(empty);
  ASSERT_TRUE(vision_.LoadMap(empty.str()));
  core_->SaveFeatureMap(true);  // Unchanged since loaded: nothing to save.
  auto saved = db_->LoadFeatureMap();
  ASSERT_TRUE(saved.has_value());
  EXPECT_FALSE(saved->has_value());

  vision_.MarkMapUnsaved();  // Changed, as far as saving goes.
  db_.Refuse("feature_map");
  core_->SaveFeatureMap(true);
  EXPECT_TRUE(core_->health.view().failing);
  db_.Allow("feature_map");
  core_->SaveFeatureMap(true);  // Offered again.
  saved = db_->LoadFeatureMap();
  ASSERT_TRUE(saved.has_value());
  ASSERT_TRUE(saved->has_value());
  EXPECT_EQ(**saved, empty.str());
  vision_.Stop();
}

}  // namespace
}  // namespace canary::server
