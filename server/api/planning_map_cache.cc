#include "server/api/planning_map_cache.h"

#include <boost/beast/http.hpp>

#include "server/views/json_views.h"
#include "server/views/mission_views.h"

namespace canary::server {

namespace http = boost::beast::http;

void PlanningMapCache::Set(const mapping::PlanningMap& map, double build_s) {
  auto json = std::make_shared<const std::string>(
      Dump(PlanningMapJsonOf(map, build_s)));
  MutexLock lock(mutex_);
  json_ = std::move(json);
}

HttpResponse PlanningMapCache::Get(const HttpRequest& request) const {
  std::shared_ptr<const std::string> json;
  {
    MutexLock lock(mutex_);
    json = json_;
  }
  if (!json) {
    return ErrorResponse(http::status::not_found, "no_planning_map",
                         "the site map is not ready for planning yet",
                         request.version(), request.keep_alive());
  }
  return JsonResponse(http::status::ok, *json, request.version(),
                      request.keep_alive());
}

}  // namespace canary::server
