// Whether a gas sensor's readings can be trusted, judged as fleet tools for
// portable gas detectors judge it: calibrated within its interval, bump
// tested (exposed to a known gas, and it alarmed) within its interval or
// before each mission, the last of each passed, warmed up, and its reading
// inside its range. A sensor that fails any of these still reports: its
// readings are flagged, never hidden. Times are seconds on one clock (the
// station's, as Unix seconds).
#ifndef CANARY_MAPPING_GAS_SENSOR_HEALTH_H_
#define CANARY_MAPPING_GAS_SENSOR_HEALTH_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace canary::mapping {

struct SensorPolicy {
  double calibration_interval_days = 180;
  double bump_interval_hours = 24;  // 0: no interval of its own.
  // A bump test is due again once a mission has started since it.
  bool bump_before_mission = true;
  double warm_up_s = 60;  // After the sensor powers on.
};

// What the station knows of one sensor.
struct SensorRecordSummary {
  bool has_calibration = false;  // An active station calibration.
  std::optional<double> calibrated_s;
  bool calibration_passed = true;
  std::optional<double> bumped_s;
  bool bump_passed = true;
  std::optional<double> uptime_s;  // From the robot; unknown: not flagged.
  bool over_range = false;         // The latest reading's.
  bool below_zero = false;
  // Missions of this robot started since the last bump test, and whether
  // one runs now: a bump covers the one mission after it.
  int missions_since_bump = 0;
  bool mission_active = false;
  // The robot calibrates the sensor itself (a commercial multi-gas unit
  // whose hello says so) and the station holds no calibration of its own:
  // none is expected, and a calibration of unknown date is not overdue.
  bool calibrated_on_robot = false;
};

enum SensorFlag : uint32_t {
  kNoCalibration = 1u << 0,       // No station calibration: the robot's value.
  kCalibrationOverdue = 1u << 1,  // Or never calibrated.
  kCalibrationFailed = 1u << 2,
  kBumpOverdue = 1u << 3,  // Or never bump tested.
  kBumpFailed = 1u << 4,
  kWarmingUp = 1u << 5,
  kOverRange = 1u << 6,
  kZeroDrift = 1u << 7,  // Reads well below zero.
  // Advisory, not a fault: the value is the robot's own calibration's,
  // which the station has not seen (docs/robot-link.md § 5.1).
  kCalibratedOnRobot = 1u << 8,
};
// Flags that say what a value is, not that something is wrong with it: a
// sensor with only these is trusted (no "SENSOR FLAGGED").
inline constexpr uint32_t kAdvisoryFlags = kCalibratedOnRobot;
inline constexpr bool IsTrusted(uint32_t flags) {
  return (flags & ~kAdvisoryFlags) == 0;
}
// Flags that stop a mission from starting when the station is set to
// refuse: all but the latest reading's range flags.
inline constexpr uint32_t kMissionBlockingFlags =
    kNoCalibration | kCalibrationOverdue | kCalibrationFailed | kBumpOverdue |
    kBumpFailed | kWarmingUp;

struct SensorHealth {
  uint32_t flags = 0;
  std::optional<double> calibration_due_s;  // None: never calibrated.
  std::optional<double> bump_due_s;         // By the interval.
  bool bump_due_before_next_mission = false;
};

// O(1).
SensorHealth EvaluateSensorHealth(const SensorPolicy& policy,
                                  const SensorRecordSummary& sensor,
                                  double now_s);

// "no_calibration", "calibration_overdue", "calibration_failed",
// "bump_overdue", "bump_failed", "warming_up", "over_range", "zero_drift",
// "calibrated_on_robot".
std::vector<std::string_view> SensorFlagNames(uint32_t flags);
// The names joined by '|' ("" for none), and back (unknown names ignored).
std::string FormatSensorFlags(uint32_t flags);
uint32_t ParseSensorFlags(std::string_view text);
// Whether a formatted flag list has no flag but advisory ones.
bool FlagsTrusted(std::string_view text);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_GAS_SENSOR_HEALTH_H_
