#include "server/api/robots_api.h"

#include <gtest/gtest.h>

#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>

#include "common/security/token.h"
#include "server/core/testing/temp_store.h"

namespace canary::server {
namespace {

namespace http = boost::beast::http;
using Json = nlohmann::json;

class RobotsApiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto auth = AuthService::Open(db_.path(), {}, clock_.Now());
    ASSERT_TRUE(auth) << auth.error().message;
    auth_ = *auth;
    api_.emplace(RobotsApi::Deps{&db_.store(), auth_.get(), &clock_});
  }
  HttpResponse Provision(const std::string& body) {
    HttpRequest r{http::verb::post, "/api/robots", 11};
    r.body() = body;
    r.prepare_payload();
    ApiCall call;
    call.identity = Identity{"ada", Role::kAdmin, "", "", {}};
    return api_->Provision(r, call);
  }
  static Json Body(const HttpResponse& res) {
    return Json::parse(res.body(), nullptr, false);
  }

  testing::TempStore db_;
  ManualClock clock_;
  std::shared_ptr<AuthService> auth_;
  std::optional<RobotsApi> api_;
};

// The token is shown once and only its hash is kept; a rotation replaces
// it; every change is audited.
TEST_F(RobotsApiTest, ARobotIsProvisionedWithATokenShownOnceAndRotated) {
  auto res = Provision(R"({"id": "ugv7", "kind": "ugv"})");
  ASSERT_EQ(res.result(), http::status::created) << res.body();
  const std::string token = Body(res)["token"];
  EXPECT_EQ(token.size(), 64u);
  auto robot = db_->FindRobot("ugv7");
  ASSERT_TRUE(robot && *robot);
  EXPECT_EQ((*robot)->kind, "ugv");
  EXPECT_EQ((*robot)->token_sha256, security::Sha256Hex(token));

  EXPECT_EQ(Provision(R"({"id": "ugv7", "kind": "ugv"})").result(),
            http::status::conflict);
  res = Provision(R"({"id": "ugv7", "rotate": true})");
  ASSERT_EQ(res.result(), http::status::ok) << res.body();
  EXPECT_EQ(Body(res)["kind"], "ugv");
  const std::string rotated = Body(res)["token"];
  EXPECT_NE(rotated, token);
  robot = db_->FindRobot("ugv7");
  EXPECT_EQ((*robot)->token_sha256, security::Sha256Hex(rotated));

  auto audit = auth_->ListAudit("", 10, 0);
  ASSERT_TRUE(audit);
  ASSERT_EQ(audit->size(), 3u);
  EXPECT_EQ((*audit)[0].action, "robot_rotate");
  EXPECT_EQ((*audit)[1].outcome, "failed");
  EXPECT_EQ((*audit)[2].action, "robot_add");
  EXPECT_EQ((*audit)[2].actor, "ada");
}

TEST_F(RobotsApiTest, BadRequestsAreRefusedByName) {
  auto code = [&](const std::string& body) {
    const auto r = Provision(body);
    return std::pair<unsigned, std::string>(r.result_int(),
                                            Body(r).value("error", ""));
  };
  using P = std::pair<unsigned, std::string>;
  EXPECT_EQ(code("[]"), P(400, "bad_request"));
  EXPECT_EQ(code(R"({"id": 5})"), P(400, "bad_request"));
  EXPECT_EQ(code(R"({"id": "no spaces", "kind": "ugv"})"),
            P(400, "bad_robot_id"));
  EXPECT_EQ(code(R"({"id": "ugv8", "kind": "tank"})"), P(400, "bad_kind"));
  EXPECT_EQ(code(R"({"id": "ugv9", "rotate": true})"), P(404, "not_found"));
  EXPECT_FALSE(*db_->FindRobot("ugv8"));
}

}  // namespace
}  // namespace canary::server
