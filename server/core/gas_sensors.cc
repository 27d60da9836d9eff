#include "server/core/gas_sensors.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "common/time.h"

namespace canary::server {
namespace {

// Enough for any bump policy: only starts after a sensor's latest bump
// count.
constexpr std::ptrdiff_t kMissionStartsKept = 64;

}  // namespace

GasSensors::GasSensors(GasSensorOptions options)
    : options_(std::move(options)) {}

void GasSensors::SetRecords(
    const std::vector<storage::CalibrationRecord>& calibrations,
    const std::vector<storage::SensorEventRecord>& bumps,
    const std::vector<storage::SensorEventRecord>& calibrated) {
  for (auto& [id, robot] : robots_) {
    robot.cross.reset();
    for (auto& [sid, sensor] : robot.sensors) {
      sensor.calibration.reset();
      sensor.bump.reset();
      sensor.calibrated.reset();
    }
  }
  for (const auto& c : calibrations) {
    Sensor& s = robots_[c.robot].sensors[c.sensor_id];
    s.calibration = c;
    if (s.gas.empty()) s.gas = c.gas;
  }
  for (const auto& e : bumps) {
    robots_[e.robot].sensors[e.sensor_id].bump = e;
  }
  for (const auto& e : calibrated) {
    robots_[e.robot].sensors[e.sensor_id].calibrated = e;
  }
}

mapping::CrossSensitivity GasSensors::Matrix(const Robot& robot) const {
  // The gases of the robot's calibrated sensors, plus the ones their rows
  // name; a row per calibrated gas (one sensor per gas: the first).
  std::vector<std::string> gases;
  std::map<std::string, const storage::CalibrationRecord*> rows;
  for (const auto& [sid, s] : robot.sensors) {
    if (!s.calibration || s.calibration->cross_sensitivity.empty()) continue;
    if (rows.count(s.calibration->gas)) continue;
    rows[s.calibration->gas] = &*s.calibration;
  }
  std::set<std::string> all;
  for (const auto& [gas, c] : rows) {
    all.insert(gas);
    for (const auto& [other, k] : c->cross_sensitivity) all.insert(other);
  }
  mapping::CrossSensitivity m;
  m.gases.assign(all.begin(), all.end());
  if (m.gases.size() > 16) m.gases.resize(16);
  const size_t n = m.gases.size();
  m.k.assign(n, std::vector<double>(n, 0));
  for (size_t i = 0; i < n; ++i) {
    const auto row = rows.find(m.gases[i]);
    if (row == rows.end()) continue;
    for (const auto& [other, k] : row->second->cross_sensitivity) {
      const auto j = std::find(m.gases.begin(), m.gases.end(), other);
      if (j != m.gases.end())
        m.k[i][static_cast<size_t>(j - m.gases.begin())] = k;
    }
  }
  return m;
}

Result<ConvertedReading> GasSensors::Accept(
    const std::string& robot_id, const robot_link::GasReading& reading,
    double t_s) {
  Robot& robot = robots_[robot_id];
  Sensor probe;
  const auto known = robot.sensors.find(reading.sensor_id);
  const Sensor& sensor = known == robot.sensors.end() ? probe : known->second;
  ConvertedReading out;
  bool over = false, below = false;
  if (reading.raw && sensor.calibration) {
    const storage::CalibrationRecord& cal = *sensor.calibration;
    if (cal.gas != reading.gas) {
      return MakeError("calibration_gas_mismatch",
                       "sensor " + reading.sensor_id + " is calibrated for " +
                           cal.gas + ", not " + reading.gas);
    }
    const auto c = mapping::ConvertSignal(
        cal.model,
        {reading.raw->value, reading.raw->unit, reading.raw->temperature_c});
    if (!c) return Unexpected{c.error()};
    out.apparent = c->value;
    out.unit = cal.model.unit;
    out.calibration_id = cal.id;
    over = c->over_range;
    below = c->below_zero;
  } else if (reading.has_value) {
    out.apparent = reading.value;
    out.unit = reading.unit;
  } else {
    return MakeError("uncalibrated_signal",
                     "sensor " + reading.sensor_id + " of robot " + robot_id +
                         " sent a raw signal and the station has no "
                         "calibration for it (canary-calibrate fit ...)");
  }
  out.value = out.apparent;
  // Cross-sensitivity: this gas's true concentration from its apparent
  // reading and the robot's recent readings of the gases it answers to.
  if (!robot.cross) robot.cross = Matrix(robot);
  const mapping::CrossSensitivity& m = *robot.cross;
  if (std::find(m.gases.begin(), m.gases.end(), reading.gas) != m.gases.end()) {
    std::vector<std::pair<std::string, double>> apparent = {
        {reading.gas, out.apparent}};
    for (const auto& [gas, vt] : robot.apparent) {
      if (gas == reading.gas) continue;
      if (t_s - vt.second > options_.cross_sensitivity_max_age_s) continue;
      apparent.emplace_back(gas, vt.first);
    }
    if (auto c = mapping::CorrectCrossSensitivity(m, reading.gas, apparent)) {
      out.value = *c;
    } else {
      cross_failures_++;  // The apparent value stands, uncorrected.
    }
  }
  robot.apparent[reading.gas] = {out.apparent, t_s};
  Sensor& s = robot.sensors[reading.sensor_id];
  s.gas = reading.gas;
  if (!reading.sensor_kind.empty()) s.kind = reading.sensor_kind;
  s.seen = true;
  s.value = out.value;
  s.unit = out.unit;
  s.t_s = t_s;
  s.raw = reading.raw;
  s.over_range = over;
  s.below_zero = below;
  s.calibration_id = out.calibration_id;
  out.flags = Health(robot, s, t_s).flags;
  return out;
}

mapping::SensorHealth GasSensors::Health(const Robot& robot, const Sensor& s,
                                         double now_s) const {
  mapping::SensorRecordSummary in;
  // A sensor the robot calibrates itself (no raw signal) needs only the
  // calibration event on record, or the hello's word for it.
  in.has_calibration =
      s.calibration.has_value() || (s.calibrated.has_value() && !s.raw);
  // Declared calibrated on the robot, and no calibration of the station's
  // own converts it: the value is the robot's, and says so.
  in.calibrated_on_robot = s.onboard.has_value() && !s.calibration;
  if (s.calibrated) {
    in.calibrated_s = ToUnixSeconds(s.calibrated->time);
    in.calibration_passed = s.calibrated->passed;
  }
  if (in.calibrated_on_robot && s.onboard->calibrated_at_s &&
      (!in.calibrated_s || *s.onboard->calibrated_at_s > *in.calibrated_s)) {
    in.calibrated_s = *s.onboard->calibrated_at_s;
    in.calibration_passed = true;
  }
  // The newer bump test counts, the station's record or the robot's.
  std::optional<double> bumped;
  if (s.bump) {
    bumped = ToUnixSeconds(s.bump->time);
    in.bump_passed = s.bump->passed;
  }
  if (s.onboard && s.onboard->bump_tested_at_s &&
      (!bumped || *s.onboard->bump_tested_at_s > *bumped)) {
    bumped = *s.onboard->bump_tested_at_s;
    in.bump_passed = s.onboard->bump_passed;
  }
  if (bumped) {
    in.bumped_s = bumped;
    in.missions_since_bump = static_cast<int>(std::count_if(
        robot.mission_starts_s.begin(), robot.mission_starts_s.end(),
        [&](double t) { return t > *bumped; }));
  }
  in.mission_active = robot.mission_active;
  if (s.raw) in.uptime_s = s.raw->uptime_s;
  in.over_range = s.over_range;
  in.below_zero = s.below_zero;
  return mapping::EvaluateSensorHealth(options_.policy, in, now_s);
}

std::vector<std::string> GasSensors::Robots() const {
  std::vector<std::string> out;
  for (const auto& [id, r] : robots_) {
    if (!r.sensors.empty()) out.push_back(id);
  }
  return out;
}

void GasSensors::DeclareSensors(
    const std::string& robot_id,
    const std::vector<robot_link::SensorInfo>& sensors) {
  Robot& robot = robots_[robot_id];
  for (auto& [sid, s] : robot.sensors) s.onboard.reset();
  // Sensors known only from an earlier declaration (never seen, nothing on
  // record) go: a robot renaming its sensors must not grow this for ever.
  std::erase_if(robot.sensors, [](const auto& entry) {
    const Sensor& s = entry.second;
    return !s.seen && !s.calibration && !s.bump && !s.calibrated;
  });
  for (const auto& info : sensors) {
    if (info.type != "gas") continue;
    Sensor& s = robot.sensors[info.id];
    if (s.gas.empty()) s.gas = info.gas;
    if (s.kind.empty()) s.kind = info.sensor_kind;
    s.onboard = info.onboard_calibration;
  }
}

void GasSensors::MissionStarted(const std::string& robot, double t_s) {
  AddMissionStarts({{robot, t_s}});
  robots_[robot].mission_active = true;
}

void GasSensors::AddMissionStarts(
    const std::vector<std::pair<std::string, double>>& starts_s) {
  for (const auto& [robot, t_s] : starts_s) {
    if (std::isfinite(t_s)) robots_[robot].mission_starts_s.push_back(t_s);
  }
  for (auto& [id, r] : robots_) {
    auto& v = r.mission_starts_s;
    std::sort(v.begin(), v.end());
    // A start read back from the database differs from the one remembered
    // by the nanosecond rounding only.
    v.erase(std::unique(v.begin(), v.end(),
                        [](double a, double b) { return b - a < 1e-3; }),
            v.end());
    if (std::ssize(v) > kMissionStartsKept) {
      v.erase(v.begin(), v.end() - kMissionStartsKept);
    }
  }
}

void GasSensors::MissionEnded(const std::string& robot) {
  robots_[robot].mission_active = false;
}

uint32_t GasSensors::Flags(const std::string& robot_id,
                           const std::string& sensor_id, double now_s) const {
  // A sensor the station knows nothing of is judged as one with no record.
  static const Robot kUnknownRobot;
  static const Sensor kUnknownSensor;
  const auto r = robots_.find(robot_id);
  const Robot& robot = r == robots_.end() ? kUnknownRobot : r->second;
  const auto s = robot.sensors.find(sensor_id);
  return Health(robot, s == robot.sensors.end() ? kUnknownSensor : s->second,
                now_s)
      .flags;
}

std::vector<SensorPanel> GasSensors::RobotSensors(const std::string& robot_id,
                                                  double now_s) const {
  std::vector<SensorPanel> out;
  const auto r = robots_.find(robot_id);
  if (r == robots_.end()) return out;
  for (const auto& [sid, s] : r->second.sensors) {
    SensorPanel p;
    p.sensor_id = sid;
    p.gas = s.gas;
    p.kind = s.kind;
    p.health = Health(r->second, s, now_s);
    p.calibration = s.calibration;
    p.last_bump = s.bump;
    p.last_calibration = s.calibrated;
    p.onboard = s.onboard;
    if (s.seen) {
      p.latest =
          SensorPanel::Latest{s.value, s.t_s, s.unit, s.calibration_id, s.raw};
    }
    out.push_back(std::move(p));
  }
  return out;
}

std::vector<std::string> GasSensors::MissionBlockers(
    const std::string& robot_id, double now_s) const {
  std::vector<std::string> out;
  if (!options_.refuse_mission_when_flagged) return out;
  const auto r = robots_.find(robot_id);
  if (r == robots_.end()) return out;
  for (const auto& [sid, s] : r->second.sensors) {
    // Before the mission starts: a mission run since the last bump has
    // used it up.
    const uint32_t flags =
        Health(r->second, s, now_s).flags & mapping::kMissionBlockingFlags;
    if (flags) {
      out.push_back(sid + " (" + s.gas +
                    "): " + mapping::FormatSensorFlags(flags));
    }
  }
  return out;
}

}  // namespace canary::server
