// One gas reading's path through the station, and a robot's own warning's:
// converted once at its entry (the station's calibration, cross-sensitivity,
// the sensor's flags; then once into the thresholds' unit), shown, kept with
// its raw signal, mapped where it was taken, and judged by the alarm rules.
// The placement (docs/robot-link.md § 3.10) and the station time are the
// link's to work out (server/core/pose_track.h, server/link/robot_clock.h):
// they come in with the reading. Pipeline thread; not thread-safe except the
// counters. No Beast, no JSON: what the dashboards are shown goes out as a
// plain GasShown through a hook.
#ifndef CANARY_SERVER_CORE_GAS_PIPELINE_H_
#define CANARY_SERVER_CORE_GAS_PIPELINE_H_

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common/geo/local_frame.h"
#include "common/result.h"
#include "common/time.h"
#include "mapping/sensor/pose_2d.h"
#include "robot-link/protocol/messages.h"
#include "server/core/alarm_book.h"
#include "server/core/gas_alarms.h"
#include "server/core/gas_maps.h"
#include "server/core/gas_sensors.h"
#include "server/core/pose3.h"
#include "server/core/pose_track.h"
#include "server/core/readings_recorder.h"

namespace canary::server {

struct GasPipelineOptions {
  // The 2D gas map is of the air at ground level: readings taken higher (a
  // UAV's) go to the 3D map only.
  double ground_max_height_m = 1.0;
  // Readings remembered per robot for SLAM to move (the oldest forgotten).
  std::size_t max_placed_readings = 200'000;
  // A reading moves in the 2D map when SLAM puts it at least this far from
  // where it was.
  double min_move_m = 0.05;
  // Readings arrive in nearly the order they were taken (resends after an
  // outage come late): a correction from robot time t moves those from
  // t minus this on.
  double arrival_disorder_s = 60;
  // A reading placed by the robot's own pose moves only where the
  // trajectory has nodes this close around it: across a gap in the scans
  // (a link cut) its own pose is better than a line between two nodes.
  double strict_max_gap_s = 1.0;
};

// What the gas path keeps of one robot (pipeline thread). Forget() on a
// new boot.
struct RobotGasState {
  // Readings its pose placed, in robot-time order: moved with the
  // trajectory when SLAM corrects the past.
  struct Placed {
    GasReadingRef ref;
    double t_s = 0;       // Robot clock, Unix seconds.
    bool strict = false;  // Placement::strict.
  };
  std::vector<Placed> placed;
  // Per gas sensor: its flags and the calibration that made its latest
  // reading (for the alarms that reading raises).
  std::map<std::string, std::pair<uint32_t, int64_t>> sensor_flags;
  bool warned_no_pose = false;  // Logged once per robot.

  // The trajectory of a new boot says nothing of the old boot's readings.
  void Forget() { placed.clear(); }
};

// Whose message, and when: what the link knows of every message it hands
// over.
struct RobotMessageOrigin {
  std::string robot, boot_id;
  uint64_t seq = 0;
  Time robot_stamp{};   // The robot's own stamp.
  Time station_time{};  // The stamp in the station's clock.
  Time received{};      // When the station accepted it.
};

// A gas reading as the link hands it over.
struct GasReadingIn {
  RobotMessageOrigin from;
  robot_link::GasReading reading;  // As sent.
  Placement placed;                // Where it was taken (§ 3.10).
};

// What the dashboards are shown of an accepted reading (the /live "gas"
// frame, docs/live-protocol.md).
struct GasShown {
  std::string robot, gas, unit, sensor_id;
  double value = 0;  // Converted: what the station maps and alarms on.
  Time stamp{};      // The robot's.
  uint64_t seq = 0;
  std::optional<Pose3> where;  // Site frame; none: unknown.
  std::string placement;       // Placement::how.
  int64_t calibration_id = 0;
  std::string flags;  // mapping::FormatSensorFlags.
};

// What became of a reading: 'shown' when it was accepted (stored, mapped,
// judged); 'refused' to tell the robot, with or without it (a reading whose
// unit the thresholds cannot take is kept but not judged).
struct GasOutcome {
  std::optional<GasShown> shown;
  std::optional<Error> refused;
};

// A robot's own warning (docs/robot-link.md § 3.5) as the link hands it
// over.
struct WarningIn {
  RobotMessageOrigin from;
  robot_link::Warning warning;
  // Its odometry_pose through the station's correction at its stamp, when
  // that is known; else the position the warning carries is used.
  std::optional<Pose3> corrected_pose;
};

class GasPipeline {
 public:
  struct Hooks {
    // An accepted reading, for the dashboards.
    std::function<void(const GasShown&)> show;
    // A placed reading for the 3D gas map (value in the thresholds' unit
    // where the gas has them; station time, Unix seconds).
    std::function<void(const std::string& robot, const std::string& gas,
                       const std::string& unit, const Pose3& where,
                       double value, double t_s)>
        add_3d;
  };
  // Cumulative; read from any thread.
  struct Counters {
    std::atomic<uint64_t> flagged_readings{0};  // Of a flagged sensor.
    // How each reading was placed (§ 3.10).
    std::atomic<uint64_t> placed_by_robot_pose{0};
    std::atomic<uint64_t> placed_by_odometry{0};
    std::atomic<uint64_t> placed_by_gps{0};
    std::atomic<uint64_t> unplaced{0};
    std::atomic<uint64_t> map_readings{0};    // Into the 2D maps.
    std::atomic<uint64_t> map_rejected{0};    // Refused by them.
    std::atomic<uint64_t> at_height{0};       // 3D map only.
    std::atomic<uint64_t> readings_moved{0};  // By SLAM corrections.
    std::atomic<uint64_t> warnings_placed_by_robot_pose{0};
  };

  // Every pointer outlives the pipeline.
  GasPipeline(GasPipelineOptions options, GasSensors* sensors, GasMaps* maps,
              GasAlarms* alarms, AlarmBook* book, ReadingsRecorder* recorder,
              Hooks hooks);

  // A reading of 'robot': converted (refused, and nothing kept, when the
  // sensor's calibration cannot take it: GasSensors::Accept's errors),
  // shown, recorded, into the 2D and 3D maps where it was placed (a
  // reading of unknown position stays out: put anywhere, it would draw a
  // plume that is not there), and judged. 'frame' places a new alarm in
  // WGS84. Cost: one kernel per map, the alarm rules, a queued write.
  GasOutcome Accept(const GasReadingIn& in, RobotGasState& robot,
                    const geo::LocalFrame& frame);

  // A robot's warning: stored once (a resend after a restart is a
  // duplicate), then watched by its sensor's readings. The id it was
  // stored under (0: shown but not stored yet), none for a duplicate.
  std::optional<int64_t> AcceptWarning(const WarningIn& in,
                                       const geo::LocalFrame& frame);

  // SLAM changed the robot's trajectory from robot time from_t_s on: its
  // readings placed since (less arrival_disorder_s) move to where
  // 'pose_at'(t_s, max_gap_s) now puts them (none: left where they are).
  void MoveAlongTrajectory(RobotGasState& robot, double from_t_s,
                           const std::function<std::optional<mapping::Pose2D>(
                               double t_s, double max_gap_s)>& pose_at);

  const Counters& counters() const { return counters_; }

 private:
  void AddToMaps(const GasReadingIn& in, RobotGasState& robot,
                 const std::string& unit, double value, const Pose3& where,
                 bool trusted);

  const GasPipelineOptions options_;
  GasSensors* const sensors_;
  GasMaps* const maps_;
  GasAlarms* const alarms_;
  AlarmBook* const book_;
  ReadingsRecorder* const recorder_;
  const Hooks hooks_;
  Counters counters_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_GAS_PIPELINE_H_
