#include "storage/station_store.h"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <random>

#include "common/geo/mgrs.h"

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
  for (const char* type : {"raised", "escalated"}) {
    AlarmEventRecord e;
    e.alarm_id = a.id;
    e.type = type;
    e.time = FromUnixSeconds(1797052001);
    e.level = type[0] == 'r' ? "A1" : "A2";
    e.value = type[0] == 'r' ? 12.5 : 31;
    ASSERT_TRUE(store->InsertAlarmEvent(e).has_value());
  }
  a.state = "cleared";
  a.cleared = FromUnixSeconds(1797052060);
  a.acked_by = "op";
  a.acked = FromUnixSeconds(1797052050);
  ASSERT_TRUE(store->UpdateAlarmLifecycle(a).has_value());
  auto back = store->FindAlarm(a.id);
  ASSERT_TRUE(back.has_value() && back->has_value());
  const AlarmRecord& b = **back;
  EXPECT_EQ(b.level, "A2");
  EXPECT_EQ(b.state, "cleared");
  EXPECT_DOUBLE_EQ(b.peak_value, 31);
  EXPECT_DOUBLE_EQ(b.peak_x_m, 22);
  EXPECT_DOUBLE_EQ(b.value, 12.5);  // The raising reading's.
  EXPECT_NEAR(ToUnixSeconds(b.cleared), 1797052060, 1e-6);
  EXPECT_EQ(b.acked_by, "op");
  auto events = store->ListAlarmEvents(a.id);
  ASSERT_TRUE(events.has_value());
  ASSERT_EQ(events->size(), 2u);
  EXPECT_EQ((*events)[1].type, "escalated");
  EXPECT_FALSE(
      store->FindActiveAlarm("ugv1", "gas-H2S", "H2S", "level")->has_value());
  AlarmQuery q;
  q.state = "active";
  EXPECT_EQ(*store->CountAlarms(q), 1);  // The TWA alarm.
  q.state = "cleared";
  EXPECT_EQ(*store->CountAlarms(q), 1);
  a.id = 9999;
  EXPECT_EQ(store->UpdateAlarmLifecycle(a).error().code, "not_found");
  AlarmEventRecord bad;
  bad.alarm_id = 1;
  bad.type = "exploded";
  EXPECT_FALSE(store->InsertAlarmEvent(bad).has_value());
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
  EXPECT_EQ((*all)[0].state, "active");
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
  c.state = "sent";
  c.created = c.updated = FromUnixSeconds(50);
  auto id = store->InsertCommand(c);
  ASSERT_TRUE(id.has_value());
  c.id = *id;
  c.robot = "ugv2";
  ASSERT_TRUE(store->InsertCommand(c).has_value());
  c.robot = "ugv1";
  c.state = "running";
  c.progress_pct = 40;
  c.updated = FromUnixSeconds(55);
  ASSERT_TRUE(store->UpdateCommand(c));
  auto list = store->ListCommands("ugv1", 10);
  ASSERT_TRUE(list.has_value());
  ASSERT_EQ(list->size(), 1u);
  EXPECT_EQ((*list)[0].state, "running");
  EXPECT_EQ((*list)[0].args_json, R"({"x_m":1,"y_m":2})");
  ASSERT_TRUE((*list)[0].progress_pct.has_value());
  EXPECT_DOUBLE_EQ(*(*list)[0].progress_pct, 40);
  EXPECT_EQ(store->ListCommands("", 10)->size(), 2u);
  EXPECT_FALSE((*store->ListCommands("", 10))[0].progress_pct.has_value());
}

}  // namespace
}  // namespace canary::storage
