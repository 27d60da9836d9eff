#include "mapping/gas/gas_alarm_rules.h"

#include <cmath>

namespace canary::mapping {

std::string_view AlarmLevelName(AlarmLevel level) {
  switch (level) {
    case AlarmLevel::kNone:
      return "none";
    case AlarmLevel::kA1:
      return "A1";
    case AlarmLevel::kA2:
      return "A2";
    case AlarmLevel::kIdlh:
      return "IDLH";
  }
  return "none";
}

std::optional<AlarmLevel> ParseAlarmLevel(std::string_view name) {
  if (name == "none") return AlarmLevel::kNone;
  if (name == "A1") return AlarmLevel::kA1;
  if (name == "A2") return AlarmLevel::kA2;
  if (name == "IDLH") return AlarmLevel::kIdlh;
  return std::nullopt;
}

std::vector<GasThresholds> DefaultGasThresholds() {
  return {
      {"CH4", "%vol", false, 1.0, 1.5, std::nullopt, 0.05, std::nullopt,
       std::nullopt},
      {"O2", "%vol", true, 19.5, 23.5, std::nullopt, 0.01, std::nullopt,
       std::nullopt},
      {"CO", "ppm", false, 35, 70, 1200, 0.05, 35, 200},
      {"H2S", "ppm", false, 10, 20, 100, 0.05, 10, 15},
      {"SO2", "ppm", false, 2, 4, 100, 0.05, 2, 5},
      {"NO2", "ppm", false, 3, 6, 20, 0.05, std::nullopt, std::nullopt},
      {"CO2", "%vol", false, 0.5, 1.0, std::nullopt, 0.05, std::nullopt,
       std::nullopt},
  };
}

Result<double> ConvertConcentration(double value, std::string_view from,
                                    std::string_view to) {
  auto to_ppm = [](std::string_view unit) -> std::optional<double> {
    if (unit == "ppm") return 1.0;
    if (unit == "ppb") return 1e-3;
    if (unit == "%vol") return 1e4;
    return std::nullopt;
  };
  const auto f = to_ppm(from), t = to_ppm(to);
  if (!f)
    return MakeError("unknown_unit",
                     "unknown concentration unit '" + std::string(from) + "'");
  if (!t)
    return MakeError("unknown_unit",
                     "unknown concentration unit '" + std::string(to) + "'");
  return value * *f / *t;
}

std::optional<double> LowerExplosiveLimitPercentVol(std::string_view gas) {
  if (gas == "CH4") return 5.0;
  if (gas == "H2") return 4.0;
  if (gas == "C3H8") return 2.1;
  if (gas == "CO") return 12.5;
  return std::nullopt;
}

Result<double> ConvertGasConcentration(std::string_view gas, double value,
                                       std::string_view from,
                                       std::string_view to) {
  if (from != "%LEL" && to != "%LEL")
    return ConvertConcentration(value, from, to);
  const auto lel = LowerExplosiveLimitPercentVol(gas);
  if (!lel) {
    return MakeError("unknown_unit", "no lower explosive limit known for '" +
                                         std::string(gas) + "'");
  }
  if (from == "%LEL" && to == "%LEL") return value;
  if (from == "%LEL")
    return ConvertConcentration(value / 100.0 * *lel, "%vol", to);
  auto vol = ConvertConcentration(value, from, "%vol");
  if (!vol) return vol;
  return *vol / *lel * 100.0;
}

GasAlarmTracker::GasAlarmTracker(GasThresholds thresholds)
    : thresholds_(std::move(thresholds)) {}

AlarmLevel GasAlarmTracker::LevelFor(double value, AlarmLevel current) const {
  const auto& t = thresholds_;
  const double h = t.hysteresis_fraction;
  // A level already held persists until the value is back past the threshold
  // by the hysteresis margin.
  auto above = [&](double threshold, AlarmLevel level) {
    const bool held = static_cast<int>(current) >= static_cast<int>(level);
    return held ? value > threshold * (1.0 - h) : value >= threshold;
  };
  if (t.oxygen) {
    // Enrichment (A2) and deficiency (A1) are different hazards; enrichment
    // wins.
    if (above(t.a2, AlarmLevel::kA2)) return AlarmLevel::kA2;
    const bool held_low = current == AlarmLevel::kA1;
    const bool low = held_low ? value < t.a1 * (1.0 + h) : value <= t.a1;
    return low ? AlarmLevel::kA1 : AlarmLevel::kNone;
  }
  if (t.idlh && above(*t.idlh, AlarmLevel::kIdlh)) return AlarmLevel::kIdlh;
  if (above(t.a2, AlarmLevel::kA2)) return AlarmLevel::kA2;
  if (above(t.a1, AlarmLevel::kA1)) return AlarmLevel::kA1;
  return AlarmLevel::kNone;
}

std::optional<AlarmTransition> GasAlarmTracker::Update(double value) {
  if (!std::isfinite(value)) return std::nullopt;
  const AlarmLevel next = LevelFor(value, level_);
  if (next == level_) return std::nullopt;
  AlarmTransition tr{level_, next, 0, false};
  tr.raised = thresholds_.oxygen
                  ? next != AlarmLevel::kNone
                  : static_cast<int>(next) > static_cast<int>(level_);
  switch (next) {
    case AlarmLevel::kIdlh:
      tr.threshold = thresholds_.idlh.value_or(0);
      break;
    case AlarmLevel::kA2:
      tr.threshold = thresholds_.a2;
      break;
    case AlarmLevel::kA1:
      tr.threshold = thresholds_.a1;
      break;
    case AlarmLevel::kNone:
      tr.threshold = 0;
      break;
  }
  level_ = next;
  return tr;
}

}  // namespace canary::mapping
