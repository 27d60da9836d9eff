// Bad input against the real station: every malformed robot message gets an
// error frame and a counter, the link lives on, and the station keeps serving.
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/station_process.h"

namespace canary {
namespace {

using Json = nlohmann::json;
using testing::Health;
using testing::HttpGet;
using testing::StationProcess;
using testing::WsClient;

Json Msg(const std::string& type, uint64_t seq, Json data) {
  return {{"v", 1},     {"type", type},          {"robot", "ugv9"},
          {"seq", seq}, {"stamp", 1797052180.0}, {"data", std::move(data)}};
}

Json Hello(StationProcess& station) {
  return Msg("hello", 0,
             {{"kind", "ugv"},
              {"boot_id", "test-boot"},
              {"token", station.Provision("ugv9")}});
}

// Robot ugv9 says hello and stands at (3, 4): seq 0 and 1.
void SayHelloAt34(StationProcess& station, WsClient& ws) {
  ws.SendText(Hello(station).dump());
  ASSERT_TRUE(ws.Read(5).has_value());
  ws.SendText(
      Msg("odometry", 1, {{"x_m", 3}, {"y_m", 4}, {"yaw_rad", 0}}).dump());
}

Json ExpectError(WsClient& ws, const std::string& code) {
  // Acknowledgements may come in between; the next other frame must be it.
  while (true) {
    auto frame = ws.Read(5);
    EXPECT_TRUE(frame.has_value()) << "no reply, expected " << code;
    if (!frame) return {};
    const Json j = Json::parse(*frame);
    if (j["type"] == "ack" || j["type"] == "time_sync") continue;
    EXPECT_EQ(j["type"], "error") << *frame;
    EXPECT_EQ(j["code"], code) << *frame;
    EXPECT_FALSE(j["message"].get<std::string>().empty());
    return j;
  }
}

Json Scan(int beams, double value) {
  return {{"sensor_id", "laser0"},
          {"angle_min_rad", -1.5707963},
          {"angle_max_rad", 1.5707963},
          {"angle_increment_rad", 3.1415926 / (beams - 1)},
          {"range_min_m", 0.1},
          {"range_max_m", 30.0},
          {"ranges_m",
           Json(std::vector<double>(static_cast<std::size_t>(beams), value))}};
}

TEST(StationRobustnessTest, MalformedMessagesGetErrorFramesAndTheLinkLivesOn) {
  StationProcess station;
  WsClient ws(station.port(), "/robot");

  // Before hello, even a valid message is refused.
  ws.SendText(Msg("heading", 1, {{"yaw_rad", 0.1}}).dump());
  ExpectError(ws, "hello_required");

  ws.SendText(Hello(station).dump());
  auto welcome = ws.Read(5);
  ASSERT_TRUE(welcome.has_value());
  EXPECT_EQ(Json::parse(*welcome)["type"], "welcome");

  ws.SendText("{this is not json");
  ExpectError(ws, "bad_json");
  ws.SendText(
      R"({"v":1,"type":"odometry","robot":"ugv9","seq":2,"stamp":1797052180,"data":{"x_m":NaN,"y_m":0,"yaw_rad":0}})");
  // NaN is not JSON, but the field that carried it is named (§ 2).
  EXPECT_NE(ExpectError(ws, "bad_field")["message"].get<std::string>().find(
                "data.x_m"),
            std::string::npos);
  ws.SendText(
      Msg("odometry", 3, {{"x_m", "ten"}, {"y_m", 0}, {"yaw_rad", 0}}).dump());
  ExpectError(ws, "bad_field");
  ws.SendText(
      Msg("odometry", 4, {{"x_m", 1e300}, {"y_m", 0}, {"yaw_rad", 0}}).dump());
  ExpectError(ws, "bad_field");
  ws.SendText(Msg("laser_scan", 5, Scan(181, -1.0)).dump());
  ExpectError(ws, "bad_field");  // Negative ranges.
  ws.SendText(Msg("laser_scan", 6, Scan(20000, 1.0)).dump());
  ExpectError(ws, "bad_field");  // Too many beams.
  ws.SendText(
      Msg("gas", 7,
          {{"sensor_id", "g"}, {"gas", "H2S"}, {"value", -3}, {"unit", "ppm"}})
          .dump());
  ExpectError(ws, "bad_field");
  ws.SendText(Msg("teleport", 8, Json::object()).dump());
  ExpectError(ws, "unknown_type");
  Json wrong_robot = Msg("heading", 9, {{"yaw_rad", 0.1}});
  wrong_robot["robot"] = "ugv8";
  ws.SendText(wrong_robot.dump());
  ExpectError(ws, "robot_mismatch");
  ws.SendBinary(std::string(100, '\x01'));
  ExpectError(ws, "bad_binary");  // Not a CNRY frame.
  ws.SendText(std::string(300 * 1024, ' '));
  ExpectError(ws, "too_large");

  // The link still works: a valid message is accepted (no error for seq 10);
  // a resend of seq 10 is dropped quietly as a duplicate (no error either),
  // so the next error is for seq 11.
  ws.SendText(
      Msg("odometry", 10, {{"x_m", 1}, {"y_m", 2}, {"yaw_rad", 0}}).dump());
  ws.SendText(
      Msg("odometry", 10, {{"x_m", 1}, {"y_m", 2}, {"yaw_rad", 0}}).dump());
  ws.SendText(Msg("teleport", 11, Json::object()).dump());
  EXPECT_EQ(ExpectError(ws, "unknown_type")["seq"], 11);
  // A refused message with a whole envelope is decided and acknowledged;
  // one of an unknown type is not (§ 3.7): the ack covers 12, never 11 alone.
  ws.SendText(Msg("heading", 12, {{"yaw_rad", "north"}}).dump());
  EXPECT_EQ(ExpectError(ws, "bad_field")["seq"], 12);
  std::vector<uint64_t> acks;
  for (int i = 0; i < 20 && (acks.empty() || acks.back() < 12); ++i) {
    if (auto frame = ws.Read(2)) {
      const Json j = Json::parse(*frame);
      if (j["type"] == "ack") acks.push_back(j["seq"].get<uint64_t>());
    }
  }
  ASSERT_FALSE(acks.empty());
  EXPECT_EQ(acks.back(), 12u);
  for (uint64_t a : acks) EXPECT_NE(a, 11u);

  const Json health = Json::parse(HttpGet(station.port(), "/api/health").body);
  EXPECT_EQ(health["status"], "ok");
  EXPECT_EQ(health["messages_rejected"], 14) << health.dump();
  EXPECT_EQ(health["rejected_by_code"]["bad_field"], 7);
  EXPECT_EQ(health["rejected_by_code"]["bad_json"], 1);
  EXPECT_EQ(health["robots_connected"], 1);
  const Json robots = Json::parse(HttpGet(station.port(), "/api/robots").body);
  ASSERT_EQ(robots["robots"].size(), 1u);
  const Json& robot = robots["robots"][0];
  EXPECT_DOUBLE_EQ(robot["pose"]["x_m"].get<double>(), 1.0);
  // The robot's own counters: everything after its hello (the message sent
  // before it could not be attributed).
  EXPECT_EQ(robot["messages_rejected"], 13) << robot.dump();
  EXPECT_EQ(robot["rejected_by_code"]["bad_json"], 1);
  EXPECT_EQ(robot["rejected_by_code"]["unknown_type"], 2);
  EXPECT_EQ(robot["duplicates"], 1);
  EXPECT_EQ(robot["messages_accepted"], 1);
}

TEST(StationRobustnessTest, OversizedFrameClosesOnlyThatLink) {
  StationProcess station;
  WsClient bad(station.port(), "/robot");
  // Over the 64 KiB a link may send before its hello (small enough for the
  // socket buffers, so the write completes before the station hangs up).
  // Refused with 1009, "message too big" (or, if the station hung up before
  // the frame was out, its log says so).
  if (!bad.SendExpectingTooBig(std::string(200 << 10, 'x'))) {
    EXPECT_NE(station.log().find("message over 65536 bytes"), std::string::npos)
        << "close code " << bad.close_code().value_or(0) << "; "
        << station.log();
  }
  WsClient good(station.port(), "/robot");
  good.SendText(Hello(station).dump());
  ASSERT_TRUE(good.Read(5).has_value());
  EXPECT_EQ(HttpGet(station.port(), "/api/health").status, 200);
}

TEST(StationRobustnessTest, ANewConnectionReplacesTheOldOneForTheSameRobot) {
  StationProcess station;
  WsClient first(station.port(), "/robot");
  first.SendText(Hello(station).dump());
  ASSERT_TRUE(first.Read(5).has_value());
  WsClient second(station.port(), "/robot");
  second.SendText(Hello(station).dump());
  ASSERT_TRUE(second.Read(5).has_value());
  while (first.Read(5)) {  // Its time_sync may still come first.
  }
  EXPECT_EQ(first.close_code(), 1008);  // Policy: replaced.
  const Json health = Json::parse(HttpGet(station.port(), "/api/health").body);
  EXPECT_EQ(health["robots_connected"], 1);
}

TEST(StationRobustnessTest, ImplausibleAndUnboundedRobotInputIsRefused) {
  StationProcess station;
  WsClient ws(station.port(), "/robot");
  ws.SendText(Hello(station).dump());
  ASSERT_TRUE(ws.Read(5).has_value());
  // 10 km in 0.1 s: corrupt odometry must not smear the map.
  Json a = Msg("odometry", 1, {{"x_m", 0}, {"y_m", 0}, {"yaw_rad", 0}});
  Json b = Msg("odometry", 2, {{"x_m", 10000}, {"y_m", 0}, {"yaw_rad", 0}});
  b["stamp"] = 1797052180.1;
  ws.SendText(a.dump());
  ws.SendText(b.dump());
  EXPECT_EQ(ExpectError(ws, "implausible_motion")["seq"], 2);
  // At most 16 gases per robot.
  for (int i = 0; i < 17; ++i) {
    ws.SendText(Msg("gas", 10 + i,
                    {{"sensor_id", "g"},
                     {"gas", "GAS" + std::to_string(i)},
                     {"value", 1},
                     {"unit", "ppm"}})
                    .dump());
  }
  EXPECT_EQ(ExpectError(ws, "too_many_gases")["seq"], 26);
}

TEST(StationRobustnessTest, AFlappingSensorRaisesOneAlarmNotAStorm) {
  StationProcess station;
  WsClient ws(station.port(), "/robot");
  ws.SendText(Hello(station).dump());
  ASSERT_TRUE(ws.Read(5).has_value());
  ws.SendText(
      Msg("odometry", 1, {{"x_m", 3}, {"y_m", 4}, {"yaw_rad", 0}}).dump());
  // H2S hovering around A1 (10 ppm) with more noise than the hysteresis,
  // twice a second for 10 s.
  for (int i = 0; i < 20; ++i) {
    Json m = Msg("gas", 2 + i,
                 {{"sensor_id", "h2s"},
                  {"gas", "H2S"},
                  {"value", i % 2 ? 8.0 : 12.0},
                  {"unit", "ppm"}});
    m["stamp"] = 1797052180.0 + 0.5 * i;
    ws.SendText(m.dump());
  }
  // A methane reading in %LEL (catalytic sensors): 30 %LEL is 1.5 %vol, A2.
  Json lel = Msg("gas", 40,
                 {{"sensor_id", "lel"},
                  {"gas", "CH4"},
                  {"value", 30.0},
                  {"unit", "%LEL"}});
  ws.SendText(lel.dump());
  ws.SendText(Msg("heading", 41, {{"yaw_rad", 0}}).dump());
  ws.SendText(Msg("teleport", 42, Json::object()).dump());  // Marks the end.
  ExpectError(ws, "unknown_type");
  const Json alarms = Json::parse(HttpGet(station.port(), "/api/alarms").body);
  ASSERT_EQ(alarms["total"], 2) << alarms.dump();
  const Json& ch4 = alarms["alarms"][0];  // Newest first.
  EXPECT_EQ(ch4["gas"], "CH4");
  EXPECT_EQ(ch4["level"], "A2");
  EXPECT_EQ(ch4["unit"], "%LEL");
  EXPECT_DOUBLE_EQ(ch4["threshold"].get<double>(), 30.0);
  const Json& h2s = alarms["alarms"][1];
  EXPECT_EQ(h2s["gas"], "H2S");
  EXPECT_EQ(h2s["level"], "A1");
  EXPECT_DOUBLE_EQ(h2s["x_m"].get<double>(), 3.0);
  // One alarm, still open: the value flapped faster than the 5 s an alarm
  // waits before it clears.
  EXPECT_EQ(h2s["state"], "active") << h2s.dump();
  EXPECT_DOUBLE_EQ(h2s["peak_value"].get<double>(), 12.0);

  // Every alarm has its MGRS grid reference (1 m: two letters of square and
  // five digits each way after the zone), and the history filters.
  for (const Json& a : alarms["alarms"]) {
    const std::string mgrs = a["mgrs"].get<std::string>();
    EXPECT_GE(mgrs.size(), 15u) << a.dump();
  }
  auto get = [&](const std::string& query) {
    return HttpGet(station.port(), "/api/alarms?" + query);
  };
  const Json only_ch4 = Json::parse(get("gas=CH4").body);
  EXPECT_EQ(only_ch4["total"], 1) << only_ch4.dump();
  EXPECT_EQ(only_ch4["alarms"][0]["gas"], "CH4");
  EXPECT_EQ(Json::parse(get("level=A1&robot=ugv9").body)["total"], 1);
  EXPECT_EQ(Json::parse(get("state=acknowledged").body)["total"], 0);
  // Both were read where the robot stood, (3, 4).
  EXPECT_EQ(Json::parse(get("bbox=2.5,3.5,3.5,4.5").body)["total"], 2);
  EXPECT_EQ(Json::parse(get("bbox=3.5,3.5,9,9").body)["total"], 0);
  EXPECT_EQ(Json::parse(get("from=2099-01-01T00:00:00Z").body)["total"], 0);
  // A malformed or unknown filter is refused, named and counted.
  const auto typo = get("lvl=A1");
  EXPECT_EQ(typo.status, 400);
  EXPECT_EQ(Json::parse(typo.body)["error"], "unknown_parameter") << typo.body;
  const auto bad_box = get("bbox=1,2,x,4");
  EXPECT_EQ(bad_box.status, 400);
  EXPECT_NE(bad_box.body.find("bbox"), std::string::npos) << bad_box.body;
  const Json after = Json::parse(HttpGet(station.port(), "/api/health").body);
  EXPECT_EQ(after["api_bad_parameters"], 2) << after.dump();
}

// An alarm's life through the real station: H2S raised at A1, escalated to
// A2 with its peak, latched after the gas went, cleared by the
// acknowledgement; CH4 at A1 clears by itself. Every step is in the
// alarm's history.
TEST(StationRobustnessTest, AnAlarmLivesFromRaiseToClear) {
  StationProcess station;
  WsClient ws(station.port(), "/robot");
  ASSERT_NO_FATAL_FAILURE(SayHelloAt34(station, ws));
  const double t0 = 1797052180.0;
  uint64_t seq = 2;
  auto gas = [&](const char* g, double value, const char* unit, double t) {
    Json m = Msg("gas", seq++,
                 {{"sensor_id", std::string("s-") + g},
                  {"gas", g},
                  {"value", value},
                  {"unit", unit}});
    m["stamp"] = t;
    ws.SendText(m.dump());
  };
  gas("H2S", 12, "ppm", t0);      // A1.
  gas("H2S", 25, "ppm", t0 + 1);  // A2.
  gas("H2S", 30, "ppm", t0 + 2);  // A new peak.
  gas("CH4", 1.1, "%vol", t0 + 2);
  for (int i = 3; i <= 12; ++i) {
    gas("H2S", 1, "ppm", t0 + i);
    gas("CH4", 0.2, "%vol", t0 + i);
  }
  ws.SendText(Msg("teleport", seq++, Json::object()).dump());  // The end.
  ExpectError(ws, "unknown_type");

  const Json list = Json::parse(HttpGet(station.port(), "/api/alarms").body);
  ASSERT_EQ(list["total"], 2) << list.dump();
  const Json ch4 = list["alarms"][0];
  const Json h2s = list["alarms"][1];
  EXPECT_EQ(ch4["gas"], "CH4");
  EXPECT_EQ(ch4["state"], "cleared");  // A1: by itself, 5 s after.
  EXPECT_EQ(h2s["level"], "A2");
  EXPECT_EQ(h2s["state"], "active");  // Latched: waits for an operator.
  EXPECT_DOUBLE_EQ(h2s["value"].get<double>(), 12);  // The raising reading.
  EXPECT_DOUBLE_EQ(h2s["peak_value"].get<double>(), 30);
  EXPECT_DOUBLE_EQ(h2s["threshold"].get<double>(), 20);
  EXPECT_EQ(
      Json::parse(
          HttpGet(station.port(), "/api/alarms?state=active").body)["total"],
      1);

  const std::string id = std::to_string(h2s["id"].get<int64_t>());
  const auto acked =
      testing::HttpPost(station.port(), "/api/alarms/" + id + "/ack", "{}");
  ASSERT_EQ(acked.status, 200) << acked.body;
  EXPECT_EQ(Json::parse(acked.body)["alarm"]["state"], "cleared");
  const Json one =
      Json::parse(HttpGet(station.port(), "/api/alarms/" + id).body)["alarm"];
  std::vector<std::string> steps;
  for (const Json& e : one["history"]) steps.push_back(e["type"]);
  EXPECT_EQ(steps, (std::vector<std::string>{"raised", "escalated",
                                             "acknowledged", "cleared"}))
      << one.dump();
  EXPECT_EQ(one["history"][2]["user"], StationProcess::kAdminName);
  EXPECT_EQ(HttpGet(station.port(), "/api/alarms/424242").status, 404);
  const Json health = Json::parse(HttpGet(station.port(), "/api/health").body);
  EXPECT_EQ(health["alarms_cleared"], 2) << health.dump();
}

// A robot's own warning lives by its sensor's readings as the station's
// alarms do: its peak follows them, an A1 clears by itself once the gas has
// gone, an A2 waits for the operator too; one whose sensor sends nothing
// is the operator's to clear.
TEST(StationRobustnessTest, ARobotsOwnWarningLivesByItsSensor) {
  StationProcess station;
  WsClient ws(station.port(), "/robot");
  ASSERT_NO_FATAL_FAILURE(SayHelloAt34(station, ws));
  const double t0 = 1797052180.0;
  uint64_t seq = 2;
  auto send = [&](const char* type, Json data, double t) {
    Json m = Msg(type, seq++, std::move(data));
    m["stamp"] = t;
    ws.SendText(m.dump());
  };
  auto warning = [&](const char* sensor, const char* gas, double value,
                     const char* level, double threshold, double t) {
    send("warning",
         {{"sensor_id", sensor},
          {"gas", gas},
          {"value", value},
          {"unit", "ppm"},
          {"level", level},
          {"threshold", threshold},
          {"x_m", 3},
          {"y_m", 4}},
         t);
  };
  auto gas = [&](const char* sensor, const char* g, double value, double t) {
    send("gas",
         {{"sensor_id", sensor}, {"gas", g}, {"value", value}, {"unit", "ppm"}},
         t);
  };
  warning("s-CO", "CO", 40, "A1", 35, t0);
  warning("s-H2S", "H2S", 25, "A2", 20, t0);
  warning("s-NO2", "NO2", 4, "A1", 3, t0);  // This sensor sends nothing.
  gas("s-CO", "CO", 52, t0 + 1);            // The warning's new peak.
  gas("s-H2S", "H2S", 26, t0 + 1);
  for (int i = 2; i <= 9; ++i) {
    gas("s-CO", "CO", 10, t0 + i);
    gas("s-H2S", "H2S", 2, t0 + i);
  }
  ws.SendText(Msg("teleport", seq++, Json::object()).dump());  // The end.
  ExpectError(ws, "unknown_type");

  const Json list =
      Json::parse(HttpGet(station.port(), "/api/alarms?source=robot").body);
  ASSERT_EQ(list["total"], 3) << list.dump();
  std::map<std::string, Json> by_gas;
  for (const auto& a : list["alarms"]) by_gas[a["gas"]] = a;
  EXPECT_EQ(by_gas["CO"]["state"], "cleared");  // A1, gas gone 5 s.
  EXPECT_DOUBLE_EQ(by_gas["CO"]["peak_value"].get<double>(), 52);
  EXPECT_DOUBLE_EQ(by_gas["CO"]["value"].get<double>(), 40);
  EXPECT_EQ(by_gas["H2S"]["state"], "active");  // Latched.
  EXPECT_EQ(by_gas["NO2"]["state"], "active");

  auto ack = [&](const Json& a) {
    const auto r = testing::HttpPost(
        station.port(),
        "/api/alarms/" + std::to_string(a["id"].get<int64_t>()) + "/ack", "{}");
    EXPECT_EQ(r.status, 200) << r.body;
    return Json::parse(r.body)["alarm"];
  };
  EXPECT_EQ(ack(by_gas["H2S"])["state"], "cleared");  // Gone and acked.
  EXPECT_EQ(ack(by_gas["NO2"])["state"], "cleared");  // Unwatched: acked.
  const Json co =
      Json::parse(HttpGet(station.port(),
                          "/api/alarms/" +
                              std::to_string(by_gas["CO"]["id"].get<int64_t>()))
                      .body)["alarm"];
  std::vector<std::string> steps;
  for (const Json& e : co["history"]) steps.push_back(e["type"]);
  EXPECT_EQ(steps, (std::vector<std::string>{"raised", "cleared"}))
      << co.dump();
}

TEST(StationRobustnessTest, BrowsersCannotPoseAsRobotsOrReadFromElsewhere) {
  StationProcess station;
  const std::string self = "http://127.0.0.1:" + std::to_string(station.port());
  EXPECT_ANY_THROW(WsClient(station.port(), "/robot", "http://evil.example"));
  EXPECT_ANY_THROW(
      WsClient(station.port(), "/robot", self));  // Robots send no Origin.
  EXPECT_ANY_THROW(WsClient(station.port(), "/live", "http://evil.example"));
  WsClient dashboard(station.port(), "/live", self);
  auto hello = dashboard.Read(5);
  ASSERT_TRUE(hello.has_value());
  EXPECT_EQ(Json::parse(*hello)["type"], "hello");
}

TEST(StationRobustnessTest, ALinkThatNeverSaysHelloIsClosed) {
  StationProcess station;
  WsClient idle(station.port(), "/robot");
  EXPECT_FALSE(idle.Read(20).has_value());
  EXPECT_EQ(idle.close_code(), 1008);
}

// Issue 26, defect 1: links that never say hello, as many as a station
// would keep waiting, kept every real robot out (503). Now the address
// holding the most waiting links makes room for a robot from another.
TEST(StationRobustnessTest, SilentLinksFromOtherAddressesCannotKeepARobotOut) {
  // The pool stays full for the whole test (a 2 s deadline under pressure
  // could empty it first on a slow machine, and the counts below with it).
  StationProcess station(
      {"--hello-timeout-under-pressure", "30", "--hello-timeout", "30"});
  std::vector<std::unique_ptr<WsClient>> silent;
  // Four attacking addresses, each up to its own cap (16 by default): the
  // station-wide pool of 64 is full.
  for (int a = 2; a <= 5; ++a) {
    for (int i = 0; i < 16; ++i) {
      silent.push_back(std::make_unique<WsClient>(
          station.port(), "/robot", "", testing::As::Default(),
          "127.0.0." + std::to_string(a)));
    }
  }
  // One address cannot take more than its share.
  EXPECT_THROW(WsClient(station.port(), "/robot", "", testing::As::Default(),
                        "127.0.0.2"),
               std::exception);
  // A provisioned robot from its own address gets in and is welcomed, each
  // time the attackers have filled the pool again.
  const std::string hello = Hello(station).dump();
  for (int attempt = 0; attempt < 3; ++attempt) {
    if (attempt > 0) {
      silent.push_back(std::make_unique<WsClient>(
          station.port(), "/robot", "", testing::As::Default(), "127.0.0.2"));
    }
    WsClient robot(station.port(), "/robot");
    robot.SendText(hello);
    auto welcome = robot.Read(5);
    ASSERT_TRUE(welcome.has_value()) << "attempt " << attempt;
    EXPECT_EQ(Json::parse(*welcome)["type"], "welcome") << *welcome;
  }
  const Json health = Health(station);
  EXPECT_EQ(health.value("robot_links_displaced", 0), 3) << health.dump();
  EXPECT_GE(health.value("websocket_upgrades_refused", 0), 1) << health.dump();
  // The displaced links were closed with "try again later".
  int closed = 0;
  for (auto& s : silent) {
    if (!s->Read(0.05) && s->close_code() == 1013) ++closed;
  }
  EXPECT_EQ(closed, 3);
}

// Defect 3: 64 dashboards behind one gateway used up the WebSockets one
// address could have, and the robots behind it were refused.
TEST(StationRobustnessTest, DashboardsAndRobotsBehindOneAddressAreCappedApart) {
  StationProcess station;
  std::vector<std::unique_ptr<WsClient>> dashboards;
  for (int i = 0; i < 64; ++i)
    dashboards.push_back(std::make_unique<WsClient>(station.port(), "/live"));
  EXPECT_THROW(WsClient(station.port(), "/live"), std::exception);
  const std::string hello = Hello(station).dump();
  WsClient robot(station.port(), "/robot");
  robot.SendText(hello);
  auto welcome = robot.Read(5);
  ASSERT_TRUE(welcome.has_value());
  EXPECT_EQ(Json::parse(*welcome)["type"], "welcome") << *welcome;
}

TEST(StationRobustnessTest, HttpErrorsAreJsonAndSpecific) {
  StationProcess station;
  auto r = HttpGet(station.port(), "/api/alarms?limit=abc");
  EXPECT_EQ(r.status, 400);
  EXPECT_EQ(Json::parse(r.body)["error"], "bad_parameter");
  EXPECT_EQ(HttpGet(station.port(), "/api/alarms?limit=5000").status, 400);
  EXPECT_EQ(HttpGet(station.port(), "/api/alarms?offset=-1").status, 400);
  r = HttpGet(station.port(), "/api/alarms?limit=10&offset=0");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(Json::parse(r.body)["total"], 0);
  r = HttpGet(station.port(), "/api/nothing");
  EXPECT_EQ(r.status, 404);
  EXPECT_EQ(Json::parse(r.body)["error"], "not_found");
  EXPECT_EQ(HttpGet(station.port(), "/../../etc/passwd").status, 400);
  EXPECT_EQ(HttpGet(station.port(), "/no-such-file.js").status, 404);
  r = HttpGet(station.port(), "/");
  EXPECT_EQ(r.status, 200);
  EXPECT_NE(r.content_type.find("text/html"), std::string::npos);
  EXPECT_NE(r.body.find("Canary"), std::string::npos);
  r = HttpGet(station.port(), "/vendor/uPlot.esm.js");
  EXPECT_EQ(r.status, 200) << "scripts/setup vendors uPlot into web/vendor";
  EXPECT_NE(r.content_type.find("javascript"), std::string::npos);
  // Issue 26, defect 10: a directory answered 200 with an empty body, and a
  // time with junk after it was read as its prefix.
  for (const char* dir : {"/vendor", "/.", "/vendor/."}) {
    r = HttpGet(station.port(), dir);
    EXPECT_EQ(r.status, 404) << dir;
    EXPECT_EQ(Json::parse(r.body)["error"], "not_found") << dir;
  }
  r = HttpGet(station.port(), "/api/alarms?from=2026-12-01T00:00:00Zjunk");
  EXPECT_EQ(r.status, 400) << r.body;
  EXPECT_EQ(
      HttpGet(station.port(), "/api/alarms?from=2026-12-01T00:00:00Z").status,
      200);
}

TEST(StationRobustnessTest,
     SigtermClosesSocketsWithGoingAwayAndFlushesTheDatabase) {
  StationProcess station;
  WsClient robot(station.port(), "/robot");
  robot.SendText(Hello(station).dump());
  ASSERT_TRUE(robot.Read(5).has_value());
  WsClient live(station.port(), "/live");
  ASSERT_TRUE(live.Read(5).has_value());  // hello
  station.process().Signal(SIGTERM);
  // Both links get a close frame with 1001 "going away".
  while (robot.Read(5)) {
  }
  EXPECT_EQ(robot.close_code(), 1001);
  while (live.Read(5)) {
  }
  EXPECT_EQ(live.close_code(), 1001);
  EXPECT_EQ(station.process().Wait(10), 0) << station.log();
  // The WAL was checkpointed into the main file and the file is sound.
  const auto wal = station.db_path() + "-wal";
  EXPECT_TRUE(!std::filesystem::exists(wal) ||
              std::filesystem::file_size(wal) == 0);
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(station.db_path().c_str(), &db,
                            SQLITE_OPEN_READONLY, nullptr),
            SQLITE_OK);
  sqlite3_stmt* stmt = nullptr;
  sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &stmt, nullptr);
  ASSERT_EQ(sqlite3_step(stmt), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(stmt, 0)),
               "ok");
  sqlite3_finalize(stmt);
  sqlite3_prepare_v2(db, "SELECT COUNT(*) FROM robots WHERE id = 'ugv9'", -1,
                     &stmt, nullptr);
  ASSERT_EQ(sqlite3_step(stmt), SQLITE_ROW);
  EXPECT_EQ(sqlite3_column_int(stmt, 0), 1);
  sqlite3_finalize(stmt);
  sqlite3_close(db);
  const std::string log = station.log();
  EXPECT_NE(log.find("database flushed"), std::string::npos) << log;
}

TEST(StationRobustnessTest, RefusesToStartOnABusyPortWithAClearError) {
  StationProcess first;
  testing::ChildProcess second(
      testing::BinDir() + "/canary-station",
      {"--listen", "127.0.0.1:" + std::to_string(first.port()), "--db",
       (first.dir() / "other.db").string()},
      (first.dir() / "second.log").string());
  EXPECT_EQ(second.Wait(10), 2);
  std::ifstream in(first.dir() / "second.log");
  std::stringstream s;
  s << in.rdbuf();
  EXPECT_NE(s.str().find("bind"), std::string::npos) << s.str();
}

}  // namespace
}  // namespace canary
