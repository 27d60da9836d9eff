#include "server/core/storage_health.h"

#include "common/logging.h"

namespace canary::server {

void StorageHealth::Failed(const std::string& message) {
  view_.errors++;
  view_.errors_since_ok++;
  view_.last_error = message;
  view_.last_error_at = clock_->Now();
  if (view_.failing) return;
  view_.failing = true;
  CANARY_LOG(Error) << "DATABASE FAILING (" << db_path_ << "): " << message
                    << "; alarms are held and retried, the robots keep "
                       "theirs until they are stored";
}

void StorageHealth::Worked() {
  if (!view_.failing) return;
  view_.failing = false;
  CANARY_LOG(Warning) << "database writes work again after "
                      << view_.errors_since_ok
                      << " failures (last: " << view_.last_error << ")";
  view_.errors_since_ok = 0;
}

}  // namespace canary::server
