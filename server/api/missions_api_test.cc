#include "server/api/missions_api.h"

#include <gtest/gtest.h>

#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>

#include "server/api/routes.h"
#include "server/core/testing/mission_harness.h"

namespace canary::server {
namespace {

namespace http = boost::beast::http;
using Json = nlohmann::json;

// The mission handlers over real mission control (a real planning worker
// on a mapped hall), called as the router calls them.
class MissionsApiTest : public ::testing::Test {
 protected:
  void SetUp() override { Make(GasSensorOptions{}); }
  void Make(GasSensorOptions sensor_options) {
    sensors_.emplace(sensor_options);
    api_.emplace(MissionsApi::Deps{
        &*h_.missions, &options_, &*sensors_, &h_.clock,
        [this](const std::string& id) -> std::optional<MissionRobot> {
          if (id != "ugv1") return std::nullopt;
          return h_.robot;
        },
        [](const GasAvoidanceRequest& r) -> Result<mapping::GasAvoidance> {
          return MakeError("bad_field", "no gas map for '" + r.gas + "'");
        }});
  }
  // The answer to POST 'target' with 'body', when it comes.
  HttpResponse Post(RouteId route, const std::string& target,
                    const std::string& body,
                    std::vector<std::string> params = {}) {
    HttpRequest r{http::verb::post, target, 11};
    r.body() = body;
    r.prepare_payload();
    ApiCall call;
    for (const auto& route_entry : ApiRoutes()) {
      if (route_entry.id == route) call.route = &route_entry;
    }
    call.params = std::move(params);
    call.identity = Identity{"olga", Role::kOperator, "", "", {}};
    std::optional<HttpResponse> answer;
    api_->Handle(r, call, [&](HttpResponse res) { answer = std::move(res); });
    EXPECT_TRUE(h_.RunUntil([&] { return answer.has_value(); }));
    return answer.value_or(HttpResponse{});
  }
  HttpResponse Goal(const std::string& body) {
    return Post(RouteId::kRobotGoal, "/api/robots/ugv1/goal", body, {"ugv1"});
  }
  HttpResponse Explore(const std::string& body,
                       const std::string& robot = "ugv1") {
    return Post(RouteId::kRobotExplore, "/api/robots/" + robot + "/explore",
                body, {robot});
  }
  static std::pair<unsigned, std::string> Code(const HttpResponse& r) {
    const Json j = Json::parse(r.body(), nullptr, false);
    return {r.result_int(), j.is_object() ? j.value("error", "") : ""};
  }

  testing::MissionHarness h_;
  MissionOptions options_;
  std::optional<GasSensors> sensors_;
  std::optional<MissionsApi> api_;
};

using P = std::pair<unsigned, std::string>;

TEST_F(MissionsApiTest, RequestsAreCheckedBeforeAnythingMoves) {
  EXPECT_EQ(Code(Goal("[1, 2]")), P(400, "bad_json"));
  EXPECT_EQ(Code(Post(RouteId::kPlan, "/api/plan",
                      R"({"goal": {"x_m": 1, "y_m": 1}})")),
            P(400, "bad_field"));
  EXPECT_EQ(Code(Explore(R"({"confirm": true})", "ghost")),
            P(404, "unknown_robot"));
  EXPECT_EQ(Code(Explore("{}")), P(400, "confirm_required"));
  EXPECT_EQ(Code(Explore(R"({"confirm": "yes"})")), P(400, "bad_field"));
  EXPECT_EQ(
      Code(Explore(
          R"({"confirm": true, "bounds": {"min_x_m": 5, "min_y_m": 0, "max_x_m": 1, "max_y_m": 4}})")),
      P(400, "bad_field"));
  EXPECT_EQ(Code(Goal(R"({"x_m": 1e7, "y_m": 0})")), P(400, "bad_field"));
  EXPECT_EQ(Code(Goal(R"({"x_m": 3, "y_m": 2, "planner": "teleport"})")),
            P(400, "bad_field"));
  EXPECT_EQ(
      Code(Goal(
          R"({"x_m": 3, "y_m": 2, "avoid_gas": {"gas": "CH4", "above": 1}})")),
      P(400, "bad_field"));  // No gas map of CH4.
  EXPECT_EQ(Code(Goal(R"({"plan_id": 1})")), P(400, "confirm_required"));
  EXPECT_EQ(Code(Goal(R"({"plan_id": 1, "confirm": true})")),
            P(404, "unknown_plan"));
  h_.robot.connected = false;
  EXPECT_EQ(Code(Explore(R"({"confirm": true})")),
            P(409, "robot_not_connected"));
  h_.robot.pose.reset();
  EXPECT_EQ(Code(Goal(R"({"x_m": 3, "y_m": 2})")), P(409, "no_position"));
  EXPECT_EQ(h_.missions->counters().plans_failed, 13u);
  EXPECT_TRUE(h_.commands.empty());
}

// A preview, then its confirmation: the robot drives the plan it was shown.
TEST_F(MissionsApiTest, APlanIsPreviewedThenDispatchedByItsId) {
  h_.MapTheHall();
  auto res = Post(RouteId::kPlan, "/api/plan",
                  R"({"robot": "ugv1", "goal": {"x_m": 8, "y_m": 4.5},
                      "planner": "grid"})");
  ASSERT_EQ(res.result(), http::status::ok) << res.body();
  const Json plan = Json::parse(res.body())["plan"];
  EXPECT_EQ(plan["robot"], "ugv1");
  EXPECT_GE(plan["path"].size(), 2u);
  EXPECT_EQ(plan["expires_in_s"], options_.plan_lifetime_s);
  EXPECT_TRUE(h_.commands.empty());

  res = Goal(R"({"plan_id": )" + std::to_string(plan["id"].get<int64_t>()) +
             R"(, "confirm": true})");
  ASSERT_EQ(res.result(), http::status::accepted) << res.body();
  EXPECT_EQ(Json::parse(res.body())["mission"]["state"], "driving");
  ASSERT_EQ(h_.commands.size(), 1u);
  EXPECT_EQ(h_.commands[0].actor, "olga (mission)");  // On her behalf.

  const auto list =
      api_->List(HttpRequest{http::verb::get, "/api/missions", 11});
  const Json missions = Json::parse(list.body())["missions"];
  ASSERT_EQ(missions.size(), 1u);
  EXPECT_EQ(missions[0]["mode"], "goal");
}

// With the station set to refuse, a robot whose gas sensor is flagged
// may be shown a route but not sent along it.
TEST_F(MissionsApiTest, AFlaggedSensorKeepsTheRobotInWhenSetSo) {
  GasSensorOptions refuse;
  refuse.refuse_mission_when_flagged = true;
  Make(refuse);
  ASSERT_TRUE(sensors_->Accept("ugv1", {"mox", "CH4", 0.1, "%vol", "mox"},
                               ToUnixSeconds(h_.clock.Now())));
  h_.MapTheHall();
  EXPECT_EQ(
      Code(Goal(
          R"({"x_m": 8, "y_m": 4.5, "planner": "grid", "confirm": true})")),
      P(409, "sensor_not_ready"));
  EXPECT_EQ(Code(Explore(R"({"confirm": true})")), P(409, "sensor_not_ready"));
  const auto preview = Goal(R"({"x_m": 8, "y_m": 4.5, "planner": "grid"})");
  EXPECT_EQ(preview.result(), http::status::ok) << preview.body();
  EXPECT_TRUE(h_.commands.empty());
}

}  // namespace
}  // namespace canary::server
