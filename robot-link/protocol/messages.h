// Robot link protocol 1: the messages between a robot and the station over
// the /robot WebSocket, as plain value types. The wire format (JSON text
// frames, binary frames for bulk sensor data) is in codec.h and
// docs/robot-link.md; nothing here knows about bytes.
#ifndef CANARY_ROBOT_LINK_PROTOCOL_MESSAGES_H_
#define CANARY_ROBOT_LINK_PROTOCOL_MESSAGES_H_

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "common/command_state.h"
#include "common/time.h"
#include "mapping/sensor/laser_scan.h"

namespace canary::robot_link {

inline constexpr int kProtocolVersion = 1;

enum class RobotKind { kUgv, kUav };

// "ugv" or "uav", as hello's kind says it (the registry and the API too).
inline const char* RobotKindName(RobotKind kind) {
  return kind == RobotKind::kUav ? "uav" : "ugv";
}

struct Envelope {
  int version = kProtocolVersion;
  std::string type;
  std::string robot;  // Robot id: 1..32 of [A-Za-z0-9_-].
  uint64_t seq = 0;   // Per robot, increasing.
  Time stamp{};       // Robot's clock, UTC.
};

// A gas sensor the robot calibrates itself (commercial multi-gas units):
// the dates of its last calibration and bump test as the robot knows them,
// robot clock, Unix seconds.
struct OnboardCalibration {
  std::optional<double> calibrated_at_s;
  std::optional<double> bump_tested_at_s;
  bool bump_passed = true;  // Of that bump test.
};

struct SensorInfo {
  std::string id;
  // "laser", "gas", "gps", "compass", "odometry", "imu", "camera", "depth"
  // (IsKnownSensorType), or a newer robot's type this station does not
  // know: listed, and its data refused by name.
  std::string type;
  std::string gas;          // For gas sensors.
  std::string unit;         // For gas sensors.
  std::string sensor_kind;  // For gas sensors: "ndir", "electrochemical"...
  std::optional<OnboardCalibration> onboard_calibration =
      std::nullopt;  // Gas sensors.
};

// Opens a session. Unsequenced (seq 0), like Heartbeat and TimeReply.
struct Hello {
  RobotKind kind = RobotKind::kUgv;
  std::string token;  // Provisioned at the station; 16..128 characters.
  std::vector<SensorInfo> sensors;
  // Names one run of sequence numbers: a new boot_id restarts them, the same
  // one continues them (after a reconnect or a restart with saved state).
  std::string boot_id;
  std::string software;  // Optional, for the station's log.
};

// Keeps a quiet link alive. Unsequenced.
struct Heartbeat {
  std::optional<double> uptime_s;
};

// Answer to the station's time_sync: t1 echoed (station clock), t2 and t3
// the robot's clock when the request arrived and when it answered, Unix
// seconds. Unsequenced.
struct TimeReply {
  double t1_s = 0, t2_s = 0, t3_s = 0;
};

enum class RobotMode {
  kIdle,
  kManual,
  kAutonomous,
  kReturning,
  kStopped,
  kEmergencyStop,
  kFault
};

struct RobotStatus {
  double battery_pct = 0;
  std::optional<double> battery_v;
  std::optional<double> link_quality_pct;
  RobotMode mode = RobotMode::kIdle;
  std::vector<std::string> faults;
};

// sensor_msgs/Imu conventions, robot base frame.
struct Imu {
  std::optional<std::array<double, 4>> orientation_xyzw;  // In the site frame.
  std::array<double, 3> angular_velocity_radps{};
  std::array<double, 3> linear_acceleration_mps2{};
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

// A gas cell's raw signal, for the station to convert with its own
// calibration (mapping/gas/sensor_calibration.h).
struct RawGasSignal {
  double value = 0;
  std::string unit;                     // "uA", "nA", "mV", "V", "ohm", "kohm".
  std::optional<double> temperature_c;  // Of the cell.
  std::optional<double> humidity_pct;
  std::optional<double> uptime_s;  // Since the cell powered on.
};

// The robot's own odometry pose (its odometry frame, docs/robot-link.md
// § 4) when a reading was taken, so the station can place the reading
// whenever it arrives. covariance: x, y, yaw, row-major (m², m·rad, rad²).
struct ReportedPose {
  double x_m = 0, y_m = 0, z_m = 0;
  std::optional<double> yaw_rad;
  std::optional<std::array<double, 9>> covariance;
};

struct GasReading {
  std::string sensor_id;
  std::string gas;  // Chemical formula: "CH4", "H2S", "O2", "CO", ...
  double value = 0;
  std::string unit;  // "ppm", "ppb", "%vol" or "%LEL".
  std::string
      sensor_kind;  // Optional: "electrochemical", "mox", "ndir", "pid", ...
  std::optional<RawGasSignal> raw = std::nullopt;
  bool has_value = true;  // False: only the raw signal came.
  std::optional<ReportedPose> odometry_pose = std::nullopt;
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

// The robot's own gas warning (the papers' warning): where it is, which gas,
// how much. Position in the site frame; lat/lon when the robot has GPS.
struct Warning {
  std::string sensor_id;
  std::string gas;
  double value = 0;
  std::string unit;
  std::string level;  // "A1", "A2" or "IDLH".
  double threshold = 0;
  double x_m = 0, y_m = 0, z_m = 0;
  std::optional<double> lat_deg, lon_deg;
  std::optional<ReportedPose> odometry_pose = std::nullopt;
};

// The link's command states are the station's (common/command_state.h).
using canary::CommandState;

// A robot's report on a station command.
struct CommandStateReport {
  std::string command_id;
  CommandState state = CommandState::kAccepted;
  std::string message;
  std::optional<double> progress_pct;
};

// Binary frame: two images of a stereo pair and the name of the calibration
// that relates them. 'left' and 'right' hold the encoded images.
enum class ImageEncoding { kMono8, kPng, kJpeg };
struct StereoFrame {
  std::string camera_id;
  std::string calibration;
  ImageEncoding encoding = ImageEncoding::kMono8;
  int width = 0, height = 0;
  std::vector<uint8_t> left, right;
};

// Binary frame: float32 points, 3 (xyz) or 4 (xyzi) per point; a NaN x
// marks an invalid point of an organized cloud.
struct PointCloud {
  std::string sensor_id;
  bool in_site_frame = false;  // false: robot base frame.
  bool has_intensity = false;
  uint32_t width = 0, height = 0;  // 0 when unorganized.
  std::vector<float> values;       // points * (3 or 4).
  std::size_t points() const { return values.size() / (has_intensity ? 4 : 3); }
};

// Heading of the robot base in the site frame (from the compass, already
// corrected for declination and the site axis), counter-clockwise from +x.
struct Heading {
  double yaw_rad = 0;
};

// Order matters: TypeName() indexes by it.
using Payload =
    std::variant<Hello, Heartbeat, TimeReply, RobotStatus, Odometry,
                 LaserScanMessage, Imu, Heading, GpsFix, GasReading, Warning,
                 CommandStateReport, StereoFrame, PointCloud>;

struct RobotMessage {
  Envelope envelope;
  Payload payload;
};

// ---------------------------------------------------------------------------
// Station -> robot.

struct GoToPose {
  double x_m = 0, y_m = 0;
  std::optional<double> yaw_rad;
};
struct FollowPath {
  std::vector<std::array<double, 2>> path_m;  // Driving order.
  // false: the site frame. true: the robot's own odometry frame (the
  // station's map path moved by its current SLAM correction), so a robot
  // that knows only its odometry drives where the station planned.
  bool odometry_frame = false;
};
struct Stop {};
struct ReturnHome {};
struct Bounds {
  double min_x_m = 0, min_y_m = 0, max_x_m = 0, max_y_m = 0;
};
struct Explore {
  std::optional<Bounds> bounds;
};
struct ThresholdSetting {
  std::string gas;
  std::string unit;
  double a1 = 0, a2 = 0;
  std::optional<double> idlh;
};
struct SetThresholds {
  std::vector<ThresholdSetting> thresholds;
};
using CommandArgs = std::variant<GoToPose, FollowPath, Stop, ReturnHome,
                                 Explore, SetThresholds>;

struct Command {
  std::string command_id;
  CommandArgs args;
  Time issued{};
};

}  // namespace canary::robot_link

#endif  // CANARY_ROBOT_LINK_PROTOCOL_MESSAGES_H_
