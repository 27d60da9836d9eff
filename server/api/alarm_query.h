// The alarm history's query string (GET /api/alarms and its export), read
// into a storage::AlarmQuery: every parameter checked, unknown ones refused,
// so a typo in a filter is an error and never a silently wider answer.
//
//   limit=1..1000 (50)   offset=N (0)
//   from=, to=           ISO 8601 UTC, "2026-12-20T08:00:00Z" (to exclusive)
//   gas=H2S  level=A1|A2|IDLH  robot=ugv1  source=station|robot
//   state=active|cleared|acknowledged|unacknowledged
//   bbox=min_x,min_y,max_x,max_y   site frame, metres
// Values are percent-decoded ("%3A" for ':').
#ifndef CANARY_SERVER_API_ALARM_QUERY_H_
#define CANARY_SERVER_API_ALARM_QUERY_H_

#include <string_view>
#include <vector>

#include "common/result.h"
#include "storage/station_store.h"

namespace canary::server {

struct AlarmQueryOptions {
  bool paging = true;  // limit and offset allowed (not for exports).
  // Parameters the caller reads itself ("format"), skipped here.
  std::vector<std::string_view> other_keys;
};

// Errors: "bad_parameter" (a value out of range or malformed) and
// "unknown_parameter", each naming the parameter.
Result<storage::AlarmQuery> ParseAlarmQuery(
    std::string_view query, const AlarmQueryOptions& options = {});

}  // namespace canary::server

#endif  // CANARY_SERVER_API_ALARM_QUERY_H_
