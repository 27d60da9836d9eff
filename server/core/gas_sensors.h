// What the station knows of each robot's gas sensors and whether their
// readings can be trusted: each sensor's newest calibration (which turns
// its raw signal into a concentration, cross-sensitivity corrected), its
// latest bump test and calibration event, its warm-up and range, and the
// missions run since its last bump (storage/sensor_store.h keeps the
// records; mapping/gas/sensor_calibration.h and sensor_health.h do the
// sums). A flagged sensor's readings are kept, mapped and alarmed on, and
// carry the flags everywhere they go. Pipeline thread only.
#ifndef CANARY_SERVER_CORE_GAS_SENSORS_H_
#define CANARY_SERVER_CORE_GAS_SENSORS_H_

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "common/result.h"
#include "mapping/gas/sensor_calibration.h"
#include "mapping/gas/sensor_health.h"
#include "robot-link/protocol/messages.h"
#include "storage/sensor_store.h"

namespace canary::server {

struct GasSensorOptions {
  mapping::SensorPolicy policy;
  // A mission does not start while one of its robot's sensors has a
  // mission-blocking flag (mapping::kMissionBlockingFlags).
  bool refuse_mission_when_flagged = false;
  // An interfering gas's reading older than this is not used to correct
  // another sensor's.
  double cross_sensitivity_max_age_s = 10;
};

struct ConvertedReading {
  double value = 0;  // What the station maps and alarms on.
  std::string unit;
  double apparent = 0;         // Before the cross-sensitivity correction.
  int64_t calibration_id = 0;  // 0: the robot's own value.
  uint32_t flags = 0;          // mapping::SensorFlag.
};

// One sensor as the robot's panel shows it (GET /api/sensors; the JSON is
// server/views/json_views.h SensorPanelJson).
struct SensorPanel {
  std::string sensor_id, gas, kind;
  mapping::SensorHealth health;  // Flags and due dates now.
  std::optional<storage::CalibrationRecord> calibration;  // Newest.
  std::optional<storage::SensorEventRecord> last_bump, last_calibration;
  // Declared in the robot's hello: calibrated on the robot.
  std::optional<robot_link::OnboardCalibration> onboard;
  struct Latest {
    double value = 0, t_s = 0;  // Station time, Unix seconds.
    std::string unit;
    int64_t calibration_id = 0;
    std::optional<robot_link::RawGasSignal> raw;
  };
  std::optional<Latest> latest;  // None until a reading is accepted.
};

class GasSensors {
 public:
  explicit GasSensors(GasSensorOptions options = {});

  // What the database holds: every sensor's newest calibration and each
  // sensor's latest bump and calibration events. Replaces what was known.
  void SetRecords(const std::vector<storage::CalibrationRecord>& calibrations,
                  const std::vector<storage::SensorEventRecord>& bumps,
                  const std::vector<storage::SensorEventRecord>& calibrated);

  // A reading of 'robot' at station time t_s (Unix seconds): converted
  // through the sensor's calibration when it came with a raw signal and the
  // station has one (else the robot's value), cross-sensitivity corrected
  // with the robot's other recent readings, and flagged. Refused (nothing
  // is remembered of it) with "uncalibrated_signal" (a raw signal alone and
  // no calibration), "calibration_gas_mismatch", and the conversion's
  // "signal_out_of_range", "signal_unit_mismatch", "bad_signal".
  Result<ConvertedReading> Accept(const std::string& robot,
                                  const robot_link::GasReading& reading,
                                  double t_s);

  // What the robot's hello says of its gas sensors (docs/robot-link.md
  // § 5.1): those that declare onboard_calibration are calibrated on the
  // robot, with the dates it knows (robot clock, Unix seconds, taken as
  // the station's: days, not seconds, matter here). Replaces the robot's
  // earlier declaration; sensors not of type "gas" are ignored.
  void DeclareSensors(const std::string& robot,
                      const std::vector<robot_link::SensorInfo>& sensors);

  // A mission of 'robot' set off at t_s (Unix seconds): the bump before it
  // is used up.
  void MissionStarted(const std::string& robot, double t_s);
  // Mission starts on record (robot, Unix seconds), as after a restart:
  // merged with those known (the same start once), the newest 64 per
  // robot kept.
  void AddMissionStarts(
      const std::vector<std::pair<std::string, double>>& starts_s);
  void MissionEnded(const std::string& robot);

  // The sensor's flags now (its latest reading's range flags included).
  uint32_t Flags(const std::string& robot, const std::string& sensor_id,
                 double now_s) const;
  // The robot's sensors for its panel: calibration, due dates, last bump,
  // flags and latest reading, by sensor id. O(sensors).
  std::vector<SensorPanel> RobotSensors(const std::string& robot,
                                        double now_s) const;
  // Why a mission of this robot may not start (empty: it may), one line
  // per flagged sensor; always empty unless refuse_mission_when_flagged.
  std::vector<std::string> MissionBlockers(const std::string& robot,
                                           double now_s) const;
  // Every robot with a sensor on record or seen.
  std::vector<std::string> Robots() const;
  const GasSensorOptions& options() const { return options_; }
  // Readings left uncorrected because the robot's cross-sensitivity
  // matrix could not be solved.
  uint64_t cross_failures() const { return cross_failures_; }

 private:
  struct Sensor {
    std::string gas, kind;
    std::optional<storage::CalibrationRecord> calibration;
    std::optional<storage::SensorEventRecord> bump, calibrated;
    // The latest reading.
    bool seen = false;
    double value = 0, t_s = 0;
    std::string unit;
    std::optional<robot_link::RawGasSignal> raw;
    bool over_range = false, below_zero = false;
    int64_t calibration_id = 0;
    // Declared in the robot's hello: calibrated on the robot.
    std::optional<robot_link::OnboardCalibration> onboard;
  };
  struct Robot {
    std::map<std::string, Sensor> sensors;  // By sensor id.
    // The latest apparent concentration per gas, for cross-sensitivity.
    std::map<std::string, std::pair<double, double>> apparent;  // (v, t_s)
    std::vector<double> mission_starts_s;
    bool mission_active = false;
    // Matrix(*this), built at the first reading after the calibrations
    // changed (SetRecords), not at every reading.
    std::optional<mapping::CrossSensitivity> cross;
  };
  mapping::SensorHealth Health(const Robot& robot, const Sensor& sensor,
                               double now_s) const;
  mapping::CrossSensitivity Matrix(const Robot& robot) const;

  GasSensorOptions options_;
  std::map<std::string, Robot> robots_;
  uint64_t cross_failures_ = 0;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_GAS_SENSORS_H_
