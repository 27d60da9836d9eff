#include "storage/station_store.h"

#include <algorithm>

namespace canary::storage {
namespace {

int64_t ToNs(Time t) { return t.time_since_epoch().count(); }
Time FromNs(int64_t ns) { return Time(std::chrono::nanoseconds(ns)); }

// Each entry takes the schema from version i to i + 1. Never edit a shipped
// entry: add a new one.
constexpr const char* kMigrations[] = {
    R"sql(
CREATE TABLE alarms (
  id INTEGER PRIMARY KEY,
  time_ns INTEGER NOT NULL,
  received_ns INTEGER NOT NULL,
  robot TEXT NOT NULL,
  sensor_id TEXT NOT NULL,
  seq INTEGER NOT NULL,
  gas TEXT NOT NULL,
  value REAL NOT NULL,
  unit TEXT NOT NULL,
  level TEXT NOT NULL CHECK (level IN ('A1', 'A2', 'IDLH')),
  threshold REAL NOT NULL,
  x_m REAL NOT NULL,
  y_m REAL NOT NULL,
  z_m REAL NOT NULL,
  lat_deg REAL NOT NULL CHECK (lat_deg BETWEEN -90 AND 90),
  lon_deg REAL NOT NULL CHECK (lon_deg BETWEEN -180 AND 180),
  alt_m REAL NOT NULL
);
CREATE INDEX alarms_by_time ON alarms (time_ns);
CREATE TABLE robots (
  id TEXT PRIMARY KEY,
  kind TEXT NOT NULL CHECK (kind IN ('ugv', 'uav')),
  first_seen_ns INTEGER NOT NULL,
  last_seen_ns INTEGER NOT NULL
);
)sql",
    // v2: which boot of the robot sent the reading, so a reading resent
    // after a station restart cannot raise its alarm twice.
    R"sql(
ALTER TABLE alarms ADD COLUMN boot_id TEXT NOT NULL DEFAULT '';
CREATE UNIQUE INDEX alarms_once ON alarms (robot, boot_id, seq) WHERE boot_id != '';
)sql",
};
constexpr int64_t kMigrationCount =
    sizeof(kMigrations) / sizeof(kMigrations[0]);
static_assert(kMigrationCount == kSchemaVersion);

constexpr const char* kAlarmColumns =
    "id, time_ns, received_ns, robot, sensor_id, seq, gas, value, unit, level, "
    "threshold, "
    "x_m, y_m, z_m, lat_deg, lon_deg, alt_m";

AlarmRecord ReadAlarm(const Statement& s) {
  AlarmRecord a;
  a.id = s.ColumnInt(0);
  a.time = FromNs(s.ColumnInt(1));
  a.received = FromNs(s.ColumnInt(2));
  a.robot = s.ColumnText(3);
  a.sensor_id = s.ColumnText(4);
  a.seq = static_cast<uint64_t>(s.ColumnInt(5));
  a.gas = s.ColumnText(6);
  a.value = s.ColumnDouble(7);
  a.unit = s.ColumnText(8);
  a.level = s.ColumnText(9);
  a.threshold = s.ColumnDouble(10);
  a.x_m = s.ColumnDouble(11);
  a.y_m = s.ColumnDouble(12);
  a.z_m = s.ColumnDouble(13);
  a.lat_deg = s.ColumnDouble(14);
  a.lon_deg = s.ColumnDouble(15);
  a.alt_m = s.ColumnDouble(16);
  return a;
}

}  // namespace

Result<StationStore> StationStore::Open(const std::string& path) {
  auto db = Database::Open(path);
  if (!db) return Unexpected{db.error()};
  StationStore store(std::move(db.value()));
  if (auto s = store.Migrate(); !s) return Unexpected{s.error()};
  return store;
}

Status StationStore::Migrate() {
  auto version = db_.UserVersion();
  if (!version) return Unexpected{version.error()};
  if (*version > kSchemaVersion) {
    return MakeError("schema_too_new",
                     "database schema version " + std::to_string(*version) +
                         " is newer than this station (" +
                         std::to_string(kSchemaVersion) + ")");
  }
  for (int64_t v = *version; v < kSchemaVersion; ++v) {
    Transaction tx(db_);
    if (!tx.begin_status()) return tx.begin_status();
    if (auto s = db_.Exec(kMigrations[v]); !s) return s;
    if (auto s = db_.Exec("PRAGMA user_version = " + std::to_string(v + 1)); !s)
      return s;
    if (auto s = tx.Commit(); !s) return s;
  }
  return OkStatus();
}

Result<int64_t> StationStore::InsertAlarm(const AlarmRecord& a) {
  auto stmt = db_.Prepare(
      "INSERT INTO alarms (time_ns, received_ns, robot, sensor_id, seq, gas, "
      "value, unit, level, "
      "threshold, x_m, y_m, z_m, lat_deg, lon_deg, alt_m, boot_id) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, ToNs(a.time))
      .Bind(2, ToNs(a.received))
      .Bind(3, a.robot)
      .Bind(4, a.sensor_id)
      .Bind(5, static_cast<int64_t>(a.seq))
      .Bind(6, a.gas)
      .Bind(7, a.value)
      .Bind(8, a.unit)
      .Bind(9, a.level)
      .Bind(10, a.threshold)
      .Bind(11, a.x_m)
      .Bind(12, a.y_m)
      .Bind(13, a.z_m)
      .Bind(14, a.lat_deg)
      .Bind(15, a.lon_deg)
      .Bind(16, a.alt_m)
      .Bind(17, a.boot_id);
  if (auto s = stmt->Run(); !s) {
    if (db_.LastErrorWasUniqueViolation()) {
      return MakeError("duplicate", "alarm for robot " + a.robot + " seq " +
                                        std::to_string(a.seq) +
                                        " is already stored");
    }
    return Unexpected{s.error()};
  }
  return db_.LastInsertRowId();
}

Result<std::vector<AlarmRecord>> StationStore::ListAlarms(int64_t limit,
                                                          int64_t offset) {
  limit = std::clamp<int64_t>(limit, 1, 1000);
  offset = std::max<int64_t>(offset, 0);
  auto stmt = db_.Prepare(std::string("SELECT ") + kAlarmColumns +
                          " FROM alarms ORDER BY id DESC LIMIT ? OFFSET ?");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, limit).Bind(2, offset);
  std::vector<AlarmRecord> out;
  while (true) {
    auto row = stmt->Step();
    if (!row) return Unexpected{row.error()};
    if (!*row) break;
    out.push_back(ReadAlarm(*stmt));
  }
  return out;
}

Result<int64_t> StationStore::CountAlarms() {
  auto stmt = db_.Prepare("SELECT COUNT(*) FROM alarms");
  if (!stmt) return Unexpected{stmt.error()};
  auto row = stmt->Step();
  if (!row) return Unexpected{row.error()};
  return stmt->ColumnInt(0);
}

Status StationStore::UpsertRobot(const RobotRecord& r) {
  auto stmt = db_.Prepare(
      "INSERT INTO robots (id, kind, first_seen_ns, last_seen_ns) VALUES (?, "
      "?, ?, ?) "
      "ON CONFLICT (id) DO UPDATE SET kind = excluded.kind, last_seen_ns = "
      "excluded.last_seen_ns");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, r.id)
      .Bind(2, r.kind)
      .Bind(3, ToNs(r.first_seen))
      .Bind(4, ToNs(r.last_seen));
  return stmt->Run();
}

Result<std::vector<RobotRecord>> StationStore::ListRobots() {
  auto stmt = db_.Prepare(
      "SELECT id, kind, first_seen_ns, last_seen_ns FROM robots ORDER BY id");
  if (!stmt) return Unexpected{stmt.error()};
  std::vector<RobotRecord> out;
  while (true) {
    auto row = stmt->Step();
    if (!row) return Unexpected{row.error()};
    if (!*row) break;
    out.push_back({stmt->ColumnText(0), stmt->ColumnText(1),
                   FromNs(stmt->ColumnInt(2)), FromNs(stmt->ColumnInt(3))});
  }
  return out;
}

}  // namespace canary::storage
