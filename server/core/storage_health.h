// Whether the station's database is taking writes: every service that writes
// reports here, so /api/health and the dashboard say "storage failing" once,
// with the latest error, instead of each service logging its own. Pipeline
// thread only; not thread-safe.
#ifndef CANARY_SERVER_CORE_STORAGE_HEALTH_H_
#define CANARY_SERVER_CORE_STORAGE_HEALTH_H_

#include <cstdint>
#include <string>
#include <utility>

#include "common/time.h"
#include "server/core/clock.h"

namespace canary::server {

class StorageHealth {
 public:
  struct View {
    bool failing = false;  // Since the last failure, no write has worked.
    std::string last_error;
    Time last_error_at{};
    uint64_t errors_since_ok = 0;
    uint64_t errors = 0;  // Since the start.
  };

  // 'db_path' names the database in the log; 'clock' outlives this.
  StorageHealth(std::string db_path, const Clock* clock)
      : db_path_(std::move(db_path)), clock_(clock) {}

  // A write failed with 'message'. Logs when the database starts failing.
  void Failed(const std::string& message);
  // A write worked. Logs when the database works again.
  void Worked();
  const View& view() const { return view_; }

 private:
  const std::string db_path_;
  const Clock* const clock_;
  View view_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_STORAGE_HEALTH_H_
