#include "server/api/accounts_api.h"

#include <gtest/gtest.h>

#include <boost/beast/http.hpp>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>

namespace canary::server {
namespace {

namespace http = boost::beast::http;
using Json = nlohmann::json;

// The account routes answered in-process: a real AuthService on a real
// database, requests built as the HTTP session hands them over.
class AccountsApiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    dir_ = std::filesystem::temp_directory_path() /
           ("canary-accounts-api-" + std::to_string(rd()));
    std::filesystem::create_directories(dir_);
    auto auth = AuthService::Open((dir_ / "station.db").string(), {}, now_);
    ASSERT_TRUE(auth) << auth.error().message;
    auth_ = *auth;
    ASSERT_TRUE(auth_->CreateUser("alice", Role::kAdmin,
                                  "correct horse battery", {"cli:test", ""},
                                  now_));
  }
  void TearDown() override {
    auth_.reset();
    std::filesystem::remove_all(dir_);
  }

  HttpResponse Call(http::verb method, const std::string& target,
                    const std::string& body,
                    std::optional<Identity> identity = std::nullopt) {
    HttpRequest request{method, target, 11};
    request.body() = body;
    request.prepare_payload();
    const std::string path = target.substr(0, target.find('?'));
    const auto match = MatchRoute(method, path);
    EXPECT_NE(match.route, nullptr) << target;
    ApiCall call{match.route, match.params, std::move(identity), "127.0.0.1"};
    return AnswerAccountCall(*auth_, request, call, now_);
  }
  static Json Body(const HttpResponse& r) {
    return Json::parse(r.body(), nullptr, false);
  }
  Identity LogIn() {
    const auto r =
        Call(http::verb::post, "/api/login",
             R"({"name":"alice","password":"correct horse battery"})");
    EXPECT_EQ(r.result(), http::status::ok) << r.body();
    const Json j = Body(r);
    Identity id;
    id.user = j.value("user", "");
    id.role = Role::kAdmin;
    id.csrf_token = j.value("csrf_token", "");
    return id;
  }

  std::filesystem::path dir_;
  Time now_ = FromUnixSeconds(1.8e9);
  std::shared_ptr<AuthService> auth_;
};

TEST_F(AccountsApiTest, ALoginAnswersTheSessionAndSetsAStrictCookie) {
  const auto r = Call(http::verb::post, "/api/login",
                      R"({"name":"alice","password":"correct horse battery"})");
  ASSERT_EQ(r.result(), http::status::ok) << r.body();
  const Json j = Body(r);
  EXPECT_EQ(j["user"], "alice");
  EXPECT_EQ(j["role"], "admin");
  EXPECT_FALSE(j["csrf_token"].get<std::string>().empty());
  const std::string cookie(r[http::field::set_cookie]);
  EXPECT_NE(cookie.find(kSessionCookie), std::string::npos) << cookie;
  EXPECT_NE(cookie.find("HttpOnly"), std::string::npos) << cookie;
  EXPECT_NE(cookie.find("SameSite=Strict"), std::string::npos) << cookie;
}

TEST_F(AccountsApiTest, BadBodiesAndWrongPasswordsAreRefusedWithTheirCodes) {
  auto r = Call(http::verb::post, "/api/login", "not json");
  EXPECT_EQ(r.result(), http::status::bad_request);
  EXPECT_EQ(Body(r)["error"], "bad_json") << r.body();
  r = Call(http::verb::post, "/api/login", R"({"name":"alice"})");
  EXPECT_EQ(r.result(), http::status::bad_request);
  EXPECT_EQ(Body(r)["error"], "bad_login");
  r = Call(http::verb::post, "/api/login",
           R"({"name":"alice","password":"wrong horse battery"})");
  EXPECT_EQ(r.result(), http::status::unauthorized);
  EXPECT_EQ(Body(r)["error"], "invalid_login");
  // Enough wrong ones lock the account: 429 with when to try again.
  for (int i = 0; i < 20 && r.result() != http::status::too_many_requests;
       ++i) {
    r = Call(http::verb::post, "/api/login",
             R"({"name":"alice","password":"wrong horse battery"})");
  }
  ASSERT_EQ(r.result(), http::status::too_many_requests) << r.body();
  EXPECT_FALSE(std::string(r[http::field::retry_after]).empty());
}

TEST_F(AccountsApiTest, AdminsManageUsersAndReadTheAudit) {
  const Identity admin = LogIn();
  auto r = Call(
      http::verb::post, "/api/users",
      R"({"name":"bob","role":"operator","password":"a long enough secret"})",
      admin);
  ASSERT_EQ(r.result(), http::status::created) << r.body();
  r = Call(
      http::verb::post, "/api/users",
      R"({"name":"bob","role":"operator","password":"a long enough secret"})",
      admin);
  EXPECT_EQ(r.result(), http::status::conflict);
  EXPECT_EQ(Body(r)["error"], "exists");
  r = Call(
      http::verb::post, "/api/users",
      R"({"name":"carol","role":"emperor","password":"a long enough secret"})",
      admin);
  EXPECT_EQ(r.result(), http::status::bad_request);
  r = Call(http::verb::get, "/api/users", "", admin);
  ASSERT_EQ(r.result(), http::status::ok);
  EXPECT_EQ(Body(r)["users"].size(), 2u);
  // The last admin cannot be demoted.
  r = Call(http::verb::post, "/api/users/alice", R"({"role":"viewer"})", admin);
  EXPECT_EQ(r.result(), http::status::conflict);
  EXPECT_EQ(Body(r)["error"], "last_admin");
  r = Call(http::verb::post, "/api/users/bob", R"({"disabled":"yes"})", admin);
  EXPECT_EQ(r.result(), http::status::bad_request);
  r = Call(http::verb::get, "/api/audit?limit=5&action=user_create", "", admin);
  ASSERT_EQ(r.result(), http::status::ok) << r.body();
  EXPECT_GE(Body(r)["total"].get<int>(), 1);
  r = Call(http::verb::get, "/api/audit?limit=5000", "", admin);
  EXPECT_EQ(r.result(), http::status::bad_request);
  r = Call(http::verb::get, "/api/audit?action=DROP%20TABLE", "", admin);
  EXPECT_EQ(r.result(), http::status::bad_request);
}

}  // namespace
}  // namespace canary::server
