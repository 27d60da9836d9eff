#include "sim/robot_warnings.h"

#include <cmath>
#include <cstdio>
#include <set>
#include <string_view>

namespace canary::sim {
namespace {

// docs/robot-link.md 7.1: set_thresholds takes 1-16 entries.
constexpr std::size_t kMaxThresholdEntries = 16;
constexpr std::size_t kMaxGasNameLength = 16;

bool IsValidGasName(std::string_view gas) {
  if (gas.empty() || gas.size() > kMaxGasNameLength) return false;
  for (const char c : gas) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') ||
                    (c >= '0' && c <= '9') || c == '_' || c == '-' || c == '.';
    if (!ok) return false;
  }
  return true;
}

bool IsPercentUnit(std::string_view unit) {
  return unit == "%vol" || unit == "%LEL";
}

std::string Number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g", v);
  return buffer;
}

// Empty if `t` is valid, else why not.
std::string Check(const WarningThresholds& t) {
  if (!IsValidGasName(t.gas)) {
    return "bad gas name '" + t.gas + "' (1-16 of A-Z a-z 0-9 _ - .)";
  }
  const std::string where = t.gas + ": ";
  if (t.unit != "ppm" && t.unit != "ppb" && !IsPercentUnit(t.unit)) {
    return where + "unknown unit '" + t.unit + "' (ppm, ppb, %vol, %LEL)";
  }
  if (t.unit == "%LEL" && !mapping::LowerExplosiveLimitPercentVol(t.gas)) {
    return where + "%LEL needs a gas with a known lower explosive limit";
  }
  const bool is_o2 = t.gas == "O2";
  if (t.oxygen != is_o2) {
    return where + (is_o2 ? "O2 thresholds must be of the oxygen kind"
                          : "only O2 has oxygen (falling and rising) "
                            "thresholds");
  }
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!positive(t.a1) || !positive(t.a2)) {
    return where + "a1 and a2 must be finite and positive";
  }
  if (!(t.a1 < t.a2)) {
    return where + "a1 (" + Number(t.a1) + ") must be below a2 (" +
           Number(t.a2) + ")";
  }
  if (t.idlh) {
    if (t.oxygen) return where + "O2 has no idlh threshold";
    if (!positive(*t.idlh) || !(*t.idlh > t.a2)) {
      return where + "idlh (" + Number(*t.idlh) +
             ") must be finite and above a2 (" + Number(t.a2) + ")";
    }
  }
  const double top = t.idlh.value_or(t.a2);
  if (IsPercentUnit(t.unit) && top > 100) {
    return where + "thresholds in " + t.unit + " must be at most 100";
  }
  if (!(t.hysteresis_fraction >= 0 && t.hysteresis_fraction < 0.5)) {
    return where + "hysteresis_fraction must be in [0, 0.5)";
  }
  return {};
}

mapping::GasThresholds ToRules(const WarningThresholds& t) {
  mapping::GasThresholds rules;
  rules.gas = t.gas;
  rules.unit = t.unit;
  rules.oxygen = t.oxygen;
  rules.a1 = t.a1;
  rules.a2 = t.a2;
  rules.idlh = t.idlh;
  rules.hysteresis_fraction = t.hysteresis_fraction;
  return rules;
}

}  // namespace

WarningThresholds MakeWarningThresholds(std::string gas, std::string unit,
                                        double a1, double a2,
                                        std::optional<double> idlh) {
  const bool oxygen = gas == "O2";
  return WarningThresholds{
      .gas = std::move(gas),
      .unit = std::move(unit),
      .oxygen = oxygen,
      .a1 = a1,
      .a2 = a2,
      .idlh = idlh,
      .hysteresis_fraction =
          oxygen ? kOxygenHysteresisFraction : kRisingHysteresisFraction};
}

std::vector<WarningThresholds> DefaultWarningThresholds() {
  return {MakeWarningThresholds("CH4", "%vol", 1.0, 1.5),
          MakeWarningThresholds("H2S", "ppm", 10, 20, 100),
          MakeWarningThresholds("O2", "%vol", 19.5, 23.5)};
}

RobotWarnings::RobotWarnings() {
  for (WarningThresholds& t : DefaultWarningThresholds()) {
    std::string gas = t.gas;
    thresholds_.emplace(std::move(gas), std::move(t));
  }
}

Status RobotWarnings::SetThresholds(
    const std::vector<WarningThresholds>& thresholds) {
  if (thresholds.empty() || thresholds.size() > kMaxThresholdEntries) {
    return MakeError("bad_thresholds",
                     "thresholds needs 1 to 16 entries, got " +
                         std::to_string(thresholds.size()));
  }
  std::set<std::string> gases;
  for (const WarningThresholds& t : thresholds) {
    if (std::string why = Check(t); !why.empty()) {
      return MakeError("bad_thresholds", std::move(why));
    }
    if (!gases.insert(t.gas).second) {
      return MakeError("bad_thresholds", t.gas + " is listed twice");
    }
  }
  for (const WarningThresholds& t : thresholds) {
    thresholds_.insert_or_assign(t.gas, t);
    std::erase_if(trackers_, [&](const auto& entry) {
      return entry.first.second == t.gas;
    });
  }
  return OkStatus();
}

std::optional<RobotWarning> RobotWarnings::Feed(const WarningReading& reading) {
  if (!std::isfinite(reading.value)) return std::nullopt;
  const auto rules = thresholds_.find(reading.gas);
  if (rules == thresholds_.end()) return std::nullopt;
  const WarningThresholds& t = rules->second;
  const Result<double> value = mapping::ConvertGasConcentration(
      reading.gas, reading.value, reading.unit, t.unit);
  if (!value) return std::nullopt;

  auto it = trackers_
                .try_emplace(std::make_pair(reading.sensor_id, reading.gas),
                             ToRules(t))
                .first;
  const std::optional<mapping::AlarmTransition> change =
      it->second.Update(*value);
  if (!change || !change->raised) return std::nullopt;
  // The threshold in the reading's unit, as the warning reports the value.
  const Result<double> threshold = mapping::ConvertGasConcentration(
      reading.gas, change->threshold, t.unit, reading.unit);
  return RobotWarning{.sensor_id = reading.sensor_id,
                      .gas = reading.gas,
                      .value = reading.value,
                      .unit = reading.unit,
                      .level = std::string(mapping::AlarmLevelName(change->to)),
                      .threshold = threshold ? *threshold : change->threshold,
                      .x_m = reading.x_m,
                      .y_m = reading.y_m,
                      .z_m = reading.z_m};
}

std::vector<WarningThresholds> RobotWarnings::thresholds() const {
  std::vector<WarningThresholds> out;
  out.reserve(thresholds_.size());
  for (const auto& [gas, t] : thresholds_) out.push_back(t);
  return out;
}

}  // namespace canary::sim
