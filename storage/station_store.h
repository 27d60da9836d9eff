// The station's persistent records: alarms and the robots that ever
// connected. Owns one SQLite connection; use from one thread.
#ifndef CANARY_STORAGE_STATION_STORE_H_
#define CANARY_STORAGE_STATION_STORE_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/result.h"
#include "common/time.h"
#include "storage/sqlite/database.h"

namespace canary::storage {

// Current schema version (PRAGMA user_version after migrating).
inline constexpr int64_t kSchemaVersion = 2;

struct AlarmRecord {
  int64_t id = 0;   // Assigned on insert.
  Time time{};      // When the reading was taken (robot clock).
  Time received{};  // When the station accepted it (station clock).
  std::string robot;
  std::string sensor_id;
  uint64_t seq = 0;     // The reading's message sequence number.
  std::string boot_id;  // The robot boot that sent it (with seq: unique).
  std::string gas;
  double value = 0;
  std::string unit;
  std::string level;  // "A1", "A2" or "IDLH".
  double threshold = 0;
  double x_m = 0, y_m = 0, z_m = 0;            // Site frame.
  double lat_deg = 0, lon_deg = 0, alt_m = 0;  // WGS84.
};

struct RobotRecord {
  std::string id;
  std::string kind;
  Time first_seen{};
  Time last_seen{};
};

class StationStore {
 public:
  // Opens 'path' and migrates the schema to kSchemaVersion. Refuses a file
  // whose schema is newer than this build knows.
  static Result<StationStore> Open(const std::string& path);

  // Stores 'alarm' in its own committed transaction; returns its id, or the
  // error "duplicate" when (robot, boot_id, seq) is already stored.
  Result<int64_t> InsertAlarm(const AlarmRecord& alarm);
  // Newest first in the order the station accepted them (so a robot with a
  // wrong clock cannot bury an alarm). 'limit' 1..1000.
  Result<std::vector<AlarmRecord>> ListAlarms(int64_t limit, int64_t offset);
  Result<int64_t> CountAlarms();

  Status UpsertRobot(const RobotRecord& robot);
  Result<std::vector<RobotRecord>> ListRobots();

  Status Checkpoint() { return db_.Checkpoint(); }

 private:
  explicit StationStore(Database db) : db_(std::move(db)) {}
  Status Migrate();
  Database db_;
};

}  // namespace canary::storage

#endif  // CANARY_STORAGE_STATION_STORE_H_
