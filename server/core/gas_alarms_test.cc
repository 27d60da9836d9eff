#include "server/core/gas_alarms.h"

#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "mapping/gas/sensor_health.h"
#include "server/core/testing/temp_store.h"

namespace canary::server {
namespace {

const geo::LocalFrame kFrame =
    geo::LocalFrame::Create({{50.9296, 13.3400, 400.0}, 0.3}).value();

// Readings of one robot through the alarm rules, on a real database.
class GasAlarmsTest : public ::testing::Test {
 protected:
  void SetUp() override { Restart(); }
  // A fresh book and rules on the same database, as after a restart.
  void Restart() {
    rules_.reset();
    book_ = std::make_unique<AlarmBook>(
        AlarmBookOptions{}, &db_.store(), &health_,
        AlarmBook::Hooks{nullptr, [this](const storage::AlarmRecord& a) {
                           rules_->StoredLate(a);
                         }});
    rules_ = std::make_unique<GasAlarms>(mapping::DefaultGasThresholds(),
                                         book_.get(), &db_.store(), &health_);
  }
  std::optional<Error> Read(const std::string& gas, double value,
                            const std::string& unit, double t_s,
                            std::string sensor = "mox") {
    JudgedReading r;
    r.robot = "ugv1";
    r.boot_id = "boot-1";
    r.seq = ++seq_;
    r.time = r.robot_time = r.received = FromUnixSeconds(1.8e9 + t_s);
    r.sensor_id = std::move(sensor);
    r.gas = gas;
    r.value = value;
    r.unit = unit;
    r.in_thresholds_unit = rules_->InThresholdsUnit(gas, value, unit);
    r.where = Pose3{t_s, 2, 0.5, 0};
    r.placed_by_gps = placed_by_gps_;
    r.sensor_flags = flags_;
    r.calibration_id = 7;
    return rules_->Judge(r, kFrame);
  }
  std::vector<storage::AlarmRecord> Rows() {
    auto rows = db_->ListAlarms(100, 0);
    EXPECT_TRUE(rows.has_value());
    return rows.value_or(std::vector<storage::AlarmRecord>{});
  }
  storage::AlarmRecord Row(int64_t id) {
    auto a = db_->FindAlarm(id);
    EXPECT_TRUE(a.has_value() && a->has_value()) << id;
    return a.has_value() && a->has_value() ? **a : storage::AlarmRecord{};
  }
  std::vector<std::string> Steps(int64_t id) {
    std::vector<std::string> out;
    if (auto events = db_->ListAlarmEvents(id)) {
      for (const auto& e : *events)
        out.push_back(std::string(storage::AlarmStepName(e.type)));
    }
    return out;
  }

  testing::TempStore db_;
  ManualClock clock_;
  StorageHealth health_{"station.db", &clock_};
  std::unique_ptr<AlarmBook> book_;
  std::unique_ptr<GasAlarms> rules_;
  uint64_t seq_ = 0;
  bool placed_by_gps_ = false;
  uint32_t flags_ = 0;
};

TEST_F(GasAlarmsTest, AnAlarmIsRaisedInTheReadingsUnitPlacedAndKeyed) {
  EXPECT_FALSE(Read("CH4", 5000, "ppm", 0).has_value());
  EXPECT_TRUE(Rows().empty());
  EXPECT_FALSE(Read("CH4", 12000, "ppm", 1).has_value());  // 1.2 %vol: A1.
  const auto rows = Rows();
  ASSERT_EQ(rows.size(), 1u);
  const auto& a = rows[0];
  EXPECT_EQ(a.level, "A1");
  EXPECT_EQ(a.condition, "level");
  EXPECT_DOUBLE_EQ(a.value, 12000);
  EXPECT_EQ(a.unit, "ppm");
  EXPECT_DOUBLE_EQ(a.threshold, 10000);
  EXPECT_EQ(a.seq, 2u);
  EXPECT_EQ(a.boot_id, "boot-1");
  EXPECT_DOUBLE_EQ(a.x_m, 1);
  const auto g = kFrame.ToGeodetic(1, 2, 0.5);
  EXPECT_NEAR(a.lat_deg, g.lat_deg, 1e-9);
  EXPECT_EQ(a.georef, "site_frame");
  EXPECT_FALSE(a.mgrs.empty());
  EXPECT_EQ(a.calibration_id, 7);
  EXPECT_EQ(Steps(a.id), std::vector<std::string>{"raised"});
  EXPECT_TRUE(rules_->HasChannel("ugv1", "mox", "CH4"));
  EXPECT_EQ(rules_->channels("ugv1"), 1u);
}

TEST_F(GasAlarmsTest, AnA1AlarmClearsItselfOnceTheGasHasGone) {
  Read("CH4", 1.2, "%vol", 0);
  Read("CH4", 1.4, "%vol", 1);  // A new peak.
  Read("CH4", 0.5, "%vol", 2);
  ASSERT_EQ(Rows().at(0).state,
            storage::AlarmState::kActive);  // Not gone for 5 s yet.
  Read("CH4", 0.5, "%vol", 8);
  const auto a = Rows().at(0);
  EXPECT_EQ(a.state, storage::AlarmState::kCleared);
  EXPECT_DOUBLE_EQ(a.peak_value, 1.4);
  EXPECT_DOUBLE_EQ(a.peak_x_m, 1);
  EXPECT_EQ(Steps(a.id), (std::vector<std::string>{"raised", "cleared"}));
  EXPECT_EQ(rules_->counters().cleared, 1u);
}

TEST_F(GasAlarmsTest, AnEscalatedAlarmIsLatchedUntilAcknowledged) {
  Read("CH4", 1.2, "%vol", 0);
  Read("CH4", 1.7, "%vol", 1);  // A2.
  Read("CH4", 0.5, "%vol", 2);
  Read("CH4", 0.5, "%vol", 9);
  auto a = Rows().at(0);
  EXPECT_EQ(a.level, "A2");
  EXPECT_DOUBLE_EQ(a.threshold, 1.5);
  EXPECT_EQ(a.state,
            storage::AlarmState::kActive);  // Gone, but nobody acknowledged it.
  EXPECT_EQ(Steps(a.id), (std::vector<std::string>{"raised", "escalated"}));
  a.acked_by = "alice";
  EXPECT_TRUE(rules_->Acknowledge(a, FromUnixSeconds(1.8e9 + 10)));
  EXPECT_EQ(a.state, storage::AlarmState::kCleared);
  EXPECT_EQ(rules_->counters().cleared, 1u);
  // As the station does: the acknowledgement and the clearing stored.
  book_->RecordStep(a, storage::AlarmStep::kAcknowledged, a.cleared,
                    a.peak_value, {}, "alice");
  // The stream knows it is over: the gas back raises a new alarm.
  Read("CH4", 1.2, "%vol", 11);
  EXPECT_EQ(Rows().size(), 2u);
}

TEST_F(GasAlarmsTest, AnAcknowledgedAlarmStillPresentStaysOpen) {
  Read("CH4", 1.7, "%vol", 0);
  auto a = Rows().at(0);
  a.acked_by = "alice";
  EXPECT_FALSE(rules_->Acknowledge(a, FromUnixSeconds(1.8e9 + 1)));
  EXPECT_EQ(a.state, storage::AlarmState::kActive);
  // One the station does not watch (its stream is gone: a restart) clears
  // at the operator's word.
  Restart();
  a = Rows().at(0);
  a.acked_by = "bob";
  EXPECT_TRUE(rules_->Acknowledge(a, FromUnixSeconds(1.8e9 + 2)));
}

TEST_F(GasAlarmsTest, UnitsThatDoNotConvertAreRefusedAndUnruledGasesIgnored) {
  const auto refused = Read("CH4", 3, "furlongs", 0);
  ASSERT_TRUE(refused.has_value());
  EXPECT_EQ(refused->code, "unit_mismatch");
  EXPECT_FALSE(Read("Xe", 1e6, "ppm", 1).has_value());
  EXPECT_TRUE(Rows().empty());
  EXPECT_EQ(rules_->channels("ugv1"), 0u);
}

TEST_F(GasAlarmsTest, AFixPlacedReadingKeepsTheFixAndFlagsAreKept) {
  placed_by_gps_ = true;
  flags_ = 1;  // Any flag: the sensor was not to be trusted.
  Read("H2S", 12, "ppm", 0);
  const auto a = Rows().at(0);
  EXPECT_EQ(a.georef, "robot_gps");
  EXPECT_EQ(a.sensor_flags, mapping::FormatSensorFlags(1));
  EXPECT_FALSE(a.sensor_flags.empty());
}

TEST_F(GasAlarmsTest, ARestartedStationCarriesOnTheOpenAlarm) {
  Read("CH4", 1.2, "%vol", 0);
  Restart();
  Read("CH4", 1.25, "%vol", 1);  // Raises in the new stream: goes on.
  Read("CH4", 1.8, "%vol", 2);
  const auto rows = Rows();
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].level, "A2");
  EXPECT_EQ(Steps(rows[0].id),
            (std::vector<std::string>{"raised", "escalated"}));
}

TEST_F(GasAlarmsTest, AReadingResentAfterARestartRaisesNothingTwice) {
  Read("CH4", 1.2, "%vol", 0);
  Read("CH4", 0.5, "%vol", 1);
  Read("CH4", 0.5, "%vol", 7);
  ASSERT_EQ(Rows().at(0).state, storage::AlarmState::kCleared);
  Restart();
  seq_ = 0;  // The robot resends from seq 1.
  Read("CH4", 1.2, "%vol", 0);
  EXPECT_EQ(Rows().size(), 1u);
  EXPECT_EQ(book_->counters().duplicates, 1u);
}

TEST_F(GasAlarmsTest, ARobotsWarningLivesByItsSensorsReadings) {
  storage::AlarmRecord w;
  w.source = "robot";
  w.robot = "ugv1";
  w.boot_id = "boot-1";
  w.seq = 100;
  w.sensor_id = "ec";
  w.gas = "H2S";
  w.value = 12;
  w.unit = "ppm";
  w.level = "A1";
  w.threshold = 10;
  w.peak_value = 12;
  const auto id = book_->Commit(w);
  ASSERT_TRUE(id && *id > 0);
  rules_->WatchWarning("ugv1", *id, "ec", "H2S", "ppm", "A1", 10, 12);
  Read("H2S", 15000, "ppb", 0, "ec");  // 15 ppm: a new peak.
  auto a = Row(*id);
  EXPECT_DOUBLE_EQ(a.peak_value, 15);
  EXPECT_EQ(a.state, storage::AlarmState::kActive);
  for (double t = 1; t < 40 && Row(*id).state == storage::AlarmState::kActive;
       t += 1) {
    Read("H2S", 1, "ppm", t, "ec");
  }
  a = Row(*id);
  EXPECT_EQ(a.state, storage::AlarmState::kCleared);
  EXPECT_EQ(Steps(a.id).back(), "cleared");
  // It is the station's H2S rule too: that raised (and cleared) its own.
  EXPECT_EQ(Rows().size(), 2u);
}

TEST_F(GasAlarmsTest, AnAlarmTheDatabaseRefusedGoesOnUnderItsIdOnceStored) {
  db_.Refuse("alarms");
  Read("CH4", 1.2, "%vol", 0);
  EXPECT_TRUE(Rows().empty());
  EXPECT_EQ(book_->unstored(), 1u);
  Read("CH4", 0.5, "%vol", 1);
  db_.Allow("alarms");
  book_->RetryUnstored();
  ASSERT_EQ(Rows().size(), 1u);
  Read("CH4", 1.45, "%vol", 2);  // Back up: a new peak of the same alarm.
  EXPECT_DOUBLE_EQ(Rows().at(0).peak_value, 1.45);
}

}  // namespace
}  // namespace canary::server
