// What the station knows about one robot, as shown to operators (its JSON
// is server/views/json_views.h RobotJson). Plain values; pipeline thread.
#ifndef CANARY_SERVER_CORE_ROBOT_VIEW_H_
#define CANARY_SERVER_CORE_ROBOT_VIEW_H_

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "common/time.h"
#include "robot-link/protocol/messages.h"
#include "server/core/pose3.h"

namespace canary::server {

struct GasLatest {
  double value = 0;
  std::string unit;
  Time stamp{};
  std::string flags;  // Its sensor's (mapping::FormatSensorFlags).
};

// What the station knows about one robot, as shown to operators.
struct RobotView {
  std::string id;
  robot_link::RobotKind kind = robot_link::RobotKind::kUgv;
  bool connected = false;
  std::optional<Pose3> pose;
  Time last_seen{};  // Station clock.
  std::map<std::string, GasLatest> gas;
  std::optional<robot_link::GpsFix> gps;
  std::optional<double> heading_rad;
  std::optional<robot_link::RobotStatus> status;
  std::optional<robot_link::Imu> imu;
  // Station clock minus robot clock, and the round trip of the sample it
  // came from; unset until the first time reply.
  std::optional<double> clock_offset_s, rtt_s;
  double clock_rate = 0;  // d(offset)/dt: 0 for a clock keeping pace.
  uint64_t stereo_frames = 0, point_clouds = 0;
  uint64_t bulk_bytes = 0;  // Bytes of binary frames accepted.
  uint64_t warnings = 0;    // Robot-side warnings stored.
  uint64_t messages_accepted = 0;
  uint64_t duplicates = 0;  // Resent messages the station already had.
  std::map<std::string, uint64_t> rejected_by_code;  // Error code -> count.
  // The sensors its hello listed, known types or not (a newer robot's
  // sensor is listed, its data refused by name).
  std::vector<robot_link::SensorInfo> declared_sensors;
  // Its laser SLAM, once the filter has processed a scan.
  struct Slam {
    int particles = 0;
    uint64_t processed_scans = 0;
    uint64_t resamplings = 0;
    double neff = 0;  // Effective sample size after the last update.
    // How far the map pose is from the odometry's now.
    double correction_m = 0;
    double correction_rad = 0;
  };
  std::optional<Slam> slam;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_ROBOT_VIEW_H_
