#include "mapping/gas/sensor_health.h"

#include <array>
#include <utility>

namespace canary::mapping {
namespace {

constexpr std::array<std::pair<SensorFlag, std::string_view>, 9> kNames = {{
    {kNoCalibration, "no_calibration"},
    {kCalibrationOverdue, "calibration_overdue"},
    {kCalibrationFailed, "calibration_failed"},
    {kBumpOverdue, "bump_overdue"},
    {kBumpFailed, "bump_failed"},
    {kWarmingUp, "warming_up"},
    {kOverRange, "over_range"},
    {kZeroDrift, "zero_drift"},
    {kCalibratedOnRobot, "calibrated_on_robot"},
}};

}  // namespace

SensorHealth EvaluateSensorHealth(const SensorPolicy& policy,
                                  const SensorRecordSummary& s, double now_s) {
  SensorHealth out;
  if (s.calibrated_on_robot) {
    out.flags |= kCalibratedOnRobot;
  } else if (!s.has_calibration) {
    out.flags |= kNoCalibration;
  }
  if (s.calibrated_s) {
    out.calibration_due_s =
        *s.calibrated_s + policy.calibration_interval_days * 86400;
    if (now_s > *out.calibration_due_s) out.flags |= kCalibrationOverdue;
    if (!s.calibration_passed) out.flags |= kCalibrationFailed;
  } else if (!s.calibrated_on_robot) {
    out.flags |= kCalibrationOverdue;
  }
  if (s.bumped_s) {
    if (policy.bump_interval_hours > 0) {
      out.bump_due_s = *s.bumped_s + policy.bump_interval_hours * 3600;
    }
    if (policy.bump_before_mission) {
      out.bump_due_before_next_mission = s.missions_since_bump > 0;
      // The bump before this mission covers it, not the next one.
      if (s.missions_since_bump > 1 ||
          (s.missions_since_bump == 1 && !s.mission_active)) {
        out.flags |= kBumpOverdue;
      }
    }
    if (out.bump_due_s && now_s > *out.bump_due_s) out.flags |= kBumpOverdue;
    if (!s.bump_passed) out.flags |= kBumpFailed;
  } else {
    out.flags |= kBumpOverdue;
  }
  if (s.uptime_s && *s.uptime_s < policy.warm_up_s) out.flags |= kWarmingUp;
  if (s.over_range) out.flags |= kOverRange;
  if (s.below_zero) out.flags |= kZeroDrift;
  return out;
}

std::vector<std::string_view> SensorFlagNames(uint32_t flags) {
  std::vector<std::string_view> out;
  for (const auto& [flag, name] : kNames) {
    if (flags & flag) out.push_back(name);
  }
  return out;
}

std::string FormatSensorFlags(uint32_t flags) {
  std::string out;
  for (std::string_view name : SensorFlagNames(flags)) {
    if (!out.empty()) out += '|';
    out += name;
  }
  return out;
}

uint32_t ParseSensorFlags(std::string_view text) {
  uint32_t flags = 0;
  while (!text.empty()) {
    const size_t bar = text.find('|');
    const std::string_view name = text.substr(0, bar);
    for (const auto& [flag, known] : kNames) {
      if (known == name) flags |= flag;
    }
    if (bar == std::string_view::npos) break;
    text.remove_prefix(bar + 1);
  }
  return flags;
}

bool FlagsTrusted(std::string_view text) {
  return IsTrusted(ParseSensorFlags(text));
}

}  // namespace canary::mapping
