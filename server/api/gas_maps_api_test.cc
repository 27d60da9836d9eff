#include "server/api/gas_maps_api.h"

#include <gtest/gtest.h>

#include <boost/beast/http.hpp>
#include <cmath>
#include <nlohmann/json.hpp>

#include "mapping/gas/gas_alarm_rules.h"
#include "server/api/routes.h"
#include "server/core/testing/temp_store.h"

namespace canary::server {
namespace {

namespace http = boost::beast::http;
using Json = nlohmann::json;

const geo::LocalFrame kGasMapFrame =
    geo::LocalFrame::Create({{50.9296, 13.3400, 400.0}, 0.0}).value();

// The gas-map handlers over real maps, alarm rules and site frame.
class GasMapsApiTest : public ::testing::Test {
 protected:
  GasMapsApiTest()
      : site_frame_(
            SiteFrameOptions{}, kGasMapFrame, &db_.store(), &clock_,
            SiteFrameService::Hooks{[](const std::string&, double) {
                                      return std::optional<mapping::Pose2D>{};
                                    },
                                    [](const geo::LocalFrame&) {}, [] {}, [] {},
                                    [](const std::string&) {}}),
        api_(GasMapsApi::Deps{&maps_, &rules_, &site_frame_, &counters_}) {}

  // A plume of 'gas' around (cx, cy) on a 10 m x 10 m lawnmower pattern.
  void Plume(const std::string& gas, const std::string& unit, double peak,
             double cx, double cy) {
    double t_s = 1.8e9;
    for (double y = 0; y <= 10; y += 0.5) {
      for (double x = 0; x <= 10; x += 0.5) {
        const double d2 = (x - cx) * (x - cx) + (y - cy) * (y - cy);
        ASSERT_TRUE(
            maps_.Add(gas, unit, x, y, peak * std::exp(-d2 / 4), t_s += 1));
      }
    }
  }
  HttpResponse Map(const std::string& gas) {
    ApiCall call;
    call.params = {gas};
    return api_.Map(HttpRequest{http::verb::get, "/api/gas_maps/" + gas, 11},
                    call);
  }
  static Json Body(const HttpResponse& res) {
    return Json::parse(res.body(), nullptr, false);
  }

  testing::TempStore db_;
  ManualClock clock_;
  StorageHealth health_{"station.db", &clock_};
  AlarmBook book_{AlarmBookOptions{}, &db_.store(), &health_,
                  AlarmBook::Hooks{nullptr, nullptr}};
  GasAlarms rules_{mapping::DefaultGasThresholds(), &book_, &db_.store(),
                   &health_};
  GasMaps maps_;
  SiteFrameService site_frame_;
  ApiCounters counters_;
  GasMapsApi api_;
};

TEST_F(GasMapsApiTest, TheListNamesEachGasWithItsUnitReadingsAndBounds) {
  auto j = Body(api_.List(HttpRequest{http::verb::get, "/api/gas_maps", 11}));
  EXPECT_EQ(j["gases"], Json::array());
  EXPECT_EQ(j["kernel_width_m"], 1.0);
  Plume("CH4", "%vol", 2.0, 6, 4);
  j = Body(api_.List(HttpRequest{http::verb::get, "/api/gas_maps", 11}));
  ASSERT_EQ(j["gases"].size(), 1u);
  EXPECT_EQ(j["gases"][0]["gas"], "CH4");
  EXPECT_EQ(j["gases"][0]["unit"], "%vol");
  EXPECT_EQ(j["gases"][0]["readings"], 21 * 21);
  EXPECT_EQ(j["gases"][0]["bounds_m"]["max_x"], 10.0);
}

// The map's raster is whole, its thresholds are the gas's in its unit, and
// its suspected source is the plume's peak, in WGS84 too.
TEST_F(GasMapsApiTest, AMapHasItsRasterThresholdsAndSource) {
  Plume("CH4", "%vol", 2.0, 6, 4);
  const auto res = Map("CH4");
  ASSERT_EQ(res.result(), http::status::ok) << res.body();
  const Json j = Body(res);
  const std::size_t cells =
      j["width"].get<std::size_t>() * j["height"].get<std::size_t>();
  EXPECT_GT(cells, 0u);
  EXPECT_EQ(j["mean"].size(), cells);
  EXPECT_EQ(j["variance"].size(), cells);
  EXPECT_EQ(j["confidence"].size(), cells);
  EXPECT_EQ(j["thresholds"]["a1"], 1.0);
  EXPECT_EQ(j["thresholds"]["direction"], "rising");
  const Json& sources = j["suspected_sources"]["mean"];
  ASSERT_GE(sources.size(), 1u);
  EXPECT_NEAR(sources[0]["x_m"].get<double>(), 6, 0.5);
  EXPECT_NEAR(sources[0]["y_m"].get<double>(), 4, 0.5);
  const auto g = kGasMapFrame.ToGeodetic(sources[0]["x_m"].get<double>(),
                                         sources[0]["y_m"].get<double>(), 0);
  // The position is rounded to centimetres, the WGS84 one is not: 1e-6
  // degrees is some 0.1 m.
  EXPECT_NEAR(sources[0]["lat_deg"].get<double>(), g.lat_deg, 1e-6);
  EXPECT_NEAR(sources[0]["lon_deg"].get<double>(), g.lon_deg, 1e-6);
  EXPECT_FALSE(sources[0]["mgrs"].get<std::string>().empty());
}

// Oxygen's hazard is a low value: no "source" of it.
TEST_F(GasMapsApiTest, OxygenHasNoSuspectedSource) {
  Plume("O2", "%vol", 20.9, 5, 5);
  const Json j = Body(Map("O2"));
  EXPECT_EQ(j["thresholds"]["direction"], "o2");
  EXPECT_EQ(j["suspected_sources"]["mean"], Json::array());
}

TEST_F(GasMapsApiTest, BadAndUnknownGasesAreToldApart) {
  EXPECT_EQ(Map("H2 S").result(), http::status::bad_request);
  EXPECT_EQ(Map("").result(), http::status::bad_request);
  EXPECT_EQ(Map(std::string(17, 'A')).result(), http::status::bad_request);
  EXPECT_EQ(counters_.bad_parameters, 3u);
  const auto unknown = Map("NO2");
  EXPECT_EQ(unknown.result(), http::status::not_found);
  EXPECT_EQ(Body(unknown)["error"], "unknown_gas");
  // A gas without thresholds is mapped, with none shown.
  Plume("VOC", "ppm", 30, 5, 5);
  const Json j = Body(Map("VOC"));
  EXPECT_TRUE(j["thresholds"].is_null());
}

}  // namespace
}  // namespace canary::server
