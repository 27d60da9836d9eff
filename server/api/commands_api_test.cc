#include "server/api/commands_api.h"

#include <gtest/gtest.h>

#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>

#include "robot-link/protocol/codec.h"
#include "server/core/testing/temp_store.h"

namespace canary::server {
namespace {

namespace http = boost::beast::http;
using Json = nlohmann::json;

// The command handlers over a real database; the station's issuing is a
// function that records what it was asked, as CommandTracker would.
class CommandsApiTest : public ::testing::Test {
 protected:
  CommandsApiTest()
      : api_(CommandsApi::Deps{
            &db_.store(), &health_,
            [](const std::string& id) { return id == "ugv1" || id == "uav1"; },
            [this](const std::string& robot,
                   const robot_link::CommandArgs& args,
                   const Actor& actor) -> Result<storage::CommandRecord> {
              if (robot == "uav1") {
                return MakeError("robot_not_connected", "uav1 is away");
              }
              if (refuse_) return MakeError("storage_error", "disk on fire");
              storage::CommandRecord c;
              c.robot = robot;
              c.command = std::string(robot_link::CommandName(args));
              c.args_json = robot_link::EncodeCommandArgs(args);
              c.state = CommandState::kSent;
              c.issued_by = actor.name;
              c.created = c.updated = clock_.Now();
              auto id = db_->InsertCommand(c);
              if (!id) return Unexpected{id.error()};
              c.id = *id;
              return c;
            }}) {}

  HttpResponse Post(const std::string& robot, const std::string& body) {
    HttpRequest r{http::verb::post, "/api/robots/" + robot + "/commands", 11};
    r.body() = body;
    r.prepare_payload();
    ApiCall call;
    call.params = {robot};
    call.identity = Identity{"olga", Role::kOperator, "", "", {}};
    return api_.Post(r, call);
  }
  HttpResponse List(const std::string& query) {
    return api_.List(HttpRequest{http::verb::get, "/api/commands" + query, 11});
  }
  static Json Body(const HttpResponse& res) {
    return Json::parse(res.body(), nullptr, false);
  }

  testing::TempStore db_;
  ManualClock clock_;
  StorageHealth health_{"station.db", &clock_};
  bool refuse_ = false;
  CommandsApi api_;
};

TEST_F(CommandsApiTest, ACommandIsCheckedIssuedAndListed) {
  auto res = Post("ugv1",
                  R"({"command": "go_to_pose", "args": {"x_m": 3, "y_m": 4}})");
  ASSERT_EQ(res.result(), http::status::accepted) << res.body();
  EXPECT_EQ(Body(res)["command"]["command"], "go_to_pose");
  EXPECT_EQ(Body(res)["command"]["issued_by"], "olga");
  ASSERT_EQ(Post("ugv1", R"({"command": "stop"})").result(),
            http::status::accepted);

  auto list = Body(List("?robot=ugv1&limit=10"));
  ASSERT_EQ(list["commands"].size(), 2u);
  EXPECT_EQ(list["commands"][0]["command"], "stop");  // Newest first.
  EXPECT_EQ(Body(List("?robot=uav1"))["commands"], Json::array());
  EXPECT_EQ(List("?limit=0").result(), http::status::bad_request);
  EXPECT_EQ(List("?limit=1001").result(), http::status::bad_request);
  EXPECT_EQ(List("?robot=bad%20id").result(), http::status::bad_request);
}

// Every refusal with its own status, in the order the checks run: who,
// then what, then whether it can be sent.
TEST_F(CommandsApiTest, RefusalsAreToldApart) {
  auto code = [](const HttpResponse& r) {
    return std::pair<unsigned, std::string>(r.result_int(),
                                            Body(r).value("error", ""));
  };
  using P = std::pair<unsigned, std::string>;
  EXPECT_EQ(code(Post("ghost", "not json")), P(404, "unknown_robot"));
  EXPECT_EQ(code(Post("ugv1", "not json")), P(400, "bad_command"));
  EXPECT_EQ(code(Post("ugv1", R"({"command": 7})")), P(400, "bad_command"));
  EXPECT_EQ(code(Post("ugv1", R"({"command": "dance"})")).first, 400u);
  EXPECT_EQ(
      code(
          Post("ugv1",
               R"({"command": "go_to_pose", "args": {"x_m": 1e9, "y_m": 0}})")),
      P(400, "bad_field"));
  EXPECT_EQ(code(Post("uav1", R"({"command": "stop"})")),
            P(409, "robot_not_connected"));
  refuse_ = true;
  EXPECT_EQ(code(Post("ugv1", R"({"command": "stop"})")),
            P(503, "storage_error"));
  EXPECT_EQ(Body(List(""))["commands"], Json::array());
}

}  // namespace
}  // namespace canary::server
