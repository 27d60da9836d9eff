// The station's alarms as stored: each stored exactly once per robot, boot
// and seq; one the database refuses is shown anyway, held, retried in order,
// and the robot's acknowledgement stops short of it, so neither a failing
// disk nor a restart loses it. Every step of an alarm's lifecycle goes to its
// row and its history, then to the dashboards (through Hooks::show).
// Pipeline thread only; not thread-safe.
#ifndef CANARY_SERVER_CORE_ALARM_BOOK_H_
#define CANARY_SERVER_CORE_ALARM_BOOK_H_

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <string>
#include <string_view>

#include "mapping/gas/alarm_engine.h"
#include "server/core/storage_health.h"
#include "storage/station_store.h"

namespace canary::server {

struct AlarmBookOptions {
  // Alarms kept in memory for the dashboards' snapshot, newest first.
  std::size_t recent_alarms = 200;
  // Alarms held while the database refuses them; beyond, the oldest is
  // given up (logged).
  std::size_t max_unstored_alarms = 65536;
};

class AlarmBook {
 public:
  // How the dashboards are told: a new alarm (also one stored at last
  // after a retry), or a step of one they have.
  enum class Shown { kRaised, kUpdated };
  struct Hooks {
    // 'stored' false: held for a retry (it has no id yet). 'must_deliver':
    // a lagging dashboard must get it rather than lose it.
    std::function<void(const storage::AlarmRecord& alarm, Shown how,
                       bool stored, bool must_deliver)>
        show;
    // A held alarm was stored after a retry: its lifecycle goes on under
    // its new id.
    std::function<void(const storage::AlarmRecord& alarm)> stored_late;
  };
  struct Counters {
    uint64_t raised = 0;           // Alarms and robot warnings, stored or held.
    uint64_t duplicates = 0;       // Resent after a restart: stored before.
    uint64_t warnings_stored = 0;  // Robot warnings in the database.
  };

  // 'store' and 'health' outlive the book.
  AlarmBook(AlarmBookOptions options, storage::StationStore* store,
            StorageHealth* health, Hooks hooks);

  // Stores 'alarm' and shows it. Its id; 0 when the database refused it
  // (held and retried); nullopt when (robot, boot_id, seq) was stored
  // before (a resend after a restart: neither stored nor shown again).
  std::optional<int64_t> Commit(storage::AlarmRecord alarm);
  // The "raised" step of a stored alarm's history.
  void StoreRaisedStep(const storage::AlarmRecord& alarm);
  // Writes 'alarm''s lifecycle (state, level, peak, acknowledgement) and,
  // with a 'step', that step of its history (escalated, acknowledged,
  // cleared) at 'at' with 'value' at 'where' by 'user'; then shows it (a
  // step must be delivered, a new peak may be dropped).
  void RecordStep(const storage::AlarmRecord& alarm,
                  std::optional<storage::AlarmStep> step, Time at, double value,
                  const mapping::AlarmPosition& where, std::string_view user);
  // Stores the held alarms, oldest first, until the database refuses one.
  // Cost: one insert per held alarm.
  void RetryUnstored();
  // The highest seq of 'robot''s boot 'boot_id' the station may
  // acknowledge, given the highest it decided: short of its oldest held
  // alarm. O(held).
  uint64_t AckLimit(const std::string& robot, const std::string& boot_id,
                    uint64_t last_seq) const;

  // Newest first; the held ones have id 0.
  const std::deque<storage::AlarmRecord>& recent() const { return recent_; }
  std::size_t unstored() const { return unstored_.size(); }
  // Every alarm held in memory (recent and held), for a change that moves
  // them all (SLAM, the site frame's tie). Stored ones must also be
  // written by the caller.
  void ForEachInMemory(const std::function<void(storage::AlarmRecord&)>& f);
  // Replaces the recent copy of the stored alarm 'alarm.id'.
  void UpdateRecent(const storage::AlarmRecord& alarm);
  const Counters& counters() const { return counters_; }

 private:
  void Show(const storage::AlarmRecord& a, Shown how, bool stored,
            bool must_deliver) const {
    if (hooks_.show) hooks_.show(a, how, stored, must_deliver);
  }

  const AlarmBookOptions options_;
  storage::StationStore* const store_;
  StorageHealth* const health_;
  const Hooks hooks_;
  std::deque<storage::AlarmRecord> recent_;
  std::deque<storage::AlarmRecord> unstored_;  // Oldest first.
  Counters counters_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_ALARM_BOOK_H_
