#include "server/core/alarm_book.h"

#include <algorithm>
#include <utility>

#include "common/logging.h"

namespace canary::server {

AlarmBook::AlarmBook(AlarmBookOptions options, storage::StationStore* store,
                     StorageHealth* health, Hooks hooks)
    : options_(options),
      store_(store),
      health_(health),
      hooks_(std::move(hooks)) {}

std::optional<int64_t> AlarmBook::Commit(storage::AlarmRecord a) {
  auto id = store_->InsertAlarm(a);
  if (!id && id.error().code == "duplicate") {
    // A reading resent after a station restart: its alarm is already in the
    // history (and was shown then). Exactly once.
    counters_.duplicates++;
    CANARY_LOG(Info) << "alarm for " << a.robot << " seq " << a.seq
                     << " already stored (resent after a restart)";
    return std::nullopt;
  }
  const bool stored = id.has_value();
  if (stored) {
    health_->Worked();
    a.id = *id;
    if (a.source == "robot") counters_.warnings_stored++;
  } else {
    // Never silent: the operator still sees it, flagged, and the log says
    // why. It is retried on every tick, and the robot's ack stops short of
    // it until it is stored, so a station restart cannot lose it either.
    health_->Failed(id.error().message);
    CANARY_LOG(Error) << "ALARM NOT STORED (" << id.error().message
                      << "); retrying, and holding the robot's ack";
    if (unstored_.size() >= options_.max_unstored_alarms) {
      CANARY_LOG(Error) << "more than " << options_.max_unstored_alarms
                        << " alarms not stored: the oldest is given up";
      unstored_.pop_front();
    }
    unstored_.push_back(a);
  }
  counters_.raised++;
  recent_.push_front(a);
  if (recent_.size() > options_.recent_alarms) recent_.pop_back();
  CANARY_LOG(Warning) << (a.source == "robot" ? "ROBOT WARNING " : "ALARM ")
                      << a.level << " " << a.gas << " " << a.value << " "
                      << a.unit << " robot " << a.robot
                      << (a.position_known
                              ? " at (" + std::to_string(a.x_m) + ", " +
                                    std::to_string(a.y_m) + ") lat " +
                                    std::to_string(a.lat_deg) + " lon " +
                                    std::to_string(a.lon_deg)
                              : std::string(" position unknown"));
  Show(a, Shown::kRaised, stored, /*must_deliver=*/true);
  return a.id;
}

void AlarmBook::StoreRaisedStep(const storage::AlarmRecord& a) {
  storage::AlarmEventRecord step{0,      a.id,    storage::AlarmStep::kRaised,
                                 a.time, a.level, a.value,
                                 a.x_m,  a.y_m,   ""};
  step.position_known = a.position_known;
  if (auto s = store_->InsertAlarmEvent(step); !s) {
    health_->Failed(s.error().message);
  }
}

void AlarmBook::RecordStep(const storage::AlarmRecord& a,
                           std::optional<storage::AlarmStep> type, Time at,
                           double value, const mapping::AlarmPosition& where,
                           std::string_view user) {
  if (auto s = store_->UpdateAlarmLifecycle(a); !s) {
    health_->Failed(s.error().message);
  } else {
    health_->Worked();
  }
  if (type) {
    storage::AlarmEventRecord step{0,
                                   a.id,
                                   *type,
                                   at,
                                   a.level,
                                   value,
                                   where.known ? where.x_m : 0,
                                   where.known ? where.y_m : 0,
                                   std::string(user)};
    step.position_known = where.known;
    if (auto s = store_->InsertAlarmEvent(step); !s) {
      health_->Failed(s.error().message);
    }
  }
  UpdateRecent(a);
  Show(a, Shown::kUpdated, /*stored=*/true, /*must_deliver=*/type.has_value());
}

void AlarmBook::RetryUnstored() {
  while (!unstored_.empty()) {
    storage::AlarmRecord a = unstored_.front();
    auto id = store_->InsertAlarm(a);
    if (!id && id.error().code != "duplicate") return;  // Still failing.
    unstored_.pop_front();
    health_->Worked();
    if (!id) continue;
    a.id = *id;
    if (a.source == "robot") counters_.warnings_stored++;
    CANARY_LOG(Info) << "alarm of robot " << a.robot << " seq " << a.seq
                     << " stored after a retry (id " << a.id << ")";
    StoreRaisedStep(a);
    if (hooks_.stored_late) hooks_.stored_late(a);
    for (auto& r : recent_) {
      if (r.robot == a.robot && r.boot_id == a.boot_id && r.seq == a.seq &&
          r.id == 0) {
        r.id = a.id;
      }
    }
    Show(a, Shown::kRaised, /*stored=*/true, /*must_deliver=*/true);
  }
}

uint64_t AlarmBook::AckLimit(const std::string& robot,
                             const std::string& boot_id,
                             uint64_t last_seq) const {
  uint64_t limit = last_seq;
  for (const auto& a : unstored_) {
    if (a.robot == robot && a.boot_id == boot_id && a.seq > 0)
      limit = std::min(limit, a.seq - 1);
  }
  return limit;
}

void AlarmBook::ForEachInMemory(
    const std::function<void(storage::AlarmRecord&)>& f) {
  for (auto* alarms : {&recent_, &unstored_}) {
    for (auto& a : *alarms) f(a);
  }
}

void AlarmBook::UpdateRecent(const storage::AlarmRecord& alarm) {
  if (alarm.id == 0) return;  // Held: it has no row to update yet.
  for (auto& r : recent_) {
    if (r.id == alarm.id) r = alarm;
  }
}

}  // namespace canary::server
