// GET /api/planning/map: the planner's newest map as the dashboard's layers
// draw it (objects, shapes, the waypoint graph). Its JSON is made once per
// map, on the planning worker's thread that built it, and answered from any
// thread. Thread-safe.
#ifndef CANARY_SERVER_API_PLANNING_MAP_CACHE_H_
#define CANARY_SERVER_API_PLANNING_MAP_CACHE_H_

#include <memory>
#include <string>

#include "common/mutex.h"
#include "common/thread_annotations.h"
#include "mapping/planning/path_planner.h"
#include "server/net/http_message.h"

namespace canary::server {

class PlanningMapCache {
 public:
  // A new planning map, built in 'build_s'. Cost: its JSON (about 1 MB for
  // a large site's graph).
  void Set(const mapping::PlanningMap& map, double build_s);
  // The newest map's JSON; 404 "no_planning_map" before the first. O(1)
  // under the lock, then a copy of the text.
  HttpResponse Get(const HttpRequest& request) const;

 private:
  mutable Mutex mutex_;
  std::shared_ptr<const std::string> json_ CANARY_GUARDED_BY(mutex_);
};

}  // namespace canary::server

#endif  // CANARY_SERVER_API_PLANNING_MAP_CACHE_H_
