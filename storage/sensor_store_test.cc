#include "storage/sensor_store.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "storage/station_store.h"

namespace canary::storage {
namespace {

class SensorStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    dir_ = std::filesystem::temp_directory_path() /
           ("canary-sensors-" + std::to_string(rd()));
    std::filesystem::create_directories(dir_);
    path_ = (dir_ / "station.db").string();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  static CalibrationRecord CoCalibration(double sensitivity) {
    CalibrationRecord r;
    r.robot = "ugv1";
    r.sensor_id = "co";
    r.gas = "CO";
    r.model.kind = mapping::CalibrationKind::kLinear;
    r.model.signal_unit = "uA";
    r.model.zero_signal = 0.4;
    r.model.sensitivity = sensitivity;
    r.model.signal_min = -5;
    r.model.range_max = 1000;
    r.cross_sensitivity = {{"H2", 0.2}, {"H2S", 0.3}};
    r.created_by = "maria";
    r.created = FromUnixSeconds(1.8e9);
    r.reference_gas = "CO 100 ppm in air";
    r.reference_concentration = 100;
    r.fit_rms = 0.8;
    r.fit_points = 30;
    r.t90_s = 27.5;
    return r;
  }

  static GasReadingRecord Reading(uint64_t seq, double raw_ua) {
    GasReadingRecord r;
    r.robot = "ugv1";
    r.boot_id = "boot-a";
    r.seq = seq;
    r.sensor_id = "co";
    r.gas = "CO";
    r.time = FromUnixSeconds(1.8e9 + static_cast<double>(seq));
    r.received = r.time;
    r.x_m = static_cast<double>(seq);
    r.value = (raw_ua - 0.4) / 0.07;
    r.unit = "ppm";
    r.raw_value = raw_ua;
    r.raw_unit = "uA";
    r.temperature_c = 21.5;
    r.calibration_id = 1;
    return r;
  }

  std::filesystem::path dir_;
  std::string path_;
};

TEST_F(SensorStoreTest, CalibrationsAreVersionedRecords) {
  auto store = SensorStore::Open(path_);
  ASSERT_TRUE(store) << store.error().message;
  EXPECT_FALSE(*store->ActiveCalibration("ugv1", "co"));
  const auto first = store->InsertCalibration(CoCalibration(0.07));
  ASSERT_TRUE(first) << first.error().message;
  EXPECT_EQ(first->version, 1);
  const auto second = store->InsertCalibration(CoCalibration(0.065));
  ASSERT_TRUE(second);
  EXPECT_EQ(second->version, 2);

  auto reopened = SensorStore::Open(path_);
  const auto active = reopened->ActiveCalibration("ugv1", "co");
  ASSERT_TRUE(active && *active);
  const CalibrationRecord& r = **active;
  EXPECT_EQ(r.id, second->id);
  EXPECT_EQ(r.version, 2);
  EXPECT_DOUBLE_EQ(r.model.sensitivity, 0.065);
  EXPECT_DOUBLE_EQ(r.model.zero_signal, 0.4);
  EXPECT_DOUBLE_EQ(r.model.signal_min, -5);
  EXPECT_TRUE(std::isinf(r.model.signal_max));  // Open ends survive JSON.
  EXPECT_EQ(r.created_by, "maria");
  EXPECT_EQ(r.reference_gas, "CO 100 ppm in air");
  EXPECT_DOUBLE_EQ(r.t90_s, 27.5);
  ASSERT_EQ(r.cross_sensitivity.size(), 2u);
  EXPECT_EQ(r.cross_sensitivity[0].first, "H2");
  EXPECT_DOUBLE_EQ(r.cross_sensitivity[1].second, 0.3);
  EXPECT_EQ(reopened->ListCalibrations("ugv1", "co")->size(), 2u);
  EXPECT_EQ(reopened->ActiveCalibrations()->size(), 1u);
  // Each calibration is also an event in the sensor's history.
  const auto events = reopened->ListEvents("ugv1", "co", 10);
  ASSERT_EQ(events->size(), 2u);
  EXPECT_EQ((*events)[0].type, "calibration");
  EXPECT_EQ((*events)[0].calibration_id, second->id);
}

TEST_F(SensorStoreTest, ABadCalibrationIsRefusedAndNothingIsStored) {
  auto store = SensorStore::Open(path_);
  const auto counter = *store->ChangeCounter();
  auto bad = CoCalibration(0);  // A non-positive slope.
  const auto refused = store->InsertCalibration(bad);
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().code, "bad_calibration");
  auto self = CoCalibration(0.07);
  self.cross_sensitivity = {{"CO", 0.1}};  // Its own gas.
  EXPECT_FALSE(store->InsertCalibration(self));
  auto nameless = CoCalibration(0.07);
  nameless.sensor_id = "";
  EXPECT_FALSE(store->InsertCalibration(nameless));
  EXPECT_EQ(*store->ChangeCounter(), counter);
  EXPECT_TRUE(store->ListEvents("", "", 10)->empty());
}

// A calibration row this build cannot read (edited by hand) is left out
// and counted; the other sensors' records are still there.
TEST_F(SensorStoreTest, AnUnreadableRowHidesNoOtherRecord) {
  auto store = SensorStore::Open(path_);
  ASSERT_TRUE(store->InsertCalibration(CoCalibration(0.07)));
  auto h2s = CoCalibration(1.6);
  h2s.sensor_id = "h2s";
  h2s.gas = "H2S";
  h2s.cross_sensitivity.clear();
  ASSERT_TRUE(store->InsertCalibration(h2s));
  {
    auto db = Database::Open(path_);
    ASSERT_TRUE(
        db->Exec("UPDATE calibrations SET parameters = '{broken' WHERE "
                 "sensor_id = 'co'"));
  }
  const auto active = store->ActiveCalibrations();
  ASSERT_TRUE(active) << active.error().message;
  ASSERT_EQ(active->size(), 1u);
  EXPECT_EQ((*active)[0].sensor_id, "h2s");
  EXPECT_EQ(store->bad_records(), 1);
}

TEST_F(SensorStoreTest, BumpTestsAndTheLatestOfEach) {
  auto store = SensorStore::Open(path_);
  SensorEventRecord bump;
  bump.robot = "ugv1";
  bump.sensor_id = "co";
  bump.type = "bump";
  bump.gas = "CO";
  bump.applied_concentration = 100;
  bump.response = 96;
  bump.tolerance_pct = 20;
  bump.time_to_alarm_s = 14;
  bump.passed = true;
  bump.time = FromUnixSeconds(1.8e9);
  ASSERT_TRUE(store->InsertEvent(bump));
  bump.passed = false;
  bump.response = 41;
  bump.time = FromUnixSeconds(1.8e9 + 3600);
  ASSERT_TRUE(store->InsertEvent(bump));
  bump.sensor_id = "h2s";
  bump.passed = true;
  ASSERT_TRUE(store->InsertEvent(bump));
  const auto latest = store->LatestEvents("bump");
  ASSERT_EQ(latest->size(), 2u);
  EXPECT_EQ((*latest)[0].sensor_id, "co");
  EXPECT_FALSE((*latest)[0].passed);
  EXPECT_DOUBLE_EQ((*latest)[0].response, 41);
  EXPECT_TRUE((*latest)[1].passed);
  bump.type = "party";
  EXPECT_EQ(store->InsertEvent(bump).error().code, "bad_event");
  bump.type = "bump";
  bump.response = std::nan("");
  EXPECT_FALSE(store->InsertEvent(bump));
}

TEST_F(SensorStoreTest, MissionStartsAreKeptNewestPerRobot) {
  {
    auto store = SensorStore::Open(path_);
    ASSERT_TRUE(store);
    const int64_t before = *store->ChangeCounter();
    for (int i = 0; i < 5; ++i) {
      ASSERT_TRUE(store->InsertMissionStart(
          "ugv1", FromUnixSeconds(1.8e9 + 100 * (5 - i))));  // Out of order.
    }
    ASSERT_TRUE(store->InsertMissionStart("uav1", FromUnixSeconds(1.8e9)));
    // The station's own writes: no reload of the sensor records for them.
    EXPECT_EQ(*store->ChangeCounter(), before);
    EXPECT_EQ(
        store->InsertMissionStart("", FromUnixSeconds(1.8e9)).error().code,
        "bad_mission_start");
    EXPECT_EQ(store->RecentMissionStarts(0).error().code, "bad_limit");
  }
  // Read back by another connection, as a restarted station would.
  auto store = SensorStore::Open(path_);
  ASSERT_TRUE(store);
  const auto starts = store->RecentMissionStarts(3);
  ASSERT_TRUE(starts);
  ASSERT_EQ(starts->size(), 4u);
  EXPECT_EQ((*starts)[0].first, "uav1");
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ((*starts)[1 + i].first, "ugv1");
    EXPECT_DOUBLE_EQ(ToUnixSeconds((*starts)[1 + i].second),
                     1.8e9 + 100 * (3 + i));  // The newest three, in order.
  }
}

// Applying a new calibration to history recomputes each reading from its
// raw signal and keeps the value it replaced.
TEST_F(SensorStoreTest, RecomputingHistoryKeepsTheOldValues) {
  auto store = SensorStore::Open(path_);
  const auto old_cal = store->InsertCalibration(CoCalibration(0.07));
  ASSERT_TRUE(old_cal);
  std::vector<GasReadingRecord> readings;
  for (uint64_t seq = 1; seq <= 10; ++seq) {
    readings.push_back(
        Reading(seq, 0.4 + 0.07 * 10 * static_cast<double>(seq)));
  }
  GasReadingRecord robot_value = Reading(11, 0);  // The robot's own value.
  robot_value.raw_value.reset();
  robot_value.raw_unit = "";
  robot_value.value = 5;
  robot_value.calibration_id = 0;
  robot_value.flags = "no_calibration";
  readings.push_back(robot_value);
  ASSERT_EQ(*store->InsertReadings(readings), 11);
  EXPECT_EQ(*store->InsertReadings(readings), 0);  // Stored once.

  const auto new_cal = store->InsertCalibration(CoCalibration(0.056));
  ASSERT_TRUE(new_cal);
  int64_t calls = 0;
  const auto done = store->RecomputeReadings(
      new_cal->id, FromUnixSeconds(1.8e9 + 3), FromUnixSeconds(1.8e9 + 8),
      FromUnixSeconds(1.9e9), [&](int64_t) { calls++; });
  ASSERT_TRUE(done) << done.error().message;
  EXPECT_EQ(done->recomputed, 5);  // Seq 3 to 7: the window.
  GasReadingQuery q;
  q.robot = "ugv1";
  const auto after = store->ListReadings(q);
  ASSERT_EQ(after->size(), 11u);
  for (const GasReadingRecord& r : *after) {
    const double seq = static_cast<double>(r.seq);
    if (r.seq >= 3 && r.seq <= 7) {
      EXPECT_NEAR(r.value, 10 * seq * 0.07 / 0.056, 1e-9) << r.seq;
      EXPECT_EQ(r.calibration_id, new_cal->id);
      EXPECT_EQ(r.revisions, 1);
      const auto kept = store->ListRevisions(r.id);
      ASSERT_EQ(kept->size(), 1u);
      EXPECT_NEAR((*kept)[0].value, 10 * seq, 1e-9);
      EXPECT_EQ((*kept)[0].calibration_id, 1);
    } else if (r.seq <= 10) {
      EXPECT_NEAR(r.value, 10 * seq, 1e-9) << r.seq;
      EXPECT_EQ(r.revisions, 0);
    } else {
      EXPECT_EQ(r.value, 5);  // No raw signal: left alone.
      EXPECT_FALSE(r.raw_value);
      EXPECT_EQ(r.flags, "no_calibration");
    }
  }
  EXPECT_TRUE(after->front().temperature_c);
  EXPECT_DOUBLE_EQ(*after->front().temperature_c, 21.5);
  EXPECT_FALSE(after->front().humidity_pct);
  // An unknown calibration changes nothing.
  EXPECT_EQ(
      store->RecomputeReadings(999, {}, {}, FromUnixSeconds(2e9)).error().code,
      "not_found");
  const auto same = store->ListReadings(q);
  for (size_t i = 0; i < same->size(); ++i) {
    EXPECT_EQ((*same)[i].value, (*after)[i].value);
  }
}

// More readings than a page, some sharing a time: every one recomputed
// once, a page per transaction.
TEST_F(SensorStoreTest, RecomputingPagesThroughALongHistory) {
  auto store = SensorStore::Open(path_);
  ASSERT_TRUE(store->InsertCalibration(CoCalibration(0.07)));
  std::vector<GasReadingRecord> readings;
  for (uint64_t seq = 1; seq <= 2500; ++seq) {
    GasReadingRecord r = Reading(seq, 0.4 + 0.07 * 10);
    r.time = FromUnixSeconds(1.8e9 + static_cast<double>(seq / 3));
    readings.push_back(r);
  }
  const auto inserted = store->InsertReadings(readings);
  ASSERT_TRUE(inserted) << inserted.error().message;
  ASSERT_EQ(*inserted, 2500);
  const auto cal = store->InsertCalibration(CoCalibration(0.056));
  ASSERT_TRUE(cal);
  std::vector<int64_t> progress;
  const auto done =
      store->RecomputeReadings(cal->id, {}, {}, FromUnixSeconds(1.9e9),
                               [&](int64_t n) { progress.push_back(n); });
  ASSERT_TRUE(done) << done.error().message;
  EXPECT_EQ(done->recomputed, 2500);
  EXPECT_EQ(progress, (std::vector<int64_t>{1000, 2000, 2500}));
  GasReadingQuery q;
  q.limit = 100000;
  const auto all = store->ListReadings(q);  // (A temporary would dangle.)
  ASSERT_TRUE(all);
  ASSERT_EQ(all->size(), 2500u);
  for (const auto& r : *all) {
    ASSERT_EQ(r.revisions, 1) << r.seq;
    ASSERT_NEAR(r.value, 12.5, 1e-9);
  }
}

TEST_F(SensorStoreTest, ReadingsAreQueriedBySensorTimeAndPage) {
  auto store = SensorStore::Open(path_);
  std::vector<GasReadingRecord> readings;
  for (uint64_t seq = 1; seq <= 30; ++seq) {
    GasReadingRecord r = Reading(seq, 1.0);
    if (seq % 3 == 0) {
      r.sensor_id = "h2s";
      r.gas = "H2S";
    }
    readings.push_back(r);
  }
  ASSERT_TRUE(store->InsertReadings(readings));
  GasReadingQuery q;
  q.gas = "H2S";
  EXPECT_EQ(store->ListReadings(q)->size(), 10u);
  q = {};
  q.sensor_id = "co";
  q.from = FromUnixSeconds(1.8e9 + 10);
  q.to = FromUnixSeconds(1.8e9 + 20);
  EXPECT_EQ(store->ListReadings(q)->size(), 7u);  // 10..19 without 12, 15, 18.
  q = {};
  q.limit = 12;
  const auto page1 = store->ListReadings(q);
  ASSERT_EQ(page1->size(), 12u);
  q.after_id = page1->back().id;
  const auto page2 = store->ListReadings(q);
  ASSERT_EQ(page2->size(), 12u);
  EXPECT_EQ(page2->front().id, page1->back().id + 1);
}

TEST_F(SensorStoreTest, ModelsRoundTripThroughJson) {
  mapping::SensorCalibration m;
  m.kind = mapping::CalibrationKind::kPolynomial;
  m.signal_unit = "mV";
  m.coefficients = {1, 0.5, 0.001};
  m.signal_min = 0;
  m.signal_max = 500;
  const auto back = ParseCalibrationModelJson(CalibrationModelJson(m));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->coefficients, m.coefficients);
  EXPECT_EQ(back->kind, m.kind);
  EXPECT_FALSE(ParseCalibrationModelJson("{\"kind\": \"magic\"}"));
  EXPECT_FALSE(
      ParseCalibrationModelJson("{\"kind\": \"linear\", \"sensitivity\": -1}"));
  EXPECT_FALSE(ParseCalibrationModelJson(
      "{\"kind\": \"linear\", \"sensitivity\": \"high\"}"));
  EXPECT_FALSE(ParseCalibrationModelJson("not json"));
}

// A reading the station could not place is stored with its position NULL,
// never (0, 0), says how it was placed, and stays unplaced when its value
// is recomputed.
TEST_F(SensorStoreTest, AReadingOfUnknownPositionIsNullNotZero) {
  auto store = SensorStore::Open(path_);
  ASSERT_TRUE(store);
  const auto cal = store->InsertCalibration(CoCalibration(0.05));
  ASSERT_TRUE(cal);
  GasReadingRecord unplaced = Reading(1, 1.1);
  unplaced.position_known = false;
  unplaced.x_m = 4;  // Whatever it says: not stored.
  unplaced.y_m = 5;
  unplaced.placement = "unknown";
  GasReadingRecord origin = Reading(2, 1.1);  // Known, at (0, 0, 0).
  origin.x_m = 0;
  origin.placement = "robot_pose";
  GasReadingRecord fix = Reading(3, 1.1);
  fix.placement = "gps";
  ASSERT_EQ(*store->InsertReadings({unplaced, origin, fix}), 3);
  {
    auto db = Database::Open(path_);
    ASSERT_TRUE(db);
    auto raw = db->Prepare(
        "SELECT x_m IS NULL, y_m IS NULL, z_m IS NULL, placement FROM "
        "gas_readings ORDER BY id");
    ASSERT_TRUE(raw);
    std::vector<std::string> rows;
    while (*raw->Step()) {
      rows.push_back(std::to_string(raw->ColumnInt(0)) +
                     std::to_string(raw->ColumnInt(1)) +
                     std::to_string(raw->ColumnInt(2)) + " " +
                     raw->ColumnText(3));
    }
    EXPECT_EQ(rows, (std::vector<std::string>{"111 unknown", "000 robot_pose",
                                              "000 gps"}));
  }
  auto check = [&](const char* when) {
    const auto back = store->ListReadings({});
    ASSERT_TRUE(back) << when;
    ASSERT_EQ(back->size(), 3u) << when;
    EXPECT_FALSE((*back)[0].position_known) << when;
    EXPECT_EQ((*back)[0].x_m, 0) << when;
    EXPECT_EQ((*back)[0].y_m, 0) << when;
    EXPECT_EQ((*back)[0].placement, "unknown") << when;
    EXPECT_TRUE((*back)[1].position_known) << when;
    EXPECT_EQ((*back)[1].x_m, 0) << when;
    EXPECT_EQ((*back)[1].placement, "robot_pose") << when;
    EXPECT_TRUE((*back)[2].position_known) << when;
    EXPECT_EQ((*back)[2].x_m, 3) << when;
    EXPECT_EQ((*back)[2].placement, "gps") << when;
  };
  check("as stored");
  const auto result = store->RecomputeReadings(
      cal->id, std::nullopt, std::nullopt, FromUnixSeconds(1.9e9));
  ASSERT_TRUE(result) << result.error().message;
  EXPECT_EQ(result->recomputed, 3);
  check("recomputed");
  EXPECT_NEAR((*store->ListReadings({}))[0].value, (1.1 - 0.4) / 0.05, 1e-9);
}

}  // namespace
}  // namespace canary::storage
