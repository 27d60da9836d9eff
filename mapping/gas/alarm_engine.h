// Gas alarms as events with a lifecycle, for one sensor stream (one robot's
// sensor of one gas), as portable multi-gas detectors keep them:
//
//   raised -> updated (a new peak: value and where) -> escalated (a higher
//   level) -> acknowledged (who, when) -> cleared
//
// Conditions, each with at most one open alarm:
//   kLevel        a rising gas at A1, A2 or IDLH (GasAlarmTracker's levels,
//                 with its hysteresis, so a value hovering at a threshold
//                 does not chatter). One alarm per episode; its level is the
//                 highest reached.
//   kOxygenLow    O2 below its A1 threshold (deficiency).
//   kOxygenHigh   O2 above its A2 threshold (enrichment).
//   kTwa, kStel   the 8 h time-weighted average and the 15 min short-term
//                 exposure at or above the gas's limits.
// An A1 alarm (and O2 deficiency, and STEL) clears itself when its
// condition is gone. A2, IDLH, O2 enrichment and TWA alarms are latched:
// they clear only once an operator has acknowledged them and the
// condition is gone, in either order. An escalation needs a new
// acknowledgement.
//
// TWA and STEL follow the OSHA method detectors use: each reading's value
// holds until the next one (at most max_hold_s; a longer gap counts as no
// exposure), summed in whole minutes; TWA = the sum over the last 480
// minutes / 480 min (the oldest minutes drop out after 8 h), STEL = the
// sum over the current minute and the 14 before it / 15 min.
//
// Times are seconds on any monotonic clock the caller chooses (the station
// uses its own); readings must come in time order. Not thread-safe.
#ifndef CANARY_MAPPING_GAS_ALARM_ENGINE_H_
#define CANARY_MAPPING_GAS_ALARM_ENGINE_H_

#include <array>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/result.h"
#include "mapping/gas/gas_alarm_rules.h"

namespace canary::mapping {

enum class AlarmCondition { kLevel, kOxygenLow, kOxygenHigh, kTwa, kStel };
inline constexpr int kAlarmConditions = 5;
// "level", "o2_low", "o2_high", "twa", "stel".
std::string_view AlarmConditionName(AlarmCondition condition);
std::optional<AlarmCondition> ParseAlarmCondition(std::string_view name);

struct AlarmPosition {
  double x_m = 0;  // Site frame.
  double y_m = 0;
  double z_m = 0;
  // False: where the reading was taken is not known (the station could not
  // place it); x, y, z mean nothing then. Its value still counts.
  bool known = true;
};

struct AlarmEvent {
  enum class Type {
    kRaised,        // A new alarm: level, value, where.
    kEscalated,     // Its level rose; acknowledgement is needed again.
    kPeak,          // A more hazardous value than the alarm's peak so far.
    kAcknowledged,  // By 'user'.
    kCleared,       // The alarm is over.
  };
  Type type = Type::kRaised;
  AlarmCondition condition = AlarmCondition::kLevel;
  AlarmLevel level = AlarmLevel::kNone;  // The alarm's level after the event.
  double threshold = 0;  // Crossed to raise or escalate (thresholds' unit).
  double value = 0;      // The reading (or TWA/STEL) that caused the event.
  AlarmPosition where;   // Where that reading was taken.
  double time_s = 0;
  std::string user;  // kAcknowledged only.
};
std::string_view AlarmEventTypeName(AlarmEvent::Type type);

// One open alarm.
struct OpenAlarm {
  AlarmCondition condition = AlarmCondition::kLevel;
  AlarmLevel level = AlarmLevel::kNone;  // Highest reached.
  bool latched = false;
  double raised_s = 0;
  double peak_value = 0;
  AlarmPosition peak_where;
  double peak_s = 0;
  bool acknowledged = false;  // Since the last raise or escalation.
  std::string acknowledged_by;
  double acknowledged_s = 0;
  bool condition_present = true;  // False once the value is back.
  double gone_since_s = 0;        // When it went, if it has.
};

struct ExposureOptions {
  // Beyond this gap between readings, the last value stops counting.
  double max_hold_s = 30;
  // TWA and STEL alarms clear below limit x (1 - this).
  double hysteresis_fraction = 0.05;
  // An alarm clears only once its condition has been gone this long
  // (readings at least this far apart in time all below): a value noisier
  // than the hysteresis, flapping across a threshold, stays one alarm.
  double clear_after_s = 5;
};

class GasAlarmStream {
 public:
  // 'thresholds' in their own unit; readings must be converted to it.
  explicit GasAlarmStream(GasThresholds thresholds,
                          ExposureOptions exposure = {});

  // Feeds one reading (in the thresholds' unit) taken at 'where' at
  // 'time_s'. Returns the events it caused, raises before clears. Refuses
  // (and changes nothing) a non-finite or negative value, a non-finite
  // time or (known) position, or a time before the previous reading's. A
  // reading of unknown position alarms like any other; the events it
  // causes carry its unknown position.
  Result<std::vector<AlarmEvent>> Update(double value,
                                         const AlarmPosition& where,
                                         double time_s);

  // An operator acknowledges the open alarm of 'condition'. Returns the
  // events: kAcknowledged, and kCleared when a latched alarm's condition
  // has been gone clear_after_s already (else the next reading clears it).
  // Errors "not_found" (no open alarm of that condition) and
  // "already_acknowledged".
  Result<std::vector<AlarmEvent>> Acknowledge(AlarmCondition condition,
                                              std::string_view user,
                                              double time_s);

  const std::optional<OpenAlarm>& open(AlarmCondition condition) const {
    return open_[static_cast<std::size_t>(condition)];
  }
  // Exposure at the last reading, in the thresholds' unit.
  double twa() const;
  double stel() const;
  AlarmLevel level() const { return tracker_.level(); }
  bool has_reading() const { return has_reading_; }
  double last_time_s() const { return last_time_s_; }
  const GasThresholds& thresholds() const { return tracker_.thresholds(); }

 private:
  void Accumulate(double until_s);
  // Opens, escalates, updates or clears the alarm of 'condition' given
  // whether its condition holds now at 'level'.
  void Step(AlarmCondition condition, bool present, AlarmLevel level,
            bool latched, double threshold, double value,
            const AlarmPosition& where, double time_s, bool lower_is_worse,
            std::vector<AlarmEvent>* events);

  GasAlarmTracker tracker_;
  ExposureOptions exposure_;
  std::array<std::optional<OpenAlarm>, kAlarmConditions> open_;
  // Exposure: concentration x seconds per whole minute, newest last.
  std::deque<std::pair<int64_t, double>> minutes_;
  bool has_reading_ = false;
  double last_time_s_ = 0;
  double last_value_ = 0;
};

// A robot's own warning (robot link "warning") watched through the
// readings of the sensor that raised it, so it lives as the station's own
// alarms do: its peak follows the readings; it clears once the value has
// been back past the warning's threshold by the hysteresis for
// clear_after_s, and, when latched (A2, IDLH, O2 enrichment), only once an
// operator has acknowledged it too. Values in the warning's unit; times in
// the robot's clock, seconds.
class WarningWatch {
 public:
  enum class Change { kNone, kNewPeak, kCleared };
  // lower_is_worse: an O2 deficiency warning (hazard below the threshold).
  WarningWatch(double threshold, double raised_value, bool lower_is_worse,
               bool latched, double hysteresis_fraction = 0.05,
               double clear_after_s = 5);
  // A reading of the watched sensor. Non-finite values are ignored. O(1).
  Change Observe(double value, double time_s);
  // The operator acknowledged: true when that clears it (gas gone long
  // enough already).
  bool Acknowledge();
  double peak_value() const { return peak_; }
  bool cleared() const { return cleared_; }
  // Whether any reading came: without one the station cannot tell.
  bool observed() const { return observed_; }

 private:
  bool Gone(double value) const;
  double threshold_;
  double peak_;
  bool lower_is_worse_, latched_;
  double hysteresis_fraction_, clear_after_s_;
  bool acknowledged_ = false;
  bool gone_long_enough_ = false;
  bool cleared_ = false;
  bool observed_ = false;
  std::optional<double> gone_since_s_;
};

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_GAS_ALARM_ENGINE_H_
