#include "server/core/gas_alarms.h"

#include <algorithm>
#include <utility>

#include "common/geo/mgrs.h"
#include "common/logging.h"
#include "mapping/gas/sensor_health.h"

namespace canary::server {

void PlaceInWgs84(const geo::LocalFrame& frame, storage::AlarmRecord& a) {
  if (!a.position_known) {
    a.lat_deg = a.lon_deg = a.alt_m = 0;
    a.mgrs.clear();
    return;
  }
  const auto g = frame.ToGeodetic(a.x_m, a.y_m, a.z_m);
  a.lat_deg = g.lat_deg;
  a.lon_deg = g.lon_deg;
  a.alt_m = g.alt_m;
  a.mgrs = geo::ToMgrs(g.lat_deg, g.lon_deg).value_or("");
}

GasAlarms::GasAlarms(std::vector<mapping::GasThresholds> thresholds,
                     AlarmBook* book, storage::StationStore* store,
                     StorageHealth* health)
    : thresholds_(std::move(thresholds)),
      book_(book),
      store_(store),
      health_(health) {}

const mapping::GasThresholds* GasAlarms::ThresholdsFor(
    const std::string& gas) const {
  for (const auto& t : thresholds_) {
    if (t.gas == gas) return &t;
  }
  return nullptr;
}

std::optional<double> GasAlarms::InThresholdsUnit(
    const std::string& gas, double value, const std::string& unit) const {
  const mapping::GasThresholds* t = ThresholdsFor(gas);
  if (t == nullptr) return std::nullopt;
  auto v = mapping::ConvertGasConcentration(gas, value, unit, t->unit);
  return v ? std::optional<double>(*v) : std::nullopt;
}

std::size_t GasAlarms::channels(const std::string& robot) const {
  const auto it = robots_.find(robot);
  return it == robots_.end() ? 0 : it->second.streams.size();
}

bool GasAlarms::HasChannel(const std::string& robot,
                           const std::string& sensor_id,
                           const std::string& gas) const {
  const auto it = robots_.find(robot);
  return it != robots_.end() &&
         it->second.streams.contains(sensor_id + "/" + gas);
}

std::optional<Error> GasAlarms::Judge(const JudgedReading& r,
                                      const geo::LocalFrame& frame) {
  PerRobot& robot = robots_[r.robot];
  ObserveWarnings(robot, r);
  const mapping::GasThresholds* thresholds = ThresholdsFor(r.gas);
  if (thresholds == nullptr) return std::nullopt;  // No rule for this gas.
  if (!r.in_thresholds_unit) {
    return Error{"unit_mismatch", r.gas + " in " + r.unit +
                                      " cannot be checked against thresholds "
                                      "in " +
                                      thresholds->unit};
  }
  const std::string key = r.sensor_id + "/" + r.gas;
  auto stream = robot.streams.find(key);
  if (stream == robot.streams.end()) {
    stream =
        robot.streams.emplace(key, mapping::GasAlarmStream(*thresholds)).first;
  }
  // The engine's clock is the station's: the robot's stamp corrected by its
  // offset, kept in order (the offset estimate moves) so no reading is
  // refused for it.
  double t_s = ToUnixSeconds(r.time);
  if (stream->second.has_reading()) {
    t_s = std::max(t_s, stream->second.last_time_s());
  }
  mapping::AlarmPosition at;
  if (r.where) {
    at = {r.where->x_m, r.where->y_m, r.where->z_m, true};
  } else {
    at.known = false;
  }
  auto events = stream->second.Update(*r.in_thresholds_unit, at, t_s);
  if (!events) {
    CANARY_LOG(Warning) << "robot " << r.robot << ": " << r.gas
                        << " not judged: " << events.error().message;
    return std::nullopt;
  }
  for (const auto& e : *events) {
    Apply(robot, r, stream->second.thresholds(), e, frame);
  }
  return std::nullopt;
}

void GasAlarms::Apply(PerRobot& robot, const JudgedReading& r,
                      const mapping::GasThresholds& thresholds,
                      const mapping::AlarmEvent& e,
                      const geo::LocalFrame& frame) {
  using Type = mapping::AlarmEvent::Type;
  const std::string condition(mapping::AlarmConditionName(e.condition));
  const std::string key = r.sensor_id + "/" + r.gas + "/" + condition;
  // Values and thresholds go out in the reading's own unit.
  auto in_reading_unit = [&](double v) {
    auto c =
        mapping::ConvertGasConcentration(r.gas, v, thresholds.unit, r.unit);
    return c ? *c : v;
  };
  const Time at = FromUnixSeconds(e.time_s);
  const std::string level(mapping::AlarmLevelName(e.level));

  if (e.type == Type::kRaised) {
    storage::AlarmRecord a;
    // A station restarted while this alarm was open: it goes on.
    auto open = store_->FindActiveAlarm(r.robot, r.sensor_id, r.gas, condition);
    if (open && open->has_value() && (*open)->source == "station") {
      a = **open;
      robot.open[key] = a.id;
      const auto rank = [](const std::string& l) {
        const auto p = mapping::ParseAlarmLevel(l);
        return p ? static_cast<int>(*p) : 0;
      };
      if (rank(level) > rank(a.level)) {
        a.level = level;
        a.threshold = in_reading_unit(e.threshold);
        a.acked_by.clear();
        book_->RecordStep(a, storage::AlarmStep::kEscalated, at,
                          in_reading_unit(e.value), e.where, "");
      }
      CANARY_LOG(Info) << "alarm " << a.id << " (" << a.gas << " " << a.level
                       << ") goes on after the restart";
      return;
    }
    a.time = r.time;
    a.robot_time = r.robot_time;
    a.received = r.received;
    a.robot = r.robot;
    a.sensor_id = r.sensor_id;
    a.seq = r.seq;
    a.boot_id = r.boot_id;
    a.gas = r.gas;
    a.value = in_reading_unit(e.value);
    a.unit = r.unit;
    a.level = level;
    a.threshold = in_reading_unit(e.threshold);
    a.condition = condition;
    a.position_known = e.where.known;
    if (e.where.known) {
      a.x_m = e.where.x_m;
      a.y_m = e.where.y_m;
      a.z_m = e.where.z_m;
    }
    PlaceInWgs84(frame, a);
    if (r.placed_by_gps) a.georef = "robot_gps";
    // Whether the sensor could be trusted when it raised the alarm.
    a.sensor_flags = mapping::FormatSensorFlags(r.sensor_flags);
    a.calibration_id = r.calibration_id;
    a.peak_value = a.value;
    a.peak_x_m = a.x_m;
    a.peak_y_m = a.y_m;
    a.peak_z_m = a.z_m;
    a.peak_position_known = a.position_known;
    a.peak_time = a.time;
    auto id = book_->Commit(a);
    if (!id) {
      // Raised by a reading resent after a restart: the stored alarm.
      auto stored =
          store_->FindAlarmOfReading(r.robot, r.boot_id, r.seq, condition);
      id = stored && stored->has_value() ? (*stored)->id : 0;
    } else if (*id > 0) {
      a.id = *id;
      book_->StoreRaisedStep(a);
    }
    robot.open[key] = *id;
    return;
  }

  const auto open = robot.open.find(key);
  if (open == robot.open.end() || open->second == 0) {
    // Not in the database (it refused the raise); the dashboard has it
    // from the raise, the retry stores it as raised.
    if (e.type == Type::kCleared && open != robot.open.end()) {
      robot.open.erase(open);
    }
    return;
  }
  auto stored = store_->FindAlarm(open->second);
  if (!stored || !stored->has_value()) {
    if (!stored) health_->Failed(stored.error().message);
    return;
  }
  storage::AlarmRecord a = **stored;
  // The engine's view of it (gone once it cleared; the row has its peak).
  const auto& now =
      robot.streams.at(r.sensor_id + "/" + r.gas).open(e.condition);
  // Only a new peak replaces the stored one (which SLAM may have moved
  // since the engine saw it).
  if (now && in_reading_unit(now->peak_value) != a.peak_value) {
    a.peak_value = in_reading_unit(now->peak_value);
    a.peak_position_known = now->peak_where.known;
    a.peak_x_m = now->peak_where.known ? now->peak_where.x_m : 0;
    a.peak_y_m = now->peak_where.known ? now->peak_where.y_m : 0;
    a.peak_z_m = now->peak_where.known ? now->peak_where.z_m : 0;
    a.peak_time = FromUnixSeconds(now->peak_s);
  }
  switch (e.type) {
    case Type::kEscalated:
      a.level = level;
      a.threshold = in_reading_unit(e.threshold);
      a.acked_by.clear();  // A higher level is a new hazard to acknowledge.
      CANARY_LOG(Warning) << "ALARM " << a.id << " ESCALATED to " << a.level
                          << " " << a.gas << " " << in_reading_unit(e.value)
                          << " " << a.unit << " robot " << a.robot;
      book_->RecordStep(a, storage::AlarmStep::kEscalated, at,
                        in_reading_unit(e.value), e.where, "");
      break;
    case Type::kPeak:
      // The peak lives in the alarm's row, not as a step of its history.
      book_->RecordStep(a, std::nullopt, at, 0, {}, "");
      break;
    case Type::kCleared:
      a.state = storage::AlarmState::kCleared;
      a.cleared = at;
      counters_.cleared++;
      CANARY_LOG(Info) << "alarm " << a.id << " (" << a.gas << " " << a.level
                       << ") cleared";
      book_->RecordStep(a, storage::AlarmStep::kCleared, at,
                        in_reading_unit(e.value), e.where, "");
      robot.open.erase(open);
      break;
    case Type::kAcknowledged:  // Through Acknowledge, not readings.
    case Type::kRaised:
      break;
  }
}

void GasAlarms::WatchWarning(const std::string& robot, int64_t id,
                             const std::string& sensor_id,
                             const std::string& gas, const std::string& unit,
                             const std::string& level, double threshold,
                             double value) {
  const mapping::GasThresholds* t = ThresholdsFor(gas);
  const bool lower_is_worse = t != nullptr && t->oxygen && level == "A1";
  const bool latched = level == "A2" || level == "IDLH";
  auto& watched = robots_[robot].watched;
  if (watched.size() >= kMaxWatchedPerRobot) watched.erase(watched.begin());
  watched.push_back(
      {id, sensor_id, gas, unit,
       mapping::WarningWatch(threshold, value, lower_is_worse, latched,
                             t != nullptr ? t->hysteresis_fraction : 0.05)});
}

void GasAlarms::ObserveWarnings(PerRobot& robot, const JudgedReading& r) {
  auto& watched = robot.watched;
  for (auto it = watched.begin(); it != watched.end();) {
    if (it->sensor_id != r.sensor_id || it->gas != r.gas) {
      ++it;
      continue;
    }
    double value = r.value;
    if (r.unit != it->unit) {
      auto v = mapping::ConvertGasConcentration(r.gas, value, r.unit, it->unit);
      if (!v) {
        ++it;
        continue;
      }
      value = *v;
    }
    const auto change = it->watch.Observe(value, ToUnixSeconds(r.robot_time));
    if (change == mapping::WarningWatch::Change::kNone) {
      ++it;
      continue;
    }
    auto stored = store_->FindAlarm(it->id);
    if (!stored || !stored->has_value()) {
      if (!stored) health_->Failed(stored.error().message);
      ++it;
      continue;
    }
    storage::AlarmRecord a = **stored;
    if (change == mapping::WarningWatch::Change::kNewPeak) {
      a.peak_value = value;
      a.peak_position_known = r.where.has_value();
      a.peak_x_m = r.where ? r.where->x_m : 0;
      a.peak_y_m = r.where ? r.where->y_m : 0;
      a.peak_z_m = r.where ? r.where->z_m : 0;
      a.peak_time = r.time;
      book_->RecordStep(a, std::nullopt, r.received, 0, {}, "");
      ++it;
      continue;
    }
    a.state = storage::AlarmState::kCleared;
    a.cleared = r.received;
    counters_.cleared++;
    CANARY_LOG(Info) << "robot warning " << a.id << " (" << a.gas << " "
                     << a.level << ", robot " << a.robot << ") cleared";
    book_->RecordStep(
        a, storage::AlarmStep::kCleared, r.received, a.peak_value,
        {a.peak_x_m, a.peak_y_m, a.peak_z_m, a.peak_position_known}, "");
    it = watched.erase(it);
  }
}

bool GasAlarms::Acknowledge(storage::AlarmRecord& a, Time now) {
  if (a.state != storage::AlarmState::kActive) return false;
  bool watched = false;
  bool cleared = false;
  auto robot = robots_.find(a.robot);
  const std::string stream_key = a.sensor_id + "/" + a.gas;
  if (robot != robots_.end() && a.source == "station") {
    auto open = robot->second.open.find(stream_key + "/" + a.condition);
    auto stream = robot->second.streams.find(stream_key);
    if (open != robot->second.open.end() && open->second == a.id &&
        stream != robot->second.streams.end()) {
      if (const auto cond = mapping::ParseAlarmCondition(a.condition)) {
        watched = true;
        const double t_s =
            std::max(stream->second.last_time_s(), ToUnixSeconds(now));
        auto events = stream->second.Acknowledge(*cond, a.acked_by, t_s);
        if (events) {
          for (const auto& e : *events) {
            if (e.type != mapping::AlarmEvent::Type::kCleared) continue;
            cleared = true;
            robot->second.open.erase(open);
          }
        }
      }
    }
  }
  if (robot != robots_.end() && a.source == "robot") {
    auto& warnings = robot->second.watched;
    auto w = std::find_if(warnings.begin(), warnings.end(),
                          [&](const auto& x) { return x.id == a.id; });
    if (w != warnings.end() && !w->watch.observed()) {
      warnings.erase(w);  // Its sensor never spoke: the operator's call.
    } else if (w != warnings.end()) {
      watched = true;
      if (w->watch.Acknowledge()) cleared = true;
      if (w->watch.cleared()) warnings.erase(w);
    }
  }
  if (!watched) cleared = true;
  if (cleared) {
    a.state = storage::AlarmState::kCleared;
    a.cleared = now;
    counters_.cleared++;
  }
  return cleared;
}

void GasAlarms::StoredLate(const storage::AlarmRecord& a) {
  auto robot = robots_.find(a.robot);
  if (robot == robots_.end()) return;
  auto open =
      robot->second.open.find(a.sensor_id + "/" + a.gas + "/" + a.condition);
  if (open != robot->second.open.end() && open->second == 0) {
    open->second = a.id;
  }
}

}  // namespace canary::server
