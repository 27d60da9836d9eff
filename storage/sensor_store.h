// Gas sensors' calibrations, bump tests and readings (schema v9). A
// calibration is a versioned record: who fitted it, when, against which
// reference gas, its model and fit residual; a sensor's newest version is
// the one in use. Every stored reading keeps its raw signal (when the robot
// sent one), the calibration that made its value and the sensor's flags
// then; recomputing history with a new calibration keeps each replaced
// value as a revision. Its own SQLite connection on the station's file
// (WAL lets canary-calibrate write beside a running station); use from
// one thread at a time.
#ifndef CANARY_STORAGE_SENSOR_STORE_H_
#define CANARY_STORAGE_SENSOR_STORE_H_

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/result.h"
#include "common/time.h"
#include "mapping/gas/sensor_calibration.h"
#include "storage/sqlite/database.h"

namespace canary::storage {

struct CalibrationRecord {
  int64_t id = 0;       // Assigned on insert.
  int64_t version = 0;  // 1, 2, ... per sensor; assigned on insert.
  std::string robot, sensor_id, gas;
  mapping::SensorCalibration model;
  // This sensor's row of the unit's cross-sensitivity matrix: what it reads
  // per unit of each interfering gas.
  std::vector<std::pair<std::string, double>> cross_sensitivity;
  std::string created_by;
  Time created{};
  std::string reference_gas;  // The span gas, e.g. "CO 100 ppm in air".
  double reference_concentration = 0;
  double fit_rms = 0;  // Concentration units.
  int64_t fit_points = 0;
  double t90_s = 0;  // 0: not measured.
  bool passed = true;
  std::string note;
};

struct SensorEventRecord {
  int64_t id = 0;
  std::string robot, sensor_id;
  std::string type;  // "bump" or "calibration".
  Time time{};
  bool passed = false;
  std::string gas;                   // The test gas.
  double applied_concentration = 0;  // What the test gas holds.
  double response = 0;               // The sensor's peak reading.
  double tolerance_pct = 0;          // Allowed deviation of the response.
  double time_to_alarm_s = 0;        // 0: did not alarm / not measured.
  int64_t calibration_id = 0;        // "calibration" events: the record.
  std::string by;
  std::string note;
};

struct GasReadingRecord {
  int64_t id = 0;
  std::string robot, boot_id;
  uint64_t seq = 0;
  std::string sensor_id, gas;
  Time time{};      // Station clock.
  Time received{};  // When accepted.
  double x_m = 0, y_m = 0, z_m = 0;
  // False (schema v11): the station could not place the reading honestly;
  // x, y, z (site frame) are unknown (NULL in the database, 0 here).
  bool position_known = true;
  // How the station placed it (schema v11): "robot_pose" (the robot's own
  // odometry pose through the station's correction), "odometry" (the
  // station's odometry history at the stamp), "gps" or "unknown"; "" for
  // readings stored before v11.
  std::string placement;
  double value = 0;
  std::string unit;
  // The raw signal, when the robot sent one.
  std::optional<double> raw_value;
  std::string raw_unit;
  std::optional<double> temperature_c, humidity_pct, uptime_s;
  // What the cross-sensitivity correction took off (value = the
  // calibration's reading - this, at least 0).
  double cross_correction = 0;
  int64_t calibration_id = 0;  // 0: the robot's own value.
  std::string flags;           // mapping::FormatSensorFlags.
  int64_t revisions = 0;       // Earlier values kept (read only).
};

struct GasReadingQuery {
  std::string robot, sensor_id, gas;  // Empty: any.
  std::optional<Time> from, to;       // time in [from, to).
  std::optional<int64_t> after_id;    // Keyset paging, oldest first.
  int64_t limit = 1000;               // 1..100000.
};

struct RecomputeResult {
  int64_t recomputed = 0;
  int64_t skipped = 0;  // No raw signal, or one the calibration refuses.
};

class SensorStore {
 public:
  // Opens the station's database at 'path' (migrating it if needed).
  static Result<SensorStore> Open(const std::string& path);

  // Validates the model (mapping::ValidateCalibration) and the
  // cross-sensitivity factors (finite, not the sensor's own gas), then
  // stores it as the sensor's next version with a "calibration" event.
  // Returns the record as stored (id and version set).
  Result<CalibrationRecord> InsertCalibration(CalibrationRecord record);
  // The sensor's newest version; nullopt when it has none.
  Result<std::optional<CalibrationRecord>> ActiveCalibration(
      std::string_view robot, std::string_view sensor_id);
  Result<std::optional<CalibrationRecord>> FindCalibration(int64_t id);
  // Every sensor's newest version, by robot and sensor.
  Result<std::vector<CalibrationRecord>> ActiveCalibrations();
  // A sensor's versions, newest first.
  Result<std::vector<CalibrationRecord>> ListCalibrations(
      std::string_view robot, std::string_view sensor_id);

  // Type "bump" (or "calibration" for a failed one with no record).
  Result<int64_t> InsertEvent(const SensorEventRecord& event);
  // Newest first; limit 1..1000; robot/sensor empty: any.
  Result<std::vector<SensorEventRecord>> ListEvents(std::string_view robot,
                                                    std::string_view sensor_id,
                                                    int64_t limit);
  // Each sensor's newest event of 'type'.
  Result<std::vector<SensorEventRecord>> LatestEvents(std::string_view type);
  // Grows with every calibration or event: a running station polls it to
  // see what canary-calibrate wrote. O(1).
  Result<int64_t> ChangeCounter();

  // A mission of 'robot' set off at 'time' (a bump test covers one
  // mission). The station writes these and reads them back at start-up;
  // ChangeCounter leaves them out. Errors: "bad_mission_start" (no robot).
  Result<int64_t> InsertMissionStart(std::string_view robot, Time time);
  // The newest 'per_robot' (1..1000) mission starts of every robot, by
  // robot, oldest first. O(mission starts on record).
  Result<std::vector<std::pair<std::string, Time>>> RecentMissionStarts(
      int64_t per_robot);

  // In one transaction; a reading already stored (robot, boot, seq) is
  // skipped. Returns how many were new.
  Result<int64_t> InsertReadings(const std::vector<GasReadingRecord>& readings);
  Result<std::vector<GasReadingRecord>> ListReadings(
      const GasReadingQuery& query);
  // Calibration rows the last query could not read (left out of it).
  int64_t bad_records() const { return bad_records_; }

  // The earlier values of a reading, oldest first: (value, calibration id,
  // flags, when replaced).
  struct Revision {
    double value = 0;
    int64_t calibration_id = 0;
    std::string flags;
    Time replaced{};
  };
  Result<std::vector<Revision>> ListRevisions(int64_t reading_id);

  // Recomputes the value of every reading of the calibration's sensor with
  // time in [from, to) and a raw signal, through calibration 'id' (minus
  // each reading's cross-sensitivity correction), keeping each old value
  // as a revision. A transaction per 1000 readings, so a running station
  // is not held up: a failure part-way leaves the pages before it done
  // (each with its revision); running it again redoes them all.
  // 'progress' is called after each page with the number done. Errors:
  // "not_found" (nothing changes).
  Result<RecomputeResult> RecomputeReadings(
      int64_t calibration_id, std::optional<Time> from, std::optional<Time> to,
      Time now, const std::function<void(int64_t)>& progress = {});

  // Why the database was opened read-only ("" when it takes writes; see
  // Database::Open).
  const std::string& read_only() const { return db_.read_only(); }
  // See Database::SetLockWaits (a thread that must stay live sets short
  // ones).
  void SetLockWaits(std::chrono::milliseconds busy_timeout,
                    std::chrono::milliseconds write_backoff) {
    db_.SetLockWaits(busy_timeout, write_backoff);
  }

 private:
  explicit SensorStore(Database db) : db_(std::move(db)) {}
  Result<std::vector<CalibrationRecord>> QueryCalibrations(
      const std::string& where, const std::vector<std::string>& args);
  Database db_;
  int64_t bad_records_ = 0;
};

// The model's parameters as JSON text and back (the calibrations table's
// 'parameters' column; also canary-calibrate's output).
std::string CalibrationModelJson(const mapping::SensorCalibration& model);
Result<mapping::SensorCalibration> ParseCalibrationModelJson(
    std::string_view text);

}  // namespace canary::storage

#endif  // CANARY_STORAGE_SENSOR_STORE_H_
