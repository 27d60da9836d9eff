#include "server/api/api_gate.h"

#include <gtest/gtest.h>

#include <boost/beast/http.hpp>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>

namespace canary::server {
namespace {

namespace http = boost::beast::http;

// The gate over a real account database: a viewer and an operator logged
// in, requests as a browser sends them.
class ApiGateTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    dir_ = std::filesystem::temp_directory_path() /
           ("canary-gate-" + std::to_string(rd()));
    std::filesystem::create_directories(dir_);
    auto auth = AuthService::Open((dir_ / "station.db").string(), {}, now_);
    ASSERT_TRUE(auth) << auth.error().message;
    auth_ = *auth;
    const Actor cli{"cli:test", ""};
    ASSERT_TRUE(auth_->CreateUser("olga", Role::kOperator, "olga password 1",
                                  cli, now_));
    ASSERT_TRUE(
        auth_->CreateUser("vic", Role::kViewer, "vic password 1", cli, now_));
    operator_ = auth_->Login("olga", "olga password 1", "127.0.0.1", now_);
    viewer_ = auth_->Login("vic", "vic password 1", "127.0.0.1", now_);
    ASSERT_EQ(operator_.code, LoginResult::Code::kOk);
    ASSERT_EQ(viewer_.code, LoginResult::Code::kOk);
  }
  void TearDown() override {
    auth_.reset();
    std::filesystem::remove_all(dir_);
  }
  HttpRequest Request(http::verb method, const std::string& target,
                      const LoginResult* as, bool with_csrf = true) {
    HttpRequest r{method, target, 11};
    r.set(http::field::host, "127.0.0.1:8080");
    if (as != nullptr) {
      r.set(http::field::cookie,
            "theme=dark; " + std::string(kSessionCookie) + "=" + as->token);
      if (with_csrf) {
        r.set(boost::beast::string_view(kCsrfHeader.data(), kCsrfHeader.size()),
              as->identity.csrf_token);
      }
    }
    return r;
  }
  // The refusal's status and error code, or 0 and "" when admitted.
  std::pair<unsigned, std::string> Admit(const HttpRequest& r) {
    auto out = AdmitApiRequest(r, "127.0.0.1", *auth_, /*tls=*/false, now_);
    if (std::holds_alternative<ApiCall>(out)) return {0, ""};
    const auto& res = std::get<HttpResponse>(out);
    const std::string body = res.body();
    const auto j = nlohmann::json::parse(body, nullptr, false);
    return {res.result_int(), j.value("error", std::string())};
  }

  std::filesystem::path dir_;
  Time now_ = FromUnixSeconds(1.8e9);
  std::shared_ptr<AuthService> auth_;
  LoginResult operator_, viewer_;
};

TEST_F(ApiGateTest, WithoutASessionEveryPathIs401KnownOrNot) {
  using P = std::pair<unsigned, std::string>;
  EXPECT_EQ(Admit(Request(http::verb::get, "/api/alarms", nullptr)),
            P(401, "unauthenticated"));
  EXPECT_EQ(Admit(Request(http::verb::get, "/api/no-such-thing", nullptr)),
            P(401, "unauthenticated"));
  // The login itself is public.
  EXPECT_EQ(Admit(Request(http::verb::post, "/api/login", nullptr)), P(0, ""));
}

TEST_F(ApiGateTest, AnAdmittedCallCarriesRouteParametersAndWho) {
  auto out = AdmitApiRequest(
      Request(http::verb::post, "/api/robots/ugv1/commands?x=1", &operator_),
      "10.1.2.3", *auth_, false, now_);
  ASSERT_TRUE(std::holds_alternative<ApiCall>(out));
  const ApiCall& call = std::get<ApiCall>(out);
  ASSERT_NE(call.route, nullptr);
  EXPECT_EQ(call.route->id, RouteId::kPostCommand);
  EXPECT_EQ(call.params, std::vector<std::string>{"ugv1"});
  EXPECT_EQ(call.actor().name, "olga");
  EXPECT_EQ(call.actor().remote, "10.1.2.3");
}

TEST_F(ApiGateTest, UnknownPathsAndMethodsAreToldApart) {
  using P = std::pair<unsigned, std::string>;
  EXPECT_EQ(Admit(Request(http::verb::get, "/api/no-such-thing", &viewer_)),
            P(404, "not_found"));
  EXPECT_EQ(Admit(Request(http::verb::delete_, "/api/alarms", &viewer_)),
            P(405, "method_not_allowed"));
}

// A viewer may look, not act; what it tried is on the audit log.
TEST_F(ApiGateTest, ARoleThatMayNotIsForbiddenAndAudited) {
  using P = std::pair<unsigned, std::string>;
  EXPECT_EQ(Admit(Request(http::verb::get, "/api/alarms", &viewer_)), P(0, ""));
  EXPECT_EQ(
      Admit(Request(http::verb::post, "/api/robots/ugv1/commands", &viewer_)),
      P(403, "forbidden"));
  EXPECT_EQ(Admit(Request(http::verb::get, "/api/users", &operator_)),
            P(403, "forbidden"));
  auto denied = auth_->ListAudit("denied", 10, 0);
  ASSERT_TRUE(denied);
  // Only the state-changing attempt: reads are not audited.
  ASSERT_EQ(denied->size(), 1u);
  EXPECT_EQ((*denied)[0].actor, "vic");
  EXPECT_EQ((*denied)[0].target, "POST /api/robots/ugv1/commands");
}

TEST_F(ApiGateTest, StateChangesNeedTheOwnOriginAndTheCsrfToken) {
  using P = std::pair<unsigned, std::string>;
  const std::string target = "/api/robots/ugv1/commands";
  EXPECT_EQ(Admit(Request(http::verb::post, target, &operator_, false)),
            P(403, "csrf"));
  auto wrong = Request(http::verb::post, target, &operator_, false);
  wrong.set(boost::beast::string_view(kCsrfHeader.data(), kCsrfHeader.size()),
            viewer_.identity.csrf_token);  // Another session's.
  EXPECT_EQ(Admit(wrong), P(403, "csrf"));
  auto other_site = Request(http::verb::post, target, &operator_);
  other_site.set(http::field::origin, "http://evil.example");
  EXPECT_EQ(Admit(other_site), P(403, "cross_origin"));
  auto own = Request(http::verb::post, target, &operator_);
  own.set(http::field::origin, "http://127.0.0.1:8080");
  EXPECT_EQ(Admit(own), P(0, ""));
  // Over TLS the page's origin is https.
  EXPECT_FALSE(SameOrigin(own, /*tls=*/true));
  // Reads need no token.
  EXPECT_EQ(Admit(Request(http::verb::get, "/api/alarms", &operator_, false)),
            P(0, ""));
}

TEST_F(ApiGateTest, AnEndedSessionIsToldSo) {
  UserChange disable;
  disable.disabled = true;
  ASSERT_TRUE(auth_->ChangeUser("vic", disable, {"cli:test", ""}, now_));
  EXPECT_EQ(Admit(Request(http::verb::get, "/api/alarms", &viewer_)),
            (std::pair<unsigned, std::string>(401, "session_ended")));
}

TEST_F(ApiGateTest, FilesNeedASessionExceptTheLoginPages) {
  EXPECT_FALSE(CheckFileAccess(Request(http::verb::get, "/login.html", nullptr),
                               *auth_, now_));
  const auto page =
      CheckFileAccess(Request(http::verb::get, "/", nullptr), *auth_, now_);
  ASSERT_TRUE(page);
  EXPECT_EQ(page->result(), http::status::see_other);
  EXPECT_EQ((*page)[http::field::location], "/login.html");
  const auto script = CheckFileAccess(
      Request(http::verb::get, "/app.js", nullptr), *auth_, now_);
  ASSERT_TRUE(script);
  EXPECT_EQ(script->result(), http::status::unauthorized);
  EXPECT_FALSE(CheckFileAccess(Request(http::verb::get, "/app.js", &viewer_),
                               *auth_, now_));
}

// Robots get small frames until their hello; a dashboard needs a session
// and this station's own page; a page posing as a robot is refused.
TEST_F(ApiGateTest, UpgradesAreAdmittedByPathOriginAndSession) {
  auto status = [&](const HttpRequest& r) -> unsigned {
    auto out = AdmitUpgrade(r, *auth_, /*tls=*/false, now_);
    if (std::holds_alternative<UpgradeAdmission>(out)) return 0;
    return std::get<HttpResponse>(out).result_int();
  };
  auto robot = Request(http::verb::get, "/robot?v=1", nullptr);
  auto admitted = AdmitUpgrade(robot, *auth_, false, now_);
  ASSERT_TRUE(std::holds_alternative<UpgradeAdmission>(admitted));
  const auto& up = std::get<UpgradeAdmission>(admitted);
  EXPECT_EQ(up.kind, ChannelKind::kRobot);
  EXPECT_EQ(up.limits.max_message_bytes, kPreHelloMaxMessageBytes);
  EXPECT_EQ(up.limits.max_messages_in_flight, kPreHelloMessagesInFlight);
  EXPECT_FALSE(up.viewer);
  robot.set(http::field::origin, "http://127.0.0.1:8080");
  EXPECT_EQ(status(robot), 403u);

  EXPECT_EQ(status(Request(http::verb::get, "/live", nullptr)), 401u);
  auto live = Request(http::verb::get, "/live", &viewer_);
  admitted = AdmitUpgrade(live, *auth_, false, now_);
  ASSERT_TRUE(std::holds_alternative<UpgradeAdmission>(admitted));
  EXPECT_EQ(std::get<UpgradeAdmission>(admitted).kind, ChannelKind::kLive);
  ASSERT_TRUE(std::get<UpgradeAdmission>(admitted).viewer);
  EXPECT_EQ(std::get<UpgradeAdmission>(admitted).viewer->user, "vic");
  live.set(http::field::origin, "http://127.0.0.1:8080");
  EXPECT_EQ(status(live), 0u);
  live.set(http::field::origin, "http://evil.example");
  EXPECT_EQ(status(live), 403u);
  EXPECT_EQ(status(Request(http::verb::get, "/chat", &viewer_)), 404u);
}

TEST(ApiGatePathTest, PathsAndRoutesOfTheAccountsWorker) {
  EXPECT_EQ(PathOf("/api/alarms?limit=5"), "/api/alarms");
  EXPECT_EQ(PathOf("/api/alarms"), "/api/alarms");
  EXPECT_TRUE(IsAccountRoute(RouteId::kLogin));
  EXPECT_TRUE(IsAccountRoute(RouteId::kAudit));
  EXPECT_FALSE(IsAccountRoute(RouteId::kAlarms));
  EXPECT_TRUE(IsPublicFile("/login.js"));
  EXPECT_FALSE(IsPublicFile("/app.js"));
}

}  // namespace
}  // namespace canary::server
