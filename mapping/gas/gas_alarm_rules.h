// Threshold alarms on gas readings, as portable multi-gas detectors raise them:
// two levels (A1, A2) plus IDLH as the top severity, rising for toxic and
// flammable gases, falling for oxygen deficiency. Hysteresis keeps a value that
// hovers at a threshold from raising alarm after alarm.
//
// GasAlarmTracker keeps the level; GasAlarmStream (alarm_engine.h) turns it
// into alarms with a lifecycle, latching, acknowledgement, TWA and STEL.
#ifndef CANARY_MAPPING_GAS_GAS_ALARM_RULES_H_
#define CANARY_MAPPING_GAS_GAS_ALARM_RULES_H_

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/result.h"

namespace canary::mapping {

enum class AlarmLevel { kNone = 0, kA1 = 1, kA2 = 2, kIdlh = 3 };
std::string_view AlarmLevelName(
    AlarmLevel level);  // "none", "A1", "A2", "IDLH".
std::optional<AlarmLevel> ParseAlarmLevel(std::string_view name);

struct GasThresholds {
  std::string gas;   // "CH4", "H2S", "O2", ...
  std::string unit;  // Unit the thresholds are written in: "ppm" or "%vol".
  // Rising thresholds alarm above the value. O2 is special: A1 alarms below
  // 'a1' (deficiency) and A2 above 'a2' (enrichment).
  bool oxygen = false;
  double a1 = 0;
  double a2 = 0;
  std::optional<double> idlh;  // Immediately dangerous to life or health.
  double hysteresis_fraction =
      0.05;  // Fall back this far below a threshold to clear.
  // Exposure limits, in 'unit': the 8 h time-weighted average and the
  // 15 min short-term exposure limit (GasAlarmStream).
  std::optional<double> twa;
  std::optional<double> stel;
};

// Defaults per gas (site configuration may override them): CH4 1.0/1.5 %vol
// (mine practice), O2 19.5/23.5 %vol, CO 35/70 ppm (IDLH 1200, TWA 35,
// STEL 200), H2S 10/20 ppm (IDLH 100, TWA 10, STEL 15), SO2 2/4 ppm (IDLH
// 100, TWA 2, STEL 5), NO2 3/6 ppm (IDLH 20), CO2 0.5/1.0 %vol.
std::vector<GasThresholds> DefaultGasThresholds();

// Converts 'value' between concentration units ("ppm", "ppb", "%vol").
// Fails for unknown units or units of different kinds.
Result<double> ConvertConcentration(double value, std::string_view from,
                                    std::string_view to);

// Lower explosive limit of 'gas' in %vol, where known: CH4 5.0 (the mine
// practice the CH4 defaults follow; IEC 60079-20-1 gives 4.4), H2 4.0,
// C3H8 2.1, CO 12.5.
std::optional<double> LowerExplosiveLimitPercentVol(std::string_view gas);

// As ConvertConcentration, and also to and from "%LEL" for gases with a
// known lower explosive limit.
Result<double> ConvertGasConcentration(std::string_view gas, double value,
                                       std::string_view from,
                                       std::string_view to);

struct AlarmTransition {
  AlarmLevel from = AlarmLevel::kNone;
  AlarmLevel to = AlarmLevel::kNone;
  double threshold = 0;  // The threshold crossed, in the rules' unit.
  // A new hazard: a higher level, or for oxygen any move into A1 or A2
  // (deficiency and enrichment are different hazards, not one scale).
  bool raised = false;
};

// Level state for one gas on one sensor stream. Not thread-safe.
class GasAlarmTracker {
 public:
  explicit GasAlarmTracker(GasThresholds thresholds);

  // Feeds one reading in the thresholds' unit; returns the level change it
  // caused, if any. Non-finite values are ignored (validate before).
  std::optional<AlarmTransition> Update(double value);

  AlarmLevel level() const { return level_; }
  const GasThresholds& thresholds() const { return thresholds_; }

 private:
  AlarmLevel LevelFor(double value, AlarmLevel current) const;
  GasThresholds thresholds_;
  AlarmLevel level_ = AlarmLevel::kNone;
};

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_GAS_GAS_ALARM_RULES_H_
