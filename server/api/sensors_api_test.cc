#include "server/api/sensors_api.h"

#include <gtest/gtest.h>

#include <boost/asio/io_context.hpp>
#include <boost/beast/http.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "server/api/routes.h"
#include "server/core/testing/temp_store.h"

namespace canary::server {
namespace {

namespace http = boost::beast::http;
using Json = nlohmann::json;

constexpr double kSensorsT0 = 1.8e9;
const geo::LocalFrame kSensorsFrame =
    geo::LocalFrame::Create({{50.9296, 13.3400, 400.0}, 0.0}).value();

// The sensor handlers over the real sensor records and readings queue on
// one database file, called as the router calls them.
class SensorsApiTest : public ::testing::Test {
 protected:
  SensorsApiTest()
      : site_frame_(
            SiteFrameOptions{}, kSensorsFrame, &db_.store(), &clock_,
            SiteFrameService::Hooks{[](const std::string&, double) {
                                      return std::optional<mapping::Pose2D>{};
                                    },
                                    [](const geo::LocalFrame&) {}, [] {}, [] {},
                                    [](const std::string&) {}}) {}
  void SetUp() override {
    auto auth = AuthService::Open(db_.path(), {}, clock_.Now());
    ASSERT_TRUE(auth) << auth.error().message;
    auth_ = *auth;
    auto store = storage::SensorStore::Open(db_.path());
    ASSERT_TRUE(store) << store.error().message;
    store_.emplace(std::move(*store));
    recorder_.set_readings_store(&*store_);
    api_.emplace(SensorsApi::Deps{&sensors_, &recorder_, &site_frame_,
                                  auth_.get(), &health_, &clock_, &counters_,
                                  &turns_, [this] { ++reloads_; }});
    api_->set_store(&*store_);
  }
  ApiCall Call(RouteId route, std::vector<std::string> params = {}) {
    ApiCall call;
    for (const auto& r : ApiRoutes()) {
      if (r.id == route) call.route = &r;
    }
    call.params = std::move(params);
    call.identity = Identity{"maria", Role::kOperator, "", "", {}};
    return call;
  }
  HttpResponse Post(RouteId route, const std::string& target,
                    const std::string& body) {
    HttpRequest r{http::verb::post, target, 11};
    r.body() = body;
    r.prepare_payload();
    return api_->Handle(r, Call(route, {"ugv1", "co"}));
  }
  // A CO reading of ugv1 at kSensorsT0 + t_s, placed at (x, y) or not at all.
  void Read(double t_s, double value, std::optional<double> x = 1.0) {
    storage::GasReadingRecord r;
    r.robot = "ugv1";
    r.boot_id = "boot-1";
    r.seq = ++seq_;
    r.sensor_id = "co";
    r.gas = "CO";
    r.time = r.received = FromUnixSeconds(kSensorsT0 + t_s);
    r.value = value;
    r.unit = "ppm";
    r.position_known = x.has_value();
    r.x_m = x.value_or(0);
    r.y_m = 2;
    r.placement = x ? "odometry" : "unknown";
    recorder_.AddReading(r);
  }
  // Runs an export to its answer; the spool file's text, or the error.
  std::pair<HttpResponse, std::string> Export(const std::string& target) {
    std::optional<HttpResponse> answer;
    api_->StartReadingsExport(HttpRequest{http::verb::get, target, 11},
                              [&](HttpResponse r) { answer = std::move(r); });
    turns_.restart();
    turns_.run();
    EXPECT_TRUE(answer);
    if (!answer) return {HttpResponse{}, ""};
    const auto path = (*answer)[boost::beast::string_view(
        kSpoolFileField.data(), kSpoolFileField.size())];
    if (path.empty()) return {*answer, ""};
    const std::string file(path);
    std::ifstream in(file);
    std::stringstream text;
    text << in.rdbuf();
    std::filesystem::remove(file);
    return {*answer, text.str()};
  }
  static Json Body(const HttpResponse& res) {
    return Json::parse(res.body(), nullptr, false);
  }

  testing::TempStore db_;
  ManualClock clock_{FromUnixSeconds(kSensorsT0 + 3600)};
  StorageHealth health_{"station.db", &clock_};
  SiteFrameService site_frame_;
  std::shared_ptr<AuthService> auth_;
  std::optional<storage::SensorStore> store_;
  GasSensors sensors_;
  ReadingsRecorder recorder_{ReadingsRecorderOptions{}, &db_.store(), &health_};
  ApiCounters counters_;
  boost::asio::io_context turns_;
  std::optional<SensorsApi> api_;
  int reloads_ = 0;
  uint64_t seq_ = 0;
};

TEST_F(SensorsApiTest, WithoutTheRecordsEveryRouteIs503) {
  api_->set_store(nullptr);
  const auto res =
      api_->Handle(HttpRequest{http::verb::get, "/api/sensors", 11},
                   Call(RouteId::kSensors));
  EXPECT_EQ(res.result(), http::status::service_unavailable);
  EXPECT_EQ(Body(res)["error"], "storage_error");
}

// A bump test the operator records: judged against its tolerance, stored,
// audited, the records reloaded, and in the sensor's history.
TEST_F(SensorsApiTest, ABumpTestIsJudgedStoredAuditedAndListed) {
  auto res = Post(RouteId::kSensorBump, "/api/sensors/ugv1/co/bump",
                  R"({"applied": 100, "response": 85, "gas": "CO"})");
  ASSERT_EQ(res.result(), http::status::created) << res.body();
  EXPECT_TRUE(Body(res)["within_tolerance"].get<bool>());  // 20 % default.
  EXPECT_TRUE(Body(res)["event"]["passed"].get<bool>());
  EXPECT_EQ(Body(res)["event"]["by"], "maria");
  EXPECT_EQ(reloads_, 1);
  res = Post(RouteId::kSensorBump, "/api/sensors/ugv1/co/bump",
             R"({"applied": 100, "response": 70, "tolerance_pct": 10})");
  ASSERT_EQ(res.result(), http::status::created);
  EXPECT_FALSE(Body(res)["event"]["passed"].get<bool>());

  for (const char* bad :
       {R"([1, 2])", R"({"applied": 0, "response": 1})", R"({"applied": 100})",
        R"({"applied": 100, "response": 90, "passed": 1})",
        R"({"applied": 100, "response": 90,
                              "tolerance_pct": 300})"}) {
    EXPECT_EQ(
        Post(RouteId::kSensorBump, "/api/sensors/ugv1/co/bump", bad).result(),
        http::status::bad_request)
        << bad;
  }
  EXPECT_EQ(counters_.bad_parameters, 5u);
  EXPECT_EQ(reloads_, 2);

  auto audit = auth_->ListAudit("bump_test", 10, 0);
  ASSERT_TRUE(audit);
  ASSERT_EQ(audit->size(), 2u);
  EXPECT_EQ((*audit)[0].target, "ugv1/co");
  EXPECT_EQ((*audit)[0].detail, "failed");

  res = api_->Handle(HttpRequest{http::verb::get, "/api/sensors/ugv1/co", 11},
                     Call(RouteId::kSensorHistory, {"ugv1", "co"}));
  ASSERT_EQ(res.result(), http::status::ok);
  EXPECT_EQ(Body(res)["events"].size(), 2u);
  EXPECT_EQ(Body(res)["calibrations"], Json::array());
  EXPECT_EQ(api_->Handle(HttpRequest{http::verb::get, "/api/sensors/x/y", 11},
                         Call(RouteId::kSensorHistory,
                              {"bad id!", std::string(40, 's')}))
                .result(),
            http::status::bad_request);
}

// The sensor against a reference instrument that read 2 ppm less, 5 s
// earlier: the lag and the bias come out, from the readings still queued.
TEST_F(SensorsApiTest, TheComparisonFindsLagAndBiasFromQueuedReadings) {
  auto truth = [](double t) { return 20 + 10 * std::sin(t / 15.0); };
  std::string csv = "time,value\n";
  for (int t = 0; t <= 300; ++t) {
    Read(t, truth(t - 5) + 2);
    csv +=
        std::to_string(kSensorsT0 + t) + "," + std::to_string(truth(t)) + "\n";
  }
  EXPECT_GT(recorder_.pending_readings(), 0u);
  const auto res =
      Post(RouteId::kSensorCompare, "/api/sensors/ugv1/co/compare?max_lag_s=30",
           Json{{"csv", csv}}.dump());
  ASSERT_EQ(res.result(), http::status::ok) << res.body();
  const Json j = Body(res);
  EXPECT_EQ(recorder_.pending_readings(), 0u);
  EXPECT_NEAR(j["lag_s"].get<double>(), 5, 1.01);
  EXPECT_NEAR(j["bias"].get<double>(), 2, 0.3);
  EXPECT_GT(j["pairs"].get<int>(), 200);
  EXPECT_EQ(j["unit"], "ppm");
  EXPECT_EQ(Post(RouteId::kSensorCompare,
                 "/api/sensors/ugv1/co/compare?max_lag_s=9999", csv)
                .result(),
            http::status::bad_request);
  EXPECT_EQ(Post(RouteId::kSensorCompare, "/api/sensors/ugv1/co/compare",
                 "when,what\n1,2\n")
                .result(),
            http::status::bad_request);
}

// Every reading, over several pages; an unplaced one has empty cells and a
// null geometry, never the site origin; a typo in a parameter is an error.
TEST_F(SensorsApiTest, TheReadingsExportSpoolsEveryPageAndHidesNoPosition) {
  for (int i = 0; i < 12000; ++i) Read(i, 5 + i % 7);
  Read(20000, 9, std::nullopt);
  auto [res, csv] = Export("/api/readings/export?format=csv");
  ASSERT_EQ(res.result(), http::status::ok) << res.body();
  std::istringstream lines(csv);
  std::string line, last;
  std::size_t n = 0;
  while (std::getline(lines, line)) {
    ++n;
    last = line;
  }
  EXPECT_EQ(n, 12002u);  // The header and every reading.
  EXPECT_NE(last.find(",unknown,"), std::string::npos) << last;
  EXPECT_NE(last.find("ppm,,,,,,unknown"), std::string::npos) << last;
  EXPECT_EQ(counters_.readings_exports, 1u);

  auto [geo_res, geojson] =
      Export("/api/readings/export?format=geojson&from=2027-01-15T08:00:00Z");
  ASSERT_EQ(geo_res.result(), http::status::ok);
  const Json fc = Json::parse(geojson, nullptr, false);
  ASSERT_FALSE(fc.is_discarded());
  ASSERT_GE(fc["features"].size(), 1u);
  EXPECT_TRUE(fc["features"].back()["geometry"].is_null());
  EXPECT_EQ(fc["features"].back()["properties"]["placement"], "unknown");

  EXPECT_EQ(Export("/api/readings/export?format=csv&robt=ugv1").first.result(),
            http::status::bad_request);
  EXPECT_EQ(Export("/api/readings/export?format=xml").first.result(),
            http::status::bad_request);
  EXPECT_EQ(
      Export("/api/readings/export?format=csv&from=yesterday").first.result(),
      http::status::bad_request);
  EXPECT_EQ(counters_.bad_parameters, 3u);
  EXPECT_EQ(counters_.readings_exports, 2u);
}

}  // namespace
}  // namespace canary::server
