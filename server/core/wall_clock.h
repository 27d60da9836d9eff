// The station's wall clock (UTC), for what the station itself stamps:
// receptions, audits, records. Robot data keep their own stamps.
#ifndef CANARY_SERVER_CORE_WALL_CLOCK_H_
#define CANARY_SERVER_CORE_WALL_CLOCK_H_

#include <chrono>

#include "common/time.h"

namespace canary::server {

inline Time Now() {
  return std::chrono::time_point_cast<std::chrono::nanoseconds>(
      std::chrono::system_clock::now());
}

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_WALL_CLOCK_H_
