#include "mapping/gas/alarm_engine.h"

#include <cmath>
#include <utility>

namespace canary::mapping {
namespace {

constexpr double kMinuteS = 60;
constexpr int64_t kTwaMinutes = 480;
constexpr int64_t kStelMinutes = 15;

int64_t MinuteOf(double t_s) {
  return static_cast<int64_t>(std::floor(t_s / kMinuteS));
}

}  // namespace

std::string_view AlarmConditionName(AlarmCondition condition) {
  switch (condition) {
    case AlarmCondition::kLevel:
      return "level";
    case AlarmCondition::kOxygenLow:
      return "o2_low";
    case AlarmCondition::kOxygenHigh:
      return "o2_high";
    case AlarmCondition::kTwa:
      return "twa";
    case AlarmCondition::kStel:
      return "stel";
  }
  return "level";
}

std::optional<AlarmCondition> ParseAlarmCondition(std::string_view name) {
  for (int c = 0; c < kAlarmConditions; ++c) {
    const auto condition = static_cast<AlarmCondition>(c);
    if (AlarmConditionName(condition) == name) return condition;
  }
  return std::nullopt;
}

std::string_view AlarmEventTypeName(AlarmEvent::Type type) {
  switch (type) {
    case AlarmEvent::Type::kRaised:
      return "raised";
    case AlarmEvent::Type::kEscalated:
      return "escalated";
    case AlarmEvent::Type::kPeak:
      return "peak";
    case AlarmEvent::Type::kAcknowledged:
      return "acknowledged";
    case AlarmEvent::Type::kCleared:
      return "cleared";
  }
  return "raised";
}

GasAlarmStream::GasAlarmStream(GasThresholds thresholds,
                               ExposureOptions exposure)
    : tracker_(std::move(thresholds)), exposure_(exposure) {}

void GasAlarmStream::Accumulate(double until_s) {
  if (!has_reading_) return;
  double from = last_time_s_;
  const double to = std::min(until_s, last_time_s_ + exposure_.max_hold_s);
  while (from < to) {
    const int64_t minute = MinuteOf(from);
    const double end = std::min(to, static_cast<double>(minute + 1) * kMinuteS);
    if (minutes_.empty() || minutes_.back().first != minute) {
      minutes_.push_back({minute, 0});
    }
    minutes_.back().second += last_value_ * (end - from);
    from = end;
  }
  const int64_t now = MinuteOf(until_s);
  while (!minutes_.empty() && minutes_.front().first <= now - kTwaMinutes) {
    minutes_.pop_front();
  }
}

double GasAlarmStream::twa() const {
  const int64_t now = MinuteOf(last_time_s_);
  double sum = 0;
  for (const auto& [minute, dose] : minutes_) {
    if (minute > now - kTwaMinutes) sum += dose;
  }
  return sum / (kTwaMinutes * kMinuteS);
}

double GasAlarmStream::stel() const {
  const int64_t now = MinuteOf(last_time_s_);
  double sum = 0;
  for (auto it = minutes_.rbegin(); it != minutes_.rend(); ++it) {
    if (it->first <= now - kStelMinutes) break;
    sum += it->second;
  }
  return sum / (kStelMinutes * kMinuteS);
}

void GasAlarmStream::Step(AlarmCondition condition, bool present,
                          AlarmLevel level, bool latched, double threshold,
                          double value, const AlarmPosition& where,
                          double time_s, bool lower_is_worse,
                          std::vector<AlarmEvent>* events) {
  auto& a = open_[static_cast<std::size_t>(condition)];
  auto event = [&](AlarmEvent::Type type) {
    AlarmEvent e;
    e.type = type;
    e.condition = condition;
    e.level = a->level;
    e.threshold = threshold;
    e.value = value;
    e.where = where;
    e.time_s = time_s;
    events->push_back(std::move(e));
  };
  if (!a) {
    if (!present) return;
    a = OpenAlarm{};
    a->condition = condition;
    a->level = level;
    a->latched = latched;
    a->raised_s = time_s;
    a->peak_value = value;
    a->peak_where = where;
    a->peak_s = time_s;
    event(AlarmEvent::Type::kRaised);
    return;
  }
  if (!present && a->condition_present) a->gone_since_s = time_s;
  a->condition_present = present;
  if (present) {
    const bool worse =
        lower_is_worse ? value < a->peak_value : value > a->peak_value;
    if (worse) {
      a->peak_value = value;
      a->peak_where = where;
      a->peak_s = time_s;
    }
    if (static_cast<int>(level) > static_cast<int>(a->level)) {
      a->level = level;
      a->latched = a->latched || latched;
      a->acknowledged = false;
      a->acknowledged_by.clear();
      event(AlarmEvent::Type::kEscalated);
    } else if (worse) {
      event(AlarmEvent::Type::kPeak);
    }
    return;
  }
  if ((!a->latched || a->acknowledged) &&
      time_s - a->gone_since_s >= exposure_.clear_after_s) {
    event(AlarmEvent::Type::kCleared);
    a.reset();
  }
}

Result<std::vector<AlarmEvent>> GasAlarmStream::Update(
    double value, const AlarmPosition& where, double time_s) {
  if (!std::isfinite(value) || value < 0) {
    return MakeError("bad_value", "gas value must be finite and >= 0");
  }
  if (!std::isfinite(time_s) ||
      (where.known && (!std::isfinite(where.x_m) || !std::isfinite(where.y_m) ||
                       !std::isfinite(where.z_m)))) {
    return MakeError("bad_reading", "non-finite time or position");
  }
  if (has_reading_ && time_s < last_time_s_) {
    return MakeError("out_of_order",
                     "reading older than the previous one on this stream");
  }
  Accumulate(time_s);
  has_reading_ = true;
  last_time_s_ = time_s;
  last_value_ = value;

  std::vector<AlarmEvent> events;
  tracker_.Update(value);
  const GasThresholds& t = tracker_.thresholds();
  const AlarmLevel now = tracker_.level();
  if (t.oxygen) {
    Step(AlarmCondition::kOxygenLow, now == AlarmLevel::kA1, AlarmLevel::kA1,
         false, t.a1, value, where, time_s, /*lower_is_worse=*/true, &events);
    Step(AlarmCondition::kOxygenHigh, now == AlarmLevel::kA2, AlarmLevel::kA2,
         true, t.a2, value, where, time_s, false, &events);
  } else {
    double threshold = t.a1;
    if (now == AlarmLevel::kA2) threshold = t.a2;
    if (now == AlarmLevel::kIdlh) threshold = t.idlh.value_or(t.a2);
    Step(AlarmCondition::kLevel, now != AlarmLevel::kNone, now,
         static_cast<int>(now) >= static_cast<int>(AlarmLevel::kA2), threshold,
         value, where, time_s, false, &events);
  }
  const double h = exposure_.hysteresis_fraction;
  auto exposure_present = [&](AlarmCondition c, double limit, double level) {
    return open(c) ? level > limit * (1 - h) : level >= limit;
  };
  if (t.twa) {
    const double twa_now = twa();
    Step(AlarmCondition::kTwa,
         exposure_present(AlarmCondition::kTwa, *t.twa, twa_now),
         AlarmLevel::kA1, true, *t.twa, twa_now, where, time_s, false, &events);
  }
  if (t.stel) {
    const double stel_now = stel();
    Step(AlarmCondition::kStel,
         exposure_present(AlarmCondition::kStel, *t.stel, stel_now),
         AlarmLevel::kA1, false, *t.stel, stel_now, where, time_s, false,
         &events);
  }
  return events;
}

Result<std::vector<AlarmEvent>> GasAlarmStream::Acknowledge(
    AlarmCondition condition, std::string_view user, double time_s) {
  auto& a = open_[static_cast<std::size_t>(condition)];
  if (!a) {
    return MakeError(
        "not_found",
        "no open " + std::string(AlarmConditionName(condition)) + " alarm");
  }
  if (a->acknowledged) {
    return MakeError("already_acknowledged",
                     "acknowledged by " + a->acknowledged_by);
  }
  a->acknowledged = true;
  a->acknowledged_by = std::string(user);
  a->acknowledged_s = time_s;
  std::vector<AlarmEvent> events;
  AlarmEvent e;
  e.type = AlarmEvent::Type::kAcknowledged;
  e.condition = condition;
  e.level = a->level;
  e.value = a->peak_value;
  e.where = a->peak_where;
  e.time_s = time_s;
  e.user = std::string(user);
  events.push_back(e);
  if (!a->condition_present &&
      time_s - a->gone_since_s >= exposure_.clear_after_s) {
    e.type = AlarmEvent::Type::kCleared;
    e.user.clear();
    events.push_back(e);
    a.reset();
  }
  return events;
}

WarningWatch::WarningWatch(double threshold, double raised_value,
                           bool lower_is_worse, bool latched,
                           double hysteresis_fraction, double clear_after_s)
    : threshold_(threshold),
      peak_(raised_value),
      lower_is_worse_(lower_is_worse),
      latched_(latched),
      hysteresis_fraction_(hysteresis_fraction),
      clear_after_s_(clear_after_s) {}

bool WarningWatch::Gone(double value) const {
  return lower_is_worse_ ? value > threshold_ * (1 + hysteresis_fraction_)
                         : value < threshold_ * (1 - hysteresis_fraction_);
}

WarningWatch::Change WarningWatch::Observe(double value, double time_s) {
  if (cleared_ || !std::isfinite(value) || !std::isfinite(time_s)) {
    return Change::kNone;
  }
  observed_ = true;
  if (!Gone(value)) {
    gone_since_s_.reset();
    gone_long_enough_ = false;
    const bool worse = lower_is_worse_ ? value < peak_ : value > peak_;
    if (worse) {
      peak_ = value;
      return Change::kNewPeak;
    }
    return Change::kNone;
  }
  if (!gone_since_s_) gone_since_s_ = time_s;
  gone_long_enough_ = time_s - *gone_since_s_ >= clear_after_s_;
  if (gone_long_enough_ && (!latched_ || acknowledged_)) {
    cleared_ = true;
    return Change::kCleared;
  }
  return Change::kNone;
}

bool WarningWatch::Acknowledge() {
  acknowledged_ = true;
  if (cleared_ || !gone_long_enough_) return false;
  cleared_ = true;
  return true;
}

}  // namespace canary::mapping
