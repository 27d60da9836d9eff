// The robot's own gas warnings (docs/robot-link.md 5.11): the robot judges
// its readings against its own thresholds (set by the station with the
// set_thresholds command, 7.1) and reports where it was and what it
// measured. Levels as the station's alarms have them (mapping/gas): A1 and
// A2 plus IDLH for toxic gases, rising; for O2 A1 is deficiency (below a1)
// and A2 enrichment (above a2).
//
// One warning when a level is first crossed (the most severe one crossed),
// one more for each escalation to a higher level, and none again for that
// level until the value has gone back past its threshold by the hysteresis
// margin and crossed it again. State is per (sensor, gas). Pure and
// deterministic; not thread-safe.
#ifndef CANARY_SIM_ROBOT_WARNINGS_H_
#define CANARY_SIM_ROBOT_WARNINGS_H_

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common/result.h"
#include "mapping/gas/gas_alarm_rules.h"

namespace canary::sim {

// Rising gases clear a level 10 % below its threshold (a CH4 A1 of
// 1.0 %vol clears at 0.9 %vol).
inline constexpr double kRisingHysteresisFraction = 0.10;
// O2 sits close to its thresholds in normal air (20.9 %vol against 19.5),
// so 10 % would never clear a deficiency: 2 % (19.5 -> 19.89 %vol).
inline constexpr double kOxygenHysteresisFraction = 0.02;

struct WarningThresholds {
  std::string gas;   // "CH4", "H2S", "O2", ...
  std::string unit;  // "ppm", "ppb", "%vol" or "%LEL".
  // false: rising (warn above a1, a2, idlh). true: oxygen (A1 below a1,
  // A2 above a2, no IDLH). Only O2 is oxygen.
  bool oxygen = false;
  double a1 = 0;
  double a2 = 0;
  std::optional<double> idlh;
  double hysteresis_fraction = kRisingHysteresisFraction;
};

// A set_thresholds entry: O2 gets the oxygen direction and
// kOxygenHysteresisFraction, every other gas is rising with
// kRisingHysteresisFraction.
WarningThresholds MakeWarningThresholds(
    std::string gas, std::string unit, double a1, double a2,
    std::optional<double> idlh = std::nullopt);

// CH4 1.0/1.5 %vol, H2S 10/20 ppm (IDLH 100), O2 19.5/23.5 %vol.
std::vector<WarningThresholds> DefaultWarningThresholds();

// One gas reading and where the robot was when it took it (site frame).
struct WarningReading {
  std::string sensor_id;
  std::string gas;
  std::string unit;
  double value = 0;
  double x_m = 0;
  double y_m = 0;
  std::optional<double> z_m;
};

// A warning to send: the fields of docs/robot-link.md 5.11.
struct RobotWarning {
  std::string sensor_id;
  std::string gas;
  double value = 0;
  std::string unit;      // The reading's unit.
  std::string level;     // "A1", "A2" or "IDLH".
  double threshold = 0;  // That level's threshold, in `unit`.
  double x_m = 0;
  double y_m = 0;
  std::optional<double> z_m;
};

class RobotWarnings {
 public:
  // With DefaultWarningThresholds().
  RobotWarnings();

  // Replaces the thresholds of the gases named in `thresholds` (1 to 16
  // entries, each gas at most once); other gases keep theirs. All or
  // nothing: if any entry is invalid nothing changes and the error
  // (code "bad_thresholds") says which and why. Valid: a gas name of
  // 1-16 of A-Z a-z 0-9 _ - ., a known unit, finite positive thresholds,
  // a1 < a2 < idlh, at most 100 in %vol and %LEL, %LEL only for gases with a
  // known LEL, oxygen exactly for O2 (and then no idlh), hysteresis in
  // [0, 0.5). A gas whose thresholds change starts afresh: a value above a
  // new threshold warns at its next reading.
  Status SetThresholds(const std::vector<WarningThresholds>& thresholds);

  // Judges one reading; returns the warning to send, if any. Readings of a
  // gas without thresholds, in a unit that cannot be converted to the
  // thresholds' unit, or with a non-finite value are ignored.
  std::optional<RobotWarning> Feed(const WarningReading& reading);

  // Current thresholds, sorted by gas.
  std::vector<WarningThresholds> thresholds() const;

 private:
  std::map<std::string, WarningThresholds> thresholds_;  // By gas.
  // By (sensor_id, gas).
  std::map<std::pair<std::string, std::string>, mapping::GasAlarmTracker>
      trackers_;
};

}  // namespace canary::sim

#endif  // CANARY_SIM_ROBOT_WARNINGS_H_
