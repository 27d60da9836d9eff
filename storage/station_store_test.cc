#include "storage/station_store.h"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "common/geo/mgrs.h"
#include "storage/sensor_store.h"

namespace canary::storage {
namespace {

class StationStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    dir_ = std::filesystem::temp_directory_path() /
           ("canary-store-" + std::to_string(rd()));
    std::filesystem::create_directories(dir_);
    path_ = (dir_ / "station.db").string();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  static AlarmRecord Alarm(double t_s, const std::string& gas,
                           const std::string& level) {
    AlarmRecord a;
    a.time = FromUnixSeconds(t_s);
    a.received = FromUnixSeconds(t_s + 0.2);
    a.robot = "ugv1";
    a.sensor_id = "gas-" + gas;
    a.seq = static_cast<uint64_t>(t_s);
    a.gas = gas;
    a.value = 12.5;
    a.unit = "ppm";
    a.level = level;
    a.threshold = 10;
    a.x_m = 20.5;
    a.y_m = 15.25;
    a.lat_deg = 50.93;
    a.lon_deg = 13.34;
    a.alt_m = 400;
    return a;
  }

  // Every row 'sql' returns through a connection of its own, each value
  // with its storage class and reals exactly (hex), so that rows can be
  // compared value by value.
  std::vector<std::vector<std::string>> Rows(const std::string& sql) const {
    std::vector<std::vector<std::string>> out;
    sqlite3* db = nullptr;
    if (sqlite3_open(path_.c_str(), &db) != SQLITE_OK) {
      ADD_FAILURE() << "open " << path_;
      sqlite3_close(db);
      return out;
    }
    sqlite3_stmt* stmt = nullptr;
    if (sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt, nullptr) != SQLITE_OK) {
      ADD_FAILURE() << sqlite3_errmsg(db) << ": " << sql;
      sqlite3_close(db);
      return out;
    }
    while (sqlite3_step(stmt) == SQLITE_ROW) {
      std::vector<std::string> row;
      for (int i = 0; i < sqlite3_column_count(stmt); ++i) {
        switch (sqlite3_column_type(stmt, i)) {
          case SQLITE_INTEGER:
            row.push_back("i:" + std::to_string(sqlite3_column_int64(stmt, i)));
            break;
          case SQLITE_FLOAT: {
            char text[64];
            std::snprintf(text, sizeof text, "r:%a",
                          sqlite3_column_double(stmt, i));
            row.push_back(text);
            break;
          }
          case SQLITE_TEXT:
            row.push_back("t:" + std::string(reinterpret_cast<const char*>(
                                     sqlite3_column_text(stmt, i))));
            break;
          case SQLITE_NULL:
            row.push_back("null");
            break;
          default:
            row.push_back("blob");
        }
      }
      out.push_back(std::move(row));
    }
    sqlite3_finalize(stmt);
    sqlite3_close(db);
    return out;
  }

  std::filesystem::path dir_;
  std::string path_;
};

TEST_F(StationStoreTest, MigratesAFreshFileToTheCurrentSchema) {
  ASSERT_TRUE(StationStore::Open(path_).has_value());
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* stmt = nullptr;
  sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &stmt, nullptr);
  ASSERT_EQ(sqlite3_step(stmt), SQLITE_ROW);
  EXPECT_EQ(sqlite3_column_int64(stmt, 0), kSchemaVersion);
  sqlite3_finalize(stmt);
  sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &stmt, nullptr);
  ASSERT_EQ(sqlite3_step(stmt), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(stmt, 0)),
               "wal");
  sqlite3_finalize(stmt);
  sqlite3_close(db);
}

TEST_F(StationStoreTest, ListsAlarmsNewestFirstWithPaging) {
  auto store = StationStore::Open(path_);
  ASSERT_TRUE(store.has_value());
  for (int i = 0; i < 5; ++i) {
    auto id = store->InsertAlarm(
        Alarm(1797052000.0 + i, i % 2 ? "CH4" : "H2S", "A1"));
    ASSERT_TRUE(id.has_value()) << id.error().message;
  }
  EXPECT_EQ(*store->CountAlarms(), 5);
  auto page = store->ListAlarms(2, 0);
  ASSERT_TRUE(page.has_value());
  ASSERT_EQ(page->size(), 2u);
  EXPECT_NEAR(ToUnixSeconds((*page)[0].time), 1797052004.0, 1e-6);
  EXPECT_NEAR(ToUnixSeconds((*page)[1].time), 1797052003.0, 1e-6);
  auto next = store->ListAlarms(2, 2);
  ASSERT_EQ(next->size(), 2u);
  EXPECT_NEAR(ToUnixSeconds((*next)[0].time), 1797052002.0, 1e-6);
  EXPECT_EQ(store->ListAlarms(10, 4)->size(), 1u);
  EXPECT_TRUE(store->ListAlarms(10, 50)->empty());
}

// Every filter of the history, alone and together, against the same rows
// counted by hand; the total ignores the page.
TEST_F(StationStoreTest, FiltersTheHistoryByTimeGasLevelRobotStateAndBox) {
  auto store = StationStore::Open(path_);
  ASSERT_TRUE(store.has_value());
  // 12 alarms, one per second: gas alternates H2S/CH4, level A1/A2/IDLH in
  // turn, robots ugv1 (even) and ugv2 (odd), x = 2 i, the first four
  // acknowledged.
  for (int i = 0; i < 12; ++i) {
    AlarmRecord a = Alarm(1797052000.0 + i, i % 2 ? "CH4" : "H2S",
                          i % 3 == 0 ? "A1" : (i % 3 == 1 ? "A2" : "IDLH"));
    a.robot = i % 2 ? "ugv2" : "ugv1";
    a.x_m = 2.0 * i;
    a.y_m = i < 6 ? 0 : 10;
    a.mgrs = "33UUS6860237" + std::to_string(100 + i);
    auto id = store->InsertAlarm(a);
    ASSERT_TRUE(id.has_value());
    if (i < 4) {
      ASSERT_TRUE(store->AcknowledgeAlarm(*id, "op", a.time).has_value());
    }
  }
  auto count = [&](const AlarmQuery& q) {
    auto n = store->CountAlarms(q);
    EXPECT_TRUE(n.has_value());
    auto rows = store->ListAlarms(q);
    EXPECT_TRUE(rows.has_value());
    // With the default page of 50 every match is listed.
    const int64_t matched = n ? *n : -1;
    EXPECT_EQ(rows ? static_cast<int64_t>(rows->size()) : -2, matched);
    return matched;
  };
  AlarmQuery q;
  EXPECT_EQ(count(q), 12);
  q.gas = "CH4";
  EXPECT_EQ(count(q), 6);
  q.robot = "ugv2";  // CH4 is always ugv2 here.
  EXPECT_EQ(count(q), 6);
  q.level = "A2";  // i = 1, 7 (odd and i % 3 == 1).
  EXPECT_EQ(count(q), 2);
  q = {};
  q.from = FromUnixSeconds(1797052003);
  q.to = FromUnixSeconds(1797052007);  // i = 3..6.
  EXPECT_EQ(count(q), 4);
  q.acknowledged = true;  // Of those, i = 3.
  EXPECT_EQ(count(q), 1);
  q = {};
  q.acknowledged = false;
  EXPECT_EQ(count(q), 8);
  q = {};
  q.box = AlarmQuery::Box{3.0, -1.0, 12.0, 5.0};  // x 4..12, y 0: i = 2..5.
  EXPECT_EQ(count(q), 4);
  q.source = "robot";
  EXPECT_EQ(count(q), 0);
  // Edges count, exactly: the R*Tree's rounding does not widen the box.
  q = {};
  q.box = AlarmQuery::Box{4.0, 0.0, 4.0, 0.0};
  EXPECT_EQ(count(q), 1);
  q.box = AlarmQuery::Box{4.000001, 0.0, 5.999999, 0.0};
  EXPECT_EQ(count(q), 0);

  // Paging over a filter: newest first, the total stays.
  q = {};
  q.gas = "H2S";
  q.limit = 4;
  q.offset = 4;
  auto page = store->ListAlarms(q);
  ASSERT_TRUE(page.has_value());
  ASSERT_EQ(page->size(), 2u);  // H2S: i = 10, 8, 6, 4 | 2, 0.
  EXPECT_DOUBLE_EQ((*page)[0].x_m, 4.0);
  EXPECT_DOUBLE_EQ((*page)[1].x_m, 0.0);
  EXPECT_EQ((*page)[1].mgrs, "33UUS6860237100");
  EXPECT_EQ(*store->CountAlarms(q), 6);
}

// An alarm's life in the store: raised, escalated (the acknowledgement
// taken back), acknowledged, cleared, each step in its history; one
// reading may raise alarms of two conditions.
TEST_F(StationStoreTest, KeepsAnAlarmsLifecycleAndItsSteps) {
  auto store = StationStore::Open(path_);
  ASSERT_TRUE(store.has_value());
  AlarmRecord a = Alarm(1797052000, "H2S", "A1");
  a.boot_id = "boot-1";
  a.peak_value = a.value;
  auto id = store->InsertAlarm(a);
  ASSERT_TRUE(id.has_value());
  a.id = *id;
  AlarmRecord twa = a;
  twa.condition = "twa";
  EXPECT_TRUE(store->InsertAlarm(twa).has_value());  // Same reading.
  EXPECT_EQ(store->InsertAlarm(twa).error().code, "duplicate");

  auto found = store->FindActiveAlarm("ugv1", "gas-H2S", "H2S", "level");
  ASSERT_TRUE(found.has_value() && found->has_value());
  EXPECT_EQ((*found)->id, a.id);
  auto of_reading = store->FindAlarmOfReading("ugv1", "boot-1", a.seq, "twa");
  ASSERT_TRUE(of_reading.has_value() && of_reading->has_value());
  EXPECT_EQ((*of_reading)->condition, "twa");

  a.level = "A2";
  a.peak_value = 31;
  a.peak_x_m = 22;
  a.peak_time = FromUnixSeconds(1797052003);
  ASSERT_TRUE(store->UpdateAlarmLifecycle(a).has_value());
  for (AlarmStep type : {AlarmStep::kRaised, AlarmStep::kEscalated}) {
    AlarmEventRecord e;
    e.alarm_id = a.id;
    e.type = type;
    e.time = FromUnixSeconds(1797052001);
    e.level = type == AlarmStep::kRaised ? "A1" : "A2";
    e.value = type == AlarmStep::kRaised ? 12.5 : 31;
    ASSERT_TRUE(store->InsertAlarmEvent(e).has_value());
  }
  a.state = AlarmState::kCleared;
  a.cleared = FromUnixSeconds(1797052060);
  a.acked_by = "op";
  a.acked = FromUnixSeconds(1797052050);
  ASSERT_TRUE(store->UpdateAlarmLifecycle(a).has_value());
  auto back = store->FindAlarm(a.id);
  ASSERT_TRUE(back.has_value() && back->has_value());
  const AlarmRecord& b = **back;
  EXPECT_EQ(b.level, "A2");
  EXPECT_EQ(b.state, AlarmState::kCleared);
  EXPECT_DOUBLE_EQ(b.peak_value, 31);
  EXPECT_DOUBLE_EQ(b.peak_x_m, 22);
  EXPECT_DOUBLE_EQ(b.value, 12.5);  // The raising reading's.
  EXPECT_NEAR(ToUnixSeconds(b.cleared), 1797052060, 1e-6);
  EXPECT_EQ(b.acked_by, "op");
  auto events = store->ListAlarmEvents(a.id);
  ASSERT_TRUE(events.has_value());
  ASSERT_EQ(events->size(), 2u);
  EXPECT_EQ((*events)[1].type, AlarmStep::kEscalated);
  EXPECT_FALSE(
      store->FindActiveAlarm("ugv1", "gas-H2S", "H2S", "level")->has_value());
  AlarmQuery q;
  q.state = AlarmState::kActive;
  EXPECT_EQ(*store->CountAlarms(q), 1);  // The TWA alarm.
  q.state = AlarmState::kCleared;
  EXPECT_EQ(*store->CountAlarms(q), 1);
  a.id = 9999;
  EXPECT_EQ(store->UpdateAlarmLifecycle(a).error().code, "not_found");
  // The table admits only the four steps (a writer other than this one).
  auto db = Database::Open(path_);
  ASSERT_TRUE(db);
  auto bad = db->Prepare(
      "INSERT INTO alarm_events (alarm_id, type, time_ns, level, value, x_m, "
      "y_m, user) VALUES (1, 'exploded', 0, 'A1', 0, 0, 0, '')");
  ASSERT_TRUE(bad);
  EXPECT_FALSE(bad->Run().has_value());
  EXPECT_EQ(AlarmStepName(AlarmStep::kAcknowledged), "acknowledged");
  EXPECT_EQ(ParseAlarmStep("cleared"), AlarmStep::kCleared);
  EXPECT_EQ(ParseAlarmStep("exploded"), std::nullopt);
}

TEST_F(StationStoreTest, RegeoreferencesSiteFrameAlarmsInPages) {
  auto store = StationStore::Open(path_);
  ASSERT_TRUE(store);
  for (int i = 0; i < 5; ++i) {
    AlarmRecord a = Alarm(100 + i, "CO", "A1");
    a.x_m = 10.0 * i;
    a.y_m = -5;
    a.z_m = 1;
    if (i == 2) {
      a.georef = "robot_gps";  // The robot's own fix stays as it came.
      a.lat_deg = 1;
      a.lon_deg = 2;
      a.mgrs = "kept";
    }
    ASSERT_TRUE(store->InsertAlarm(a));
  }
  auto frame = geo::LocalFrame::Create({{50.9296, 13.34, 400}, 0.25});
  ASSERT_TRUE(frame);
  // Alarm 1 is from an earlier run: only (1, 5] is this tie's.
  SiteFrameRecord pending;
  pending.pending_after_id = 1;
  pending.pending_until_id = 5;
  ASSERT_TRUE(store->SaveSiteFrame(pending));
  auto page = store->RegeoreferenceAlarms(*frame, 1, 5, 2);
  ASSERT_TRUE(page);
  EXPECT_EQ(page->last_id, 4);  // Ids 2 and 4: alarm 3 is the robot's fix.
  EXPECT_EQ(page->updated, 2);
  EXPECT_EQ((*store->LoadSiteFrame())->pending_after_id, 4);  // Progress.
  page = store->RegeoreferenceAlarms(*frame, page->last_id, 5, 2);
  ASSERT_TRUE(page);
  EXPECT_EQ(page->last_id, 5);
  EXPECT_EQ(page->updated, 1);
  page = store->RegeoreferenceAlarms(*frame, page->last_id, 5, 2);
  ASSERT_TRUE(page);
  EXPECT_EQ(page->last_id, 0);
  EXPECT_EQ(page->updated, 0);
  ASSERT_TRUE(store->FinishRegeoreference());
  EXPECT_EQ((*store->LoadSiteFrame())->pending_until_id, 0);
  EXPECT_EQ(*store->LastAlarmId(), 5);
  auto all = store->ListAlarms(10, 0);
  ASSERT_TRUE(all);
  ASSERT_EQ(all->size(), 5u);
  for (const auto& a : *all) {
    if (a.georef == "robot_gps") {
      EXPECT_EQ(a.lat_deg, 1);
      EXPECT_EQ(a.mgrs, "kept");
      continue;
    }
    if (a.id == 1) {  // Not in the range: as stored.
      EXPECT_EQ(a.lat_deg, 50.93);
      continue;
    }
    const auto g = frame->ToGeodetic(a.x_m, a.y_m, a.z_m);
    EXPECT_DOUBLE_EQ(a.lat_deg, g.lat_deg);
    EXPECT_DOUBLE_EQ(a.lon_deg, g.lon_deg);
    EXPECT_DOUBLE_EQ(a.alt_m, g.alt_m);
    EXPECT_EQ(a.mgrs, geo::ToMgrs(g.lat_deg, g.lon_deg).value());
  }
}

TEST_F(StationStoreTest, AMovedAlarmIsFoundWhereItIsNow) {
  auto store = StationStore::Open(path_);
  ASSERT_TRUE(store);
  auto id = store->InsertAlarm(Alarm(100, "CH4", "A1"));  // At (20.5, 15.25).
  ASSERT_TRUE(id);
  auto a = store->FindAlarm(*id);
  ASSERT_TRUE(a && a->has_value());
  AlarmRecord moved = **a;
  moved.x_m = 31.0;
  moved.y_m = 2.5;
  moved.peak_x_m = 31.5;
  moved.lat_deg = 50.9301;
  moved.mgrs = "33UUS0000000000";
  ASSERT_TRUE(store->UpdateAlarmPosition(moved));
  auto count_in = [&](double x0, double y0, double x1, double y1) {
    AlarmQuery q;
    q.box = AlarmQuery::Box{x0, y0, x1, y1};
    return store->CountAlarms(q).value_or(-1);
  };
  EXPECT_EQ(count_in(30, 2, 32, 3), 1);
  EXPECT_EQ(count_in(20, 15, 21, 16), 0);  // Not where it was.
  auto back = store->FindAlarm(*id);
  EXPECT_EQ((*back)->x_m, 31.0);
  EXPECT_EQ((*back)->peak_x_m, 31.5);
  EXPECT_EQ((*back)->lat_deg, 50.9301);
  EXPECT_EQ((*back)->mgrs, "33UUS0000000000");
  EXPECT_EQ((*back)->gas, "CH4");  // The rest stays.
  moved.id = 999;
  auto missing = store->UpdateAlarmPosition(moved);
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, "not_found");
}

TEST_F(StationStoreTest, KeepsTheFittedSiteFrame) {
  {
    auto store = StationStore::Open(path_);
    ASSERT_TRUE(store);
    auto none = store->LoadSiteFrame();
    ASSERT_TRUE(none);
    EXPECT_FALSE(none->has_value());
    SiteFrameRecord r;
    r.fitted = {{50.93, 13.341, 402.5}, 0.05};
    r.configured = {{50.9296, 13.34, 400}, 0};
    r.rms_residual_m = 1.8;
    r.yaw_sigma_rad = 0.01;
    r.origin_sigma_m = 0.7;
    r.correspondences = 120;
    r.fitted_at = FromUnixSeconds(1000);
    ASSERT_TRUE(store->SaveSiteFrame(r));
    r.correspondences = 150;  // A refit replaces it.
    ASSERT_TRUE(store->SaveSiteFrame(r));
  }
  auto store = StationStore::Open(path_);
  ASSERT_TRUE(store);
  auto r = store->LoadSiteFrame();
  ASSERT_TRUE(r);
  ASSERT_TRUE(r->has_value());
  EXPECT_EQ((*r)->fitted.origin.lat_deg, 50.93);
  EXPECT_EQ((*r)->fitted.origin.alt_m, 402.5);
  EXPECT_EQ((*r)->fitted.x_axis_from_east_rad, 0.05);
  EXPECT_EQ((*r)->configured.origin.lon_deg, 13.34);
  EXPECT_EQ((*r)->correspondences, 150);
  EXPECT_EQ((*r)->rms_residual_m, 1.8);
  EXPECT_EQ((*r)->fitted_at, FromUnixSeconds(1000));
}

TEST_F(StationStoreTest, TheFeatureMapIsReplacedAndSurvivesReopening) {
  {
    auto store = StationStore::Open(path_);
    ASSERT_TRUE(store);
    auto none = store->LoadFeatureMap();
    ASSERT_TRUE(none);
    EXPECT_FALSE(none->has_value());
    ASSERT_TRUE(store->SaveFeatureMap("canary-feature-map 1\n0\n", 0,
                                      FromUnixSeconds(10)));
    ASSERT_TRUE(store->SaveFeatureMap("canary-feature-map 1\n1\nx\n", 1,
                                      FromUnixSeconds(20)));
  }
  auto store = StationStore::Open(path_);
  ASSERT_TRUE(store);
  auto text = store->LoadFeatureMap();
  ASSERT_TRUE(text);
  ASSERT_TRUE(text->has_value());
  EXPECT_EQ(**text, "canary-feature-map 1\n1\nx\n");
}

TEST_F(StationStoreTest, AlarmsSurviveReopening) {
  {
    auto store = StationStore::Open(path_);
    AlarmRecord flagged = Alarm(1797052000.5, "H2S", "A2");
    flagged.sensor_flags = "bump_failed";
    flagged.calibration_id = 7;
    ASSERT_TRUE(store->InsertAlarm(flagged).has_value());
  }
  auto store = StationStore::Open(path_);
  ASSERT_TRUE(store.has_value());
  auto all = store->ListAlarms(10, 0);
  ASSERT_EQ(all->size(), 1u);
  const AlarmRecord& a = (*all)[0];
  EXPECT_EQ(a.gas, "H2S");
  EXPECT_EQ(a.level, "A2");
  EXPECT_EQ(a.robot, "ugv1");
  EXPECT_DOUBLE_EQ(a.x_m, 20.5);
  EXPECT_DOUBLE_EQ(a.lat_deg, 50.93);
  EXPECT_NEAR(ToUnixSeconds(a.received), 1797052000.7, 1e-6);
  EXPECT_EQ(a.sensor_flags, "bump_failed");
  EXPECT_EQ(a.calibration_id, 7);
}

TEST_F(StationStoreTest, AnAlarmFromTheSameReadingIsStoredOnce) {
  auto store = StationStore::Open(path_);
  AlarmRecord a = Alarm(1797052000, "H2S", "A1");
  a.boot_id = "boot-7";
  ASSERT_TRUE(store->InsertAlarm(a).has_value());
  auto again = store->InsertAlarm(a);
  ASSERT_FALSE(again.has_value());
  EXPECT_EQ(again.error().code, "duplicate");
  a.boot_id = "boot-8";  // The robot restarted: same seq, another reading.
  EXPECT_TRUE(store->InsertAlarm(a).has_value());
  a.boot_id = "";  // Unknown boot: no uniqueness can be claimed.
  EXPECT_TRUE(store->InsertAlarm(a).has_value());
  EXPECT_TRUE(store->InsertAlarm(a).has_value());
  EXPECT_EQ(*store->CountAlarms(), 4);
}

TEST_F(StationStoreTest, MigratesAVersionOneFile) {
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
    // A version 1 database (its columns as shipped), with one alarm in it.
    ASSERT_EQ(
        sqlite3_exec(
            db,
            "CREATE TABLE alarms (id INTEGER PRIMARY KEY, time_ns INTEGER NOT "
            "NULL, "
            "received_ns INTEGER NOT NULL, robot TEXT NOT NULL, sensor_id TEXT "
            "NOT "
            "NULL, seq INTEGER NOT NULL, gas TEXT NOT NULL, value REAL NOT "
            "NULL, "
            "unit TEXT NOT NULL, level TEXT NOT NULL, threshold REAL NOT NULL, "
            "x_m "
            "REAL NOT NULL, y_m REAL NOT NULL, z_m REAL NOT NULL, lat_deg REAL "
            "NOT "
            "NULL, lon_deg REAL NOT NULL, alt_m REAL NOT NULL);"
            "CREATE TABLE robots (id TEXT PRIMARY KEY, kind TEXT NOT NULL, "
            "first_seen_ns INTEGER NOT NULL, last_seen_ns INTEGER NOT NULL);"
            "INSERT INTO alarms VALUES (1, 1, 2, 'ugv1', 'g', 5, 'CO', 40, "
            "'ppm', "
            "'A1', 35, 1, 2, 0, 50.9, 13.3, 400);"
            "PRAGMA user_version = 1;",
            nullptr, nullptr, nullptr),
        SQLITE_OK);
    sqlite3_close(db);
  }
  auto store = StationStore::Open(path_);
  ASSERT_TRUE(store.has_value()) << store.error().message;
  auto all = store->ListAlarms(10, 0);
  ASSERT_EQ(all->size(), 1u);
  EXPECT_EQ((*all)[0].gas, "CO");
  EXPECT_EQ((*all)[0].mgrs, "");  // v5 column; the API computes it.
  // v6: not acknowledged, so still active; its peak is its value.
  EXPECT_EQ((*all)[0].state, AlarmState::kActive);
  EXPECT_EQ((*all)[0].condition, "level");
  EXPECT_DOUBLE_EQ((*all)[0].peak_value, 40);
  // v5 indexes the old alarm's position (1, 2) for the box filter too.
  AlarmQuery q;
  q.box = AlarmQuery::Box{0.5, 1.5, 1.5, 2.5};
  EXPECT_EQ(*store->CountAlarms(q), 1);
  q.box = AlarmQuery::Box{1.5, 1.5, 2.5, 2.5};
  EXPECT_EQ(*store->CountAlarms(q), 0);
}

TEST_F(StationStoreTest, ConstraintViolationIsAnErrorNotACrash) {
  auto store = StationStore::Open(path_);
  auto bad = store->InsertAlarm(Alarm(1797052000, "H2S", "A9"));
  ASSERT_FALSE(bad.has_value());
  EXPECT_EQ(bad.error().code, "sqlite_error");
  AlarmRecord bad_lat = Alarm(1797052000, "H2S", "A1");
  bad_lat.lat_deg = 123;
  EXPECT_FALSE(store->InsertAlarm(bad_lat).has_value());
  EXPECT_EQ(*store->CountAlarms(), 0);
}

TEST_F(StationStoreTest, RefusesANewerSchema) {
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
    sqlite3_exec(db, "PRAGMA user_version = 99", nullptr, nullptr, nullptr);
    sqlite3_close(db);
  }
  auto store = StationStore::Open(path_);
  ASSERT_FALSE(store.has_value());
  EXPECT_EQ(store.error().code, "schema_too_new");
}

TEST_F(StationStoreTest, UnwritablePathIsAnError) {
  auto store =
      StationStore::Open((dir_ / "no" / "such" / "dir" / "x.db").string());
  ASSERT_FALSE(store.has_value());
  EXPECT_EQ(store.error().code, "sqlite_error");
}

RobotRecord Seen(const std::string& id, const std::string& kind, double t_s) {
  RobotRecord r;
  r.id = id;
  r.kind = kind;
  r.first_seen = r.last_seen = FromUnixSeconds(t_s);
  return r;
}

TEST_F(StationStoreTest, UpsertRobotKeepsFirstSeen) {
  auto store = StationStore::Open(path_);
  ASSERT_TRUE(store->UpsertRobot(Seen("ugv1", "ugv", 100)));
  ASSERT_TRUE(store->UpsertRobot(Seen("ugv1", "ugv", 500)));
  ASSERT_TRUE(store->UpsertRobot(Seen("uav1", "uav", 200)));
  auto robots = store->ListRobots();
  ASSERT_EQ(robots->size(), 2u);
  EXPECT_EQ((*robots)[1].id, "ugv1");
  EXPECT_NEAR(ToUnixSeconds((*robots)[1].first_seen), 100, 1e-9);
  EXPECT_NEAR(ToUnixSeconds((*robots)[1].last_seen), 500, 1e-9);
}

TEST_F(StationStoreTest, ProvisioningKeepsTheHashAcrossConnections) {
  auto store = StationStore::Open(path_);
  ASSERT_TRUE(store->ProvisionRobot("ugv1", "ugv", "hash-1",
                                    FromUnixSeconds(10), false));
  // Adding again is refused; rotating replaces the hash; rotating an unknown
  // robot is refused.
  auto again = store->ProvisionRobot("ugv1", "ugv", "hash-2",
                                     FromUnixSeconds(11), false);
  ASSERT_FALSE(again.has_value());
  EXPECT_EQ(again.error().code, "exists");
  EXPECT_EQ(store->ProvisionRobot("ugv9", "ugv", "h", FromUnixSeconds(11), true)
                .error()
                .code,
            "not_found");
  ASSERT_TRUE(store->ProvisionRobot("ugv1", "ugv", "hash-3",
                                    FromUnixSeconds(12), true));
  // A connection records when it was seen and must not touch the token.
  ASSERT_TRUE(store->UpsertRobot(Seen("ugv1", "ugv", 100)));
  ASSERT_TRUE(store->SaveLastSeq("ugv1", "boot-a", 4711));
  auto r = store->FindRobot("ugv1");
  ASSERT_TRUE(r.has_value());
  ASSERT_TRUE(r->has_value());
  EXPECT_EQ((*r)->token_sha256, "hash-3");
  EXPECT_NEAR(ToUnixSeconds((*r)->first_seen), 100, 1e-9);
  EXPECT_EQ((*r)->boot_id, "boot-a");
  EXPECT_EQ((*r)->last_seq, 4711u);
  EXPECT_FALSE(store->FindRobot("nobody")->has_value());
}

TEST_F(StationStoreTest, CommandsKeepTheirLatestState) {
  auto store = StationStore::Open(path_);
  CommandRecord c;
  c.robot = "ugv1";
  c.command = "go_to_pose";
  c.args_json = R"({"x_m":1,"y_m":2})";
  c.state = CommandState::kSent;
  c.created = c.updated = FromUnixSeconds(50);
  auto id = store->InsertCommand(c);
  ASSERT_TRUE(id.has_value());
  c.id = *id;
  c.robot = "ugv2";
  ASSERT_TRUE(store->InsertCommand(c).has_value());
  c.robot = "ugv1";
  c.state = CommandState::kRunning;
  c.progress_pct = 40;
  c.updated = FromUnixSeconds(55);
  ASSERT_TRUE(store->UpdateCommand(c));
  auto list = store->ListCommands("ugv1", 10);
  ASSERT_TRUE(list.has_value());
  ASSERT_EQ(list->size(), 1u);
  EXPECT_EQ((*list)[0].state, CommandState::kRunning);
  EXPECT_EQ((*list)[0].args_json, R"({"x_m":1,"y_m":2})");
  ASSERT_TRUE((*list)[0].progress_pct.has_value());
  EXPECT_DOUBLE_EQ(*(*list)[0].progress_pct, 40);
  EXPECT_EQ(store->ListCommands("", 10)->size(), 2u);
  EXPECT_FALSE((*store->ListCommands("", 10))[0].progress_pct.has_value());
  // The row holds the state's name, as docs/robot-link.md spells it.
  {
    auto db = Database::Open(path_);
    ASSERT_TRUE(db);
    auto stmt = db->Prepare("SELECT state FROM commands WHERE id = ?");
    ASSERT_TRUE(stmt);
    stmt->Bind(1, c.id);
    ASSERT_TRUE(stmt->Step().value_or(false));
    EXPECT_EQ(stmt->ColumnText(0), "running");
  }
}

// A command the last run sent and no robot answered ends as timeout at the
// next start; answered ones stay as they were.
TEST_F(StationStoreTest, UnansweredCommandsOfTheLastRunExpire) {
  auto store = StationStore::Open(path_);
  ASSERT_TRUE(store);
  CommandRecord sent;
  sent.robot = "ugv1";
  sent.command = "return_home";
  sent.args_json = "{}";
  CommandRecord done = sent;
  done.state = CommandState::kDone;
  done.message = "home";
  ASSERT_TRUE(store->InsertCommand(sent));
  ASSERT_TRUE(store->InsertCommand(done));
  auto n = store->ExpireUnansweredCommands(FromUnixSeconds(90), "no answer");
  ASSERT_TRUE(n);
  EXPECT_EQ(*n, 1);
  auto list = store->ListCommands("ugv1", 10);
  ASSERT_TRUE(list);
  ASSERT_EQ(list->size(), 2u);
  EXPECT_EQ((*list)[0].state, CommandState::kDone);  // Newest first.
  EXPECT_EQ((*list)[0].message, "home");
  EXPECT_EQ((*list)[1].state, CommandState::kTimeout);
  EXPECT_EQ((*list)[1].message, "no answer");
  EXPECT_EQ((*list)[1].updated, FromUnixSeconds(90));
  EXPECT_EQ(*store->ExpireUnansweredCommands(FromUnixSeconds(91), "x"), 0);
}

// A state this station does not know (a newer station wrote the row) is
// listed as failed, saying so, instead of dropping the command.
TEST_F(StationStoreTest, ACommandInAnUnknownStateIsListedAsFailedSayingSo) {
  auto store = StationStore::Open(path_);
  ASSERT_TRUE(store);
  CommandRecord c;
  c.robot = "ugv1";
  c.command = "stop";
  c.args_json = "{}";
  c.message = "halted";
  auto id = store->InsertCommand(c);
  ASSERT_TRUE(id);
  {
    auto db = Database::Open(path_);
    ASSERT_TRUE(db);
    auto stmt =
        db->Prepare("UPDATE commands SET state = 'paused' WHERE id = ?");
    ASSERT_TRUE(stmt);
    stmt->Bind(1, *id);
    ASSERT_TRUE(stmt->Run());
  }
  auto list = store->ListCommands("ugv1", 10);
  ASSERT_TRUE(list);
  ASSERT_EQ(list->size(), 1u);
  EXPECT_EQ((*list)[0].state, CommandState::kFailed);
  EXPECT_EQ((*list)[0].message,
            "unknown state 'paused' in the database: halted");
}

// A file as a schema 10 station left it (the first ten migrations, rows
// written by that station's SQL) moves to 11 with every row and value as it
// was, every index, and its unique and foreign keys still enforced.
TEST_F(StationStoreTest, MigratesASchemaTenFileKeepingEveryRowAndConstraint) {
  {
    auto db = Database::Open(path_);
    ASSERT_TRUE(db) << db.error().message;
    ASSERT_TRUE(MigrateStationSchemaTo(*db, 10));
    EXPECT_EQ(*db->UserVersion(), 10);
    // 1: acknowledged, escalated and cleared; 2: the same reading's TWA
    // alarm; 3: a robot's warning with its own fix; 4: from before boot
    // ids. Values with fractions, so a type or column mix-up shows.
    auto s = db->Exec(R"sql(
INSERT INTO alarms (id, time_ns, received_ns, robot, sensor_id, seq, gas,
  value, unit, level, threshold, x_m, y_m, z_m, lat_deg, lon_deg, alt_m,
  boot_id, source, robot_time_ns, acked_by, acked_ns, mgrs, condition, state,
  peak_value, peak_x_m, peak_y_m, peak_z_m, peak_time_ns, cleared_ns, georef,
  sensor_flags, calibration_id) VALUES
(1, 1797052000000000001, 1797052000200000000, 'ugv1', 'gas-H2S', 5, 'H2S',
  12.5, 'ppm', 'A2', 10, 20.5, 15.25, 0.75, 50.9301234, 13.3405678, 401.5,
  'boot-1', 'station', 1797051990000000000, 'maria', 1797052050000000000,
  '33UUS6860237100', 'level', 'cleared', 31.25, 22.5, 16.125, 0.5,
  1797052003000000000, 1797052060000000000, 'site_frame', 'bump_failed', 7),
(2, 1797052000000000001, 1797052000200000000, 'ugv1', 'gas-H2S', 5, 'H2S',
  12.5, 'ppm', 'A1', 5, 20.5, 15.25, 0.75, 50.9301234, 13.3405678, 401.5,
  'boot-1', 'station', 1797051990000000000, '', 0, '33UUS6860237100', 'twa',
  'active', 12.5, 20.5, 15.25, 0.75, 1797052000000000001, 0, 'site_frame',
  '', 0),
(3, 1797052100000000000, 1797052100500000000, 'ugv2', 'gas-CH4', 9, 'CH4',
  1.125, '%vol', 'IDLH', 1, -3.5, 7.0625, 1.25, 50.9299, 13.3399, 399.25,
  'boot-2', 'robot', 1797052099000000000, '', 0, '33UUS6860137000', 'level',
  'active', 1.375, -3.75, 7.125, 1.5, 1797052101000000000, 0, 'robot_gps',
  '', 0),
(4, 1797050000000000000, 1797050000000000000, 'uav1', 'gas-CO', 3, 'CO', 40,
  'ppm', 'A1', 35, 1, 2, 0, 50.9, 13.3, 400, '', 'station', 0, 'op',
  1797050100000000000, '', 'level', 'cleared', 40, 1, 2, 0,
  1797050000000000000, 1797050100000000000, 'site_frame', '', 0);
INSERT INTO alarm_events (id, alarm_id, type, time_ns, level, value, x_m, y_m,
  user) VALUES
(1, 1, 'raised', 1797052000000000001, 'A1', 12.5, 20.5, 15.25, ''),
(2, 1, 'escalated', 1797052003000000000, 'A2', 31.25, 22.5, 16.125, ''),
(3, 1, 'acknowledged', 1797052050000000000, 'A2', 31.25, 22.5, 16.125,
  'maria'),
(4, 1, 'cleared', 1797052060000000000, 'A2', 2.5, 21.5, 15.5, ''),
(5, 3, 'raised', 1797052100000000000, 'IDLH', 1.125, -3.5, 7.0625, '');
INSERT INTO gas_readings (id, robot, boot_id, seq, sensor_id, gas, time_ns,
  received_ns, x_m, y_m, z_m, value, unit, raw_value, raw_unit,
  temperature_c, humidity_pct, uptime_s, cross_correction, calibration_id,
  flags) VALUES
(1, 'ugv1', 'boot-1', 5, 'co', 'CO', 1797052000000000001,
  1797052000200000000, 1.5, -2.25, 0.3, 41.5, 'ppm', 3.305, 'uA', 21.5, 55.25,
  3600.5, 0.25, 2, ''),
(2, 'ugv1', 'boot-1', 6, 'co', 'CO', 1797052001000000000,
  1797052001200000000, 1.75, -2.5, 0.3, 3.0, 'ppm', NULL, '', NULL, NULL, NULL,
  0, 0, 'warming_up'),
(3, 'ugv2', '', 1, 'h2s', 'H2S', 1797052002000000000, 1797052002000000000,
  -7.125, 0, 0.5, 0.5, 'ppm', 0.125, 'uA', 19.0, NULL, 12, 0, 0, 'cal_due');
INSERT INTO gas_reading_revisions (id, reading_id, value, calibration_id,
  flags, replaced_ns) VALUES
(1, 1, 40.0, 1, '', 1797052500000000000),
(2, 1, 40.75, 1, 'cal_due', 1797052600000000000),
(3, 3, 0.375, 0, '', 1797052700000000000);
)sql");
    ASSERT_TRUE(s) << s.error().message;
  }
  const auto alarms = Rows("SELECT * FROM alarms ORDER BY id");
  const auto events = Rows("SELECT * FROM alarm_events ORDER BY id");
  const auto readings = Rows("SELECT * FROM gas_readings ORDER BY id");
  const auto revisions =
      Rows("SELECT * FROM gas_reading_revisions ORDER BY id");
  const auto where = Rows("SELECT * FROM alarms_where ORDER BY id");
  ASSERT_EQ(alarms.size(), 4u);
  ASSERT_EQ(alarms[0].size(), 34u);
  ASSERT_EQ(events.size(), 5u);
  ASSERT_EQ(readings.size(), 3u);
  ASSERT_EQ(revisions.size(), 3u);
  ASSERT_EQ(where.size(), 4u);

  auto store = StationStore::Open(path_);
  ASSERT_TRUE(store) << store.error().message;
  EXPECT_EQ(Rows("PRAGMA user_version")[0][0], "i:11");
  // Every value as it was, in the same columns.
  EXPECT_EQ(Rows("SELECT * FROM alarms ORDER BY id"), alarms);
  EXPECT_EQ(Rows("SELECT * FROM alarm_events ORDER BY id"), events);
  EXPECT_EQ(Rows("SELECT * FROM gas_reading_revisions ORDER BY id"), revisions);
  EXPECT_EQ(Rows("SELECT * FROM alarms_where ORDER BY id"), where);
  auto readings_with_placement = readings;
  for (auto& row : readings_with_placement) row.push_back("t:");
  EXPECT_EQ(Rows("SELECT * FROM gas_readings ORDER BY id"),
            readings_with_placement);

  // And through the API, field by field.
  auto first = store->FindAlarm(1);
  ASSERT_TRUE(first && first->has_value());
  const AlarmRecord& a = **first;
  EXPECT_EQ(a.time.time_since_epoch().count(), 1797052000000000001);
  EXPECT_EQ(a.received.time_since_epoch().count(), 1797052000200000000);
  EXPECT_EQ(a.robot_time.time_since_epoch().count(), 1797051990000000000);
  EXPECT_EQ(a.robot, "ugv1");
  EXPECT_EQ(a.sensor_id, "gas-H2S");
  EXPECT_EQ(a.seq, 5u);
  EXPECT_EQ(a.boot_id, "boot-1");
  EXPECT_EQ(a.gas, "H2S");
  EXPECT_EQ(a.value, 12.5);
  EXPECT_EQ(a.unit, "ppm");
  EXPECT_EQ(a.level, "A2");
  EXPECT_EQ(a.threshold, 10);
  EXPECT_TRUE(a.position_known);
  EXPECT_EQ(a.x_m, 20.5);
  EXPECT_EQ(a.y_m, 15.25);
  EXPECT_EQ(a.z_m, 0.75);
  EXPECT_EQ(a.lat_deg, 50.9301234);
  EXPECT_EQ(a.lon_deg, 13.3405678);
  EXPECT_EQ(a.alt_m, 401.5);
  EXPECT_EQ(a.mgrs, "33UUS6860237100");
  EXPECT_EQ(a.source, "station");
  EXPECT_EQ(a.georef, "site_frame");
  EXPECT_EQ(a.sensor_flags, "bump_failed");
  EXPECT_EQ(a.calibration_id, 7);
  EXPECT_EQ(a.acked_by, "maria");
  EXPECT_EQ(a.acked.time_since_epoch().count(), 1797052050000000000);
  EXPECT_EQ(a.condition, "level");
  EXPECT_EQ(a.state, AlarmState::kCleared);
  EXPECT_EQ(a.peak_value, 31.25);
  EXPECT_TRUE(a.peak_position_known);
  EXPECT_EQ(a.peak_x_m, 22.5);
  EXPECT_EQ(a.peak_y_m, 16.125);
  EXPECT_EQ(a.peak_z_m, 0.5);
  EXPECT_EQ(a.peak_time.time_since_epoch().count(), 1797052003000000000);
  EXPECT_EQ(a.cleared.time_since_epoch().count(), 1797052060000000000);
  auto warning = store->FindAlarm(3);
  ASSERT_TRUE(warning && warning->has_value());
  EXPECT_EQ((*warning)->source, "robot");
  EXPECT_EQ((*warning)->georef, "robot_gps");
  EXPECT_TRUE((*warning)->position_known);
  EXPECT_EQ((*warning)->y_m, 7.0625);
  EXPECT_EQ((*warning)->lat_deg, 50.9299);
  auto steps = store->ListAlarmEvents(1);
  ASSERT_TRUE(steps);
  ASSERT_EQ(steps->size(), 4u);
  EXPECT_EQ((*steps)[2].id, 3);
  EXPECT_EQ((*steps)[2].alarm_id, 1);
  EXPECT_EQ((*steps)[2].type, AlarmStep::kAcknowledged);
  EXPECT_EQ((*steps)[2].time.time_since_epoch().count(), 1797052050000000000);
  EXPECT_EQ((*steps)[2].level, "A2");
  EXPECT_EQ((*steps)[2].value, 31.25);
  EXPECT_TRUE((*steps)[2].position_known);
  EXPECT_EQ((*steps)[2].x_m, 22.5);
  EXPECT_EQ((*steps)[2].y_m, 16.125);
  EXPECT_EQ((*steps)[2].user, "maria");
  AlarmQuery acked;
  acked.acknowledged = true;
  EXPECT_EQ(*store->CountAlarms(acked), 2);  // 1 and 4.
  AlarmQuery box;  // Alarms 1 and 2, from the R*Tree kept as it was.
  box.box = AlarmQuery::Box{20, 15, 21, 16};
  EXPECT_EQ(*store->CountAlarms(box), 2);

  auto sensors = SensorStore::Open(path_);
  ASSERT_TRUE(sensors) << sensors.error().message;
  auto stored = sensors->ListReadings({});
  ASSERT_TRUE(stored);
  ASSERT_EQ(stored->size(), 3u);
  const GasReadingRecord& r = (*stored)[0];
  EXPECT_EQ(r.id, 1);
  EXPECT_EQ(r.robot, "ugv1");
  EXPECT_EQ(r.boot_id, "boot-1");
  EXPECT_EQ(r.seq, 5u);
  EXPECT_EQ(r.sensor_id, "co");
  EXPECT_EQ(r.gas, "CO");
  EXPECT_EQ(r.time.time_since_epoch().count(), 1797052000000000001);
  EXPECT_EQ(r.received.time_since_epoch().count(), 1797052000200000000);
  EXPECT_TRUE(r.position_known);
  EXPECT_EQ(r.x_m, 1.5);
  EXPECT_EQ(r.y_m, -2.25);
  EXPECT_EQ(r.z_m, 0.3);
  EXPECT_EQ(r.value, 41.5);
  EXPECT_EQ(r.unit, "ppm");
  EXPECT_EQ(r.raw_value, 3.305);
  EXPECT_EQ(r.raw_unit, "uA");
  EXPECT_EQ(r.temperature_c, 21.5);
  EXPECT_EQ(r.humidity_pct, 55.25);
  EXPECT_EQ(r.uptime_s, 3600.5);
  EXPECT_EQ(r.cross_correction, 0.25);
  EXPECT_EQ(r.calibration_id, 2);
  EXPECT_EQ(r.flags, "");
  EXPECT_EQ(r.placement, "");  // Stored before v11.
  EXPECT_EQ(r.revisions, 2);
  EXPECT_FALSE((*stored)[1].raw_value.has_value());
  EXPECT_FALSE((*stored)[1].temperature_c.has_value());
  EXPECT_EQ((*stored)[1].flags, "warming_up");
  auto kept = sensors->ListRevisions(1);
  ASSERT_TRUE(kept);
  ASSERT_EQ(kept->size(), 2u);
  EXPECT_EQ((*kept)[1].value, 40.75);
  EXPECT_EQ((*kept)[1].calibration_id, 1);
  EXPECT_EQ((*kept)[1].flags, "cal_due");
  EXPECT_EQ((*kept)[1].replaced.time_since_epoch().count(),
            1797052600000000000);

  // Every index and trigger again, on the new tables; no old table left;
  // the children refer to the new parents by their names.
  std::set<std::string> names;
  for (const auto& row :
       Rows("SELECT name || ' ON ' || tbl_name FROM sqlite_master WHERE type "
            "IN ('index', 'trigger') AND name NOT LIKE 'sqlite_%'")) {
    names.insert(row[0].substr(2));
  }
  for (const char* expected :
       {"alarms_by_time ON alarms", "alarms_once ON alarms",
        "alarms_by_gas ON alarms", "alarms_by_robot ON alarms",
        "alarms_by_level ON alarms", "alarms_unacknowledged ON alarms",
        "alarms_active ON alarms", "alarms_where_insert ON alarms",
        "alarms_where_delete ON alarms",
        "alarm_events_by_alarm ON alarm_events",
        "gas_readings_once ON gas_readings",
        "gas_readings_by_sensor ON gas_readings",
        "gas_readings_by_time ON gas_readings",
        "gas_reading_revisions_by_reading ON gas_reading_revisions",
        "odometry_corrections_by_boot ON odometry_corrections"}) {
    EXPECT_EQ(names.count(expected), 1u) << expected;
  }
  EXPECT_TRUE(
      Rows("SELECT name FROM sqlite_master WHERE name LIKE '%_v10'").empty());
  EXPECT_EQ(Rows("SELECT sql LIKE '%REFERENCES alarms (id)%' FROM "
                 "sqlite_master WHERE name = 'alarm_events'")[0][0],
            "i:1");
  EXPECT_EQ(Rows("SELECT sql LIKE '%REFERENCES gas_readings (id)%' FROM "
                 "sqlite_master WHERE name = 'gas_reading_revisions'")[0][0],
            "i:1");
  EXPECT_TRUE(Rows("PRAGMA foreign_key_check").empty());
  EXPECT_EQ(Rows("PRAGMA integrity_check")[0][0], "t:ok");

  // The unique keys hold as before.
  AlarmRecord again = a;
  EXPECT_EQ(store->InsertAlarm(again).error().code, "duplicate");
  again.condition = "twa";
  EXPECT_EQ(store->InsertAlarm(again).error().code, "duplicate");
  again.condition = "o2_low";  // Another condition of the same reading.
  auto added = store->InsertAlarm(again);
  ASSERT_TRUE(added) << added.error().message;
  EXPECT_EQ(*added, 5);
  box.box = AlarmQuery::Box{20, 15, 21, 16};  // The new trigger indexes it.
  EXPECT_EQ(*store->CountAlarms(box), 3);
  GasReadingRecord resent = r;
  resent.id = 0;
  resent.value = 99;
  EXPECT_EQ(*sensors->InsertReadings({resent}), 0);  // Stored once.
  resent.boot_id = "";  // No boot: no uniqueness claimed, as before.
  EXPECT_EQ(*sensors->InsertReadings({resent}), 1);
  EXPECT_EQ(sensors->ListReadings({})->size(), 4u);
  // And the foreign keys: no step of an alarm that is not there.
  AlarmEventRecord orphan = (*steps)[0];
  orphan.alarm_id = 999;
  EXPECT_FALSE(store->InsertAlarmEvent(orphan));
  orphan.alarm_id = 4;
  EXPECT_TRUE(store->InsertAlarmEvent(orphan));
  auto raw = Database::Open(path_);
  ASSERT_TRUE(raw);
  EXPECT_FALSE(
      raw->Exec("INSERT INTO gas_reading_revisions (reading_id, "
                "value, calibration_id, flags, replaced_ns) VALUES "
                "(999, 1, 0, '', 0)"));
  EXPECT_FALSE(raw->Exec("DELETE FROM alarms WHERE id = 1"));  // Has steps.
  EXPECT_EQ(*store->CountAlarms(), 5);
}

// A position the station could not place is NULL in the file, never 0,
// and reads back as unknown; a known (0, 0) stays known.
TEST_F(StationStoreTest, AnUnknownPositionIsNullNotZero) {
  auto store = StationStore::Open(path_);
  ASSERT_TRUE(store);
  AlarmRecord unknown = Alarm(100, "CO", "A1");
  unknown.position_known = false;
  unknown.peak_position_known = false;
  unknown.x_m = 5;  // Whatever it says: not stored.
  unknown.peak_x_m = 6;
  unknown.mgrs = "33UUS6860237100";
  auto unknown_id = store->InsertAlarm(unknown);
  ASSERT_TRUE(unknown_id) << unknown_id.error().message;
  AlarmRecord origin = Alarm(101, "CO", "A1");
  origin.x_m = origin.y_m = origin.z_m = 0;
  auto origin_id = store->InsertAlarm(origin);
  ASSERT_TRUE(origin_id);

  const std::string id = std::to_string(*unknown_id);
  EXPECT_EQ(Rows("SELECT x_m IS NULL, y_m IS NULL, z_m IS NULL, lat_deg IS "
                 "NULL, lon_deg IS NULL, alt_m IS NULL, mgrs, peak_x_m IS "
                 "NULL, peak_y_m IS NULL, peak_z_m IS NULL FROM alarms WHERE "
                 "id = " +
                 id),
            (std::vector<std::vector<std::string>>{{"i:1", "i:1", "i:1", "i:1",
                                                    "i:1", "i:1", "t:", "i:1",
                                                    "i:1", "i:1"}}));
  EXPECT_TRUE(Rows("SELECT id FROM alarms_where WHERE id = " + id).empty());
  EXPECT_EQ(Rows("SELECT x_m, y_m FROM alarms WHERE id = " +
                 std::to_string(*origin_id)),
            (std::vector<std::vector<std::string>>{{"r:0x0p+0", "r:0x0p+0"}}));

  auto back = store->FindAlarm(*unknown_id);
  ASSERT_TRUE(back && back->has_value());
  EXPECT_FALSE((*back)->position_known);
  EXPECT_FALSE((*back)->peak_position_known);
  EXPECT_EQ((*back)->x_m, 0);
  EXPECT_EQ((*back)->peak_x_m, 0);
  EXPECT_EQ((*back)->lat_deg, 0);
  EXPECT_EQ((*back)->mgrs, "");
  EXPECT_EQ((*back)->gas, "CO");
  auto at_origin = store->FindAlarm(*origin_id);
  ASSERT_TRUE(at_origin && at_origin->has_value());
  EXPECT_TRUE((*at_origin)->position_known);
  EXPECT_TRUE((*at_origin)->peak_position_known);

  AlarmEventRecord step;
  step.alarm_id = *unknown_id;
  step.type = AlarmStep::kRaised;
  step.level = "A1";
  step.x_m = 3;
  step.position_known = false;
  ASSERT_TRUE(store->InsertAlarmEvent(step));
  step.position_known = true;
  step.x_m = 0;
  ASSERT_TRUE(store->InsertAlarmEvent(step));
  EXPECT_EQ(
      Rows("SELECT x_m IS NULL, y_m IS NULL FROM alarm_events ORDER BY "
           "id"),
      (std::vector<std::vector<std::string>>{{"i:1", "i:1"}, {"i:0", "i:0"}}));
  auto steps = store->ListAlarmEvents(*unknown_id);
  ASSERT_TRUE(steps);
  ASSERT_EQ(steps->size(), 2u);
  EXPECT_FALSE((*steps)[0].position_known);
  EXPECT_EQ((*steps)[0].x_m, 0);
  EXPECT_TRUE((*steps)[1].position_known);

  // The peak alone: the lifecycle writes NULL while it is unknown.
  AlarmRecord lifecycle = **back;
  lifecycle.level = "A2";
  lifecycle.peak_x_m = 7;
  ASSERT_TRUE(store->UpdateAlarmLifecycle(lifecycle));
  EXPECT_EQ(
      Rows("SELECT peak_x_m IS NULL, peak_y_m IS NULL, peak_z_m IS "
           "NULL, level FROM alarms WHERE id = " +
           id),
      (std::vector<std::vector<std::string>>{{"i:1", "i:1", "i:1", "t:A2"}}));
  lifecycle.peak_position_known = true;
  lifecycle.peak_y_m = 0.5;
  lifecycle.peak_z_m = 0;
  ASSERT_TRUE(store->UpdateAlarmLifecycle(lifecycle));
  EXPECT_EQ(Rows("SELECT peak_x_m, peak_y_m, peak_z_m, x_m IS NULL FROM "
                 "alarms WHERE id = " +
                 id),
            (std::vector<std::vector<std::string>>{
                {"r:0x1.cp+2", "r:0x1p-1", "r:0x0p+0", "i:1"}}));
}

// The box filter, regeoreferencing and moving an alarm all leave an alarm
// of unknown position where it belongs: nowhere.
TEST_F(StationStoreTest, AnAlarmOfUnknownPositionIsInNoBox) {
  auto store = StationStore::Open(path_);
  ASSERT_TRUE(store);
  AlarmRecord unknown = Alarm(100, "CO", "A1");
  unknown.position_known = false;
  auto unknown_id = store->InsertAlarm(unknown);
  ASSERT_TRUE(unknown_id);
  AlarmRecord known = Alarm(101, "CO", "A1");  // At (20.5, 15.25).
  auto known_id = store->InsertAlarm(known);
  ASSERT_TRUE(known_id);
  auto in_box = [&](double x0, double y0, double x1, double y1) {
    AlarmQuery q;
    q.box = AlarmQuery::Box{x0, y0, x1, y1};
    auto rows = store->ListAlarms(q);
    EXPECT_TRUE(rows);
    std::vector<int64_t> ids;
    for (const auto& a : rows.value_or(std::vector<AlarmRecord>{})) {
      ids.push_back(a.id);
    }
    EXPECT_EQ(static_cast<int64_t>(ids.size()),
              store->CountAlarms(q).value_or(-1));
    return ids;
  };
  using Ids = std::vector<int64_t>;
  EXPECT_EQ(in_box(-1, -1, 1, 1), Ids{});  // Not at (0, 0).
  EXPECT_EQ(in_box(-1e6, -1e6, 1e6, 1e6), Ids{*known_id});
  EXPECT_EQ(*store->CountAlarms(), 2);  // Without a box it is listed.

  // Regeoreferencing skips it: nothing to re-reference.
  auto frame = geo::LocalFrame::Create({{50.9296, 13.34, 400}, 0.25});
  ASSERT_TRUE(frame);
  auto page = store->RegeoreferenceAlarms(*frame, 0, *known_id, 10);
  ASSERT_TRUE(page) << page.error().message;
  EXPECT_EQ(page->updated, 1);
  EXPECT_EQ(page->last_id, *known_id);
  const std::string id = std::to_string(*unknown_id);
  EXPECT_EQ(
      Rows("SELECT lat_deg IS NULL, lon_deg IS NULL, alt_m IS NULL, "
           "mgrs FROM alarms WHERE id = " +
           id),
      (std::vector<std::vector<std::string>>{{"i:1", "i:1", "i:1", "t:"}}));
  const auto g = frame->ToGeodetic(20.5, 15.25, 0);
  EXPECT_EQ((*store->FindAlarm(*known_id))->lat_deg, g.lat_deg);
  // A page of only unknown ones is the end.
  page = store->RegeoreferenceAlarms(*frame, 0, *unknown_id, 10);
  ASSERT_TRUE(page);
  EXPECT_EQ(page->updated, 0);
  EXPECT_EQ(page->last_id, 0);

  // Known -> unknown: out of every box; and back, where it is now.
  AlarmRecord moved = **store->FindAlarm(*known_id);
  moved.position_known = false;
  moved.peak_position_known = false;
  ASSERT_TRUE(store->UpdateAlarmPosition(moved));
  EXPECT_EQ(in_box(-1e6, -1e6, 1e6, 1e6), Ids{});
  EXPECT_EQ(
      Rows("SELECT x_m IS NULL, lat_deg IS NULL, peak_x_m IS NULL, "
           "mgrs FROM alarms WHERE id = " +
           std::to_string(*known_id)),
      (std::vector<std::vector<std::string>>{{"i:1", "i:1", "i:1", "t:"}}));
  EXPECT_FALSE((*store->FindAlarm(*known_id))->position_known);
  moved.position_known = true;
  moved.peak_position_known = true;
  moved.x_m = 31;
  moved.y_m = 2.5;
  moved.peak_x_m = 31.5;
  ASSERT_TRUE(store->UpdateAlarmPosition(moved));
  EXPECT_EQ(in_box(30, 2, 32, 3), Ids{*known_id});
  EXPECT_EQ(in_box(20, 15, 21, 16), Ids{});
  auto back = store->FindAlarm(*known_id);
  EXPECT_TRUE((*back)->position_known);
  EXPECT_EQ((*back)->x_m, 31);
  EXPECT_EQ((*back)->peak_x_m, 31.5);
  EXPECT_EQ((*back)->lat_deg, g.lat_deg);
  // The one unknown from the start, placed at last.
  AlarmRecord placed = **store->FindAlarm(*unknown_id);
  placed.position_known = true;
  placed.x_m = -4;
  placed.y_m = -4;
  ASSERT_TRUE(store->UpdateAlarmPosition(placed));
  EXPECT_EQ(in_box(-5, -5, -3, -3), Ids{*unknown_id});
  EXPECT_EQ(in_box(-1e6, -1e6, 1e6, 1e6), (Ids{*known_id, *unknown_id}));
  // Moving it twice leaves one entry in the index, not two.
  ASSERT_TRUE(store->UpdateAlarmPosition(placed));
  EXPECT_EQ(Rows("SELECT COUNT(*) FROM alarms_where")[0][0], "i:2");
}

TEST_F(StationStoreTest, OdometryCorrectionsAreKeptPerBootNewestLast) {
  {
    auto store = StationStore::Open(path_);
    ASSERT_TRUE(store);
    std::vector<OdometryCorrectionRecord> records;
    for (int t : {5, 1, 3, 2, 4}) {  // Out of order.
      records.push_back({"ugv1", "boot-a", FromUnixSeconds(1000 + t), 0.5 * t,
                         -0.25 * t, 0.01 * t});
    }
    records.push_back({"ugv1", "boot-b", FromUnixSeconds(2000), 9, 9, 0.9});
    records.push_back({"ugv2", "boot-a", FromUnixSeconds(2000), 8, 8, 0.8});
    ASSERT_TRUE(store->SaveOdometryCorrections(records));
    ASSERT_TRUE(store->SaveOdometryCorrections({}));
    OdometryCorrectionRecord bad{"ugv1", "boot-a",     FromUnixSeconds(3000),
                                 1,      std::nan(""), 0};
    EXPECT_EQ(store->SaveOdometryCorrections({records[0], bad}).error().code,
              "bad_odometry_correction");
    bad.y_m = 0;
    bad.robot = "";
    EXPECT_FALSE(store->SaveOdometryCorrections({bad}));
  }
  auto store = StationStore::Open(path_);  // As a restarted station.
  ASSERT_TRUE(store);
  auto newest = store->LoadOdometryCorrections("ugv1", "boot-a", 3);
  ASSERT_TRUE(newest) << newest.error().message;
  ASSERT_EQ(newest->size(), 3u);
  for (int i = 0; i < 3; ++i) {
    const int t = 3 + i;  // The newest three, oldest first.
    const OdometryCorrectionRecord& r = (*newest)[static_cast<size_t>(i)];
    EXPECT_EQ(r.robot, "ugv1");
    EXPECT_EQ(r.boot_id, "boot-a");
    EXPECT_EQ(r.robot_time, FromUnixSeconds(1000 + t));
    EXPECT_EQ(r.x_m, 0.5 * t);
    EXPECT_EQ(r.y_m, -0.25 * t);
    EXPECT_EQ(r.yaw_rad, 0.01 * t);
  }
  auto all = store->LoadOdometryCorrections("ugv1", "boot-a", 1'000'000);
  ASSERT_TRUE(all);
  ASSERT_EQ(all->size(), 5u);  // Not boot-b's, not ugv2's, not the refused.
  for (size_t i = 0; i < all->size(); ++i) {
    EXPECT_EQ((*all)[i].robot_time,
              FromUnixSeconds(1000 + static_cast<double>(i + 1)));
  }
  auto other = store->LoadOdometryCorrections("ugv1", "boot-b", 10);
  ASSERT_TRUE(other);
  ASSERT_EQ(other->size(), 1u);
  EXPECT_EQ((*other)[0].x_m, 9);
  EXPECT_TRUE(store->LoadOdometryCorrections("ugv3", "boot-a", 10)->empty());
  EXPECT_EQ(store->LoadOdometryCorrections("ugv1", "boot-a", 0).error().code,
            "bad_limit");
  EXPECT_EQ(
      store->LoadOdometryCorrections("ugv1", "boot-a", 1'000'001).error().code,
      "bad_limit");
  // A new boot of ugv1 prunes its other boots, not another robot's.
  auto pruned = store->PruneOdometryCorrections("ugv1", "boot-b");
  ASSERT_TRUE(pruned) << pruned.error().message;
  EXPECT_EQ(*pruned, 5);
  EXPECT_TRUE(store->LoadOdometryCorrections("ugv1", "boot-a", 10)->empty());
  EXPECT_EQ(store->LoadOdometryCorrections("ugv1", "boot-b", 10)->size(), 1u);
  EXPECT_EQ(store->LoadOdometryCorrections("ugv2", "boot-a", 10)->size(), 1u);
}

}  // namespace
}  // namespace canary::storage
