#include "storage/station_store.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "common/geo/mgrs.h"

namespace canary::storage {

std::optional<AlarmState> ParseAlarmState(std::string_view name) {
  if (name == "active") return AlarmState::kActive;
  if (name == "cleared") return AlarmState::kCleared;
  return std::nullopt;
}

namespace {
constexpr std::string_view kAlarmStepNames[] = {"raised", "escalated",
                                                "acknowledged", "cleared"};
}  // namespace

std::string_view AlarmStepName(AlarmStep step) {
  return kAlarmStepNames[static_cast<int>(step)];
}

std::optional<AlarmStep> ParseAlarmStep(std::string_view name) {
  for (int i = 0; i < static_cast<int>(std::size(kAlarmStepNames)); ++i) {
    if (kAlarmStepNames[i] == name) return static_cast<AlarmStep>(i);
  }
  return std::nullopt;
}
namespace {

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
    // v3 (robot link 1): robot-side warnings beside the station's alarms,
    // the robot's own clock beside the corrected time, provisioned robots
    // with the hash of their token, the last decided seq per robot (so a
    // restarted station drops resends), and operator commands.
    R"sql(
ALTER TABLE alarms ADD COLUMN source TEXT NOT NULL DEFAULT 'station'
  CHECK (source IN ('station', 'robot'));
ALTER TABLE alarms ADD COLUMN robot_time_ns INTEGER NOT NULL DEFAULT 0;
ALTER TABLE robots ADD COLUMN token_sha256 TEXT NOT NULL DEFAULT '';
ALTER TABLE robots ADD COLUMN provisioned_ns INTEGER NOT NULL DEFAULT 0;
ALTER TABLE robots ADD COLUMN boot_id TEXT NOT NULL DEFAULT '';
ALTER TABLE robots ADD COLUMN last_seq INTEGER NOT NULL DEFAULT 0;
CREATE TABLE commands (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  robot TEXT NOT NULL,
  command TEXT NOT NULL,
  args TEXT NOT NULL,
  state TEXT NOT NULL,
  message TEXT NOT NULL DEFAULT '',
  progress_pct REAL,
  created_ns INTEGER NOT NULL,
  updated_ns INTEGER NOT NULL
);
CREATE INDEX commands_by_robot ON commands (robot, id);
)sql",
    // v4 (accounts): operators with Argon2id password hashes and a role,
    // their sessions (only the hash of the cookie is kept), the audit log,
    // who acknowledged an alarm and who issued a command.
    R"sql(
CREATE TABLE users (
  name TEXT PRIMARY KEY,
  role TEXT NOT NULL CHECK (role IN ('viewer', 'operator', 'admin')),
  password_hash TEXT NOT NULL,
  created_ns INTEGER NOT NULL,
  updated_ns INTEGER NOT NULL,
  disabled INTEGER NOT NULL DEFAULT 0,
  failed_logins INTEGER NOT NULL DEFAULT 0,
  locked_until_ns INTEGER NOT NULL DEFAULT 0,
  last_login_ns INTEGER NOT NULL DEFAULT 0
);
CREATE TABLE sessions (
  token_sha256 TEXT PRIMARY KEY,
  user TEXT NOT NULL REFERENCES users (name) ON DELETE CASCADE,
  csrf_token TEXT NOT NULL,
  created_ns INTEGER NOT NULL,
  expires_ns INTEGER NOT NULL,
  remote TEXT NOT NULL DEFAULT ''
);
CREATE TABLE audit (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  time_ns INTEGER NOT NULL,
  actor TEXT NOT NULL,
  action TEXT NOT NULL,
  target TEXT NOT NULL DEFAULT '',
  outcome TEXT NOT NULL CHECK (outcome IN ('ok', 'denied', 'failed')),
  detail TEXT NOT NULL DEFAULT '',
  remote TEXT NOT NULL DEFAULT ''
);
CREATE INDEX audit_by_action ON audit (action, id);
ALTER TABLE alarms ADD COLUMN acked_by TEXT NOT NULL DEFAULT '';
ALTER TABLE alarms ADD COLUMN acked_ns INTEGER NOT NULL DEFAULT 0;
ALTER TABLE commands ADD COLUMN issued_by TEXT NOT NULL DEFAULT '';
)sql",
    // v5 (alarm history): the MGRS grid reference of each alarm, and
    // indices for the history's filters (time has one since v1).
    R"sql(
ALTER TABLE alarms ADD COLUMN mgrs TEXT NOT NULL DEFAULT '';
CREATE INDEX alarms_by_gas ON alarms (gas, id);
CREATE INDEX alarms_by_robot ON alarms (robot, gas, id);
CREATE INDEX alarms_by_level ON alarms (level, id);
CREATE INDEX alarms_unacknowledged ON alarms (id) WHERE acked_ns = 0;
-- Where: an R*Tree of the alarms' site positions for the bounding-box
-- filter. It keeps 32-bit floats rounded outwards, so it finds a superset
-- and the exact test on x_m, y_m follows.
CREATE VIRTUAL TABLE alarms_where USING rtree(id, min_x, max_x, min_y, max_y);
INSERT INTO alarms_where SELECT id, x_m, x_m, y_m, y_m FROM alarms;
CREATE TRIGGER alarms_where_insert AFTER INSERT ON alarms BEGIN
  INSERT INTO alarms_where VALUES (new.id, new.x_m, new.x_m, new.y_m, new.y_m);
END;
CREATE TRIGGER alarms_where_delete AFTER DELETE ON alarms BEGIN
  DELETE FROM alarms_where WHERE id = old.id;
END;
)sql",
    // v6 (alarm lifecycle): one alarm per episode with its condition, state
    // and peak, and the history of its steps. An alarm acknowledged before
    // v6 counts as over; one raised by the same reading is now one per
    // condition (a reading can raise a level and a TWA alarm at once).
    R"sql(
ALTER TABLE alarms ADD COLUMN condition TEXT NOT NULL DEFAULT 'level';
ALTER TABLE alarms ADD COLUMN state TEXT NOT NULL DEFAULT 'active'
  CHECK (state IN ('active', 'cleared'));
ALTER TABLE alarms ADD COLUMN peak_value REAL NOT NULL DEFAULT 0;
ALTER TABLE alarms ADD COLUMN peak_x_m REAL NOT NULL DEFAULT 0;
ALTER TABLE alarms ADD COLUMN peak_y_m REAL NOT NULL DEFAULT 0;
ALTER TABLE alarms ADD COLUMN peak_z_m REAL NOT NULL DEFAULT 0;
ALTER TABLE alarms ADD COLUMN peak_time_ns INTEGER NOT NULL DEFAULT 0;
ALTER TABLE alarms ADD COLUMN cleared_ns INTEGER NOT NULL DEFAULT 0;
UPDATE alarms SET peak_value = value, peak_x_m = x_m, peak_y_m = y_m,
  peak_z_m = z_m, peak_time_ns = time_ns,
  state = CASE WHEN acked_ns != 0 THEN 'cleared' ELSE 'active' END,
  cleared_ns = acked_ns;
DROP INDEX alarms_once;
CREATE UNIQUE INDEX alarms_once ON alarms (robot, boot_id, seq, condition)
  WHERE boot_id != '';
CREATE INDEX alarms_active ON alarms (robot, sensor_id, gas, condition)
  WHERE state = 'active';
CREATE TABLE alarm_events (
  id INTEGER PRIMARY KEY,
  alarm_id INTEGER NOT NULL REFERENCES alarms (id),
  type TEXT NOT NULL
    CHECK (type IN ('raised', 'escalated', 'acknowledged', 'cleared')),
  time_ns INTEGER NOT NULL,
  level TEXT NOT NULL,
  value REAL NOT NULL,
  x_m REAL NOT NULL,
  y_m REAL NOT NULL,
  user TEXT NOT NULL DEFAULT ''
);
CREATE INDEX alarm_events_by_alarm ON alarm_events (alarm_id, id);
)sql",
    // v7 (site frame fitted from GPS): where each alarm's WGS84 position
    // came from, and the fitted tie of the site frame to WGS84.
    R"sql(
ALTER TABLE alarms ADD COLUMN georef TEXT NOT NULL DEFAULT 'site_frame'
  CHECK (georef IN ('site_frame', 'robot_gps'));
-- A robot's own warning may have carried its own fix: never recomputed.
UPDATE alarms SET georef = 'robot_gps' WHERE source = 'robot';
CREATE TABLE site_frame (
  id INTEGER PRIMARY KEY CHECK (id = 1),
  lat_deg REAL NOT NULL, lon_deg REAL NOT NULL, alt_m REAL NOT NULL,
  x_axis_from_east_rad REAL NOT NULL,
  configured_lat_deg REAL NOT NULL, configured_lon_deg REAL NOT NULL,
  configured_alt_m REAL NOT NULL, configured_x_axis_from_east_rad REAL NOT NULL,
  rms_residual_m REAL NOT NULL, yaw_sigma_rad REAL NOT NULL,
  origin_sigma_m REAL NOT NULL, correspondences INTEGER NOT NULL,
  fitted_ns INTEGER NOT NULL,
  -- Alarms (after, until] still to get their WGS84 position from this tie.
  pending_after_id INTEGER NOT NULL DEFAULT 0,
  pending_until_id INTEGER NOT NULL DEFAULT 0
);
)sql",
    // 7 -> 8: the visual feature map (SURF landmarks), saved whole.
    R"sql(
CREATE TABLE feature_map (
  id INTEGER PRIMARY KEY CHECK (id = 1),
  landmarks INTEGER NOT NULL,
  saved_ns INTEGER NOT NULL,
  data TEXT NOT NULL
);
)sql",
    // 8 -> 9: gas sensors' calibrations (versioned), bump tests, and every
    // reading with its raw signal and the calibration that made its value.
    R"sql(
CREATE TABLE calibrations (
  id INTEGER PRIMARY KEY,
  robot TEXT NOT NULL,
  sensor_id TEXT NOT NULL,
  version INTEGER NOT NULL,
  gas TEXT NOT NULL,
  model TEXT NOT NULL
    CHECK (model IN ('linear', 'nernst', 'mox_power_law', 'polynomial')),
  parameters TEXT NOT NULL,
  cross_sensitivity TEXT NOT NULL DEFAULT '{}',
  created_by TEXT NOT NULL,
  created_ns INTEGER NOT NULL,
  reference_gas TEXT NOT NULL,
  reference_concentration REAL NOT NULL,
  fit_rms REAL NOT NULL,
  fit_points INTEGER NOT NULL,
  t90_s REAL NOT NULL DEFAULT 0,
  passed INTEGER NOT NULL DEFAULT 1,
  note TEXT NOT NULL DEFAULT '',
  UNIQUE (robot, sensor_id, version)
);
CREATE TABLE sensor_events (
  id INTEGER PRIMARY KEY,
  robot TEXT NOT NULL,
  sensor_id TEXT NOT NULL,
  type TEXT NOT NULL CHECK (type IN ('bump', 'calibration')),
  time_ns INTEGER NOT NULL,
  passed INTEGER NOT NULL,
  gas TEXT NOT NULL DEFAULT '',
  applied_concentration REAL NOT NULL DEFAULT 0,
  response REAL NOT NULL DEFAULT 0,
  tolerance_pct REAL NOT NULL DEFAULT 0,
  time_to_alarm_s REAL NOT NULL DEFAULT 0,
  calibration_id INTEGER NOT NULL DEFAULT 0,
  by TEXT NOT NULL DEFAULT '',
  note TEXT NOT NULL DEFAULT ''
);
CREATE INDEX sensor_events_by_sensor
  ON sensor_events (robot, sensor_id, type, time_ns);
CREATE TABLE gas_readings (
  id INTEGER PRIMARY KEY,
  robot TEXT NOT NULL,
  boot_id TEXT NOT NULL,
  seq INTEGER NOT NULL,
  sensor_id TEXT NOT NULL,
  gas TEXT NOT NULL,
  time_ns INTEGER NOT NULL,
  received_ns INTEGER NOT NULL,
  x_m REAL NOT NULL, y_m REAL NOT NULL, z_m REAL NOT NULL,
  value REAL NOT NULL,
  unit TEXT NOT NULL,
  raw_value REAL,
  raw_unit TEXT NOT NULL DEFAULT '',
  temperature_c REAL,
  humidity_pct REAL,
  uptime_s REAL,
  cross_correction REAL NOT NULL DEFAULT 0,
  calibration_id INTEGER NOT NULL DEFAULT 0,
  flags TEXT NOT NULL DEFAULT ''
);
CREATE UNIQUE INDEX gas_readings_once ON gas_readings (robot, boot_id, seq)
  WHERE boot_id != '';
CREATE INDEX gas_readings_by_sensor
  ON gas_readings (robot, sensor_id, time_ns);
CREATE INDEX gas_readings_by_time ON gas_readings (time_ns);
CREATE TABLE gas_reading_revisions (
  id INTEGER PRIMARY KEY,
  reading_id INTEGER NOT NULL REFERENCES gas_readings (id),
  value REAL NOT NULL,
  calibration_id INTEGER NOT NULL,
  flags TEXT NOT NULL,
  replaced_ns INTEGER NOT NULL
);
CREATE INDEX gas_reading_revisions_by_reading
  ON gas_reading_revisions (reading_id, id);
-- The flags of the sensor whose reading raised the alarm, and the
-- calibration that made it (0: the robot's own value).
ALTER TABLE alarms ADD COLUMN sensor_flags TEXT NOT NULL DEFAULT '';
ALTER TABLE alarms ADD COLUMN calibration_id INTEGER NOT NULL DEFAULT 0;
)sql",
    // 9 -> 10: when each robot's missions set off, so that "a bump covers
    // one mission" holds across a station restart.
    R"sql(
CREATE TABLE mission_starts (
  id INTEGER PRIMARY KEY,
  robot TEXT NOT NULL,
  time_ns INTEGER NOT NULL
);
CREATE INDEX mission_starts_by_robot ON mission_starts (robot, time_ns);
)sql",
    // 10 -> 11: a position the station cannot place honestly is NULL, never
    // (0, 0): alarms, their steps and gas readings get nullable positions
    // (SQLite cannot drop NOT NULL in place, so the tables are rebuilt),
    // readings say how they were placed, and the station keeps its
    // odometry-to-site corrections per robot boot.
    R"sql(
-- Foreign keys are enforced here and cannot be switched off inside the
-- migration's transaction. Renaming a parent rewrites its children's
-- REFERENCES to follow it, so the old tables keep pointing at each other
-- while the new ones are filled (each copied child row is checked against
-- its new parent), and the old ones are dropped child first: no drop
-- deletes a row that something still refers to.
ALTER TABLE alarms RENAME TO alarms_v10;
ALTER TABLE alarm_events RENAME TO alarm_events_v10;
ALTER TABLE gas_readings RENAME TO gas_readings_v10;
ALTER TABLE gas_reading_revisions RENAME TO gas_reading_revisions_v10;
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
  x_m REAL,
  y_m REAL,
  z_m REAL,
  lat_deg REAL CHECK (lat_deg BETWEEN -90 AND 90),
  lon_deg REAL CHECK (lon_deg BETWEEN -180 AND 180),
  alt_m REAL,
  boot_id TEXT NOT NULL DEFAULT '',
  source TEXT NOT NULL DEFAULT 'station' CHECK (source IN ('station', 'robot')),
  robot_time_ns INTEGER NOT NULL DEFAULT 0,
  acked_by TEXT NOT NULL DEFAULT '',
  acked_ns INTEGER NOT NULL DEFAULT 0,
  mgrs TEXT NOT NULL DEFAULT '',
  condition TEXT NOT NULL DEFAULT 'level',
  state TEXT NOT NULL DEFAULT 'active' CHECK (state IN ('active', 'cleared')),
  peak_value REAL NOT NULL DEFAULT 0,
  -- No DEFAULT 0 any more: a peak position left out is unknown.
  peak_x_m REAL,
  peak_y_m REAL,
  peak_z_m REAL,
  peak_time_ns INTEGER NOT NULL DEFAULT 0,
  cleared_ns INTEGER NOT NULL DEFAULT 0,
  georef TEXT NOT NULL DEFAULT 'site_frame'
    CHECK (georef IN ('site_frame', 'robot_gps')),
  sensor_flags TEXT NOT NULL DEFAULT '',
  calibration_id INTEGER NOT NULL DEFAULT 0
);
-- The same columns in the same order as v10 (the order ALTER TABLE added
-- them in), ids kept: alarms_where stays right as it is. Its triggers come
-- after the copy, which must not insert into it again.
INSERT INTO alarms SELECT * FROM alarms_v10;
CREATE TABLE alarm_events (
  id INTEGER PRIMARY KEY,
  alarm_id INTEGER NOT NULL REFERENCES alarms (id),
  type TEXT NOT NULL
    CHECK (type IN ('raised', 'escalated', 'acknowledged', 'cleared')),
  time_ns INTEGER NOT NULL,
  level TEXT NOT NULL,
  value REAL NOT NULL,
  x_m REAL,
  y_m REAL,
  user TEXT NOT NULL DEFAULT ''
);
INSERT INTO alarm_events SELECT * FROM alarm_events_v10;
CREATE TABLE gas_readings (
  id INTEGER PRIMARY KEY,
  robot TEXT NOT NULL,
  boot_id TEXT NOT NULL,
  seq INTEGER NOT NULL,
  sensor_id TEXT NOT NULL,
  gas TEXT NOT NULL,
  time_ns INTEGER NOT NULL,
  received_ns INTEGER NOT NULL,
  x_m REAL, y_m REAL, z_m REAL,
  value REAL NOT NULL,
  unit TEXT NOT NULL,
  raw_value REAL,
  raw_unit TEXT NOT NULL DEFAULT '',
  temperature_c REAL,
  humidity_pct REAL,
  uptime_s REAL,
  cross_correction REAL NOT NULL DEFAULT 0,
  calibration_id INTEGER NOT NULL DEFAULT 0,
  flags TEXT NOT NULL DEFAULT '',
  placement TEXT NOT NULL DEFAULT ''
);
INSERT INTO gas_readings SELECT *, '' FROM gas_readings_v10;
CREATE TABLE gas_reading_revisions (
  id INTEGER PRIMARY KEY,
  reading_id INTEGER NOT NULL REFERENCES gas_readings (id),
  value REAL NOT NULL,
  calibration_id INTEGER NOT NULL,
  flags TEXT NOT NULL,
  replaced_ns INTEGER NOT NULL
);
INSERT INTO gas_reading_revisions SELECT * FROM gas_reading_revisions_v10;
DROP TABLE alarm_events_v10;
DROP TABLE alarms_v10;
DROP TABLE gas_reading_revisions_v10;
DROP TABLE gas_readings_v10;
CREATE INDEX alarms_by_time ON alarms (time_ns);
CREATE UNIQUE INDEX alarms_once ON alarms (robot, boot_id, seq, condition)
  WHERE boot_id != '';
CREATE INDEX alarms_by_gas ON alarms (gas, id);
CREATE INDEX alarms_by_robot ON alarms (robot, gas, id);
CREATE INDEX alarms_by_level ON alarms (level, id);
CREATE INDEX alarms_unacknowledged ON alarms (id) WHERE acked_ns = 0;
CREATE INDEX alarms_active ON alarms (robot, sensor_id, gas, condition)
  WHERE state = 'active';
CREATE TRIGGER alarms_where_insert AFTER INSERT ON alarms
  WHEN new.x_m IS NOT NULL AND new.y_m IS NOT NULL BEGIN
  INSERT INTO alarms_where VALUES (new.id, new.x_m, new.x_m, new.y_m, new.y_m);
END;
CREATE TRIGGER alarms_where_delete AFTER DELETE ON alarms BEGIN
  DELETE FROM alarms_where WHERE id = old.id;
END;
CREATE INDEX alarm_events_by_alarm ON alarm_events (alarm_id, id);
CREATE UNIQUE INDEX gas_readings_once ON gas_readings (robot, boot_id, seq)
  WHERE boot_id != '';
CREATE INDEX gas_readings_by_sensor
  ON gas_readings (robot, sensor_id, time_ns);
CREATE INDEX gas_readings_by_time ON gas_readings (time_ns);
CREATE INDEX gas_reading_revisions_by_reading
  ON gas_reading_revisions (reading_id, id);
CREATE TABLE odometry_corrections (
  id INTEGER PRIMARY KEY,
  robot TEXT NOT NULL,
  boot_id TEXT NOT NULL,
  robot_time_ns INTEGER NOT NULL,
  x_m REAL NOT NULL,
  y_m REAL NOT NULL,
  yaw_rad REAL NOT NULL
);
CREATE INDEX odometry_corrections_by_boot
  ON odometry_corrections (robot, boot_id, robot_time_ns);
)sql",
};
constexpr int64_t kMigrationCount =
    sizeof(kMigrations) / sizeof(kMigrations[0]);
static_assert(kMigrationCount == kSchemaVersion);

constexpr const char* kAlarmColumns =
    "id, time_ns, received_ns, robot, sensor_id, seq, gas, value, unit, level, "
    "threshold, "
    "x_m, y_m, z_m, lat_deg, lon_deg, alt_m, boot_id, source, robot_time_ns, "
    "acked_by, acked_ns, mgrs, condition, state, peak_value, peak_x_m, "
    "peak_y_m, peak_z_m, peak_time_ns, cleared_ns, georef, sensor_flags, "
    "calibration_id";

AlarmRecord ReadAlarm(const Statement& s) {
  AlarmRecord a;
  a.id = s.ColumnInt(0);
  a.time = FromUnixNanoseconds(s.ColumnInt(1));
  a.received = FromUnixNanoseconds(s.ColumnInt(2));
  a.robot = s.ColumnText(3);
  a.sensor_id = s.ColumnText(4);
  a.seq = static_cast<uint64_t>(s.ColumnInt(5));
  a.gas = s.ColumnText(6);
  a.value = s.ColumnDouble(7);
  a.unit = s.ColumnText(8);
  a.level = s.ColumnText(9);
  a.threshold = s.ColumnDouble(10);
  // NULL reads as 0; any of x, y, z NULL makes the whole position unknown.
  a.position_known = s.ColumnOptionalDouble(11) && s.ColumnOptionalDouble(12) &&
                     s.ColumnOptionalDouble(13);
  if (a.position_known) {
    a.x_m = s.ColumnDouble(11);
    a.y_m = s.ColumnDouble(12);
    a.z_m = s.ColumnDouble(13);
    a.lat_deg = s.ColumnDouble(14);
    a.lon_deg = s.ColumnDouble(15);
    a.alt_m = s.ColumnDouble(16);
  }
  a.boot_id = s.ColumnText(17);
  a.source = s.ColumnText(18);
  a.robot_time = FromUnixNanoseconds(s.ColumnInt(19));
  a.acked_by = s.ColumnText(20);
  a.acked = FromUnixNanoseconds(s.ColumnInt(21));
  if (a.position_known) a.mgrs = s.ColumnText(22);
  a.condition = s.ColumnText(23);
  // The table's CHECK allows only the two.
  a.state = ParseAlarmState(s.ColumnText(24)).value_or(AlarmState::kActive);
  a.peak_value = s.ColumnDouble(25);
  a.peak_position_known = s.ColumnOptionalDouble(26) &&
                          s.ColumnOptionalDouble(27) &&
                          s.ColumnOptionalDouble(28);
  if (a.peak_position_known) {
    a.peak_x_m = s.ColumnDouble(26);
    a.peak_y_m = s.ColumnDouble(27);
    a.peak_z_m = s.ColumnDouble(28);
  }
  a.peak_time = FromUnixNanoseconds(s.ColumnInt(29));
  a.cleared = FromUnixNanoseconds(s.ColumnInt(30));
  a.georef = s.ColumnText(31);
  a.sensor_flags = s.ColumnText(32);
  a.calibration_id = s.ColumnInt(33);
  return a;
}

// The WHERE clause of 'q' (with a leading " WHERE " when it has filters)
// and a binder for its parameters, from index 1.
struct AlarmFilterSql {
  std::string where;
  std::vector<std::variant<int64_t, double, std::string>> params;
};
AlarmFilterSql AlarmFilter(const AlarmQuery& q) {
  AlarmFilterSql f;
  std::vector<std::string> terms;
  if (q.from) {
    terms.push_back("time_ns >= ?");
    f.params.push_back(ToUnixNanoseconds(*q.from));
  }
  if (q.to) {
    terms.push_back("time_ns < ?");
    f.params.push_back(ToUnixNanoseconds(*q.to));
  }
  for (const auto& [column, value] :
       {std::pair<const char*, const std::string*>{"gas", &q.gas},
        {"level", &q.level},
        {"robot", &q.robot},
        {"source", &q.source}}) {
    if (value->empty()) continue;
    terms.push_back(std::string(column) + " = ?");
    f.params.push_back(*value);
  }
  if (q.acknowledged) {
    terms.push_back(*q.acknowledged ? "acked_ns != 0" : "acked_ns = 0");
  }
  if (q.state) {
    terms.push_back("state = ?");
    f.params.push_back(std::string(AlarmStateName(*q.state)));
  }
  if (q.box) {
    // An alarm of unknown position is not in alarms_where, and NULL BETWEEN
    // is not true: it matches no box.
    terms.push_back(
        "id IN (SELECT id FROM alarms_where WHERE max_x >= ? AND min_x <= ? "
        "AND max_y >= ? AND min_y <= ?) AND x_m BETWEEN ? AND ? AND y_m "
        "BETWEEN ? AND ?");
    for (int exact = 0; exact < 2; ++exact) {
      f.params.push_back(q.box->min_x_m);
      f.params.push_back(q.box->max_x_m);
      f.params.push_back(q.box->min_y_m);
      f.params.push_back(q.box->max_y_m);
    }
  }
  if (q.before_id) {
    terms.push_back("id < ?");
    f.params.push_back(*q.before_id);
  }
  for (std::size_t i = 0; i < terms.size(); ++i) {
    f.where += (i == 0 ? " WHERE " : " AND ") + terms[i];
  }
  return f;
}

void BindFilter(Statement& stmt, const AlarmFilterSql& f) {
  int index = 1;
  for (const auto& p : f.params) {
    std::visit([&](const auto& v) { stmt.Bind(index, v); }, p);
    ++index;
  }
}

}  // namespace

Result<StationStore> StationStore::Open(const std::string& path) {
  auto db = Database::Open(path);
  if (!db) return Unexpected{db.error()};
  StationStore store(std::move(db.value()));
  if (auto s = MigrateStationSchema(store.db_); !s)
    return Unexpected{s.error()};
  return store;
}

Status MigrateStationSchema(Database& db) {
  return MigrateStationSchemaTo(db, kSchemaVersion);
}

Status MigrateStationSchemaTo(Database& db, int64_t target) {
  if (target < 0 || target > kSchemaVersion) {
    return MakeError(
        "bad_version",
        "no schema version " + std::to_string(target) + " in this station");
  }
  auto version = db.UserVersion();
  if (!version) return Unexpected{version.error()};
  if (*version > target) {
    return MakeError("schema_too_new", "database schema version " +
                                           std::to_string(*version) +
                                           " is newer than this station (" +
                                           std::to_string(target) + ")");
  }
  for (int64_t v = *version; v < target; ++v) {
    Transaction tx(db);
    if (!tx.begin_status()) return tx.begin_status();
    if (auto s = db.Exec(kMigrations[v]); !s) return s;
    if (auto s = db.Exec("PRAGMA user_version = " + std::to_string(v + 1)); !s)
      return s;
    if (auto s = tx.Commit(); !s) return s;
  }
  return OkStatus();
}

Result<int64_t> StationStore::InsertAlarm(const AlarmRecord& a) {
  auto stmt = db_.Prepare(
      "INSERT INTO alarms (time_ns, received_ns, robot, sensor_id, seq, gas, "
      "value, unit, level, "
      "threshold, x_m, y_m, z_m, lat_deg, lon_deg, alt_m, boot_id, source, "
      "robot_time_ns, mgrs, condition, state, peak_value, peak_x_m, "
      "peak_y_m, peak_z_m, peak_time_ns, cleared_ns, georef, sensor_flags, "
      "calibration_id) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, "
      "?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, ToUnixNanoseconds(a.time))
      .Bind(2, ToUnixNanoseconds(a.received))
      .Bind(3, a.robot)
      .Bind(4, a.sensor_id)
      .Bind(5, static_cast<int64_t>(a.seq))
      .Bind(6, a.gas)
      .Bind(7, a.value)
      .Bind(8, a.unit)
      .Bind(9, a.level)
      .Bind(10, a.threshold)
      .Bind(11, OrNull(a.position_known, a.x_m))
      .Bind(12, OrNull(a.position_known, a.y_m))
      .Bind(13, OrNull(a.position_known, a.z_m))
      .Bind(14, OrNull(a.position_known, a.lat_deg))
      .Bind(15, OrNull(a.position_known, a.lon_deg))
      .Bind(16, OrNull(a.position_known, a.alt_m))
      .Bind(17, a.boot_id)
      .Bind(18, a.source)
      .Bind(19, ToUnixNanoseconds(a.robot_time))
      .Bind(20, a.position_known ? std::string_view(a.mgrs) : "")
      .Bind(21, a.condition)
      .Bind(22, std::string(AlarmStateName(a.state)))
      .Bind(23, a.peak_value)
      .Bind(24, OrNull(a.peak_position_known, a.peak_x_m))
      .Bind(25, OrNull(a.peak_position_known, a.peak_y_m))
      .Bind(26, OrNull(a.peak_position_known, a.peak_z_m))
      .Bind(27, ToUnixNanoseconds(a.peak_time))
      .Bind(28, ToUnixNanoseconds(a.cleared))
      .Bind(29, a.georef)
      .Bind(30, a.sensor_flags)
      .Bind(31, a.calibration_id);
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

Result<std::vector<AlarmRecord>> StationStore::ListAlarms(
    const AlarmQuery& query) {
  const int64_t limit = std::clamp<int64_t>(query.limit, 1, 1000);
  const int64_t offset = std::max<int64_t>(query.offset, 0);
  const AlarmFilterSql filter = AlarmFilter(query);
  auto stmt =
      db_.Prepare(std::string("SELECT ") + kAlarmColumns + " FROM alarms" +
                  filter.where + " ORDER BY id DESC LIMIT ? OFFSET ?");
  if (!stmt) return Unexpected{stmt.error()};
  BindFilter(*stmt, filter);
  const int next = static_cast<int>(filter.params.size()) + 1;
  stmt->Bind(next, limit).Bind(next + 1, offset);
  std::vector<AlarmRecord> out;
  while (true) {
    auto row = stmt->Step();
    if (!row) return Unexpected{row.error()};
    if (!*row) break;
    out.push_back(ReadAlarm(*stmt));
  }
  return out;
}

Result<std::optional<AlarmRecord>> StationStore::FindAlarm(int64_t id) {
  auto stmt = db_.Prepare(std::string("SELECT ") + kAlarmColumns +
                          " FROM alarms WHERE id = ?");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, id);
  auto row = stmt->Step();
  if (!row) return Unexpected{row.error()};
  if (!*row) return std::optional<AlarmRecord>();
  return std::optional<AlarmRecord>(ReadAlarm(*stmt));
}

Status StationStore::AcknowledgeAlarm(int64_t id, std::string_view user,
                                      Time now) {
  auto stmt = db_.Prepare(
      "UPDATE alarms SET acked_by = ?, acked_ns = ? WHERE id = ? AND "
      "acked_by = ''");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, user).Bind(2, ToUnixNanoseconds(now)).Bind(3, id);
  if (auto s = stmt->Run(); !s) return s;
  if (db_.Changes() == 1) return OkStatus();
  auto existing = FindAlarm(id);
  if (!existing) return Unexpected{existing.error()};
  if (!existing->has_value())
    return MakeError("not_found", "no alarm " + std::to_string(id));
  return MakeError("already_acknowledged", "alarm " + std::to_string(id) +
                                               " was acknowledged by " +
                                               (*existing)->acked_by);
}

Status StationStore::UpdateAlarmLifecycle(const AlarmRecord& a) {
  auto stmt = db_.Prepare(
      "UPDATE alarms SET level = ?, threshold = ?, state = ?, peak_value = ?, "
      "peak_x_m = ?, peak_y_m = ?, peak_z_m = ?, peak_time_ns = ?, "
      "cleared_ns = ?, acked_by = ?, acked_ns = ? WHERE id = ?");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, a.level)
      .Bind(2, a.threshold)
      .Bind(3, std::string(AlarmStateName(a.state)))
      .Bind(4, a.peak_value)
      .Bind(5, OrNull(a.peak_position_known, a.peak_x_m))
      .Bind(6, OrNull(a.peak_position_known, a.peak_y_m))
      .Bind(7, OrNull(a.peak_position_known, a.peak_z_m))
      .Bind(8, ToUnixNanoseconds(a.peak_time))
      .Bind(9, ToUnixNanoseconds(a.cleared))
      .Bind(10, a.acked_by)
      .Bind(11, a.acked_by.empty() ? int64_t{0} : ToUnixNanoseconds(a.acked))
      .Bind(12, a.id);
  if (auto s = stmt->Run(); !s) return s;
  if (db_.Changes() != 1) {
    return MakeError("not_found", "no alarm " + std::to_string(a.id));
  }
  return OkStatus();
}

Result<StationStore::RegeoreferencePage> StationStore::RegeoreferenceAlarms(
    const geo::LocalFrame& frame, int64_t after_id, int64_t until_id,
    int64_t limit) {
  auto select = db_.Prepare(
      "SELECT id, x_m, y_m, z_m FROM alarms WHERE id > ? AND id <= ? AND "
      "georef = 'site_frame' AND x_m IS NOT NULL AND y_m IS NOT NULL AND "
      "z_m IS NOT NULL ORDER BY id LIMIT ?");
  if (!select) return Unexpected{select.error()};
  select->Bind(1, after_id)
      .Bind(2, until_id)
      .Bind(3, std::max<int64_t>(limit, 1));
  struct Row {
    int64_t id;
    double x, y, z;
  };
  std::vector<Row> rows;
  while (true) {
    auto row = select->Step();
    if (!row) return Unexpected{row.error()};
    if (!*row) break;
    rows.push_back({select->ColumnInt(0), select->ColumnDouble(1),
                    select->ColumnDouble(2), select->ColumnDouble(3)});
  }
  if (rows.empty()) return RegeoreferencePage{};
  Transaction tx(db_);
  if (!tx.begin_status()) return Unexpected{tx.begin_status().error()};
  auto update = db_.Prepare(
      "UPDATE alarms SET lat_deg = ?, lon_deg = ?, alt_m = ?, mgrs = ? "
      "WHERE id = ?");
  if (!update) return Unexpected{update.error()};
  for (const auto& r : rows) {
    const auto g = frame.ToGeodetic(r.x, r.y, r.z);
    update->Reset();
    update->Bind(1, g.lat_deg)
        .Bind(2, g.lon_deg)
        .Bind(3, g.alt_m)
        .Bind(4, geo::ToMgrs(g.lat_deg, g.lon_deg).value_or(""))
        .Bind(5, r.id);
    if (auto s = update->Run(); !s) return Unexpected{s.error()};
  }
  // Where to go on from, in the same transaction as the positions.
  auto progress = db_.Prepare(
      "UPDATE site_frame SET pending_after_id = ? WHERE id = 1 AND "
      "pending_until_id = ?");
  if (!progress) return Unexpected{progress.error()};
  progress->Bind(1, rows.back().id).Bind(2, until_id);
  if (auto s = progress->Run(); !s) return Unexpected{s.error()};
  if (auto s = tx.Commit(); !s) return Unexpected{s.error()};
  return RegeoreferencePage{rows.back().id, static_cast<int64_t>(rows.size())};
}

Status StationStore::UpdateAlarmPosition(const AlarmRecord& a) {
  Transaction tx(db_);
  if (!tx.begin_status()) return tx.begin_status();
  auto stmt = db_.Prepare(
      "UPDATE alarms SET x_m = ?, y_m = ?, z_m = ?, lat_deg = ?, lon_deg = ?, "
      "alt_m = ?, mgrs = ?, peak_x_m = ?, peak_y_m = ?, peak_z_m = ? "
      "WHERE id = ?");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, OrNull(a.position_known, a.x_m))
      .Bind(2, OrNull(a.position_known, a.y_m))
      .Bind(3, OrNull(a.position_known, a.z_m))
      .Bind(4, OrNull(a.position_known, a.lat_deg))
      .Bind(5, OrNull(a.position_known, a.lon_deg))
      .Bind(6, OrNull(a.position_known, a.alt_m))
      .Bind(7, a.position_known ? std::string_view(a.mgrs) : "")
      .Bind(8, OrNull(a.peak_position_known, a.peak_x_m))
      .Bind(9, OrNull(a.peak_position_known, a.peak_y_m))
      .Bind(10, OrNull(a.peak_position_known, a.peak_z_m))
      .Bind(11, a.id);
  if (auto s = stmt->Run(); !s) return s;
  if (db_.Changes() != 1) {
    return MakeError("not_found", "no alarm " + std::to_string(a.id));
  }
  // Out of the box index, and back in where it is now when known (it may
  // not have been in it: its position was unknown until now).
  auto remove = db_.Prepare("DELETE FROM alarms_where WHERE id = ?");
  if (!remove) return Unexpected{remove.error()};
  remove->Bind(1, a.id);
  if (auto s = remove->Run(); !s) return s;
  if (a.position_known) {
    auto insert = db_.Prepare(
        "INSERT INTO alarms_where (id, min_x, max_x, min_y, max_y) VALUES "
        "(?, ?, ?, ?, ?)");
    if (!insert) return Unexpected{insert.error()};
    insert->Bind(1, a.id).Bind(2, a.x_m).Bind(3, a.x_m).Bind(4, a.y_m).Bind(
        5, a.y_m);
    if (auto s = insert->Run(); !s) return s;
  }
  return tx.Commit();
}

Status StationStore::SaveSiteFrame(const SiteFrameRecord& r) {
  auto stmt = db_.Prepare(
      "INSERT OR REPLACE INTO site_frame (id, lat_deg, lon_deg, alt_m, "
      "x_axis_from_east_rad, configured_lat_deg, configured_lon_deg, "
      "configured_alt_m, configured_x_axis_from_east_rad, rms_residual_m, "
      "yaw_sigma_rad, origin_sigma_m, correspondences, fitted_ns, "
      "pending_after_id, pending_until_id) VALUES "
      "(1, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, r.fitted.origin.lat_deg)
      .Bind(2, r.fitted.origin.lon_deg)
      .Bind(3, r.fitted.origin.alt_m)
      .Bind(4, r.fitted.x_axis_from_east_rad)
      .Bind(5, r.configured.origin.lat_deg)
      .Bind(6, r.configured.origin.lon_deg)
      .Bind(7, r.configured.origin.alt_m)
      .Bind(8, r.configured.x_axis_from_east_rad)
      .Bind(9, r.rms_residual_m)
      .Bind(10, r.yaw_sigma_rad)
      .Bind(11, r.origin_sigma_m)
      .Bind(12, r.correspondences)
      .Bind(13, ToUnixNanoseconds(r.fitted_at))
      .Bind(14, r.pending_after_id)
      .Bind(15, r.pending_until_id);
  return stmt->Run();
}

Status StationStore::SaveFeatureMap(std::string_view text, int64_t landmarks,
                                    Time saved) {
  auto stmt = db_.Prepare(
      "INSERT OR REPLACE INTO feature_map (id, landmarks, saved_ns, data) "
      "VALUES (1, ?, ?, ?)");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, landmarks).Bind(2, ToUnixNanoseconds(saved)).Bind(3, text);
  return stmt->Run();
}

Result<std::optional<std::string>> StationStore::LoadFeatureMap() {
  auto stmt = db_.Prepare("SELECT data FROM feature_map WHERE id = 1");
  if (!stmt) return Unexpected{stmt.error()};
  auto row = stmt->Step();
  if (!row) return Unexpected{row.error()};
  if (!*row) return std::optional<std::string>();
  return std::optional<std::string>(stmt->ColumnText(0));
}

Status StationStore::FinishRegeoreference() {
  return db_.Exec(
      "UPDATE site_frame SET pending_after_id = 0, pending_until_id = 0");
}

Result<int64_t> StationStore::LastAlarmId() {
  auto stmt = db_.Prepare("SELECT COALESCE(MAX(id), 0) FROM alarms");
  if (!stmt) return Unexpected{stmt.error()};
  auto row = stmt->Step();
  if (!row) return Unexpected{row.error()};
  return stmt->ColumnInt(0);
}

Result<std::optional<SiteFrameRecord>> StationStore::LoadSiteFrame() {
  auto stmt = db_.Prepare(
      "SELECT lat_deg, lon_deg, alt_m, x_axis_from_east_rad, "
      "configured_lat_deg, configured_lon_deg, configured_alt_m, "
      "configured_x_axis_from_east_rad, rms_residual_m, yaw_sigma_rad, "
      "origin_sigma_m, correspondences, fitted_ns, pending_after_id, "
      "pending_until_id FROM site_frame WHERE id = "
      "1");
  if (!stmt) return Unexpected{stmt.error()};
  auto row = stmt->Step();
  if (!row) return Unexpected{row.error()};
  if (!*row) return std::optional<SiteFrameRecord>();
  SiteFrameRecord r;
  r.fitted = {
      {stmt->ColumnDouble(0), stmt->ColumnDouble(1), stmt->ColumnDouble(2)},
      stmt->ColumnDouble(3)};
  r.configured = {
      {stmt->ColumnDouble(4), stmt->ColumnDouble(5), stmt->ColumnDouble(6)},
      stmt->ColumnDouble(7)};
  r.rms_residual_m = stmt->ColumnDouble(8);
  r.yaw_sigma_rad = stmt->ColumnDouble(9);
  r.origin_sigma_m = stmt->ColumnDouble(10);
  r.correspondences = stmt->ColumnInt(11);
  r.fitted_at = FromUnixNanoseconds(stmt->ColumnInt(12));
  r.pending_after_id = stmt->ColumnInt(13);
  r.pending_until_id = stmt->ColumnInt(14);
  return std::optional<SiteFrameRecord>(r);
}

Status StationStore::SaveOdometryCorrections(
    const std::vector<OdometryCorrectionRecord>& records) {
  for (const auto& r : records) {
    if (r.robot.empty()) {
      return MakeError("bad_odometry_correction",
                       "an odometry correction needs its robot");
    }
    if (!std::isfinite(r.x_m) || !std::isfinite(r.y_m) ||
        !std::isfinite(r.yaw_rad)) {
      return MakeError(
          "bad_odometry_correction",
          "an odometry correction of robot " + r.robot + " is not finite");
    }
  }
  if (records.empty()) return OkStatus();
  Transaction tx(db_);
  if (!tx.begin_status()) return tx.begin_status();
  auto stmt = db_.Prepare(
      "INSERT INTO odometry_corrections (robot, boot_id, robot_time_ns, x_m, "
      "y_m, yaw_rad) VALUES (?, ?, ?, ?, ?, ?)");
  if (!stmt) return Unexpected{stmt.error()};
  for (const auto& r : records) {
    stmt->Reset();
    stmt->Bind(1, r.robot)
        .Bind(2, r.boot_id)
        .Bind(3, ToUnixNanoseconds(r.robot_time))
        .Bind(4, r.x_m)
        .Bind(5, r.y_m)
        .Bind(6, r.yaw_rad);
    if (auto s = stmt->Run(); !s) return s;
  }
  return tx.Commit();
}

Result<int64_t> StationStore::PruneOdometryCorrections(
    std::string_view robot, std::string_view keep_boot_id) {
  auto stmt = db_.Prepare(
      "DELETE FROM odometry_corrections WHERE robot = ? AND boot_id != ?");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, robot).Bind(2, keep_boot_id);
  if (auto s = stmt->Run(); !s) return Unexpected{s.error()};
  return db_.Changes();
}

Result<std::vector<OdometryCorrectionRecord>>
StationStore::LoadOdometryCorrections(std::string_view robot,
                                      std::string_view boot_id, int64_t limit) {
  if (limit < 1 || limit > 1'000'000) {
    return MakeError("bad_limit", "limit must be 1..1000000");
  }
  // The newest through the index (backwards), then oldest first.
  auto stmt = db_.Prepare(
      "SELECT robot, boot_id, robot_time_ns, x_m, y_m, yaw_rad FROM (SELECT "
      "id, robot, boot_id, robot_time_ns, x_m, y_m, yaw_rad FROM "
      "odometry_corrections WHERE robot = ? AND boot_id = ? ORDER BY "
      "robot_time_ns DESC, id DESC LIMIT ?) ORDER BY robot_time_ns, id");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, robot).Bind(2, boot_id).Bind(3, limit);
  std::vector<OdometryCorrectionRecord> out;
  while (true) {
    auto row = stmt->Step();
    if (!row) return Unexpected{row.error()};
    if (!*row) break;
    OdometryCorrectionRecord r;
    r.robot = stmt->ColumnText(0);
    r.boot_id = stmt->ColumnText(1);
    r.robot_time = FromUnixNanoseconds(stmt->ColumnInt(2));
    r.x_m = stmt->ColumnDouble(3);
    r.y_m = stmt->ColumnDouble(4);
    r.yaw_rad = stmt->ColumnDouble(5);
    out.push_back(std::move(r));
  }
  return out;
}

Result<std::optional<AlarmRecord>> StationStore::FindActiveAlarm(
    std::string_view robot, std::string_view sensor_id, std::string_view gas,
    std::string_view condition) {
  auto stmt = db_.Prepare(std::string("SELECT ") + kAlarmColumns +
                          " FROM alarms WHERE robot = ? AND sensor_id = ? AND "
                          "gas = ? AND condition = ? AND state = 'active' "
                          "ORDER BY id DESC LIMIT 1");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, robot).Bind(2, sensor_id).Bind(3, gas).Bind(4, condition);
  auto row = stmt->Step();
  if (!row) return Unexpected{row.error()};
  if (!*row) return std::optional<AlarmRecord>();
  return std::optional<AlarmRecord>(ReadAlarm(*stmt));
}

Result<std::optional<AlarmRecord>> StationStore::FindAlarmOfReading(
    std::string_view robot, std::string_view boot_id, uint64_t seq,
    std::string_view condition) {
  auto stmt = db_.Prepare(std::string("SELECT ") + kAlarmColumns +
                          " FROM alarms WHERE robot = ? AND boot_id = ? AND "
                          "seq = ? AND condition = ? LIMIT 1");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, robot)
      .Bind(2, boot_id)
      .Bind(3, static_cast<int64_t>(seq))
      .Bind(4, condition);
  auto row = stmt->Step();
  if (!row) return Unexpected{row.error()};
  if (!*row) return std::optional<AlarmRecord>();
  return std::optional<AlarmRecord>(ReadAlarm(*stmt));
}

Result<int64_t> StationStore::InsertAlarmEvent(const AlarmEventRecord& e) {
  auto stmt = db_.Prepare(
      "INSERT INTO alarm_events (alarm_id, type, time_ns, level, value, x_m, "
      "y_m, user) VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, e.alarm_id)
      .Bind(2, AlarmStepName(e.type))
      .Bind(3, ToUnixNanoseconds(e.time))
      .Bind(4, e.level)
      .Bind(5, e.value)
      .Bind(6, OrNull(e.position_known, e.x_m))
      .Bind(7, OrNull(e.position_known, e.y_m))
      .Bind(8, e.user);
  if (auto s = stmt->Run(); !s) return Unexpected{s.error()};
  return db_.LastInsertRowId();
}

Result<std::vector<AlarmEventRecord>> StationStore::ListAlarmEvents(
    int64_t alarm_id) {
  auto stmt = db_.Prepare(
      "SELECT id, alarm_id, type, time_ns, level, value, x_m, y_m, user FROM "
      "alarm_events WHERE alarm_id = ? ORDER BY id");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, alarm_id);
  std::vector<AlarmEventRecord> out;
  while (true) {
    auto row = stmt->Step();
    if (!row) return Unexpected{row.error()};
    if (!*row) break;
    AlarmEventRecord e;
    e.id = stmt->ColumnInt(0);
    e.alarm_id = stmt->ColumnInt(1);
    // The table's CHECK admits only the four names.
    e.type = ParseAlarmStep(stmt->ColumnText(2)).value_or(AlarmStep::kRaised);
    e.time = FromUnixNanoseconds(stmt->ColumnInt(3));
    e.level = stmt->ColumnText(4);
    e.value = stmt->ColumnDouble(5);
    e.position_known =
        stmt->ColumnOptionalDouble(6) && stmt->ColumnOptionalDouble(7);
    if (e.position_known) {
      e.x_m = stmt->ColumnDouble(6);
      e.y_m = stmt->ColumnDouble(7);
    }
    e.user = stmt->ColumnText(8);
    out.push_back(std::move(e));
  }
  return out;
}

Result<int64_t> StationStore::CountAlarms(const AlarmQuery& query) {
  const AlarmFilterSql filter = AlarmFilter(query);
  auto stmt = db_.Prepare("SELECT COUNT(*) FROM alarms" + filter.where);
  if (!stmt) return Unexpected{stmt.error()};
  BindFilter(*stmt, filter);
  auto row = stmt->Step();
  if (!row) return Unexpected{row.error()};
  return stmt->ColumnInt(0);
}

Status StationStore::UpsertRobot(const RobotRecord& r) {
  auto stmt = db_.Prepare(
      "INSERT INTO robots (id, kind, first_seen_ns, last_seen_ns) VALUES (?, "
      "?, ?, ?) "
      "ON CONFLICT (id) DO UPDATE SET kind = excluded.kind, last_seen_ns = "
      "excluded.last_seen_ns, first_seen_ns = CASE WHEN "
      "robots.first_seen_ns = 0 THEN excluded.first_seen_ns ELSE "
      "robots.first_seen_ns END");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, r.id)
      .Bind(2, r.kind)
      .Bind(3, ToUnixNanoseconds(r.first_seen))
      .Bind(4, ToUnixNanoseconds(r.last_seen));
  return stmt->Run();
}

Result<std::vector<RobotRecord>> StationStore::ListRobots() {
  auto stmt = db_.Prepare(
      "SELECT id, kind, first_seen_ns, last_seen_ns, token_sha256, "
      "provisioned_ns, boot_id, last_seq FROM robots ORDER BY id");
  if (!stmt) return Unexpected{stmt.error()};
  std::vector<RobotRecord> out;
  while (true) {
    auto row = stmt->Step();
    if (!row) return Unexpected{row.error()};
    if (!*row) break;
    RobotRecord r;
    r.id = stmt->ColumnText(0);
    r.kind = stmt->ColumnText(1);
    r.first_seen = FromUnixNanoseconds(stmt->ColumnInt(2));
    r.last_seen = FromUnixNanoseconds(stmt->ColumnInt(3));
    r.token_sha256 = stmt->ColumnText(4);
    r.provisioned = FromUnixNanoseconds(stmt->ColumnInt(5));
    r.boot_id = stmt->ColumnText(6);
    r.last_seq = static_cast<uint64_t>(stmt->ColumnInt(7));
    out.push_back(std::move(r));
  }
  return out;
}

Result<std::optional<RobotRecord>> StationStore::FindRobot(
    std::string_view id) {
  auto all = ListRobots();  // At most a few dozen robots.
  if (!all) return Unexpected{all.error()};
  for (auto& r : *all) {
    if (r.id == id) return std::optional<RobotRecord>(std::move(r));
  }
  return std::optional<RobotRecord>();
}

Status StationStore::ProvisionRobot(std::string_view id, std::string_view kind,
                                    std::string_view token_sha256, Time now,
                                    bool replace) {
  auto existing = FindRobot(id);
  if (!existing) return Unexpected{existing.error()};
  if (existing->has_value() && !(*existing)->token_sha256.empty() && !replace) {
    return MakeError("exists", "robot '" + std::string(id) +
                                   "' is already provisioned (use rotate)");
  }
  if (replace && !existing->has_value())
    return MakeError("not_found", "robot '" + std::string(id) + "' is unknown");
  auto stmt = db_.Prepare(
      "INSERT INTO robots (id, kind, first_seen_ns, last_seen_ns, "
      "token_sha256, provisioned_ns) VALUES (?, ?, 0, 0, ?, ?) "
      "ON CONFLICT (id) DO UPDATE SET kind = excluded.kind, token_sha256 = "
      "excluded.token_sha256, provisioned_ns = excluded.provisioned_ns");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, id)
      .Bind(2, kind)
      .Bind(3, token_sha256)
      .Bind(4, ToUnixNanoseconds(now));
  return stmt->Run();
}

Status StationStore::SaveLastSeq(std::string_view id, std::string_view boot_id,
                                 uint64_t last_seq) {
  auto stmt =
      db_.Prepare("UPDATE robots SET boot_id = ?, last_seq = ? WHERE id = ?");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, boot_id).Bind(2, static_cast<int64_t>(last_seq)).Bind(3, id);
  return stmt->Run();
}

Result<int64_t> StationStore::InsertCommand(const CommandRecord& c) {
  auto stmt = db_.Prepare(
      "INSERT INTO commands (robot, command, args, state, message, "
      "created_ns, updated_ns, issued_by) VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, c.robot)
      .Bind(2, c.command)
      .Bind(3, c.args_json)
      .Bind(4, CommandStateName(c.state))
      .Bind(5, c.message)
      .Bind(6, ToUnixNanoseconds(c.created))
      .Bind(7, ToUnixNanoseconds(c.updated))
      .Bind(8, c.issued_by);
  if (auto s = stmt->Run(); !s) return Unexpected{s.error()};
  return db_.LastInsertRowId();
}

Status StationStore::UpdateCommand(const CommandRecord& c) {
  auto stmt = db_.Prepare(
      "UPDATE commands SET state = ?, message = ?, progress_pct = ?, "
      "updated_ns = ? WHERE id = ?");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, CommandStateName(c.state))
      .Bind(2, c.message)
      .Bind(3, c.progress_pct.value_or(-1))
      .Bind(4, ToUnixNanoseconds(c.updated))
      .Bind(5, c.id);
  return stmt->Run();
}

Result<int64_t> StationStore::ExpireUnansweredCommands(
    Time now, std::string_view message) {
  auto stmt = db_.Prepare(
      "UPDATE commands SET state = ?, message = ?, updated_ns = ? "
      "WHERE state = ?");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, CommandStateName(CommandState::kTimeout))
      .Bind(2, message)
      .Bind(3, ToUnixNanoseconds(now))
      .Bind(4, CommandStateName(CommandState::kSent));
  if (auto s = stmt->Run(); !s) return Unexpected{s.error()};
  return db_.Changes();
}

Result<std::vector<CommandRecord>> StationStore::ListCommands(
    std::string_view robot, int64_t limit) {
  limit = std::clamp<int64_t>(limit, 1, 1000);
  auto stmt = db_.Prepare(
      "SELECT id, robot, command, args, state, message, progress_pct, "
      "created_ns, updated_ns, issued_by FROM commands WHERE (? = '' OR robot "
      "= ?) "
      "ORDER BY id DESC LIMIT ?");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, robot).Bind(2, robot).Bind(3, limit);
  std::vector<CommandRecord> out;
  while (true) {
    auto row = stmt->Step();
    if (!row) return Unexpected{row.error()};
    if (!*row) break;
    CommandRecord c;
    c.id = stmt->ColumnInt(0);
    c.robot = stmt->ColumnText(1);
    c.command = stmt->ColumnText(2);
    c.args_json = stmt->ColumnText(3);
    c.message = stmt->ColumnText(5);
    const std::string state = stmt->ColumnText(4);
    if (auto parsed = ParseCommandState(state)) {
      c.state = *parsed;
    } else {
      // Not a state this station knows (a newer one wrote the row): shown
      // as failed, with what the row said.
      c.state = CommandState::kFailed;
      c.message = "unknown state '" + state + "' in the database" +
                  (c.message.empty() ? "" : ": " + c.message);
    }
    const double progress = stmt->ColumnDouble(6);  // NULL reads as 0.
    if (progress >= 0 && !stmt->ColumnText(6).empty())
      c.progress_pct = progress;
    c.created = FromUnixNanoseconds(stmt->ColumnInt(7));
    c.updated = FromUnixNanoseconds(stmt->ColumnInt(8));
    c.issued_by = stmt->ColumnText(9);
    out.push_back(std::move(c));
  }
  return out;
}

}  // namespace canary::storage
