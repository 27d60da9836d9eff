#include "server/api/gas_maps_api.h"

#include <boost/beast/http.hpp>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/geo/mgrs.h"
#include "server/views/json_views.h"

namespace canary::server {

namespace http = boost::beast::http;
using Json = nlohmann::json;

HttpResponse GasMapsApi::List(const HttpRequest& request) {
  Json gases = Json::array();
  for (const auto& m : deps_.maps->List()) {
    gases.push_back({{"gas", m.gas},
                     {"unit", m.unit},
                     {"readings", m.readings},
                     {"flagged_readings", m.flagged_readings},
                     {"version", m.version},
                     {"bounds_m",
                      {{"min_x", m.min_x_m},
                       {"min_y", m.min_y_m},
                       {"max_x", m.max_x_m},
                       {"max_y", m.max_y_m}}}});
  }
  const auto& k = deps_.maps->options().kernel;
  return JsonResponse(http::status::ok,
                      Dump({{"gases", std::move(gases)},
                            {"method", "Kernel DM+V (Lilienthal et al. 2009)"},
                            {"kernel_width_m", k.kernel_width_m},
                            {"cell_size_m", k.cell_size_m},
                            {"recency_decay_per_s", k.recency_decay_per_s}}),
                      request.version(), request.keep_alive());
}

HttpResponse GasMapsApi::Map(const HttpRequest& request, const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string& gas = call.params.at(0);
  if (gas.empty() || gas.size() > 16 ||
      gas.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvw"
                            "xyz0123456789") != std::string::npos) {
    deps_.counters->bad_parameters++;
    return ErrorResponse(http::status::bad_request, "bad_parameter",
                         "a gas name is letters and digits, like H2S", v, ka);
  }
  const mapping::GasThresholds* t = deps_.rules->ThresholdsFor(gas);
  // Sources are where the mean reaches half the A1 level (in the map's
  // unit); oxygen's hazard is a low value, so it has none.
  double floor = 0;
  if (t != nullptr && t->oxygen) {
    floor = std::nan("");
  } else if (t != nullptr) {
    floor = 0.5 * t->a1;
  }
  auto map = deps_.maps->Render(gas, floor);
  if (!map) {
    return ErrorResponse(map.error().code == "unknown_gas"
                             ? http::status::not_found
                             : http::status::unprocessable_entity,
                         map.error().code, map.error().message, v, ka);
  }
  const auto& m = **map;
  const auto& r = m.raster;
  auto floats = [](const std::vector<double>& in) {
    std::vector<float> out(in.begin(), in.end());
    return out;
  };
  const geo::LocalFrame& frame = deps_.site_frame->frame();
  auto sources = [&](const std::vector<mapping::GasHotSpot>& spots) {
    Json out = Json::array();
    for (const auto& s : spots) {
      const auto g = frame.ToGeodetic(s.x_m, s.y_m, 0);
      out.push_back({{"x_m", std::round(s.x_m * 100) / 100},
                     {"y_m", std::round(s.y_m * 100) / 100},
                     {"value", s.value},
                     {"confidence", s.confidence},
                     {"lat_deg", g.lat_deg},
                     {"lon_deg", g.lon_deg},
                     {"mgrs", geo::ToMgrs(g.lat_deg, g.lon_deg).value_or("")}});
    }
    return out;
  };
  Json thresholds = nullptr;
  if (t != nullptr && t->unit == m.unit) {
    thresholds = {{"a1", t->a1},
                  {"a2", t->a2},
                  {"idlh", t->idlh ? Json(*t->idlh) : Json(nullptr)},
                  {"direction", t->oxygen ? "o2" : "rising"}};
  }
  Json body = {{"gas", m.gas},
               {"unit", m.unit},
               {"version", m.version},
               {"readings", m.readings},
               {"flagged_readings", m.flagged_readings},
               {"kernel_width_m", deps_.maps->options().kernel.kernel_width_m},
               {"origin_x_m", r.origin_x_m},
               {"origin_y_m", r.origin_y_m},
               {"cell_size_m", r.cell_size_m},
               {"width", r.width},
               {"height", r.height},
               {"row_order", "row 0 at the lowest y, x fastest"},
               {"background_mean", r.background_mean},
               {"background_variance", r.background_variance},
               {"mean", floats(r.mean)},
               {"variance", floats(r.variance)},
               {"confidence", floats(r.confidence)},
               {"thresholds", thresholds},
               {"suspected_sources",
                {{"mean", sources(m.mean_sources)},
                 {"variance", sources(m.variance_sources)}}}};
  return JsonResponse(http::status::ok, Dump(body), v, ka);
}

}  // namespace canary::server
