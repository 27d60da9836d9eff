// Station, what mission control's API needs of it (server/api/missions_api.h
// is the API): the planning map for the dashboard's layers (any thread) and
// the gas map to keep out of, rendered now (pipeline thread).
#include <boost/beast/http.hpp>
#include <limits>

#include "common/logging.h"
#include "common/time.h"
#include "server/app/station.h"
#include "server/views/mission_views.h"

namespace canary::server {

namespace http = boost::beast::http;
using Json = nlohmann::json;

HttpResponse Station::PlanningMapResponse(const HttpRequest& request) const {
  std::shared_ptr<const std::string> json;
  {
    MutexLock lock(planning_json_mutex_);
    json = planning_json_;
  }
  if (!json) {
    return ErrorResponse(http::status::not_found, "no_planning_map",
                         "the site map is not ready for planning yet",
                         request.version(), request.keep_alive());
  }
  return JsonResponse(http::status::ok, *json, request.version(),
                      request.keep_alive());
}

Result<mapping::GasAvoidance> Station::GasAvoidanceFor(
    const GasAvoidanceRequest& request) const {
  mapping::GasAvoidance a;
  a.level = request.above;
  a.sigmas = request.sigmas.value_or(config_.missions.gas_sigmas);
  // Rendering caches per gas version; the cast is for that cache only.
  auto rendered = const_cast<GasMaps&>(gas_maps_).Render(
      request.gas, std::numeric_limits<double>::quiet_NaN());
  if (!rendered) {
    return MakeError("bad_field", "no gas map for '" + request.gas +
                                      "': " + rendered.error().message);
  }
  a.gas = (*rendered)->raster;
  return a;
}

}  // namespace canary::server
