// /api/gas_maps: the gases mapped so far, and one gas's Kernel DM+V map
// (mean, variance, confidence, its suspected sources in the site frame and
// WGS84; docs/api.md). Pipeline thread (the maps live there).
#ifndef CANARY_SERVER_API_GAS_MAPS_API_H_
#define CANARY_SERVER_API_GAS_MAPS_API_H_

#include "server/api/alarms_api.h"
#include "server/api/api_call.h"
#include "server/core/gas_alarms.h"
#include "server/core/gas_maps.h"
#include "server/core/site_frame_service.h"
#include "server/net/http_message.h"

namespace canary::server {

class GasMapsApi {
 public:
  struct Deps {
    GasMaps* maps = nullptr;
    const GasAlarms* rules = nullptr;              // The thresholds, per gas.
    const SiteFrameService* site_frame = nullptr;  // Sources in WGS84.
    ApiCounters* counters = nullptr;
  };
  // Everything in 'deps' outlives the API.
  explicit GasMapsApi(Deps deps) : deps_(deps) {}

  // GET /api/gas_maps: each gas's unit, readings and bounds, and the method.
  HttpResponse List(const HttpRequest& request);
  // GET /api/gas_maps/{gas}: the map, rendered when it changed (cost: the
  // map's cells times the kernel's), with its sources: peaks of the mean
  // (and of the variance) at or above half the gas's A1 level; none for
  // oxygen, whose hazard is a low value. 400 for a name that is not
  // letters and digits, 404 for a gas never read, 422 for a map too large.
  HttpResponse Map(const HttpRequest& request, const ApiCall& call);

 private:
  const Deps deps_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_API_GAS_MAPS_API_H_
