#include "storage/sensor_store.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>

#include "storage/station_store.h"

namespace canary::storage {
namespace {

using Json = nlohmann::json;

// JSON has no infinity: an open end of the signal range is null.
Json Bound(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

constexpr const char* kCalibrationColumns =
    "id, version, robot, sensor_id, gas, model, parameters, "
    "cross_sensitivity, created_by, created_ns, reference_gas, "
    "reference_concentration, fit_rms, fit_points, t90_s, passed, note";

constexpr const char* kEventColumns =
    "id, robot, sensor_id, type, time_ns, passed, gas, applied_concentration, "
    "response, tolerance_pct, time_to_alarm_s, calibration_id, by, note";

constexpr const char* kReadingColumns =
    "id, robot, boot_id, seq, sensor_id, gas, time_ns, received_ns, x_m, y_m, "
    "z_m, value, unit, raw_value, raw_unit, temperature_c, humidity_pct, "
    "uptime_s, cross_correction, calibration_id, flags, placement, "
    "(SELECT COUNT(*) FROM gas_reading_revisions r WHERE r.reading_id = "
    "gas_readings.id)";

Result<std::vector<std::pair<std::string, double>>> ParseCross(
    const std::string& text) {
  std::vector<std::pair<std::string, double>> out;
  const Json j = Json::parse(text, nullptr, false);
  if (!j.is_object()) {
    return MakeError("bad_record", "cross_sensitivity is not an object");
  }
  for (const auto& [gas, factor] : j.items()) {
    if (!factor.is_number()) {
      return MakeError("bad_record", "a cross-sensitivity is not a number");
    }
    out.emplace_back(gas, factor.get<double>());
  }
  return out;
}

SensorEventRecord ReadEvent(const Statement& s) {
  SensorEventRecord e;
  e.id = s.ColumnInt(0);
  e.robot = s.ColumnText(1);
  e.sensor_id = s.ColumnText(2);
  e.type = s.ColumnText(3);
  e.time = FromUnixNanoseconds(s.ColumnInt(4));
  e.passed = s.ColumnInt(5) != 0;
  e.gas = s.ColumnText(6);
  e.applied_concentration = s.ColumnDouble(7);
  e.response = s.ColumnDouble(8);
  e.tolerance_pct = s.ColumnDouble(9);
  e.time_to_alarm_s = s.ColumnDouble(10);
  e.calibration_id = s.ColumnInt(11);
  e.by = s.ColumnText(12);
  e.note = s.ColumnText(13);
  return e;
}

// Every row of a statement selecting kEventColumns.
Result<std::vector<SensorEventRecord>> ReadEvents(Statement& s) {
  std::vector<SensorEventRecord> out;
  while (true) {
    auto row = s.Step();
    if (!row) return Unexpected{row.error()};
    if (!*row) break;
    out.push_back(ReadEvent(s));
  }
  return out;
}

GasReadingRecord ReadReading(const Statement& s) {
  GasReadingRecord r;
  r.id = s.ColumnInt(0);
  r.robot = s.ColumnText(1);
  r.boot_id = s.ColumnText(2);
  r.seq = static_cast<uint64_t>(s.ColumnInt(3));
  r.sensor_id = s.ColumnText(4);
  r.gas = s.ColumnText(5);
  r.time = FromUnixNanoseconds(s.ColumnInt(6));
  r.received = FromUnixNanoseconds(s.ColumnInt(7));
  // Any of x, y, z NULL makes the whole position unknown.
  r.position_known = s.ColumnOptionalDouble(8) && s.ColumnOptionalDouble(9) &&
                     s.ColumnOptionalDouble(10);
  if (r.position_known) {
    r.x_m = s.ColumnDouble(8);
    r.y_m = s.ColumnDouble(9);
    r.z_m = s.ColumnDouble(10);
  }
  r.value = s.ColumnDouble(11);
  r.unit = s.ColumnText(12);
  r.raw_value = s.ColumnOptionalDouble(13);
  r.raw_unit = s.ColumnText(14);
  r.temperature_c = s.ColumnOptionalDouble(15);
  r.humidity_pct = s.ColumnOptionalDouble(16);
  r.uptime_s = s.ColumnOptionalDouble(17);
  r.cross_correction = s.ColumnDouble(18);
  r.calibration_id = s.ColumnInt(19);
  r.flags = s.ColumnText(20);
  r.placement = s.ColumnText(21);
  r.revisions = s.ColumnInt(22);
  return r;
}

}  // namespace

std::string CalibrationModelJson(const mapping::SensorCalibration& m) {
  Json j{{"kind", mapping::CalibrationKindName(m.kind)},
         {"signal_unit", m.signal_unit},
         {"unit", m.unit},
         {"reference_temperature_c", m.reference_temperature_c},
         {"zero_tempco_per_k", m.zero_tempco_per_k},
         {"span_tempco_per_k", m.span_tempco_per_k},
         {"signal_min", Bound(m.signal_min)},
         {"signal_max", Bound(m.signal_max)},
         {"range_max", m.range_max}};
  switch (m.kind) {
    case mapping::CalibrationKind::kLinear:
      j["zero_signal"] = m.zero_signal;
      j["sensitivity"] = m.sensitivity;
      break;
    case mapping::CalibrationKind::kNernst:
      j["e0_mv"] = m.e0_mv;
      j["slope_mv_per_decade"] = m.slope_mv_per_decade;
      break;
    case mapping::CalibrationKind::kMoxPowerLaw:
      j["r0"] = m.r0;
      j["a"] = m.a;
      j["b"] = m.b;
      break;
    case mapping::CalibrationKind::kPolynomial:
      j["coefficients"] = m.coefficients;
      break;
  }
  // Text the user typed (units) may not be UTF-8: replaced, not thrown.
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

Result<mapping::SensorCalibration> ParseCalibrationModelJson(
    std::string_view text) {
  const Json j = Json::parse(text, nullptr, false);
  if (!j.is_object()) {
    return MakeError("bad_calibration", "the model is not a JSON object");
  }
  mapping::SensorCalibration m;
  const auto kind = mapping::ParseCalibrationKind(j.value("kind", ""));
  if (!kind) {
    return MakeError("bad_calibration",
                     "model kind must be linear, nernst, mox_power_law or "
                     "polynomial");
  }
  m.kind = *kind;
  std::string error;
  auto number = [&](const char* key, double fallback) {
    if (!j.contains(key) || j[key].is_null()) return fallback;
    if (!j[key].is_number()) {
      error = std::string(key) + " is not a number";
      return fallback;
    }
    return j[key].get<double>();
  };
  auto text_of = [&](const char* key, const std::string& fallback) {
    if (!j.contains(key)) return fallback;
    if (!j[key].is_string()) {
      error = std::string(key) + " is not a string";
      return fallback;
    }
    return j[key].get<std::string>();
  };
  m.signal_unit = text_of("signal_unit", m.signal_unit);
  m.unit = text_of("unit", m.unit);
  m.reference_temperature_c =
      number("reference_temperature_c", m.reference_temperature_c);
  m.zero_tempco_per_k = number("zero_tempco_per_k", 0);
  m.span_tempco_per_k = number("span_tempco_per_k", 0);
  m.signal_min = number("signal_min", m.signal_min);
  m.signal_max = number("signal_max", m.signal_max);
  m.range_max = number("range_max", 0);
  m.zero_signal = number("zero_signal", 0);
  m.sensitivity = number("sensitivity", 0);
  m.e0_mv = number("e0_mv", 0);
  m.slope_mv_per_decade = number("slope_mv_per_decade", 0);
  m.r0 = number("r0", 0);
  m.a = number("a", 0);
  m.b = number("b", 0);
  if (j.contains("coefficients")) {
    if (!j["coefficients"].is_array()) {
      error = "coefficients is not an array";
    } else {
      for (const Json& c : j["coefficients"]) {
        if (!c.is_number()) {
          error = "a coefficient is not a number";
          break;
        }
        m.coefficients.push_back(c.get<double>());
      }
    }
  }
  if (!error.empty()) return MakeError("bad_calibration", error);
  if (auto st = mapping::ValidateCalibration(m); !st) {
    return Unexpected{st.error()};
  }
  return m;
}

Result<SensorStore> SensorStore::Open(const std::string& path) {
  auto db = Database::Open(path);
  if (!db) return Unexpected{db.error()};
  if (auto s = MigrateStationSchema(*db); !s) return Unexpected{s.error()};
  return SensorStore(std::move(db.value()));
}

Result<CalibrationRecord> SensorStore::InsertCalibration(CalibrationRecord r) {
  if (auto st = mapping::ValidateCalibration(r.model); !st) {
    return Unexpected{st.error()};
  }
  if (r.robot.empty() || r.sensor_id.empty() || r.gas.empty()) {
    return MakeError("bad_calibration",
                     "a calibration needs its robot, sensor and gas");
  }
  if (!std::isfinite(r.reference_concentration) ||
      r.reference_concentration < 0 || !std::isfinite(r.fit_rms) ||
      r.fit_rms < 0 || !std::isfinite(r.t90_s) || r.t90_s < 0 ||
      r.fit_points < 0) {
    return MakeError("bad_calibration",
                     "reference concentration, fit residual, points and "
                     "t90 must be finite and not negative");
  }
  Json cross = Json::object();
  for (const auto& [gas, factor] : r.cross_sensitivity) {
    if (gas == r.gas || gas.empty() || !std::isfinite(factor) ||
        std::abs(factor) > 10 || cross.contains(gas)) {
      return MakeError("bad_calibration",
                       "cross-sensitivity to '" + gas +
                           "' must be a finite factor within +-10, once, "
                           "for another gas");
    }
    cross[gas] = factor;
  }
  const std::string cross_text =
      cross.dump(-1, ' ', false, Json::error_handler_t::replace);
  Transaction tx(db_);
  if (!tx.begin_status()) return Unexpected{tx.begin_status().error()};
  auto next = db_.Prepare(
      "SELECT COALESCE(MAX(version), 0) + 1 FROM calibrations "
      "WHERE robot = ? AND sensor_id = ?");
  if (!next) return Unexpected{next.error()};
  next->Bind(1, r.robot).Bind(2, r.sensor_id);
  if (auto row = next->Step(); !row || !*row) {
    return MakeError("storage", "could not number the calibration");
  }
  r.version = next->ColumnInt(0);
  auto stmt = db_.Prepare(
      "INSERT INTO calibrations (version, robot, sensor_id, gas, model, "
      "parameters, cross_sensitivity, created_by, created_ns, reference_gas, "
      "reference_concentration, fit_rms, fit_points, t90_s, passed, note) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, r.version)
      .Bind(2, r.robot)
      .Bind(3, r.sensor_id)
      .Bind(4, r.gas)
      .Bind(5, mapping::CalibrationKindName(r.model.kind))
      .Bind(6, CalibrationModelJson(r.model))
      .Bind(7, cross_text)
      .Bind(8, r.created_by)
      .Bind(9, ToUnixNanoseconds(r.created))
      .Bind(10, r.reference_gas)
      .Bind(11, r.reference_concentration)
      .Bind(12, r.fit_rms)
      .Bind(13, r.fit_points)
      .Bind(14, r.t90_s)
      .Bind(15, int64_t{r.passed})
      .Bind(16, r.note);
  if (auto st = stmt->Run(); !st) return Unexpected{st.error()};
  r.id = db_.LastInsertRowId();
  SensorEventRecord event;
  event.robot = r.robot;
  event.sensor_id = r.sensor_id;
  event.type = "calibration";
  event.time = r.created;
  event.passed = r.passed;
  event.gas = r.gas;
  event.applied_concentration = r.reference_concentration;
  event.calibration_id = r.id;
  event.by = r.created_by;
  event.note = "version " + std::to_string(r.version);
  if (auto id = InsertEvent(event); !id) return Unexpected{id.error()};
  if (auto st = tx.Commit(); !st) return Unexpected{st.error()};
  return r;
}

Result<std::vector<CalibrationRecord>> SensorStore::QueryCalibrations(
    const std::string& where, const std::vector<std::string>& args) {
  auto stmt = db_.Prepare(std::string("SELECT ") + kCalibrationColumns +
                          " FROM calibrations c " + where);
  if (!stmt) return Unexpected{stmt.error()};
  for (size_t i = 0; i < args.size(); ++i) {
    stmt->Bind(static_cast<int>(i + 1), args[i]);
  }
  std::vector<CalibrationRecord> out;
  bad_records_ = 0;  // Of this query.
  while (true) {
    auto row = stmt->Step();
    if (!row) return Unexpected{row.error()};
    if (!*row) break;
    CalibrationRecord r;
    r.id = stmt->ColumnInt(0);
    r.version = stmt->ColumnInt(1);
    r.robot = stmt->ColumnText(2);
    r.sensor_id = stmt->ColumnText(3);
    r.gas = stmt->ColumnText(4);
    // A row this build cannot read (edited by hand, or corrupt) is left
    // out and counted, not allowed to hide every other sensor's records.
    auto model = ParseCalibrationModelJson(stmt->ColumnText(6));
    auto cross = ParseCross(stmt->ColumnText(7));
    if (!model || !cross) {
      bad_records_++;
      continue;
    }
    r.model = std::move(*model);
    r.cross_sensitivity = std::move(*cross);
    r.created_by = stmt->ColumnText(8);
    r.created = FromUnixNanoseconds(stmt->ColumnInt(9));
    r.reference_gas = stmt->ColumnText(10);
    r.reference_concentration = stmt->ColumnDouble(11);
    r.fit_rms = stmt->ColumnDouble(12);
    r.fit_points = stmt->ColumnInt(13);
    r.t90_s = stmt->ColumnDouble(14);
    r.passed = stmt->ColumnInt(15) != 0;
    r.note = stmt->ColumnText(16);
    out.push_back(std::move(r));
  }
  return out;
}

Result<std::optional<CalibrationRecord>> SensorStore::ActiveCalibration(
    std::string_view robot, std::string_view sensor_id) {
  auto rows = QueryCalibrations(
      "WHERE robot = ? AND sensor_id = ? ORDER BY version DESC LIMIT 1",
      {std::string(robot), std::string(sensor_id)});
  if (!rows) return Unexpected{rows.error()};
  if (rows->empty()) return std::optional<CalibrationRecord>();
  return std::optional<CalibrationRecord>(std::move(rows->front()));
}

Result<std::optional<CalibrationRecord>> SensorStore::FindCalibration(
    int64_t id) {
  auto rows = QueryCalibrations("WHERE id = ?", {std::to_string(id)});
  if (!rows) return Unexpected{rows.error()};
  if (rows->empty() && bad_records_ > 0) {
    return MakeError("bad_record",
                     "calibration " + std::to_string(id) + " cannot be read");
  }
  if (rows->empty()) return std::optional<CalibrationRecord>();
  return std::optional<CalibrationRecord>(std::move(rows->front()));
}

Result<std::vector<CalibrationRecord>> SensorStore::ActiveCalibrations() {
  return QueryCalibrations(
      "WHERE version = (SELECT MAX(version) FROM calibrations d WHERE "
      "d.robot = c.robot AND d.sensor_id = c.sensor_id) "
      "ORDER BY robot, sensor_id",
      {});
}

Result<std::vector<CalibrationRecord>> SensorStore::ListCalibrations(
    std::string_view robot, std::string_view sensor_id) {
  return QueryCalibrations(
      "WHERE robot = ? AND sensor_id = ? ORDER BY version DESC",
      {std::string(robot), std::string(sensor_id)});
}

Result<int64_t> SensorStore::InsertEvent(const SensorEventRecord& e) {
  if (e.type != "bump" && e.type != "calibration") {
    return MakeError("bad_event", "an event is a bump or a calibration");
  }
  if (e.robot.empty() || e.sensor_id.empty()) {
    return MakeError("bad_event", "an event needs its robot and sensor");
  }
  for (double v : {e.applied_concentration, e.response, e.tolerance_pct,
                   e.time_to_alarm_s}) {
    if (!std::isfinite(v) || v < 0) {
      return MakeError("bad_event",
                       "concentrations, tolerance and time to alarm must be "
                       "finite and not negative");
    }
  }
  auto stmt = db_.Prepare(
      "INSERT INTO sensor_events (robot, sensor_id, type, time_ns, passed, "
      "gas, applied_concentration, response, tolerance_pct, time_to_alarm_s, "
      "calibration_id, by, note) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, "
      "?)");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, e.robot)
      .Bind(2, e.sensor_id)
      .Bind(3, e.type)
      .Bind(4, ToUnixNanoseconds(e.time))
      .Bind(5, int64_t{e.passed})
      .Bind(6, e.gas)
      .Bind(7, e.applied_concentration)
      .Bind(8, e.response)
      .Bind(9, e.tolerance_pct)
      .Bind(10, e.time_to_alarm_s)
      .Bind(11, e.calibration_id)
      .Bind(12, e.by)
      .Bind(13, e.note);
  if (auto st = stmt->Run(); !st) return Unexpected{st.error()};
  return db_.LastInsertRowId();
}

Result<std::vector<SensorEventRecord>> SensorStore::ListEvents(
    std::string_view robot, std::string_view sensor_id, int64_t limit) {
  auto stmt = db_.Prepare(
      std::string("SELECT ") + kEventColumns +
      " FROM sensor_events WHERE (? = '' OR robot = ?) AND (? = '' OR "
      "sensor_id = ?) ORDER BY time_ns DESC, id DESC LIMIT ?");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, robot)
      .Bind(2, robot)
      .Bind(3, sensor_id)
      .Bind(4, sensor_id)
      .Bind(5, std::clamp<int64_t>(limit, 1, 1000));
  return ReadEvents(*stmt);
}

Result<std::vector<SensorEventRecord>> SensorStore::LatestEvents(
    std::string_view type) {
  auto stmt = db_.Prepare(
      std::string("SELECT ") + kEventColumns +
      " FROM sensor_events e WHERE type = ? AND id = (SELECT id FROM "
      "sensor_events f WHERE f.robot = e.robot AND f.sensor_id = e.sensor_id "
      "AND f.type = e.type ORDER BY time_ns DESC, id DESC LIMIT 1) "
      "ORDER BY robot, sensor_id");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, type);
  return ReadEvents(*stmt);
}

Result<int64_t> SensorStore::ChangeCounter() {
  auto stmt = db_.Prepare(
      "SELECT (SELECT COALESCE(MAX(id), 0) FROM calibrations) + "
      "(SELECT COALESCE(MAX(id), 0) FROM sensor_events)");
  if (!stmt) return Unexpected{stmt.error()};
  auto row = stmt->Step();
  if (!row) return Unexpected{row.error()};
  return stmt->ColumnInt(0);
}

Result<int64_t> SensorStore::InsertMissionStart(std::string_view robot,
                                                Time time) {
  if (robot.empty()) {
    return MakeError("bad_mission_start", "a mission start needs its robot");
  }
  auto stmt =
      db_.Prepare("INSERT INTO mission_starts (robot, time_ns) VALUES (?, ?)");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, robot).Bind(2, ToUnixNanoseconds(time));
  if (auto st = stmt->Run(); !st) return Unexpected{st.error()};
  return db_.LastInsertRowId();
}

Result<std::vector<std::pair<std::string, Time>>>
SensorStore::RecentMissionStarts(int64_t per_robot) {
  if (per_robot < 1 || per_robot > 1000) {
    return MakeError("bad_limit", "per_robot must be 1..1000");
  }
  auto stmt = db_.Prepare(
      "SELECT robot, time_ns FROM (SELECT robot, time_ns, id, ROW_NUMBER() "
      "OVER (PARTITION BY robot ORDER BY time_ns DESC, id DESC) AS n FROM "
      "mission_starts) WHERE n <= ? ORDER BY robot, time_ns, id");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, per_robot);
  std::vector<std::pair<std::string, Time>> out;
  while (true) {
    auto row = stmt->Step();
    if (!row) return Unexpected{row.error()};
    if (!*row) break;
    out.emplace_back(stmt->ColumnText(0),
                     FromUnixNanoseconds(stmt->ColumnInt(1)));
  }
  return out;
}

Result<int64_t> SensorStore::InsertReadings(
    const std::vector<GasReadingRecord>& readings) {
  if (readings.empty()) return int64_t{0};
  Transaction tx(db_);
  if (!tx.begin_status()) return Unexpected{tx.begin_status().error()};
  auto stmt = db_.Prepare(
      "INSERT OR IGNORE INTO gas_readings (robot, boot_id, seq, sensor_id, "
      "gas, time_ns, received_ns, x_m, y_m, z_m, value, unit, raw_value, "
      "raw_unit, temperature_c, humidity_pct, uptime_s, cross_correction, "
      "calibration_id, flags, placement) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, "
      "?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  if (!stmt) return Unexpected{stmt.error()};
  int64_t added = 0;
  for (const GasReadingRecord& r : readings) {
    stmt->Reset();
    stmt->Bind(1, r.robot)
        .Bind(2, r.boot_id)
        .Bind(3, static_cast<int64_t>(r.seq))
        .Bind(4, r.sensor_id)
        .Bind(5, r.gas)
        .Bind(6, ToUnixNanoseconds(r.time))
        .Bind(7, ToUnixNanoseconds(r.received))
        .Bind(8, OrNull(r.position_known, r.x_m))
        .Bind(9, OrNull(r.position_known, r.y_m))
        .Bind(10, OrNull(r.position_known, r.z_m))
        .Bind(11, r.value)
        .Bind(12, r.unit)
        .Bind(13, r.raw_value)
        .Bind(14, r.raw_unit)
        .Bind(15, r.temperature_c)
        .Bind(16, r.humidity_pct)
        .Bind(17, r.uptime_s)
        .Bind(18, r.cross_correction)
        .Bind(19, r.calibration_id)
        .Bind(20, r.flags)
        .Bind(21, r.placement);
    if (auto st = stmt->Run(); !st) return Unexpected{st.error()};
    added += db_.Changes();
  }
  if (auto st = tx.Commit(); !st) return Unexpected{st.error()};
  return added;
}

Result<std::vector<GasReadingRecord>> SensorStore::ListReadings(
    const GasReadingQuery& q) {
  auto stmt = db_.Prepare(
      std::string("SELECT ") + kReadingColumns +
      " FROM gas_readings WHERE (? = '' OR robot = ?) AND (? = '' OR "
      "sensor_id = ?) AND (? = '' OR gas = ?) AND time_ns >= ? AND time_ns < "
      "? AND id > ? ORDER BY id LIMIT ?");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, q.robot)
      .Bind(2, q.robot)
      .Bind(3, q.sensor_id)
      .Bind(4, q.sensor_id)
      .Bind(5, q.gas)
      .Bind(6, q.gas)
      .Bind(7, q.from ? ToUnixNanoseconds(*q.from)
                      : std::numeric_limits<int64_t>::min())
      .Bind(8, q.to ? ToUnixNanoseconds(*q.to)
                    : std::numeric_limits<int64_t>::max())
      .Bind(9, q.after_id.value_or(0))
      .Bind(10, std::clamp<int64_t>(q.limit, 1, 100'000));
  std::vector<GasReadingRecord> out;
  while (true) {
    auto row = stmt->Step();
    if (!row) return Unexpected{row.error()};
    if (!*row) break;
    out.push_back(ReadReading(*stmt));
  }
  return out;
}

Result<std::vector<SensorStore::Revision>> SensorStore::ListRevisions(
    int64_t reading_id) {
  auto stmt = db_.Prepare(
      "SELECT value, calibration_id, flags, replaced_ns FROM "
      "gas_reading_revisions WHERE reading_id = ? ORDER BY id");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, reading_id);
  std::vector<Revision> out;
  while (true) {
    auto row = stmt->Step();
    if (!row) return Unexpected{row.error()};
    if (!*row) break;
    out.push_back({stmt->ColumnDouble(0), stmt->ColumnInt(1),
                   stmt->ColumnText(2),
                   FromUnixNanoseconds(stmt->ColumnInt(3))});
  }
  return out;
}

Result<RecomputeResult> SensorStore::RecomputeReadings(
    int64_t calibration_id, std::optional<Time> from, std::optional<Time> to,
    Time now, const std::function<void(int64_t)>& progress) {
  auto found = FindCalibration(calibration_id);
  if (!found) return Unexpected{found.error()};
  if (!*found) {
    return MakeError("not_found",
                     "no calibration " + std::to_string(calibration_id));
  }
  const CalibrationRecord& cal = **found;
  // Pages of readings, each its own short transaction, so a station
  // writing beside this waits milliseconds, not the whole recompute.
  constexpr int64_t kPage = 1000;
  RecomputeResult out;
  // Keyset paging in the index's order (robot, sensor, time), so each page
  // is a range scan, not a sort of everything after the last one.
  int64_t last_time_ns =
      from ? ToUnixNanoseconds(*from) : std::numeric_limits<int64_t>::min();
  int64_t last_id = -1;
  while (true) {
    Transaction tx(db_);
    if (!tx.begin_status()) return Unexpected{tx.begin_status().error()};
    auto select = db_.Prepare(
        "SELECT id, value, calibration_id, flags, raw_value, raw_unit, "
        "temperature_c, cross_correction, time_ns FROM gas_readings WHERE "
        "robot = ? AND sensor_id = ? AND time_ns < ? AND raw_value IS NOT "
        "NULL AND (time_ns > ? OR (time_ns = ? AND id > ?)) ORDER BY "
        "time_ns, id LIMIT ?");
    auto keep = db_.Prepare(
        "INSERT INTO gas_reading_revisions (reading_id, value, "
        "calibration_id, flags, replaced_ns) VALUES (?, ?, ?, ?, ?)");
    auto update = db_.Prepare(
        "UPDATE gas_readings SET value = ?, calibration_id = ?, unit = ? "
        "WHERE id = ?");
    if (!select) return Unexpected{select.error()};
    if (!keep) return Unexpected{keep.error()};
    if (!update) return Unexpected{update.error()};
    select->Bind(1, cal.robot)
        .Bind(2, cal.sensor_id)
        .Bind(3,
              to ? ToUnixNanoseconds(*to) : std::numeric_limits<int64_t>::max())
        .Bind(4, last_time_ns)
        .Bind(5, last_time_ns)
        .Bind(6, last_id)
        .Bind(7, kPage);
    int64_t rows = 0;
    while (true) {
      auto row = select->Step();
      if (!row) return Unexpected{row.error()};
      if (!*row) break;
      ++rows;
      const int64_t id = select->ColumnInt(0);
      last_id = id;
      last_time_ns = select->ColumnInt(8);
      mapping::RawSignal signal;
      signal.value = select->ColumnDouble(4);
      signal.unit = select->ColumnText(5);
      signal.temperature_c = select->ColumnOptionalDouble(6);
      const auto c = mapping::ConvertSignal(cal.model, signal);
      if (!c) {
        out.skipped++;
        continue;
      }
      const double value = std::max(0.0, c->value - select->ColumnDouble(7));
      keep->Reset();
      keep->Bind(1, id)
          .Bind(2, select->ColumnDouble(1))
          .Bind(3, select->ColumnInt(2))
          .Bind(4, select->ColumnText(3))
          .Bind(5, ToUnixNanoseconds(now));
      if (auto st = keep->Run(); !st) return Unexpected{st.error()};
      update->Reset();
      update->Bind(1, value)
          .Bind(2, cal.id)
          .Bind(3, cal.model.unit)
          .Bind(4, id);
      if (auto st = update->Run(); !st) return Unexpected{st.error()};
      ++out.recomputed;
    }
    if (auto st = tx.Commit(); !st) return Unexpected{st.error()};
    if (progress && rows > 0) progress(out.recomputed);
    if (rows < kPage) break;
  }
  return out;
}

}  // namespace canary::storage
