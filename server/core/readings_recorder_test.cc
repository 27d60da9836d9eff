#include "server/core/readings_recorder.h"

#include <gtest/gtest.h>

#include "server/core/testing/temp_store.h"

namespace canary::server {
namespace {

class ReadingsRecorderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // The sensor records on the station's own file, as the station has it.
    auto sensors = storage::SensorStore::Open(db_.path());
    ASSERT_TRUE(sensors.has_value()) << sensors.error().message;
    sensors_.emplace(std::move(*sensors));
    Make({});
  }
  void Make(ReadingsRecorderOptions options) {
    recorder_.emplace(options, &db_.store(), &health_);
  }
  storage::GasReadingRecord Reading(uint64_t seq) {
    storage::GasReadingRecord r;
    r.robot = "ugv1";
    r.boot_id = "boot-1";
    r.seq = seq;
    r.sensor_id = "mox";
    r.gas = "CH4";
    r.time = r.received = clock_.Now();
    r.value = 0.1 * static_cast<double>(seq);
    r.unit = "%vol";
    r.placement = "odometry";
    return r;
  }
  storage::OdometryCorrectionRecord Correction(double t_s) {
    return {"ugv1", "boot-1", FromUnixSeconds(1.8e9 + t_s), t_s, 0, 0.01};
  }
  std::size_t StoredReadings() {
    storage::GasReadingQuery q;
    q.limit = 100000;
    auto rows = sensors_->ListReadings(q);
    EXPECT_TRUE(rows.has_value());
    return rows ? rows->size() : 0;
  }
  std::size_t StoredCorrections() {
    auto rows = db_->LoadOdometryCorrections("ugv1", "boot-1", 100000);
    EXPECT_TRUE(rows.has_value());
    return rows ? rows->size() : 0;
  }

  testing::TempStore db_;
  ManualClock clock_;
  StorageHealth health_{"station.db", &clock_};
  std::optional<storage::SensorStore> sensors_;
  std::optional<ReadingsRecorder> recorder_;
};

TEST_F(ReadingsRecorderTest, ReadingsWaitForTheirDatabaseThenGoInOneFlush) {
  for (uint64_t seq = 1; seq <= 5; ++seq) recorder_->AddReading(Reading(seq));
  recorder_->AddCorrection(Correction(1));
  recorder_->Flush();  // No sensor records yet: the corrections go alone.
  EXPECT_EQ(recorder_->pending_readings(), 5u);
  EXPECT_EQ(StoredCorrections(), 1u);
  recorder_->set_readings_store(&*sensors_);
  recorder_->Flush();
  EXPECT_EQ(recorder_->pending_readings(), 0u);
  EXPECT_EQ(StoredReadings(), 5u);
  EXPECT_EQ(recorder_->counters().readings_stored, 5u);
  EXPECT_EQ(recorder_->counters().corrections_stored, 1u);
  EXPECT_FALSE(health_.view().failing);
}

TEST_F(ReadingsRecorderTest, ARefusedBatchIsKeptForTheNextFlush) {
  recorder_->set_readings_store(&*sensors_);
  db_.Refuse("gas_readings");
  db_.Refuse("odometry_corrections");
  recorder_->AddReading(Reading(1));
  recorder_->AddReading(Reading(2));
  recorder_->AddCorrection(Correction(1));
  recorder_->Flush();
  EXPECT_EQ(recorder_->pending_readings(), 2u);
  EXPECT_EQ(recorder_->pending_corrections(), 1u);
  EXPECT_EQ(recorder_->counters().reading_batches_failed, 1u);
  EXPECT_EQ(recorder_->counters().correction_batches_failed, 1u);
  EXPECT_TRUE(health_.view().failing);
  EXPECT_EQ(StoredReadings(), 0u);
  db_.Allow("gas_readings");
  db_.Allow("odometry_corrections");
  recorder_->AddReading(Reading(3));
  recorder_->Flush();
  EXPECT_EQ(StoredReadings(), 3u);
  EXPECT_EQ(StoredCorrections(), 1u);
  EXPECT_EQ(recorder_->pending_readings(), 0u);
  EXPECT_EQ(recorder_->pending_corrections(), 0u);
}

TEST_F(ReadingsRecorderTest, ADatabaseThatCannotKeepUpLosesTheOldestCounted) {
  Make({/*max_pending_readings=*/3, /*max_pending_corrections=*/2});
  recorder_->set_readings_store(&*sensors_);
  for (uint64_t seq = 1; seq <= 5; ++seq) recorder_->AddReading(Reading(seq));
  for (int t = 1; t <= 4; ++t) recorder_->AddCorrection(Correction(t));
  EXPECT_EQ(recorder_->counters().readings_dropped, 2u);
  EXPECT_EQ(recorder_->counters().corrections_dropped, 2u);
  recorder_->Flush();
  storage::GasReadingQuery q;
  auto rows = sensors_->ListReadings(q);
  ASSERT_TRUE(rows.has_value());
  ASSERT_EQ(rows->size(), 3u);
  EXPECT_EQ(rows->front().seq, 3u);  // The newest three were kept.
  EXPECT_EQ(StoredCorrections(), 2u);
}

}  // namespace
}  // namespace canary::server
