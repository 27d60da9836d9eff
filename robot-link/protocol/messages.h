// Robot link v0: the messages a robot sends the station over the /robot
// WebSocket, as plain value types. The wire format (JSON) is in codec.h and
// docs/robot-link.md; nothing here knows about bytes.
#ifndef CANARY_ROBOT_LINK_PROTOCOL_MESSAGES_H_
#define CANARY_ROBOT_LINK_PROTOCOL_MESSAGES_H_

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "common/time.h"
#include "mapping/sensor/laser_scan.h"

namespace canary::robot_link {

inline constexpr int kProtocolVersion = 0;

enum class RobotKind { kUgv, kUav };

struct Envelope {
  int version = kProtocolVersion;
  std::string type;
  std::string robot;  // Robot id: 1..32 of [A-Za-z0-9_-].
  uint64_t seq = 0;   // Per robot, increasing.
  Time stamp{};       // Robot's clock, UTC.
};

struct SensorInfo {
  std::string id;
  std::string
      type;  // "laser", "gas", "gps", "compass", "odometry", "imu", "camera".
  std::string gas;   // For gas sensors.
  std::string unit;  // For gas sensors.
};

// Opens a session. Its own seq is not part of the sequence (send 0).
struct Hello {
  RobotKind kind = RobotKind::kUgv;
  std::vector<SensorInfo> sensors;
  // Changes each time the robot's software starts; a new boot_id restarts
  // the sequence numbers, the same one continues them after a reconnect.
  std::string boot_id;
};

// Pose of the robot base in its odometry frame. In v0 the odometry frame is
// the site frame at the robot's start (robots are placed at a known pose).
struct Odometry {
  double x_m = 0, y_m = 0, z_m = 0, yaw_rad = 0;
  double linear_mps = 0, angular_radps = 0;
};

struct LaserScanMessage {
  std::string sensor_id;
  mapping::LaserScan
      scan;  // ranges: +inf where the wire said null (no return).
};

struct GasReading {
  std::string sensor_id;
  std::string gas;  // Chemical formula: "CH4", "H2S", "O2", "CO", ...
  double value = 0;
  std::string unit;  // "ppm", "ppb", "%vol" or "%LEL".
  std::string
      sensor_kind;  // Optional: "electrochemical", "mox", "ndir", "pid", ...
};

// sensor_msgs/NavSatFix conventions.
enum class GpsStatus { kNoFix = -1, kFix = 0, kSbasFix = 1, kGbasFix = 2 };
struct GpsFix {
  GpsStatus status = GpsStatus::kNoFix;
  double lat_deg = 0, lon_deg = 0, alt_m = 0;
  std::array<double, 9> position_covariance_m2{};  // ENU, row-major.
  int covariance_type =
      0;  // 0 unknown, 1 approximated, 2 diagonal known, 3 known.
};

// Heading of the robot base in the site frame (from the compass, already
// corrected for declination and the site axis), counter-clockwise from +x.
struct Heading {
  double yaw_rad = 0;
};

using Payload = std::variant<Hello, Odometry, LaserScanMessage, GasReading,
                             GpsFix, Heading>;

struct RobotMessage {
  Envelope envelope;
  Payload payload;
};

}  // namespace canary::robot_link

#endif  // CANARY_ROBOT_LINK_PROTOCOL_MESSAGES_H_
