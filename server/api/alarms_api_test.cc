#include "server/api/alarms_api.h"

#include <gtest/gtest.h>

#include <boost/asio/io_context.hpp>
#include <boost/beast/http.hpp>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "mapping/gas/gas_alarm_rules.h"
#include "server/api/routes.h"
#include "server/core/testing/temp_store.h"

namespace canary::server {
namespace {

namespace http = boost::beast::http;
using Json = nlohmann::json;

constexpr double kAlarmsT0 = 1.8e9;

// The alarm handlers over a real database, alarm book and account tables,
// called as the router calls them (no sockets).
class AlarmsApiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto auth = AuthService::Open(db_.path(), {}, clock_.Now());
    ASSERT_TRUE(auth) << auth.error().message;
    auth_ = *auth;
    api_.emplace(AlarmsApi::Deps{
        &db_.store(), &health_, &book_, &rules_, auth_.get(), &clock_,
        &counters_, &turns_,
        [this](const storage::AlarmRecord& a) { acknowledged_.push_back(a); }});
  }
  // A stored alarm of robot ugv1's message 'seq', raised at kAlarmsT0 + t_s.
  int64_t Raise(uint64_t seq, const std::string& gas, double t_s) {
    storage::AlarmRecord a;
    a.time = a.robot_time = a.received = a.peak_time =
        FromUnixSeconds(kAlarmsT0 + t_s);
    a.robot = "ugv1";
    a.boot_id = "boot-1";
    a.seq = seq;
    a.sensor_id = "mox";
    a.gas = gas;
    a.value = a.peak_value = 2;
    a.unit = "%vol";
    a.level = "A2";
    a.threshold = 1.5;
    a.source = "station";
    a.x_m = a.peak_x_m = 3;
    a.y_m = a.peak_y_m = 4;
    const auto id = book_.Commit(a);
    EXPECT_TRUE(id && *id > 0);
    a.id = id.value_or(0);
    book_.StoreRaisedStep(a);
    return a.id;
  }
  HttpRequest Get(const std::string& target) {
    return HttpRequest{http::verb::get, target, 11};
  }
  ApiCall Call(RouteId route, std::vector<std::string> params = {}) {
    ApiCall call;
    for (const auto& r : ApiRoutes()) {
      if (r.id == route) call.route = &r;
    }
    call.params = std::move(params);
    call.identity = Identity{"olga", Role::kOperator, "", "", {}};
    call.remote = "127.0.0.1";
    return call;
  }
  static Json Body(const HttpResponse& res) {
    return Json::parse(res.body(), nullptr, false);
  }

  testing::TempStore db_;
  ManualClock clock_{FromUnixSeconds(kAlarmsT0 + 600)};
  StorageHealth health_{"station.db", &clock_};
  AlarmBook book_{AlarmBookOptions{}, &db_.store(), &health_,
                  AlarmBook::Hooks{nullptr, nullptr}};
  GasAlarms rules_{mapping::DefaultGasThresholds(), &book_, &db_.store(),
                   &health_};
  std::shared_ptr<AuthService> auth_;
  ApiCounters counters_;
  boost::asio::io_context turns_;
  std::optional<AlarmsApi> api_;
  std::vector<storage::AlarmRecord> acknowledged_;
};

TEST_F(AlarmsApiTest, TheHistoryIsPagedNewestFirstWithItsTotal) {
  Raise(1, "CH4", 0);
  Raise(2, "H2S", 10);
  Raise(3, "CH4", 20);
  auto res =
      api_->List(Get("/api/alarms?limit=2&gas=CH4"), Call(RouteId::kAlarms));
  ASSERT_EQ(res.result(), http::status::ok) << res.body();
  const Json j = Body(res);
  EXPECT_EQ(j["total"], 2);
  EXPECT_EQ(j["limit"], 2);
  ASSERT_EQ(j["alarms"].size(), 2u);
  EXPECT_EQ(j["alarms"][0]["seq"], 3);  // Newest first.
  EXPECT_EQ(j["alarms"][1]["seq"], 1);

  res = api_->List(Get("/api/alarms?limit=banana"), Call(RouteId::kAlarms));
  EXPECT_EQ(res.result(), http::status::bad_request);
  res = api_->List(Get("/api/alarms?colour=red"), Call(RouteId::kAlarms));
  EXPECT_EQ(res.result(), http::status::bad_request);
  EXPECT_EQ(counters_.bad_parameters, 2u);
}

TEST_F(AlarmsApiTest, OneAlarmComesWithItsLifecycleAndAsCap) {
  const int64_t id = Raise(1, "CH4", 0);
  const std::string ids = std::to_string(id);
  auto res = api_->WithHistory(Get("/api/alarms/" + ids),
                               Call(RouteId::kAlarm, {ids}));
  ASSERT_EQ(res.result(), http::status::ok) << res.body();
  const Json j = Body(res);
  EXPECT_EQ(j["alarm"]["gas"], "CH4");
  ASSERT_EQ(j["alarm"]["history"].size(), 1u);
  EXPECT_EQ(j["alarm"]["history"][0]["type"], "raised");
  EXPECT_TRUE(j["alarm"]["history"][0]["user"].is_null());

  EXPECT_EQ(
      api_->WithHistory(Get("/api/alarms/999"), Call(RouteId::kAlarm, {"999"}))
          .result(),
      http::status::not_found);
  EXPECT_EQ(
      api_->WithHistory(Get("/api/alarms/x1"), Call(RouteId::kAlarm, {"x1"}))
          .result(),
      http::status::bad_request);
  EXPECT_EQ(
      api_->Cap(Get("/api/alarms/-1/cap"), Call(RouteId::kAlarmCap, {"-1"}))
          .result(),
      http::status::bad_request);
  EXPECT_EQ(counters_.bad_parameters, 2u);

  res = api_->Cap(Get("/api/alarms/" + ids + "/cap"),
                  Call(RouteId::kAlarmCap, {ids}));
  ASSERT_EQ(res.result(), http::status::ok);
  EXPECT_NE(res[http::field::content_disposition].find("canary-alarm-" + ids +
                                                       ".cap.xml"),
            std::string::npos);
  EXPECT_NE(res.body().find("urn:oasis:names:tc:emergency:cap:1.2"),
            std::string::npos);
  EXPECT_NE(res.body().find("-alarm-" + ids + "</identifier>"),
            std::string::npos);
}

// Acknowledged once, by whom, audited both ways, shown to the dashboards;
// a second acknowledgement is a conflict and changes nothing.
TEST_F(AlarmsApiTest, AnAlarmIsAcknowledgedOnceAuditedAndShown) {
  const int64_t id = Raise(1, "CH4", 0);
  const std::string ids = std::to_string(id);
  const ApiCall call = Call(RouteId::kAcknowledgeAlarm, {ids});
  HttpRequest post{http::verb::post, "/api/alarms/" + ids + "/ack", 11};
  auto res = api_->Acknowledge(post, call);
  ASSERT_EQ(res.result(), http::status::ok) << res.body();
  EXPECT_EQ(Body(res)["alarm"]["acked_by"], "olga");
  ASSERT_EQ(acknowledged_.size(), 1u);
  EXPECT_EQ(acknowledged_[0].id, id);

  res = api_->Acknowledge(post, call);
  EXPECT_EQ(res.result(), http::status::conflict);
  EXPECT_EQ(Body(res)["error"], "already_acknowledged");
  EXPECT_EQ(acknowledged_.size(), 1u);
  EXPECT_EQ(api_->Acknowledge(post, Call(RouteId::kAcknowledgeAlarm, {"12345"}))
                .result(),
            http::status::not_found);

  auto audit = auth_->ListAudit("alarm_ack", 10, 0);
  ASSERT_TRUE(audit);
  ASSERT_EQ(audit->size(), 3u);
  EXPECT_EQ((*audit)[2].outcome, "ok");
  EXPECT_EQ((*audit)[2].actor, "olga");
  EXPECT_EQ((*audit)[1].outcome, "failed");
  const auto steps = db_->ListAlarmEvents(id);
  ASSERT_TRUE(steps);
  ASSERT_GE(steps->size(), 2u);
  EXPECT_EQ((*steps)[1].type, storage::AlarmStep::kAcknowledged);
  EXPECT_EQ((*steps)[1].user, "olga");
}

// The export runs its pages as turns of the pipeline, then answers with
// the spool file; a bad format is refused before any work.
TEST_F(AlarmsApiTest, TheExportSpoolsEveryPageAndCountsIt) {
  for (uint64_t seq = 1; seq <= 1205; ++seq) Raise(seq, "CH4", seq);
  std::optional<HttpResponse> answer;
  api_->StartExport(Get("/api/alarms/export?format=csv"),
                    [&](HttpResponse r) { answer = std::move(r); });
  turns_.run();
  ASSERT_TRUE(answer);
  ASSERT_EQ(answer->result(), http::status::ok) << answer->body();
  const std::string path(answer->at(boost::beast::string_view(
      kSpoolFileField.data(), kSpoolFileField.size())));
  std::ifstream in(path);
  ASSERT_TRUE(in) << path;
  std::stringstream text;
  text << in.rdbuf();
  std::filesystem::remove(path);
  std::size_t lines = 0;
  for (char c : text.str()) lines += c == '\n';
  EXPECT_EQ(lines, 1206u);  // The header and every alarm, over two pages.
  EXPECT_EQ(counters_.alarm_exports, 1u);

  answer.reset();
  api_->StartExport(Get("/api/alarms/export?format=xls"),
                    [&](HttpResponse r) { answer = std::move(r); });
  ASSERT_TRUE(answer);
  EXPECT_EQ(answer->result(), http::status::bad_request);
  answer.reset();
  api_->StartExport(Get("/api/alarms/export"),
                    [&](HttpResponse r) { answer = std::move(r); });
  ASSERT_TRUE(answer);
  EXPECT_EQ(answer->result(), http::status::bad_request);
  EXPECT_EQ(counters_.bad_parameters, 2u);
  EXPECT_EQ(counters_.alarm_exports, 1u);
}

}  // namespace
}  // namespace canary::server
