// The station's persistent records: alarms and the robots that ever
// connected. Owns one SQLite connection; use from one thread.
#ifndef CANARY_STORAGE_STATION_STORE_H_
#define CANARY_STORAGE_STATION_STORE_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/command_state.h"
#include "common/geo/local_frame.h"
#include "common/result.h"
#include "common/time.h"
#include "storage/sqlite/database.h"

namespace canary::storage {

// Current schema version (PRAGMA user_version after migrating).
inline constexpr int64_t kSchemaVersion = 11;

// An alarm's state: active until it clears (server/core/gas_alarms.h has
// the rules); only the database and the API spell it out.
enum class AlarmState { kActive, kCleared };
// "active" or "cleared".
constexpr std::string_view AlarmStateName(AlarmState state) {
  return state == AlarmState::kCleared ? "cleared" : "active";
}
std::optional<AlarmState> ParseAlarmState(std::string_view name);

// A step of an alarm's life, as its history lists it.
enum class AlarmStep { kRaised, kEscalated, kAcknowledged, kCleared };
// "raised", "escalated", "acknowledged" or "cleared" (the database's and
// the API's names).
std::string_view AlarmStepName(AlarmStep step);
std::optional<AlarmStep> ParseAlarmStep(std::string_view name);

struct AlarmRecord {
  int64_t id = 0;     // Assigned on insert.
  Time time{};        // When measured: the robot's stamp corrected to the
                      // station clock by the estimated offset.
  Time robot_time{};  // The robot's own stamp.
  std::string source = "station";  // "station" (from a reading) or "robot".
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
  std::string mgrs;  // Grid reference at 1 m; "" for alarms stored before v5.
  // False (schema v11): the station could not place the raising reading, so
  // x, y, z, lat, lon, alt and mgrs are unknown (NULL in the database, 0 and
  // "" here) and the alarm is in no bounding box.
  bool position_known = true;
  // Where lat/lon/alt/mgrs came from (schema v7): "site_frame" (x, y, z
  // through the site frame's tie to WGS84, redone when that tie is
  // refitted) or "robot_gps" (the robot's own fix, kept as it came).
  std::string georef = "site_frame";
  // The raising reading's sensor (schema v9): its flags then
  // (mapping::FormatSensorFlags; "" when trusted) and the calibration that
  // made its value (0: the robot's own).
  std::string sensor_flags;
  int64_t calibration_id = 0;
  std::string acked_by;  // The operator who acknowledged it; "" if nobody.
  Time acked{};
  // Lifecycle (schema v6; mapping/gas/alarm_engine.h). 'level' is the
  // highest reached; 'value' and x/y/z are the raising reading's.
  std::string condition = "level";  // "level", "o2_low", "o2_high", ...
  AlarmState state = AlarmState::kActive;
  double peak_value = 0;  // The most hazardous reading so far.
  double peak_x_m = 0, peak_y_m = 0, peak_z_m = 0;
  // False (schema v11): the peak reading could not be placed; peak x, y, z
  // are unknown (NULL in the database, 0 here).
  bool peak_position_known = true;
  Time peak_time{};
  Time cleared{};  // Epoch while active.
};

// One step of an alarm's life, for the history.
struct AlarmEventRecord {
  int64_t id = 0;  // Assigned on insert.
  int64_t alarm_id = 0;
  AlarmStep type = AlarmStep::kRaised;
  Time time{};
  std::string level;
  double value = 0;
  double x_m = 0, y_m = 0;  // Site frame.
  std::string user;         // For "acknowledged".
  // False (schema v11): x, y are unknown (NULL in the database, 0 here).
  // Last, so that positional initialisers written before v11 still fit.
  bool position_known = true;
};

// The station's correction from a robot boot's odometry frame to the
// site frame at a robot-clock time: site pose = correction ∘ odometry pose.
struct OdometryCorrectionRecord {
  std::string robot, boot_id;
  Time robot_time{};  // The robot's own clock.
  // The correction as a 2D rigid transform: the odometry frame's origin in
  // the site frame (m) and its rotation (rad, counterclockwise).
  double x_m = 0, y_m = 0, yaw_rad = 0;
};

// Which alarms ListAlarms and CountAlarms return; every field left empty
// matches everything.
struct AlarmQuery {
  int64_t limit = 50;  // 1..1000.
  int64_t offset = 0;
  std::optional<Time> from;  // time >= from.
  std::optional<Time> to;    // time < to.
  std::string gas, level, robot, source;
  std::optional<bool> acknowledged;
  std::optional<AlarmState> state;  // Unset: both.
  struct Box {
    double min_x_m = 0, min_y_m = 0, max_x_m = 0, max_y_m = 0;  // Site frame.
  };
  // x, y inside, edges included; an alarm of unknown position is in none.
  std::optional<Box> box;
  // Keyset paging for long walks (exports): only ids below this one.
  std::optional<int64_t> before_id;
};

struct RobotRecord {
  std::string id;
  std::string kind;
  Time first_seen{};  // Epoch when provisioned but never connected.
  Time last_seen{};
  std::string token_sha256;  // Empty: not provisioned (may not connect).
  Time provisioned{};
  std::string boot_id;    // The boot whose messages were decided last...
  uint64_t last_seq = 0;  // ...up to this seq.
};

// An operator's command to a robot and its latest state.
struct CommandRecord {
  int64_t id = 0;  // Assigned on insert; the wire's command_id.
  std::string robot;
  std::string command;    // "go_to_pose", ...
  std::string args_json;  // As robot_link::EncodeCommandArgs writes it.
  // A state this station does not know (a newer one wrote the row) reads
  // as failed, which is final: a robot's later report on it is dropped.
  CommandState state = CommandState::kSent;
  std::string message;
  std::optional<double> progress_pct;
  Time created{};
  Time updated{};
  std::string issued_by;  // The operator's account name.
};

// The site frame's tie to WGS84 as last fitted from GPS fixes (schema v7),
// and the configured origin it was fitted against.
struct SiteFrameRecord {
  geo::SiteOrigin fitted;
  geo::SiteOrigin configured;
  double rms_residual_m = 0;
  double yaw_sigma_rad = 0;
  double origin_sigma_m = 0;
  int64_t correspondences = 0;
  Time fitted_at{};
  // Alarms with ids in (after, until] still to be re-referenced to this
  // tie (a station stopped part-way resumes); until 0: none.
  int64_t pending_after_id = 0;
  int64_t pending_until_id = 0;
};

class StationStore {
 public:
  // Opens 'path' and migrates the schema to kSchemaVersion. Refuses a file
  // whose schema is newer than this build knows.
  static Result<StationStore> Open(const std::string& path);

  // Stores 'alarm' in its own committed transaction; returns its id, or the
  // error "duplicate" when (robot, boot_id, seq) is already stored.
  Result<int64_t> InsertAlarm(const AlarmRecord& alarm);
  // The alarms 'query' matches, newest first in the order the station
  // accepted them (so a robot with a wrong clock cannot bury an alarm), a
  // page of query.limit (clamped to 1..1000) from query.offset. Each filter
  // is served by an index (schema v5); see docs/BENCHMARKS.md for the cost
  // on a million rows.
  Result<std::vector<AlarmRecord>> ListAlarms(const AlarmQuery& query);
  Result<std::vector<AlarmRecord>> ListAlarms(int64_t limit, int64_t offset) {
    AlarmQuery q;
    q.limit = limit;
    q.offset = offset;
    return ListAlarms(q);
  }
  // How many alarms the query's filters match (limit and offset ignored).
  Result<int64_t> CountAlarms(const AlarmQuery& query = {});
  Result<std::optional<AlarmRecord>> FindAlarm(int64_t id);
  // Marks alarm 'id' acknowledged by 'user'. Errors "not_found" and
  // "already_acknowledged" (the first acknowledgement stands).
  Status AcknowledgeAlarm(int64_t id, std::string_view user, Time now);
  // Writes alarm 'a.id's level, threshold, state, peak (its position NULL
  // unless a.peak_position_known), cleared time and acknowledgement (an
  // escalation takes the acknowledgement back).
  // Error "not_found".
  Status UpdateAlarmLifecycle(const AlarmRecord& a);
  // The newest active alarm of this robot's sensor, gas and condition (a
  // station restarted while it was open), if any.
  Result<std::optional<AlarmRecord>> FindActiveAlarm(
      std::string_view robot, std::string_view sensor_id, std::string_view gas,
      std::string_view condition);
  // The alarm a reading (robot, boot, seq) raised for 'condition'.
  Result<std::optional<AlarmRecord>> FindAlarmOfReading(
      std::string_view robot, std::string_view boot_id, uint64_t seq,
      std::string_view condition);
  // Recomputes lat, lon, alt and MGRS of up to 'limit' alarms with ids in
  // (after_id, until_id] whose georef is "site_frame" and whose position is
  // known (an unknown one has nothing to re-reference), from their x, y, z
  // through 'frame', in one transaction that also records the progress in
  // the site_frame row (when its pending range is this one). Cost: one
  // GeographicLib conversion and one row update per alarm.
  struct RegeoreferencePage {
    int64_t last_id = 0;  // Where to go on from; 0 when none was left.
    int64_t updated = 0;
  };
  Result<RegeoreferencePage> RegeoreferenceAlarms(const geo::LocalFrame& frame,
                                                  int64_t after_id,
                                                  int64_t until_id,
                                                  int64_t limit);
  // No alarms left to re-reference.
  Status FinishRegeoreference();
  // The newest alarm's id; 0 when there is none.
  Result<int64_t> LastAlarmId();
  // Writes alarm 'a.id's site position, WGS84 position, MGRS and peak
  // position (SLAM corrected where the robot was), and its place in the
  // bounding-box index: NULL and out of the index when !a.position_known
  // (the peak: !a.peak_position_known), back in when known again. Error
  // "not_found".
  Status UpdateAlarmPosition(const AlarmRecord& a);
  Status SaveSiteFrame(const SiteFrameRecord& record);
  // The visual feature map (mapping::FeatureMap3D's text form), one row
  // replaced on each save; nullopt before the first.
  Status SaveFeatureMap(std::string_view text, int64_t landmarks, Time saved);
  Result<std::optional<std::string>> LoadFeatureMap();
  Result<std::optional<SiteFrameRecord>> LoadSiteFrame();

  // Appends 'records' in one transaction. Error "bad_odometry_correction"
  // (no robot, or a value not finite): nothing is stored then. Cost: one
  // row and one index entry per record.
  Status SaveOdometryCorrections(
      const std::vector<OdometryCorrectionRecord>& records);
  // The newest 'limit' (1..1,000,000) corrections of (robot, boot_id) by
  // robot time, oldest first. Error "bad_limit". Cost: O(limit) through
  // the (robot, boot_id, robot time) index, then a sort of those rows.
  Result<std::vector<OdometryCorrectionRecord>> LoadOdometryCorrections(
      std::string_view robot, std::string_view boot_id, int64_t limit);
  // Deletes the corrections of every boot of 'robot' but 'keep_boot_id'
  // (a robot that starts a new boot can send nothing of its old ones);
  // returns how many went. Cost: O(rows deleted) through the index.
  Result<int64_t> PruneOdometryCorrections(std::string_view robot,
                                           std::string_view keep_boot_id);

  Result<int64_t> InsertAlarmEvent(const AlarmEventRecord& event);
  // Oldest first.
  Result<std::vector<AlarmEventRecord>> ListAlarmEvents(int64_t alarm_id);

  // Records a connection (kind, first and last seen); keeps the token.
  Status UpsertRobot(const RobotRecord& robot);
  Result<std::vector<RobotRecord>> ListRobots();
  Result<std::optional<RobotRecord>> FindRobot(std::string_view id);
  // Stores the hash of a new token for 'id'. Error "exists" if it already
  // has one and !replace; "not_found" if replace and it is unknown.
  Status ProvisionRobot(std::string_view id, std::string_view kind,
                        std::string_view token_sha256, Time now, bool replace);
  Status SaveLastSeq(std::string_view id, std::string_view boot_id,
                     uint64_t last_seq);

  Result<int64_t> InsertCommand(const CommandRecord& command);
  // Updates state, message, progress and updated of command 'command.id'.
  Status UpdateCommand(const CommandRecord& command);
  // Commands still "sent" (never answered) become "timeout" with 'message';
  // the number changed. For a station that starts after a stop.
  Result<int64_t> ExpireUnansweredCommands(Time now, std::string_view message);
  // Newest first; all robots when 'robot' is empty. 'limit' 1..1000.
  Result<std::vector<CommandRecord>> ListCommands(std::string_view robot,
                                                  int64_t limit);

  Status Checkpoint() { return db_.Checkpoint(); }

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
  explicit StationStore(Database db) : db_(std::move(db)) {}
  Database db_;
};

// Migrates 'db' to kSchemaVersion (every store opening the station's file
// calls it; it is a no-op when the schema is current).
Status MigrateStationSchema(Database& db);
// Migrates 'db' to 'version' (0..kSchemaVersion) only: for tests that need
// a file as an older station left it. Errors "bad_version" (no such
// version) and "schema_too_new" ('db' is already past it).
Status MigrateStationSchemaTo(Database& db, int64_t version);

}  // namespace canary::storage

#endif  // CANARY_STORAGE_STATION_STORE_H_
