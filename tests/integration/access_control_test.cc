// Access control end to end against the real station: every API endpoint
// and WebSocket, walked from the station's own route table, answers 401
// without a session and 403 to a role below its need; CSRF tokens and
// origins are checked on every state-changing request; logins are limited;
// the audit log records who did what.
#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>

#include "server/api/routes.h"
#include "tests/support/station_process.h"

namespace canary {
namespace {

using Json = nlohmann::json;
using server::Access;
using testing::As;
using testing::Credentials;
using testing::HttpCall;
using testing::HttpGet;
using testing::HttpPost;
using testing::StationProcess;
using testing::WsClient;

// The access each endpoint is meant to need. A route added to the station
// without an entry here fails the test: its access is a decision to review.
const std::map<std::string, Access>& ExpectedAccess() {
  static const std::map<std::string, Access> m = {
      {"POST /api/login", Access::kPublic},
      {"POST /api/logout", Access::kViewer},
      {"GET /api/session", Access::kViewer},
      {"POST /api/session/password", Access::kViewer},
      {"GET /api/health", Access::kViewer},
      {"GET /api/robots", Access::kViewer},
      {"POST /api/robots", Access::kAdmin},
      {"GET /api/alarms", Access::kViewer},
      // Rescue teams (viewers) take the history with them.
      {"GET /api/alarms/export", Access::kViewer},
      {"GET /api/alarms/{}", Access::kViewer},
      {"GET /api/alarms/{}/cap", Access::kViewer},
      {"GET /api/gasmaps", Access::kViewer},
      {"GET /api/gasmaps/{}", Access::kViewer},
      {"POST /api/plan", Access::kOperator},
      {"POST /api/robots/{}/goal", Access::kOperator},
      {"POST /api/robots/{}/explore", Access::kOperator},
      {"GET /api/missions", Access::kViewer},
      {"GET /api/planning/map", Access::kViewer},
      {"GET /api/map3d/voxels", Access::kViewer},
      {"GET /api/map3d/octomap.bt", Access::kViewer},
      {"GET /api/scene3d", Access::kViewer},
      {"GET /api/gasmaps3d/{}", Access::kViewer},
      {"GET /api/featuremap.ply", Access::kViewer},
      {"GET /api/featuremap.pcd", Access::kViewer},
      {"POST /api/robots/{}/relocalize", Access::kOperator},
      // Whether a sensor can be trusted is for everyone to see; recording
      // a bump test is an operator's act, and so (every POST is) is a
      // comparison, though it changes nothing.
      {"GET /api/sensors", Access::kViewer},
      {"GET /api/sensors/{}/{}", Access::kViewer},
      {"POST /api/sensors/{}/{}/bump", Access::kOperator},
      {"POST /api/sensors/{}/{}/compare", Access::kOperator},
      {"GET /api/readings/export", Access::kViewer},
      {"POST /api/alarms/{}/ack", Access::kOperator},
      {"GET /api/commands", Access::kViewer},
      {"POST /api/robots/{}/commands", Access::kOperator},
      {"GET /api/users", Access::kAdmin},
      {"POST /api/users", Access::kAdmin},
      {"POST /api/users/{}", Access::kAdmin},
      {"GET /api/audit", Access::kAdmin},
      // What the dashboard shows anyway, as files: anyone logged in.
      {"GET /api/maps/occupancy.pgm", Access::kViewer},
      {"GET /api/maps/occupancy.yaml", Access::kViewer},
      {"GET /api/robots/{}/trajectory.tum", Access::kViewer},
  };
  return m;
}

std::string MethodName(const server::ApiRoute& r) {
  return std::string(boost::beast::http::to_string(r.method));
}

// A concrete path for a route pattern.
std::string Concrete(std::string_view pattern) {
  std::string out;
  for (std::size_t i = 0; i < pattern.size(); ++i) {
    if (pattern.substr(i, 2) == "{}") {
      out += '1';
      ++i;
    } else {
      out += pattern[i];
    }
  }
  return out;
}

std::string Key(const server::ApiRoute& r) {
  return MethodName(r) + " " + std::string(r.pattern);
}

class AccessControlTest : public ::testing::Test {
 protected:
  void SetUp() override {
    station_ = std::make_unique<StationProcess>();
    station_->AddUser("vera", "viewer", "vera's password");
    station_->AddUser("otto", "operator", "otto's password");
    auto v = station_->Login("vera", "vera's password");
    auto o = station_->Login("otto", "otto's password");
    ASSERT_TRUE(v && o);
    viewer_ = *v;
    operator_ = *o;
    admin_ = *testing::DefaultCredentials(station_->port());
  }
  testing::HttpResult Call(const server::ApiRoute& r, const As& as) {
    return HttpCall(station_->port(), MethodName(r), Concrete(r.pattern), "{}",
                    as);
  }
  unsigned short port() const { return station_->port(); }

  std::unique_ptr<StationProcess> station_;
  Credentials viewer_, operator_, admin_;
};

TEST_F(AccessControlTest, TheRouteTableIsTheReviewedOne) {
  std::set<std::string> seen;
  for (const auto& r : server::ApiRoutes()) {
    const auto it = ExpectedAccess().find(Key(r));
    ASSERT_NE(it, ExpectedAccess().end())
        << Key(r) << " is new: add it to ExpectedAccess() after review";
    EXPECT_EQ(r.access, it->second) << Key(r);
    seen.insert(Key(r));
  }
  EXPECT_EQ(seen.size(), ExpectedAccess().size());
}

TEST_F(AccessControlTest, WithoutASessionEveryEndpointAnswers401) {
  for (const auto& r : server::ApiRoutes()) {
    if (r.access == Access::kPublic) continue;
    const auto res = Call(r, As::Nobody());
    EXPECT_EQ(res.status, 401) << Key(r) << ": " << res.body;
    EXPECT_NE(res.body.find("unauthenticated"), std::string::npos) << Key(r);
  }
  // Unknown paths too, so nobody can map the API before logging in.
  EXPECT_EQ(HttpGet(port(), "/api/nothing/here", As::Nobody()).status, 401);
  EXPECT_EQ(HttpGet(port(), "/api/nothing/here").status, 404);
  // A made-up or expired cookie is no session.
  Credentials forged{"canary_session=" + std::string(64, 'a'), "x"};
  EXPECT_EQ(HttpGet(port(), "/api/alarms", As::User(forged)).status, 401);
  // The dashboard feed needs a session; the robot link a token instead.
  EXPECT_THROW(WsClient(port(), "/live", "", As::Nobody()), std::exception);
  EXPECT_THROW(WsClient(port(), "/live", "", As::User(forged)), std::exception);
  EXPECT_NO_THROW(WsClient(port(), "/live"));
  for (const auto& w : server::WebSocketRoutes()) {
    if (w.access == Access::kPublic) continue;
    EXPECT_THROW(WsClient(port(), std::string(w.path), "", As::Nobody()),
                 std::exception)
        << w.path;
  }
}

TEST_F(AccessControlTest, PagesSendStrangersToTheLoginPage) {
  auto root = HttpGet(port(), "/", As::Nobody());
  EXPECT_EQ(root.status, 303);
  EXPECT_EQ(root.headers["location"], "/login.html");
  EXPECT_EQ(HttpGet(port(), "/index.html", As::Nobody()).status, 303);
  EXPECT_EQ(HttpGet(port(), "/app.js", As::Nobody()).status, 401);
  auto login = HttpGet(port(), "/login.html", As::Nobody());
  EXPECT_EQ(login.status, 200);
  EXPECT_EQ(login.headers["x-frame-options"], "DENY");
  EXPECT_NE(login.headers["content-security-policy"].find("default-src 'self'"),
            std::string::npos);
  EXPECT_EQ(HttpGet(port(), "/style.css", As::Nobody()).status, 200);
  EXPECT_EQ(HttpGet(port(), "/").status, 200);
  EXPECT_EQ(HttpGet(port(), "/app.js").status, 200);
}

TEST_F(AccessControlTest, EachRoleGetsExactlyItsEndpoints) {
  const std::vector<std::pair<server::Role, Credentials>> users = {
      {server::Role::kViewer, viewer_},
      {server::Role::kOperator, operator_},
      {server::Role::kAdmin, admin_}};
  for (const auto& [role, creds] : users) {
    for (const auto& r : server::ApiRoutes()) {
      // Logging out or in would end the session the loop uses.
      if (r.id == server::RouteId::kLogout || r.id == server::RouteId::kLogin)
        continue;
      const auto res = Call(r, As::User(creds));
      if (server::Allows(role, r.access)) {
        EXPECT_NE(res.status, 401) << Key(r) << " as " << RoleName(role);
        EXPECT_NE(res.status, 403)
            << Key(r) << " as " << RoleName(role) << ": " << res.body;
      } else {
        EXPECT_EQ(res.status, 403) << Key(r) << " as " << RoleName(role);
        EXPECT_NE(res.body.find("forbidden"), std::string::npos);
      }
    }
  }
  // The denied state-changing attempts are in the audit log.
  const Json audit =
      Json::parse(HttpGet(port(), "/api/audit?action=denied&limit=100").body);
  std::set<std::string> denied_actors;
  for (const auto& e : audit["entries"]) denied_actors.insert(e["actor"]);
  EXPECT_TRUE(denied_actors.contains("vera"));
  EXPECT_TRUE(denied_actors.contains("otto"));
  EXPECT_FALSE(denied_actors.contains(StationProcess::kAdminName));
}

TEST_F(AccessControlTest, StateChangesNeedTheCsrfTokenAndTheSameOrigin) {
  for (const auto& r : server::ApiRoutes()) {
    if (!server::IsStateChanging(r.method) || r.access == Access::kPublic)
      continue;
    As no_token = As::User(admin_);
    no_token.send_csrf = false;
    auto res = Call(r, no_token);
    EXPECT_EQ(res.status, 403) << Key(r);
    EXPECT_NE(res.body.find("csrf"), std::string::npos) << Key(r);
    As wrong = As::User({admin_.cookie, viewer_.csrf_token});
    EXPECT_EQ(Call(r, wrong).status, 403) << Key(r);
    res = HttpCall(port(), MethodName(r), Concrete(r.pattern), "{}",
                   As::User(admin_), {{"Origin", "http://evil.example"}});
    EXPECT_EQ(res.status, 403) << Key(r);
    EXPECT_NE(res.body.find("cross_origin"), std::string::npos) << Key(r);
  }
  // Logging in from another site's page is refused too.
  auto login = HttpCall(port(), "POST", "/api/login",
                        R"({"name":"vera","password":"vera's password"})",
                        As::Nobody(), {{"Origin", "http://evil.example"}});
  EXPECT_EQ(login.status, 403);
}

TEST_F(AccessControlTest, SessionCookiesAreHttpOnlyStrictAndEndOnLogout) {
  const auto res =
      HttpCall(port(), "POST", "/api/login",
               R"({"name":"vera","password":"vera's password"})", As::Nobody());
  ASSERT_EQ(res.status, 200);
  const std::string cookie = res.headers.at("set-cookie");
  EXPECT_NE(cookie.find("HttpOnly"), std::string::npos);
  EXPECT_NE(cookie.find("SameSite=Strict"), std::string::npos);
  EXPECT_NE(cookie.find("Max-Age=43200"), std::string::npos);
  EXPECT_EQ(cookie.find("Secure"), std::string::npos);  // No TLS here.
  const Json session =
      Json::parse(HttpGet(port(), "/api/session", As::User(viewer_)).body);
  EXPECT_EQ(session["user"], "vera");
  EXPECT_EQ(session["role"], "viewer");

  WsClient live(port(), "/live", "", As::User(viewer_));
  ASSERT_TRUE(live.Read(5));  // The snapshot.
  EXPECT_EQ(HttpPost(port(), "/api/logout", "{}", "", As::User(viewer_)).status,
            200);
  EXPECT_EQ(HttpGet(port(), "/api/alarms", As::User(viewer_)).status, 401);
  // Its dashboard is closed with "policy violation" within a stats tick.
  bool closed = false;
  for (int i = 0; i < 20 && !closed; ++i) {
    if (!live.Read(0.5) && !live.is_open()) closed = true;
  }
  EXPECT_TRUE(closed);
  EXPECT_EQ(live.close_code(), 1008) << live.last_error();
}

TEST_F(AccessControlTest, WrongPasswordsLockTheAccountAndAreAudited) {
  for (int i = 0; i < 5; ++i) {
    const auto r =
        HttpCall(port(), "POST", "/api/login",
                 R"({"name":"otto","password":"wrong guess"})", As::Nobody());
    EXPECT_EQ(r.status, 401);
    EXPECT_NE(r.body.find("invalid name or password"), std::string::npos);
  }
  auto locked =
      HttpCall(port(), "POST", "/api/login",
               R"({"name":"otto","password":"otto's password"})", As::Nobody());
  EXPECT_EQ(locked.status, 429);
  EXPECT_NE(locked.body.find("locked"), std::string::npos);
  EXPECT_FALSE(locked.headers["retry-after"].empty());
  // The admin sees the failures and the lock, and can lift it.
  const Json users = Json::parse(HttpGet(port(), "/api/users").body);
  bool otto_locked = false;
  for (const auto& u : users["users"])
    if (u["name"] == "otto") otto_locked = u["locked"];
  EXPECT_TRUE(otto_locked);
  const Json audit =
      Json::parse(HttpGet(port(), "/api/audit?action=login&limit=50").body);
  int failed = 0;
  for (const auto& e : audit["entries"])
    failed += e["outcome"] == "failed" && e["target"] == "otto";
  EXPECT_EQ(failed, 5);
  EXPECT_EQ(HttpPost(port(), "/api/users/otto", R"({"unlock":true})").status,
            200);
  EXPECT_TRUE(station_->Login("otto", "otto's password"));
  const Json health = Json::parse(HttpGet(port(), "/api/health").body);
  EXPECT_GE(health["login_failures"].get<int>(), 5);
}

TEST_F(AccessControlTest, AdminsManageAccountsAndNobodyKeepsLostRights) {
  EXPECT_EQ(HttpPost(port(), "/api/users",
                     R"({"name":"wes","role":"operator","password":"short"})")
                .status,
            400);
  ASSERT_EQ(HttpPost(port(), "/api/users",
                     R"({"name":"wes","role":"operator",)"
                     R"("password":"wes's password"})")
                .status,
            201);
  EXPECT_EQ(HttpPost(port(), "/api/users",
                     R"({"name":"wes","role":"viewer",)"
                     R"("password":"wes's password"})")
                .status,
            409);
  auto wes = station_->Login("wes", "wes's password");
  ASSERT_TRUE(wes);
  WsClient live(port(), "/live", "", As::User(*wes));
  ASSERT_TRUE(live.Read(5));
  // Disabled: the session ends at once and the dashboard is closed.
  ASSERT_EQ(HttpPost(port(), "/api/users/wes", R"({"disabled":true})").status,
            200);
  EXPECT_EQ(HttpGet(port(), "/api/robots", As::User(*wes)).status, 401);
  bool closed = false;
  for (int i = 0; i < 20 && !closed; ++i) {
    if (!live.Read(0.5) && !live.is_open()) closed = true;
  }
  EXPECT_TRUE(closed);
  EXPECT_FALSE(station_->Login("wes", "wes's password"));
  // The last admin cannot lock everybody out.
  const auto last =
      HttpPost(port(), std::string("/api/users/") + StationProcess::kAdminName,
               R"({"role":"viewer"})");
  EXPECT_EQ(last.status, 409);
  EXPECT_NE(last.body.find("last_admin"), std::string::npos);
}

TEST_F(AccessControlTest, OperatorsAcknowledgeAlarmsOnceAndTheAuditSaysWho) {
  WsClient robot(port(), "/robot");
  const Json hello = {{"v", 1},
                      {"type", "hello"},
                      {"robot", "ugv1"},
                      {"seq", 0},
                      {"stamp", 1797052180.0},
                      {"data",
                       {{"kind", "ugv"},
                        {"boot_id", "b1"},
                        {"token", station_->Provision("ugv1")}}}};
  robot.SendText(hello.dump());
  const Json warning = {{"v", 1},
                        {"type", "warning"},
                        {"robot", "ugv1"},
                        {"seq", 1},
                        {"stamp", 1797052181.0},
                        {"data",
                         {{"sensor_id", "gas-CO"},
                          {"gas", "CO"},
                          {"value", 80.0},
                          {"unit", "ppm"},
                          {"level", "A2"},
                          {"threshold", 70.0},
                          {"x_m", 3.0},
                          {"y_m", 4.0}}}};
  robot.SendText(warning.dump());
  int64_t id = 0;
  for (int i = 0; i < 50 && id == 0; ++i) {
    const Json alarms = Json::parse(HttpGet(port(), "/api/alarms").body);
    if (!alarms["alarms"].empty()) id = alarms["alarms"][0]["id"];
    if (id == 0) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_NE(id, 0);
  const std::string ack = "/api/alarms/" + std::to_string(id) + "/ack";
  WsClient live(port(), "/live", "", As::User(viewer_));
  EXPECT_EQ(HttpPost(port(), ack, "{}", "", As::User(viewer_)).status, 403);
  const auto first = HttpPost(port(), ack, "{}", "", As::User(operator_));
  ASSERT_EQ(first.status, 200) << first.body;
  EXPECT_EQ(Json::parse(first.body)["alarm"]["acked_by"], "otto");
  EXPECT_EQ(HttpPost(port(), ack, "{}", "", As::User(admin_)).status, 409);
  EXPECT_EQ(
      HttpPost(port(), "/api/alarms/99999/ack", "{}", "", As::User(operator_))
          .status,
      404);
  // Every dashboard hears of it, and the history keeps who.
  bool heard = false;
  for (int i = 0; i < 20 && !heard; ++i) {
    const auto frame = live.Read(0.5);
    heard = frame && frame->find("\"alarm_ack\"") != std::string::npos &&
            frame->find("otto") != std::string::npos;
  }
  EXPECT_TRUE(heard);
  const Json history = Json::parse(HttpGet(port(), "/api/alarms").body);
  EXPECT_EQ(history["alarms"][0]["acked_by"], "otto");
  const Json audit =
      Json::parse(HttpGet(port(), "/api/audit?action=alarm_ack").body);
  // Newest first: the unknown alarm, the late second acknowledgement, the
  // acknowledgement.
  ASSERT_EQ(audit["total"], 3);
  EXPECT_EQ(audit["entries"][2]["actor"], "otto");
  EXPECT_EQ(audit["entries"][2]["outcome"], "ok");
  EXPECT_EQ(audit["entries"][1]["actor"], StationProcess::kAdminName);
  EXPECT_EQ(audit["entries"][1]["outcome"], "failed");
  EXPECT_EQ(audit["entries"][0]["target"], "99999");
}

}  // namespace
}  // namespace canary
