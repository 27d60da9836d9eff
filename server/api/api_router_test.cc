// The router over a real account database: requests as a browser sends
// them, answered on the io_contexts the test runs itself, so which thread
// answers each route is seen, not assumed.
#include "server/api/api_router.h"

#include <gtest/gtest.h>

#include <boost/beast/http.hpp>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <stdexcept>
#include <vector>

#include "server/api/api_gate.h"

namespace canary::server {
namespace {

namespace http = boost::beast::http;
using Json = nlohmann::json;

class ApiRouterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    dir_ = std::filesystem::temp_directory_path() /
           ("canary-router-" + std::to_string(rd()));
    std::filesystem::create_directories(dir_);
    auto auth =
        AuthService::Open((dir_ / "station.db").string(), {}, clock_.Now());
    ASSERT_TRUE(auth) << auth.error().message;
    auth_ = *auth;
    ASSERT_TRUE(auth_->CreateUser("vic", Role::kViewer, "vic password 1",
                                  {"cli:test", ""}, clock_.Now()));
    viewer_ = auth_->Login("vic", "vic password 1", "127.0.0.1", clock_.Now());
    ASSERT_EQ(viewer_.code, LoginResult::Code::kOk);
    ApiRouter::Handlers h;
    h.planning_map = [this](const HttpRequest& r) {
      planning_calls_++;
      return JsonResponse(http::status::ok, "{\"version\":7}", r.version(),
                          r.keep_alive());
    };
    h.station = [this](const HttpRequest& r, const ApiCall& call) {
      station_calls_.push_back(std::string(call.route->pattern));
      if (station_throws_) throw std::runtime_error("the handler broke");
      return JsonResponse(http::status::ok, "{\"status\":\"ok\"}", r.version(),
                          r.keep_alive());
    };
    router_.emplace(ApiRouter::Deps{auth_.get(), &clock_, false, &pipeline_,
                                    &accounts_, std::move(h)});
  }
  void TearDown() override {
    router_.reset();
    auth_.reset();
    std::filesystem::remove_all(dir_);
  }
  HttpRequest Request(http::verb method, const std::string& target,
                      bool signed_in, const std::string& body = "") {
    HttpRequest r{method, target, 11};
    r.set(http::field::host, "127.0.0.1:8080");
    r.set(http::field::origin, "http://127.0.0.1:8080");
    if (signed_in) {
      r.set(http::field::cookie,
            std::string(kSessionCookie) + "=" + viewer_.token);
      r.set(boost::beast::string_view(kCsrfHeader.data(), kCsrfHeader.size()),
            viewer_.identity.csrf_token);
    }
    r.body() = body;
    r.prepare_payload();
    return r;
  }
  // Sends 'request'; the answers so far land in answers_.
  void Send(const HttpRequest& request) {
    router_->Handle(request, "127.0.0.1", [this](HttpResponse r) {
      answers_.push_back(std::move(r));
    });
  }
  // Runs what was posted to 'io'; how many handlers ran.
  static std::size_t Run(boost::asio::io_context& io) {
    io.restart();
    return io.poll();
  }
  static Json Body(const HttpResponse& r) {
    return Json::parse(r.body(), nullptr, false);
  }

  std::filesystem::path dir_;
  ManualClock clock_;
  std::shared_ptr<AuthService> auth_;
  LoginResult viewer_;
  boost::asio::io_context pipeline_, accounts_;
  std::optional<ApiRouter> router_;
  std::vector<HttpResponse> answers_;
  std::vector<std::string> station_calls_;
  int planning_calls_ = 0;
  bool station_throws_ = false;
};

TEST_F(ApiRouterTest, ARefusedRequestReachesNoHandlerAndNoThread) {
  Send(Request(http::verb::get, "/api/health", /*signed_in=*/false));
  ASSERT_EQ(answers_.size(), 1u);
  EXPECT_EQ(answers_[0].result(), http::status::unauthorized);
  Send(Request(http::verb::get, "/api/no/such/route", false));
  EXPECT_EQ(answers_.size(), 2u);
  EXPECT_EQ(Run(pipeline_), 0u);
  EXPECT_EQ(Run(accounts_), 0u);
  EXPECT_TRUE(station_calls_.empty());
}

TEST_F(ApiRouterTest, EachRouteIsAnsweredOnTheThreadThatOwnsItsData) {
  // The station's state: on the pipeline, not before it runs.
  Send(Request(http::verb::get, "/api/health", true));
  EXPECT_TRUE(answers_.empty());
  EXPECT_EQ(Run(pipeline_), 1u);
  ASSERT_EQ(answers_.size(), 1u);
  EXPECT_EQ(answers_[0].result(), http::status::ok);
  EXPECT_EQ(station_calls_, std::vector<std::string>{"/api/health"});

  // The planning map is immutable: answered at once, on the caller's thread.
  Send(Request(http::verb::get, "/api/planning/map", true));
  ASSERT_EQ(answers_.size(), 2u);
  EXPECT_EQ(Body(answers_[1])["version"], 7);
  EXPECT_EQ(planning_calls_, 1);

  // The session's own account: on the accounts worker.
  Send(Request(http::verb::get, "/api/session", true));
  EXPECT_EQ(Run(pipeline_), 0u);
  EXPECT_EQ(answers_.size(), 2u);
  EXPECT_EQ(Run(accounts_), 1u);
  ASSERT_EQ(answers_.size(), 3u);
  EXPECT_EQ(answers_[2].result(), http::status::ok);
  EXPECT_EQ(Body(answers_[2])["user"], "vic") << answers_[2].body();
}

TEST_F(ApiRouterTest, AHandlerThatThrowsAnswers500AndTheRouterGoesOn) {
  station_throws_ = true;
  Send(Request(http::verb::get, "/api/robots", true));
  Run(pipeline_);
  ASSERT_EQ(answers_.size(), 1u);
  EXPECT_EQ(answers_[0].result(), http::status::internal_server_error);
  EXPECT_EQ(Body(answers_[0])["error"], "internal");
  station_throws_ = false;
  Send(Request(http::verb::get, "/api/robots", true));
  Run(pipeline_);
  ASSERT_EQ(answers_.size(), 2u);
  EXPECT_EQ(answers_[1].result(), http::status::ok);
}

// A route whose handler the station did not wire answers 500 instead of
// crashing (here: no alarms handler).
TEST_F(ApiRouterTest, ARouteWithoutAHandlerAnswers500) {
  Send(Request(http::verb::get, "/api/alarms", true));
  Run(pipeline_);
  ASSERT_EQ(answers_.size(), 1u);
  EXPECT_EQ(answers_[0].result(), http::status::internal_server_error);
  EXPECT_NE(answers_[0].body().find("/api/alarms"), std::string::npos);
}

// Argon2id costs ~0.1 s and 64 MiB a login: beyond 16 waiting, a login is
// told to retry instead of queueing without bound.
TEST_F(ApiRouterTest, LoginsBeyondTheQueueAreToldToRetry) {
  const std::string body = R"({"name":"vic","password":"vic password 1"})";
  for (int i = 0; i < ApiRouter::kMaxPendingAccountCalls; ++i) {
    Send(Request(http::verb::post, "/api/login", false, body));
  }
  EXPECT_TRUE(answers_.empty());
  EXPECT_EQ(router_->pending_account_calls(),
            ApiRouter::kMaxPendingAccountCalls);
  Send(Request(http::verb::post, "/api/login", false, body));
  ASSERT_EQ(answers_.size(), 1u);
  EXPECT_EQ(answers_[0].result(), http::status::service_unavailable);
  EXPECT_EQ(answers_[0][http::field::retry_after], "1");
  EXPECT_EQ(Run(accounts_),
            static_cast<std::size_t>(ApiRouter::kMaxPendingAccountCalls));
  ASSERT_EQ(answers_.size(), 17u);
  EXPECT_EQ(answers_[1].result(), http::status::ok);
  EXPECT_EQ(router_->pending_account_calls(), 0);
}

}  // namespace
}  // namespace canary::server
