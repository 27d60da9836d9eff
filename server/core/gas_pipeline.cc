#include "server/core/gas_pipeline.h"

#include <algorithm>
#include <limits>

#include "common/geo/mgrs.h"
#include "common/logging.h"
#include "mapping/gas/sensor_health.h"

namespace canary::server {

GasPipeline::GasPipeline(GasPipelineOptions options, GasSensors* sensors,
                         GasMaps* maps, GasAlarms* alarms, AlarmBook* book,
                         ReadingsRecorder* recorder, Hooks hooks)
    : options_(options),
      sensors_(sensors),
      maps_(maps),
      alarms_(alarms),
      book_(book),
      recorder_(recorder),
      hooks_(std::move(hooks)) {}

GasOutcome GasPipeline::Accept(const GasReadingIn& in, RobotGasState& robot,
                               const geo::LocalFrame& frame) {
  const robot_link::GasReading& sent = in.reading;
  // The station's calibration of a raw signal (else the robot's value),
  // cross-sensitivity corrected, and the sensor's flags: from here on the
  // reading is what the station made of it.
  auto converted = sensors_->Accept(in.from.robot, sent,
                                    ToUnixSeconds(in.from.station_time));
  if (!converted) return GasOutcome{std::nullopt, converted.error()};
  robot.sensor_flags[sent.sensor_id] = {converted->flags,
                                        converted->calibration_id};
  if (!mapping::IsTrusted(converted->flags)) counters_.flagged_readings++;
  const std::string flags = mapping::FormatSensorFlags(converted->flags);

  const Placement& placed = in.placed;
  const std::optional<Pose3>& where = placed.where;
  if (placed.how == "robot_pose") {
    counters_.placed_by_robot_pose++;
  } else if (placed.how == "odometry") {
    counters_.placed_by_odometry++;
  } else if (placed.how == "gps") {
    counters_.placed_by_gps++;
  } else {
    counters_.unplaced++;
    if (!robot.warned_no_pose) {
      robot.warned_no_pose = true;
      CANARY_LOG(Warning)
          << "robot " << in.from.robot
          << ": a gas reading could not be placed (no odometry_pose, no "
             "odometry or GPS fix at its stamp): stored with its position "
             "unknown (counted in gas_readings_unplaced)";
    }
  }
  GasShown shown{in.from.robot,
                 sent.gas,
                 converted->unit,
                 sent.sensor_id,
                 converted->value,
                 in.from.robot_stamp,
                 in.from.seq,
                 where,
                 placed.how,
                 converted->calibration_id,
                 flags};
  if (hooks_.show) hooks_.show(shown);

  // Kept with its raw signal and calibration, so history can be
  // recomputed when the sensor is recalibrated.
  {
    storage::GasReadingRecord r;
    r.robot = in.from.robot;
    r.boot_id = in.from.boot_id;
    r.seq = in.from.seq;
    r.sensor_id = sent.sensor_id;
    r.gas = sent.gas;
    r.time = in.from.station_time;
    r.received = in.from.received;
    r.position_known = where.has_value();
    if (where) {
      r.x_m = where->x_m;
      r.y_m = where->y_m;
      r.z_m = where->z_m;
    }
    r.placement = placed.how;
    r.value = converted->value;
    r.unit = converted->unit;
    if (sent.raw) {
      r.raw_value = sent.raw->value;
      r.raw_unit = sent.raw->unit;
      r.temperature_c = sent.raw->temperature_c;
      r.humidity_pct = sent.raw->humidity_pct;
      r.uptime_s = sent.raw->uptime_s;
    }
    r.cross_correction = converted->apparent - converted->value;
    r.calibration_id = converted->calibration_id;
    r.flags = flags;
    // A database that cannot keep up must not grow the station without
    // bound: the oldest waiting go (counted; they are still in the maps).
    recorder_->AddReading(std::move(r));
  }

  // In the thresholds' unit, once, where the station has thresholds for
  // this gas (robots may report one gas in different units): the maps and
  // the alarm rules both take it so.
  const mapping::GasThresholds* thresholds = alarms_->ThresholdsFor(sent.gas);
  const std::optional<double> in_thresholds_unit =
      alarms_->InThresholdsUnit(sent.gas, converted->value, converted->unit);
  if (where) {
    AddToMaps(in, robot,
              in_thresholds_unit ? thresholds->unit : converted->unit,
              in_thresholds_unit.value_or(converted->value), *where,
              mapping::IsTrusted(converted->flags));
  }
  JudgedReading judged;
  judged.robot = in.from.robot;
  judged.boot_id = in.from.boot_id;
  judged.seq = in.from.seq;
  judged.time = in.from.station_time;
  judged.robot_time = in.from.robot_stamp;
  judged.received = in.from.received;
  judged.sensor_id = sent.sensor_id;
  judged.gas = sent.gas;
  judged.value = converted->value;
  judged.unit = converted->unit;
  judged.in_thresholds_unit = in_thresholds_unit;
  judged.where = where;
  judged.placed_by_gps = placed.how == "gps";
  judged.sensor_flags = converted->flags;
  judged.calibration_id = converted->calibration_id;
  return GasOutcome{std::move(shown), alarms_->Judge(judged, frame)};
}

void GasPipeline::AddToMaps(const GasReadingIn& in, RobotGasState& robot,
                            const std::string& unit, double value,
                            const Pose3& where, bool trusted) {
  const double t_s = ToUnixSeconds(in.from.station_time);
  if (hooks_.add_3d) {
    hooks_.add_3d(in.from.robot, in.reading.gas, unit, where, value, t_s);
  }
  if (where.z_m > options_.ground_max_height_m) {
    counters_.at_height++;
    return;
  }
  auto added = maps_->Add(in.reading.gas, unit, where.x_m, where.y_m, value,
                          t_s, !trusted);
  if (!added) {
    counters_.map_rejected++;
    CANARY_LOG(Debug) << "gas map refused a reading of robot " << in.from.robot
                      << ": " << added.error().message;
    return;
  }
  counters_.map_readings++;
  if (!in.placed.tracked) return;
  // In time order (a late reading goes where it belongs), so a SLAM
  // correction of the past finds it.
  RobotGasState::Placed p{*added, ToUnixSeconds(in.from.robot_stamp),
                          in.placed.strict};
  auto at = std::upper_bound(
      robot.placed.begin(), robot.placed.end(), p.t_s,
      [](double t, const RobotGasState::Placed& q) { return t < q.t_s; });
  robot.placed.insert(at, p);
  if (robot.placed.size() > options_.max_placed_readings) {
    robot.placed.erase(robot.placed.begin());
  }
}

std::optional<int64_t> GasPipeline::AcceptWarning(
    const WarningIn& in, const geo::LocalFrame& frame) {
  const robot_link::Warning& w = in.warning;
  storage::AlarmRecord a;
  a.time = in.from.station_time;
  a.robot_time = in.from.robot_stamp;
  a.received = in.from.received;
  a.robot = in.from.robot;
  a.sensor_id = w.sensor_id;
  a.seq = in.from.seq;
  a.boot_id = in.from.boot_id;
  a.gas = w.gas;
  a.source = "robot";
  a.sensor_flags = mapping::FormatSensorFlags(sensors_->Flags(
      in.from.robot, w.sensor_id, ToUnixSeconds(in.from.received)));
  a.value = w.value;
  a.unit = w.unit;
  a.level = w.level;
  a.threshold = w.threshold;
  // Where the robot was: its own odometry pose through the station's
  // correction at the stamp (docs/robot-link.md § 3.10), else the position
  // the papers' warning carries, as the robot sent it.
  if (in.corrected_pose) {
    a.x_m = in.corrected_pose->x_m;
    a.y_m = in.corrected_pose->y_m;
    a.z_m = in.corrected_pose->z_m;
    counters_.warnings_placed_by_robot_pose++;
  } else {
    a.x_m = w.x_m;
    a.y_m = w.y_m;
    a.z_m = w.z_m;
  }
  const auto geo = frame.ToGeodetic(a.x_m, a.y_m, a.z_m);
  a.lat_deg = w.lat_deg.value_or(geo.lat_deg);
  a.lon_deg = w.lon_deg.value_or(geo.lon_deg);
  a.alt_m = geo.alt_m;
  if (w.lat_deg && w.lon_deg) a.georef = "robot_gps";
  a.mgrs = geo::ToMgrs(a.lat_deg, a.lon_deg).value_or("");
  // Counted once: a warning resent after a station restart is a duplicate.
  // It lives by its sensor's readings (GasAlarms::WatchWarning); a robot that
  // sends none leaves it to the operator's acknowledgement.
  a.peak_value = a.value;
  a.peak_x_m = a.x_m;
  a.peak_y_m = a.y_m;
  a.peak_z_m = a.z_m;
  a.peak_time = a.time;
  const std::optional<int64_t> id = book_->Commit(a);
  if (id && *id > 0) {
    a.id = *id;
    book_->StoreRaisedStep(a);
    alarms_->WatchWarning(in.from.robot, a.id, w.sensor_id, w.gas, w.unit,
                          w.level, w.threshold, w.value);
  }
  return id;
}

void GasPipeline::MoveAlongTrajectory(
    RobotGasState& robot, double from_t_s,
    const std::function<std::optional<mapping::Pose2D>(
        double t_s, double max_gap_s)>& pose_at) {
  auto first = std::lower_bound(
      robot.placed.begin(), robot.placed.end(),
      from_t_s - options_.arrival_disorder_s,
      [](const RobotGasState::Placed& p, double t) { return p.t_s < t; });
  for (auto it = first; it != robot.placed.end(); ++it) {
    const auto pose =
        pose_at(it->t_s, it->strict ? options_.strict_max_gap_s
                                    : std::numeric_limits<double>::infinity());
    if (!pose) continue;
    auto moved =
        maps_->Move(it->ref, pose->x_m, pose->y_m, options_.min_move_m);
    if (moved && *moved) counters_.readings_moved++;
  }
}

}  // namespace canary::server
