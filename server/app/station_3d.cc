// The station's 3D routes: the OctoMap's voxels and .bt file, the 3D scene
// (tracks, gas readings) and the 3D gas maps. Site3d is thread-safe, so
// these answer on the network thread.
#include <boost/beast/http.hpp>
#include <charconv>
#include <string>

#include "server/app/station.h"

namespace canary::server {

namespace http = boost::beast::http;

namespace {

// ?max=N in the request target, or fallback.
size_t MaxParameter(std::string_view target, size_t fallback, size_t limit) {
  const size_t q = target.find('?');
  if (q == std::string_view::npos) return fallback;
  const std::string_view query = target.substr(q + 1);
  const size_t at = query.find("max=");
  if (at == std::string_view::npos) return fallback;
  size_t value = 0;
  const char* first = query.data() + at + 4;
  const auto [end, ec] =
      std::from_chars(first, query.data() + query.size(), value);
  if (ec != std::errc() || end == first) return fallback;
  return std::min(value, limit);
}

}  // namespace

HttpResponse Station::Site3dResponse(const HttpRequest& request,
                                     const ApiCall& call) const {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  switch (call.route->id) {
    case RouteId::kMap3dVoxels: {
      const auto target = request.target();
      const size_t max = MaxParameter(
          std::string_view(target.data(), target.size()), 400000, 400000);
      return JsonResponse(http::status::ok, Dump(site3d_->VoxelsJson(max)), v,
                          ka);
    }
    case RouteId::kMap3dOctomap: {
      auto bt = site3d_->OctomapBinary();
      if (!bt) {
        return ErrorResponse(http::status::not_found, bt.error().code,
                             bt.error().message, v, ka);
      }
      return DownloadResponse("application/octet-stream", std::move(*bt),
                              "canary-site.bt", v, ka);
    }
    case RouteId::kScene3d:
      return JsonResponse(http::status::ok, Dump(site3d_->SceneJson()), v, ka);
    case RouteId::kGasMap3d: {
      auto map = site3d_->GasMapJson(call.params[0]);
      if (!map) {
        return ErrorResponse(map.error().code == "unknown_gas"
                                 ? http::status::not_found
                                 : http::status::unprocessable_entity,
                             map.error().code, map.error().message, v, ka);
      }
      return JsonResponse(http::status::ok, Dump(*map), v, ka);
    }
    default:
      return ErrorResponse(http::status::not_found, "not_found",
                           "no such 3D route", v, ka);
  }
}

}  // namespace canary::server
