// The station's gas alarms from readings: each sensor's readings through
// the alarm engine (mapping/gas/alarm_engine.h) against the configured
// thresholds, every lifecycle step (raised, escalated, new peak, cleared,
// acknowledged) stored and shown through the AlarmBook; and the robots' own
// warnings, watched through their sensors' later readings. A reading comes
// in already converted and placed (server/core/pose_track.h), in the
// thresholds' unit once; values go out in the reading's own unit.
// Pipeline thread only; not thread-safe.
#ifndef CANARY_SERVER_CORE_GAS_ALARMS_H_
#define CANARY_SERVER_CORE_GAS_ALARMS_H_

#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "common/geo/local_frame.h"
#include "common/result.h"
#include "mapping/gas/alarm_engine.h"
#include "mapping/gas/gas_alarm_rules.h"
#include "server/core/alarm_book.h"
#include "server/core/pose3.h"
#include "server/core/storage_health.h"
#include "storage/station_store.h"

namespace canary::server {

// One gas reading as the alarm rules take it: what the station made of it
// (calibrated, cross-sensitivity corrected) and where it was taken.
struct JudgedReading {
  std::string robot, boot_id;
  uint64_t seq = 0;
  Time time{};        // Station clock: the robot's stamp, offset-corrected.
  Time robot_time{};  // The robot's own stamp.
  Time received{};    // When the station accepted it.
  std::string sensor_id, gas;
  double value = 0;  // In 'unit', the reading's own.
  std::string unit;
  // The value in the thresholds' unit (GasAlarms::InThresholdsUnit); none
  // when the gas has no thresholds or the units do not convert.
  std::optional<double> in_thresholds_unit;
  std::optional<Pose3> where;  // Site frame; none: it could not be placed.
  // Placed at the robot's GPS fix: an alarm keeps the fix's WGS84 position.
  bool placed_by_gps = false;
  uint32_t sensor_flags = 0;  // mapping::SensorFlag bits.
  int64_t calibration_id = 0;
};

class GasAlarms {
 public:
  struct Counters {
    uint64_t cleared = 0;
  };

  // 'book', 'store' and 'health' outlive this.
  GasAlarms(std::vector<mapping::GasThresholds> thresholds, AlarmBook* book,
            storage::StationStore* store, StorageHealth* health);

  // The thresholds for 'gas', or null when the station has none.
  const mapping::GasThresholds* ThresholdsFor(const std::string& gas) const;
  // 'value' in 'unit' converted to the thresholds' unit of 'gas'.
  std::optional<double> InThresholdsUnit(const std::string& gas, double value,
                                         const std::string& unit) const;

  // Judges 'reading': the robot's watched warnings of its sensor first,
  // then the station's own rules for its gas. Error "unit_mismatch" when
  // its unit does not convert to the thresholds' (nothing judged then);
  // none for a gas without thresholds. 'frame' gives a new alarm its WGS84
  // position.
  std::optional<Error> Judge(const JudgedReading& reading,
                             const geo::LocalFrame& frame);

  // A robot's own warning, stored as alarm 'id': watched from now on
  // through its sensor's readings (a peak, its end), at most
  // max_watched_per_robot per robot (then the oldest is let go).
  void WatchWarning(const std::string& robot, int64_t id,
                    const std::string& sensor_id, const std::string& gas,
                    const std::string& unit, const std::string& level,
                    double threshold, double value);

  // The operator acknowledged stored alarm 'a' at 'now' (a.acked_by set):
  // a latched alarm whose gas is gone, or one nobody watches (a warning
  // whose sensor never spoke, one open across a restart), clears now
  // (a.state and a.cleared set). True when it cleared.
  bool Acknowledge(storage::AlarmRecord& a, Time now);

  // A held alarm got its id (AlarmBook::Hooks::stored_late): its
  // lifecycle continues under it.
  void StoredLate(const storage::AlarmRecord& a);

  // Channels (sensor and gas) with an alarm stream for 'robot'; whether
  // 'sensor_id'/'gas' is one of them.
  std::size_t channels(const std::string& robot) const;
  bool HasChannel(const std::string& robot, const std::string& sensor_id,
                  const std::string& gas) const;
  const Counters& counters() const { return counters_; }

  static constexpr std::size_t kMaxWatchedPerRobot = 64;

 private:
  struct Watched {
    int64_t id = 0;
    std::string sensor_id, gas, unit;
    mapping::WarningWatch watch;
  };
  struct PerRobot {
    // The alarm lifecycle per channel ("sensor/gas"), and the database id
    // of each open alarm ("sensor/gas/condition"; 0 while it waits to be
    // stored).
    std::map<std::string, mapping::GasAlarmStream> streams;
    std::map<std::string, int64_t> open;
    std::vector<Watched> watched;  // Oldest first.
  };
  void ObserveWarnings(PerRobot& robot, const JudgedReading& r);
  void Apply(PerRobot& robot, const JudgedReading& r,
             const mapping::GasThresholds& thresholds,
             const mapping::AlarmEvent& e, const geo::LocalFrame& frame);

  const std::vector<mapping::GasThresholds> thresholds_;
  AlarmBook* const book_;
  storage::StationStore* const store_;
  StorageHealth* const health_;
  std::map<std::string, PerRobot> robots_;
  Counters counters_;
};

// An alarm's WGS84 position and MGRS reference from its site position
// through 'frame'; none for an alarm of unknown position.
void PlaceInWgs84(const geo::LocalFrame& frame, storage::AlarmRecord& a);

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_GAS_ALARMS_H_
