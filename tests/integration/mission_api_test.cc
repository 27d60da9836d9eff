// Mission control's API against bad input: every malformed request gets a
// clear error and a count, nothing moves, and the station keeps planning.
// Runs in both trees (under the sanitizers too).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "tests/support/idle_robot_suite.h"

namespace canary::testing {
namespace {

using Json = nlohmann::json;

class MissionApiTest : public IdleRobotSuite<MissionApiTest> {
 protected:
  static void SetUpTestSuite() { StartSuite({}, "1", "5"); }
};

TEST_F(MissionApiTest, BadRequestsGetClearErrorsAndNothingMoves) {
  ASSERT_EQ(HttpGet(port(), "/api/planning/map").status, 200)
      << station_->log();
  struct Case {
    std::string target, body;
    int status;
    std::string error;
  };
  const std::vector<Case> cases = {
      {"/api/plan", "{not json", 400, "bad_json"},
      {"/api/plan", "[1,2]", 400, "bad_json"},
      {"/api/plan", R"({"goal":{"x_m":1,"y_m":2}})", 400, "bad_field"},
      {"/api/plan", R"({"robot":7,"goal":{"x_m":1,"y_m":2}})", 400,
       "bad_field"},
      {"/api/plan", R"({"robot":"ugv9","goal":{"x_m":1,"y_m":2}})", 404,
       "unknown_robot"},
      {"/api/plan", R"({"robot":"ugv1"})", 400, "bad_field"},
      {"/api/plan", R"({"robot":"ugv1","goal":{"x_m":"far","y_m":2}})", 400,
       "bad_field"},
      {"/api/plan", R"({"robot":"ugv1","goal":{"x_m":1e300,"y_m":2}})", 400,
       "bad_field"},
      {"/api/plan", R"({"robot":"ugv1","goal":[1,2]})", 400, "bad_field"},
      {"/api/plan",
       R"({"robot":"ugv1","goal":{"x_m":-2,"y_m":10},"start":{"x_m":1}})", 400,
       "bad_field"},
      {"/api/plan",
       R"({"robot":"ugv1","goal":{"x_m":-2,"y_m":10},"planner":"rrt"})", 400,
       "bad_field"},
      {"/api/plan",
       R"({"robot":"ugv1","goal":{"x_m":-2,"y_m":10},"planner":3})", 400,
       "bad_field"},
      {"/api/plan",
       R"({"robot":"ugv1","goal":{"x_m":-2,"y_m":10},"avoid_gas":{"gas":"XE"}})",
       400, "bad_field"},
      {"/api/plan",
       R"({"robot":"ugv1","goal":{"x_m":-2,"y_m":10},)"
       R"("avoid_gas":{"gas":"NOPE","above":5}})",
       400, "bad_field"},
      {"/api/plan",
       R"({"robot":"ugv1","goal":{"x_m":-2,"y_m":10},)"
       R"("avoid_gas":{"gas":"CH4","above":1,"sigmas":99}})",
       400, "bad_field"},
      {"/api/plan",
       R"({"robot":"ugv1","goal":{"x_m":-2,"y_m":10},)"
       R"("avoid_gas":{"gas":"CH4","above":-1}})",
       400, "bad_field"},
      // Deep in the rock: not a place a robot can be.
      {"/api/plan", R"({"robot":"ugv1","goal":{"x_m":9,"y_m":9}})", 422,
       "goal_blocked"},
      {"/api/robots/ugv1/goal", R"({"plan_id":"one","confirm":true})", 400,
       "bad_field"},
      {"/api/robots/ugv1/goal", R"({"plan_id":12345})", 400,
       "confirm_required"},
      {"/api/robots/ugv1/goal", R"({"plan_id":12345,"confirm":true})", 404,
       "unknown_plan"},
      {"/api/robots/ugv1/goal", R"({"x_m":-2,"y_m":10,"confirm":"yes"})", 400,
       "bad_field"},
      {"/api/robots/ugv1/goal", R"({"y_m":10})", 400, "bad_field"},
      {"/api/robots/ugv9/goal", R"({"x_m":-2,"y_m":10})", 404, "unknown_robot"},
      {"/api/robots/ugv1/explore", "{}", 400, "confirm_required"},
      {"/api/robots/ugv1/explore",
       R"({"confirm":true,"bounds":{"min_x_m":5,"min_y_m":0,"max_x_m":1,"max_y_m":3}})",
       400, "bad_field"},
      {"/api/robots/ugv1/explore",
       R"({"confirm":true,"bounds":{"min_x_m":0,"min_y_m":0,"max_x_m":"x","max_y_m":3}})",
       400, "bad_field"},
  };
  for (const auto& c : cases) {
    const HttpResult r = HttpPost(port(), c.target, c.body);
    EXPECT_EQ(r.status, c.status)
        << c.target << " " << c.body << ": " << r.body;
    const Json j = Json::parse(r.body, nullptr, false);
    ASSERT_TRUE(j.is_object()) << r.body;
    EXPECT_EQ(j["error"], c.error) << c.target << " " << c.body;
    EXPECT_FALSE(j.value("message", "").empty()) << c.body;
  }
  // Nothing was sent to the robot, and no mission started.
  const Json commands = Json::parse(HttpGet(port(), "/api/commands").body);
  EXPECT_TRUE(commands["commands"].empty()) << commands.dump();
  const Json missions = Json::parse(HttpGet(port(), "/api/missions").body);
  EXPECT_TRUE(missions["missions"].empty()) << missions.dump();
  const Json health = Json::parse(HttpGet(port(), "/api/health").body);
  EXPECT_EQ(health["missions"]["plans_failed"].get<std::size_t>(),
            cases.size());
  // The station still plans: a preview to the yard, then the same plan
  // twice is one dispatch at most (the first one uses it up).
  const HttpResult ok = HttpPost(
      port(), "/api/plan", R"({"robot":"ugv1","goal":{"x_m":-2,"y_m":10}})");
  ASSERT_EQ(ok.status, 200) << ok.body;
  const Json plan = Json::parse(ok.body)["plan"];
  EXPECT_GT(plan["length_m"].get<double>(), 5);
  const std::string confirm = R"({"plan_id":)" +
                              std::to_string(plan["id"].get<int64_t>()) +
                              R"(,"confirm":true})";
  EXPECT_EQ(HttpPost(port(), "/api/robots/ugv1/goal", confirm).status, 202);
  EXPECT_EQ(HttpPost(port(), "/api/robots/ugv1/goal", confirm).status, 404);
  // The operator's Stop ends the mission.
  EXPECT_EQ(
      HttpPost(port(), "/api/robots/ugv1/commands", R"({"command":"stop"})")
          .status,
      202);
  const Json after = Json::parse(HttpGet(port(), "/api/missions").body);
  ASSERT_EQ(after["missions"].size(), 1u);
  EXPECT_EQ(after["missions"][0]["state"], "stopped");
  EXPECT_NE(after["missions"][0]["message"].get<std::string>().find("stop"),
            std::string::npos);
}

}  // namespace
}  // namespace canary::testing
