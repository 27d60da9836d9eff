// CARMEN log lines (http://carmen.sourceforge.net/logger_playback.html), the
// format of the Radish SLAM datasets: FLASER, ROBOTLASER1 and ODOM records.
// Parsing only, from text the caller reads; other record types are skipped.
#ifndef CANARY_MAPPING_SENSOR_CARMEN_LOG_H_
#define CANARY_MAPPING_SENSOR_CARMEN_LOG_H_

#include <optional>
#include <string_view>
#include <variant>

#include "common/result.h"
#include "mapping/sensor/laser_scan.h"
#include "mapping/sensor/pose_2d.h"

namespace canary::mapping {

struct CarmenLaser {
  LaserScan scan;        // Ranges as logged; stamp from the logger timestamp.
  Pose2D laser_pose;     // Laser pose in the odometry frame.
  Pose2D odometry_pose;  // Robot base pose in the odometry frame.
  double logger_timestamp_s = 0;
  // The sender's clock; relation files (Kümmerle et al. 2009) key on it.
  double ipc_timestamp_s = 0;
};

struct CarmenOdometry {
  Pose2D pose;
  double linear_mps = 0, angular_radps = 0;
  double logger_timestamp_s = 0;
};

using CarmenRecord = std::variant<CarmenLaser, CarmenOdometry>;

// Parses one line. Returns nullopt for comments, blank lines and record
// types it does not use (PARAM, SYNC, ...), an error naming the problem for a
// malformed FLASER/ROBOTLASER1/ODOM line. FLASER carries no field of view:
// by convention it spans 180 degrees from -90; an odd beam count (181, 361)
// includes both ends, an even one (180, 360) steps 180/N degrees.
// 'max_range_m': readings at or beyond it mean "no return" (CARMEN writes
// 81.91, 81.83 or 50.0 there).
Result<std::optional<CarmenRecord>> ParseCarmenLine(std::string_view line,
                                                    double max_range_m = 50.0);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_SENSOR_CARMEN_LOG_H_
