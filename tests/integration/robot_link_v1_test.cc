// Robot link protocol 1 against the real station: authentication, clock
// offset, binary frames, commands with their states, and warnings stored
// exactly once through link cuts, station restarts and robot restarts.
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "common/time.h"
#include "storage/sensor_store.h"
#include "tests/support/durability.h"
#include "tests/support/station_process.h"

namespace canary {
namespace {

using Json = nlohmann::json;
using testing::HttpGet;
using testing::HttpPost;
using testing::StationProcess;
using testing::WaitUntil;
using testing::WsClient;

Json Get(const StationProcess& s, const std::string& target) {
  return Json::parse(HttpGet(s.port(), target).body);
}

Json Msg(const std::string& robot, const std::string& type, uint64_t seq,
         Json data, double stamp = 1797052180.0) {
  return {{"v", 1},     {"type", type},   {"robot", robot},
          {"seq", seq}, {"stamp", stamp}, {"data", std::move(data)}};
}

Json Hello(const std::string& robot, const std::string& token,
           const std::string& kind = "ugv") {
  return Msg(robot, "hello", 0,
             {{"kind", kind}, {"boot_id", "b1"}, {"token", token}});
}

// A laser scan of a round room, its wall 3.025 m away (inside a cell).
Json RoundRoomScan() {
  return {{"sensor_id", "laser0"},
          {"angle_min_rad", -3.14},
          {"angle_max_rad", 3.14},
          {"angle_increment_rad", 6.28 / 359},
          {"range_min_m", 0.1},
          {"range_max_m", 30.0},
          {"ranges_m", Json(std::vector<double>(360, 3.025))}};
}

// The next frame of 'type', skipping others; null on timeout.
Json ReadType(WsClient& ws, const std::string& type, double timeout_s = 5) {
  const auto deadline =
      std::chrono::steady_clock::now() +
      std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000));
  while (std::chrono::steady_clock::now() < deadline) {
    auto frame = ws.Read(0.5);
    if (!frame) {
      if (!ws.is_open()) return nullptr;
      continue;
    }
    Json j = Json::parse(*frame);
    if (j["type"] == type) return j;
  }
  return nullptr;
}

Json RobotJson(const StationProcess& s, const std::string& id) {
  const Json all = Get(s, "/api/robots");  // (A temporary would dangle.)
  for (const auto& r : all["robots"]) {
    if (r["id"] == id) return r;
  }
  return nullptr;
}

TEST(RobotLinkV1Test, RobotsWithoutAValidTokenAreRefusedAndCounted) {
  StationProcess station;
  const std::string token = station.Provision("ugv1");
  auto refused = [&](const Json& hello) {
    WsClient ws(station.port(), "/robot");
    ws.SendText(hello.dump());
    const Json err = ReadType(ws, "error");
    EXPECT_EQ(err["code"], "auth_failed") << err.dump();
    while (ws.Read(5)) {
    }
    EXPECT_EQ(ws.close_code(), 1008);  // Policy: the link is closed.
  };
  refused(Hello("ugv2", token));                 // Not provisioned.
  refused(Hello("ugv1", std::string(64, '0')));  // Wrong token.
  refused(Hello("ugv1", token, "uav"));          // Wrong kind.
  EXPECT_EQ(Get(station, "/api/health")["auth_failures"], 3);
  // The first refusal from an address is logged with its reason; the next
  // ones within a minute are only counted (token guessing must not write a
  // line a try).
  const std::string log = station.log();
  EXPECT_NE(log.find("not provisioned"), std::string::npos) << log;
  std::size_t reasons = 0;
  for (auto at = log.find(" refused: robot '"); at != std::string::npos;
       at = log.find(" refused: robot '", at + 1)) {
    ++reasons;
  }
  EXPECT_EQ(reasons, 1u) << log;
  EXPECT_EQ(log.find("': wrong token"), std::string::npos) << log;
  EXPECT_EQ(log.find("provisioned as ugv"), std::string::npos) << log;
  // The right token gets in; no robot appears for the refused attempts.
  WsClient ws(station.port(), "/robot");
  ws.SendText(Hello("ugv1", token).dump());
  const Json welcome = ReadType(ws, "welcome");
  EXPECT_EQ(welcome["protocol"], 1);
  EXPECT_EQ(welcome["last_seq"], 0);
  EXPECT_EQ(Get(station, "/api/robots")["robots"].size(), 1u);
  // An impostor with a wrong token cannot push the real robot off its link.
  refused(Hello("ugv1", std::string(64, 'f')));
  ws.SendText(Msg("ugv1", "heading", 1, {{"yaw_rad", 0.2}}).dump());
  const Json ack = ReadType(ws, "ack");
  EXPECT_EQ(ack["seq"], 1) << "the real robot's link was closed";
  EXPECT_TRUE(RobotJson(station, "ugv1")["connected"].get<bool>());
}

TEST(RobotLinkV1Test, UnauthenticatedLinksGetSmallLimits) {
  StationProcess station;
  // Before its hello is accepted a link may not send big frames ...
  WsClient big(station.port(), "/robot");
  if (!big.SendExpectingTooBig(std::string(100 * 1024, ' '))) {
    EXPECT_NE(station.log().find("message over 65536 bytes"), std::string::npos)
        << "close code " << big.close_code().value_or(0) << "; "
        << station.log();
  }
  // ... and at most 16 links from one address may wait for their hello.
  std::vector<std::unique_ptr<WsClient>> idle;
  for (int i = 0; i < 16; ++i)
    idle.push_back(std::make_unique<WsClient>(station.port(), "/robot"));
  EXPECT_ANY_THROW(WsClient(station.port(), "/robot"));  // 503.
  // Authenticated, a link takes 4 MiB frames (a stereo pair).
  idle.pop_back();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  WsClient ws(station.port(), "/robot");
  ws.SendText(Hello("ugv1", station.Provision("ugv1")).dump());
  ASSERT_FALSE(ReadType(ws, "welcome").is_null());
  Json scan = {{"sensor_id", "laser0"},
               {"angle_min_rad", -3.14},
               {"angle_max_rad", 3.14},
               {"angle_increment_rad", 6.28 / 8191},
               {"range_min_m", 0.1},
               {"range_max_m", 30.0},
               {"ranges_m", Json(std::vector<double>(8192, 12.345678))}};
  ws.SendText(Msg("ugv1", "laser_scan", 1, scan).dump());  // ~90 KiB.
  EXPECT_EQ(ReadType(ws, "ack")["seq"], 1);
}

// A ground robot's scans go to its SLAM filter, whose map reaches the site
// map and whose state shows on the robot; a UAV's go into the map at its
// odometry pose, without a filter.
TEST(RobotLinkV1Test, GroundRobotScansGoThroughSlamAndUavScansStraightIn) {
  StationProcess station;
  // A round room around each robot.
  const Json scan = RoundRoomScan();
  auto drive = [&](const std::string& id, const std::string& kind, double x) {
    auto ws = std::make_unique<WsClient>(station.port(), "/robot");
    ws->SendText(Hello(id, station.Provision(id, kind), kind).dump());
    EXPECT_FALSE(ReadType(*ws, "welcome").is_null());
    ws->SendText(
        Msg(id, "odometry", 1, {{"x_m", x}, {"y_m", 0}, {"yaw_rad", 0}})
            .dump());
    ws->SendText(Msg(id, "laser_scan", 2, scan).dump());
    Json ack;  // Cumulative: the one for the odometry may come first.
    do {
      ack = ReadType(*ws, "ack");
    } while (!ack.is_null() && ack["seq"] != 2);
    EXPECT_FALSE(ack.is_null());
    return ws;
  };
  const auto ugv = drive("ugv1", "ugv", 0.0);
  const auto uav = drive("uav1", "uav", 20.0);
  Json robot;
  for (int i = 0; i < 50; ++i) {
    robot = RobotJson(station, "ugv1");
    if (!robot["slam"].is_null()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(robot["slam"].is_object()) << robot.dump();
  EXPECT_EQ(robot["slam"]["processed_scans"], 1);
  EXPECT_EQ(robot["slam"]["particles"], 30);
  EXPECT_TRUE(RobotJson(station, "uav1")["slam"].is_null());
  const Json health = Get(station, "/api/health");
  EXPECT_EQ(health["slam"]["scans_submitted"], 1) << health.dump();
  EXPECT_EQ(health["slam"]["updates"], 1);
  EXPECT_EQ(health["scans_inserted"], 2);
  // Both rooms are in the site map: a wall east of each robot.
  const auto map = testing::GetMapServerMap(station.port());
  ASSERT_EQ(map.yaml.status, 200) << map.yaml.body;
  ASSERT_EQ(map.pgm.status, 200);
  ASSERT_TRUE(map.parsed);
  auto pixel = [&](double x, double y) { return map.Pixel(x, y); };
  EXPECT_EQ(pixel(3.01, 0.01), 0);   // The ground robot's wall (via SLAM).
  EXPECT_EQ(pixel(23.01, 0.01), 0);  // The UAV's.
  // One scan makes the floor only 40 % likely occupied: not a wall, not yet
  // free (map_server's free is at most 20 %).
  EXPECT_EQ(pixel(1.0, 0.0), 205);
  EXPECT_EQ(pixel(21.0, 0.0), 205);
  EXPECT_EQ(pixel(10.0, 0.0), 205);  // Between: never seen.
  // No SLAM, no trajectory to download.
  const auto tum = HttpGet(station.port(), "/api/robots/uav1/trajectory.tum");
  EXPECT_EQ(tum.status, 404);
  EXPECT_NE(tum.body.find("no_trajectory"), std::string::npos);
  EXPECT_EQ(HttpGet(station.port(), "/api/robots/ugv1/trajectory.tum").status,
            200);
}

TEST(RobotLinkV1Test, ClockOffsetIsEstimatedAndAppliedToAlarmTimes) {
  StationProcess station;
  WsClient ws(station.port(), "/robot");
  ws.SendText(Hello("ugv1", station.Provision("ugv1")).dump());
  ASSERT_FALSE(ReadType(ws, "welcome").is_null());
  const Json sync = ReadType(ws, "time_sync");
  ASSERT_FALSE(sync.is_null());
  // This robot's clock is 100 s behind the station's.
  const double t1 = sync["t1"].get<double>();
  ws.SendText(
      Msg("ugv1", "time_reply", 0,
          {{"t1", t1}, {"t2", t1 - 100 + 0.001}, {"t3", t1 - 100 + 0.002}})
          .dump());
  const double robot_stamp = t1 - 100;
  ws.SendText(Msg("ugv1", "warning", 1,
                  {{"sensor_id", "gas-H2S"},
                   {"gas", "H2S"},
                   {"value", 23.5},
                   {"unit", "ppm"},
                   {"level", "A2"},
                   {"threshold", 20.0},
                   {"x_m", 12.0},
                   {"y_m", -4.0}},
                  robot_stamp)
                  .dump());
  ASSERT_FALSE(ReadType(ws, "ack").is_null());
  const Json robot = RobotJson(station, "ugv1");
  EXPECT_NEAR(robot["clock_offset_s"].get<double>(), 100, 0.5) << robot.dump();
  EXPECT_GE(robot["rtt_s"].get<double>(), 0);
  EXPECT_EQ(robot["warnings"], 1);
  const Json alarm = Get(station, "/api/alarms")["alarms"][0];
  EXPECT_EQ(alarm["source"], "robot");
  EXPECT_EQ(alarm["level"], "A2");
  EXPECT_DOUBLE_EQ(alarm["x_m"].get<double>(), 12.0);
  const double time_s =
      ToUnixSeconds(*ParseIso8601(alarm["time"].get<std::string>()));
  const double robot_time_s =
      ToUnixSeconds(*ParseIso8601(alarm["robot_time"].get<std::string>()));
  EXPECT_NEAR(robot_time_s, robot_stamp, 0.002);
  EXPECT_NEAR(time_s - robot_time_s, 100, 0.5);
}

std::string BinaryFrame(const Json& header, const std::string& blob) {
  const std::string h = header.dump();
  std::string out = "CNRY";
  for (int i = 0; i < 4; ++i)
    out.push_back(static_cast<char>((h.size() >> (8 * i)) & 0xff));
  return out + h + blob;
}

TEST(RobotLinkV1Test, BinaryFramesAreCheckedAndCounted) {
  StationProcess station;
  WsClient ws(station.port(), "/robot");
  ws.SendText(Hello("ugv1", station.Provision("ugv1")).dump());
  ASSERT_FALSE(ReadType(ws, "welcome").is_null());
  const Json stereo = Msg("ugv1", "stereo_frame", 1,
                          {{"camera_id", "stereo0"},
                           {"calibration", "euroc_v1_01"},
                           {"encoding", "mono8"},
                           {"width", 752},
                           {"height", 480},
                           {"left_bytes", 752 * 480},
                           {"right_bytes", 752 * 480}});
  ws.SendBinary(BinaryFrame(stereo, std::string(2 * 752 * 480, '\x40')));
  Json cloud = Msg("ugv1", "point_cloud", 2,
                   {{"sensor_id", "kinect"},
                    {"frame", "base"},
                    {"fields", "xyz"},
                    {"points", 1000}});
  std::vector<float> xyz(3000, 1.5f);
  ws.SendBinary(
      BinaryFrame(cloud, std::string(reinterpret_cast<const char*>(xyz.data()),
                                     xyz.size() * sizeof(float))));
  // A truncated frame is refused whole.
  cloud["seq"] = 3;
  ws.SendBinary(BinaryFrame(cloud, std::string(100, '\0')));
  const Json err = ReadType(ws, "error");
  EXPECT_EQ(err["code"], "bad_binary") << err.dump();
  EXPECT_EQ(err["seq"], 3);
  // Refused, and decided all the same: the ack covers it.
  Json ack;
  do {
    ack = ReadType(ws, "ack");
  } while (!ack.is_null() && ack["seq"].get<uint64_t>() < 3);
  ASSERT_FALSE(ack.is_null());
  EXPECT_EQ(ack["seq"], 3);
  const Json robot = RobotJson(station, "ugv1");
  EXPECT_EQ(robot["stereo_frames"], 1);
  EXPECT_EQ(robot["point_clouds"], 1);
  EXPECT_EQ(robot["bulk_bytes"], 2 * 752 * 480 + 12000);
  EXPECT_EQ(robot["rejected_by_code"]["bad_binary"], 1);
}

// A scan or cloud stamped well before the odometry the station keeps has
// no pose: placed at the oldest one kept, it would go where the robot was
// later. Refused and counted; one inside the history goes in.
TEST(RobotLinkV1Test, DataStampedBeforeTheOdometryKeptIsNotPlaced) {
  StationProcess station;
  WsClient ws(station.port(), "/robot");
  ws.SendText(Hello("ugv1", station.Provision("ugv1")).dump());
  ASSERT_FALSE(ReadType(ws, "welcome").is_null());
  const double t0 = 1797052180.0;
  const Json scan = RoundRoomScan();
  uint64_t seq = 1;
  for (double dt : {0.0, 2.0, 4.0}) {
    ws.SendText(Msg("ugv1", "odometry", seq++,
                    {{"x_m", dt}, {"y_m", 0}, {"yaw_rad", 0}}, t0 + dt)
                    .dump());
  }
  ws.SendText(Msg("ugv1", "laser_scan", seq++, scan, t0 - 3).dump());  // Old.
  ws.SendText(Msg("ugv1", "laser_scan", seq++, scan, t0 - 0.5).dump());
  Json cloud = Msg("ugv1", "point_cloud", seq++,
                   {{"sensor_id", "kinect"},
                    {"frame", "base"},
                    {"fields", "xyz"},
                    {"points", 10}},
                   t0 - 30);
  std::vector<float> xyz(30, 1.5f);
  ws.SendBinary(
      BinaryFrame(cloud, std::string(reinterpret_cast<const char*>(xyz.data()),
                                     xyz.size() * sizeof(float))));
  const uint64_t last = seq - 1;
  Json ack;
  do {
    ack = ReadType(ws, "ack");
  } while (!ack.is_null() && ack["seq"].get<uint64_t>() < last);
  ASSERT_FALSE(ack.is_null());
  const Json health = Get(station, "/api/health");
  EXPECT_EQ(health["stamps_before_history"], 2) << health.dump();
  EXPECT_EQ(health["scans_without_pose"], 1);
  EXPECT_EQ(health["clouds_without_pose"], 1);
  EXPECT_EQ(health["scans_inserted"], 1);  // The one 0.5 s before: clamped.
}

TEST(RobotLinkV1Test, OperatorCommandsReachTheRobotAndTheirStatesAreShown) {
  StationProcess station;
  const std::string token = station.Provision("ugv1");
  const std::string url = "/api/robots/ugv1/commands";
  // Unknown robot, before it ever connected.
  EXPECT_EQ(HttpPost(station.port(), url, R"({"command":"stop"})").status, 404);
  WsClient live(station.port(), "/live");
  {
    WsClient ws(station.port(), "/robot");
    ws.SendText(Hello("ugv1", token).dump());
    ASSERT_FALSE(ReadType(ws, "welcome").is_null());
    // Bad commands never reach the robot.
    auto r = HttpPost(station.port(), url, R"({"command":"self_destruct"})");
    EXPECT_EQ(r.status, 400);
    EXPECT_EQ(Json::parse(r.body)["error"], "bad_command");
    r = HttpPost(station.port(), url,
                 R"({"command":"go_to_pose","args":{"x_m":"far"}})");
    EXPECT_EQ(r.status, 400);
    EXPECT_NE(Json::parse(r.body)["message"].get<std::string>().find("x_m"),
              std::string::npos);
    EXPECT_EQ(HttpPost(station.port(), url, R"({"command":"stop"})",
                       "http://evil.example")
                  .status,
              403);
    r = HttpPost(station.port(), url,
                 R"({"command":"go_to_pose","args":{"x_m":12.5,"y_m":4}})");
    ASSERT_EQ(r.status, 202) << r.body;
    const Json created = Json::parse(r.body)["command"];
    EXPECT_EQ(created["state"], "sent");
    const Json command = ReadType(ws, "command");
    ASSERT_FALSE(command.is_null());
    EXPECT_EQ(command["command"], "go_to_pose");
    EXPECT_DOUBLE_EQ(command["args"]["x_m"].get<double>(), 12.5);
    const std::string id = command["command_id"];
    EXPECT_EQ(id, std::to_string(created["id"].get<int64_t>()));
    uint64_t seq = 1;
    for (const char* state : {"accepted", "running", "done"}) {
      ws.SendText(Msg("ugv1", "command_state", seq++,
                      {{"command_id", id}, {"state", state}})
                      .dump());
    }
    ws.SendText(Msg("ugv1", "command_state", seq++,
                    {{"command_id", "999"}, {"state", "done"}})
                    .dump());
    EXPECT_EQ(ReadType(ws, "error")["code"], "unknown_command");
    const Json list = Get(station, "/api/commands?robot=ugv1");
    ASSERT_EQ(list["commands"].size(), 1u);
    EXPECT_EQ(list["commands"][0]["state"], "done");
  }
  // The dashboard saw every state change.
  std::vector<std::string> states;
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (states.size() < 4 && std::chrono::steady_clock::now() < deadline) {
    auto frame = live.Read(1);
    if (!frame) continue;
    const Json j = Json::parse(*frame);
    if (j["type"] == "command") states.push_back(j["command"]["state"]);
  }
  EXPECT_EQ(states,
            (std::vector<std::string>{"sent", "accepted", "running", "done"}));
  // Disconnected: refused, not queued for a robot that may be anywhere.
  EXPECT_GE(
      WaitUntil(
          [&] { return !RobotJson(station, "ugv1")["connected"].get<bool>(); },
          5),
      0);
  EXPECT_EQ(HttpPost(station.port(), url, R"({"command":"stop"})").status, 409);
}

TEST(RobotLinkV1Test, TheSimulatorObeysCommandsAndReportsStatus) {
  StationProcess station;
  auto sim = station.StartSim(
      {"--robots", "ugv1", "--speed", "10", "--duration", "0", "--seed", "3"});
  ASSERT_GE(WaitUntil(
                [&] {
                  const Json r = RobotJson(station, "ugv1");
                  return !r.is_null() && !r["status"].is_null();
                },
                15),
            0);
  const Json status = RobotJson(station, "ugv1")["status"];
  EXPECT_EQ(status["mode"], "autonomous") << status.dump();
  // Its depth camera's clouds arrive as binary frames once a second.
  EXPECT_GE(WaitUntil(
                [&] {
                  return RobotJson(station, "ugv1")["point_clouds"].get<int>() >
                         0;
                },
                10),
            0);
  EXPECT_GT(status["battery_pct"].get<double>(), 90);
  auto post = [&](const std::string& body) {
    auto r = HttpPost(station.port(), "/api/robots/ugv1/commands", body);
    EXPECT_EQ(r.status, 202) << r.body;
    return Json::parse(r.body)["command"]["id"].get<int64_t>();
  };
  auto state_of = [&](int64_t id) {
    const Json all = Get(station, "/api/commands?robot=ugv1");
    for (const auto& c : all["commands"])
      if (c["id"] == id) return c["state"].get<std::string>();
    return std::string();
  };
  const int64_t stop = post(R"({"command":"stop"})");
  EXPECT_GE(WaitUntil([&] { return state_of(stop) == "done"; }, 10), 0)
      << state_of(stop);
  EXPECT_GE(WaitUntil(
                [&] {
                  return RobotJson(station, "ugv1")["status"]["mode"] ==
                         "stopped";
                },
                10),
            0);
  // Straight through a pillar: the robot refuses, and says why.
  const int64_t blocked =
      post(R"({"command":"go_to_pose","args":{"x_m":60,"y_m":15.5}})");
  EXPECT_GE(WaitUntil([&] { return state_of(blocked) == "rejected"; }, 10), 0)
      << state_of(blocked);
  const int64_t home = post(R"({"command":"return_home"})");
  EXPECT_GE(WaitUntil(
                [&] {
                  const auto s = state_of(home);
                  return s == "running" || s == "done";
                },
                10),
            0)
      << state_of(home);
  const int64_t thresholds = post(
      R"({"command":"set_thresholds","args":{"thresholds":[{"gas":"CH4","unit":"%vol","a1":0.5,"a2":1.0}]}})");
  EXPECT_GE(WaitUntil([&] { return state_of(thresholds) == "done"; }, 10), 0);
  sim->Signal(SIGTERM);
  EXPECT_EQ(sim->Wait(10), 0);
}

TEST(RobotLinkV1Test, AWarningTheDatabaseRefusedIsNotAcknowledgedUntilStored) {
  StationProcess station;
  WsClient ws(station.port(), "/robot");
  ws.SendText(Hello("ugv1", station.Provision("ugv1")).dump());
  ASSERT_FALSE(ReadType(ws, "welcome").is_null());
  ws.SendText(Msg("ugv1", "heading", 1, {{"yaw_rad", 0.1}}).dump());
  ASSERT_EQ(ReadType(ws, "ack")["seq"], 1);
  // Another process holds the database's write lock (longer than the
  // station's 5 s busy timeout): the warning cannot be stored.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(station.db_path().c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr),
            SQLITE_OK);
  ws.SendText(Msg("ugv1", "warning", 2,
                  {{"sensor_id", "gas-CH4"},
                   {"gas", "CH4"},
                   {"value", 1.6},
                   {"unit", "%vol"},
                   {"level", "A2"},
                   {"threshold", 1.5},
                   {"x_m", 40.0},
                   {"y_m", 20.0}})
                  .dump());
  ws.SendText(Msg("ugv1", "heading", 3, {{"yaw_rad", 0.2}}).dump());
  // No ack may cover seq 2 while it is not stored (the station is busy
  // retrying for a while; give it 8 s).
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::seconds(8);
  while (std::chrono::steady_clock::now() < deadline) {
    auto frame = ws.Read(0.5);
    if (!frame) continue;
    const Json j = Json::parse(*frame);
    if (j["type"] == "ack") {
      EXPECT_LT(j["seq"].get<uint64_t>(), 2u) << "acked an unstored warning";
    }
  }
  ASSERT_EQ(sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  // The lock is gone: the retry stores it, and now the ack covers it.
  const Json ack = [&] {
    Json a;
    do {
      a = ReadType(ws, "ack", 15);
    } while (!a.is_null() && a["seq"].get<uint64_t>() < 3);
    return a;
  }();
  ASSERT_FALSE(ack.is_null());
  EXPECT_EQ(ack["seq"], 3);
  const Json alarms = Get(station, "/api/alarms");
  ASSERT_EQ(alarms["total"], 1) << alarms.dump();
  EXPECT_EQ(alarms["alarms"][0]["source"], "robot");
  EXPECT_GE(Get(station, "/api/health")["storage_errors"].get<int>(), 1);
}

// The warnings a simulator run logged (--warnings-log), as
// "robot|robot_time|gas|level" keys with their counts.
std::map<std::string, int> LoggedWarnings(const std::filesystem::path& log) {
  std::map<std::string, int> out;
  std::ifstream in(log);
  std::string line;
  while (std::getline(in, line)) {
    const Json j = Json::parse(line);
    out[j["robot"].get<std::string>() + "|" +
        FormatIso8601(FromUnixSeconds(j["stamp"].get<double>())) + "|" +
        j["gas"].get<std::string>() + "|" + j["level"].get<std::string>()]++;
  }
  return out;
}

std::map<std::string, int> StoredWarnings(const StationProcess& s) {
  std::map<std::string, int> out;
  const Json all = Get(s, "/api/alarms?limit=1000");
  for (const auto& a : all["alarms"]) {
    if (a["source"] != "robot") continue;
    out[a["robot"].get<std::string>() + "|" +
        a["robot_time"].get<std::string>() + "|" + a["gas"].get<std::string>() +
        "|" + a["level"].get<std::string>()]++;
  }
  return out;
}

std::size_t LineCount(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::size_t n = 0;
  std::string line;
  while (std::getline(in, line)) ++n;
  return n;
}

TEST(RobotLinkV1Test, EveryWarningIsStoredOnceThroughALinkCut) {
  StationProcess station;
  const auto warnings = station.dir() / "warnings.jsonl";
  // The links of two robots are down from 120 s to 200 s of simulated time
  // (20 x real time), while both gas sources set off warnings.
  auto sim = station.StartSim({"--robots", "ugv1,ugv2", "--speed", "20",
                               "--duration", "300", "--seed", "5",
                               "--link-outage", "120,80", "--warnings-log",
                               warnings.string(), "--flush-timeout", "60"});
  ASSERT_EQ(sim->Wait(90), 0) << "not every warning was acknowledged";
  const auto logged = LoggedWarnings(warnings);
  const auto stored = StoredWarnings(station);
  std::size_t total = 0;
  for (const auto& [key, n] : logged) {
    total += static_cast<std::size_t>(n);
    EXPECT_EQ(stored.count(key) ? stored.at(key) : 0, n) << key;
  }
  EXPECT_EQ(stored.size(), logged.size());
  EXPECT_GE(total, 4u);
  for (const auto& [key, n] : stored) EXPECT_EQ(n, 1) << key;
  // Some of them were raised while the link was down and came afterwards.
  int during_outage = 0;
  std::ifstream in(warnings);
  std::string line;
  while (std::getline(in, line)) {
    const double sim_s = Json::parse(line)["sim_s"].get<double>();
    if (sim_s >= 120 && sim_s < 200) during_outage++;
  }
  EXPECT_GT(during_outage, 0);
}

TEST(RobotLinkV1Test, EveryWarningIsStoredOnceThroughALinkCutAndARestart) {
  StationProcess first;
  const auto warnings = first.dir() / "warnings.jsonl";
  // 20 x real time, two robots driving the loop in opposite directions
  // past both gas sources. The link is down from 100 s to 160 s of
  // simulated time, while warnings fire; the station is killed (no goodbye,
  // no checkpoint) once some warnings are in, and a new one takes over.
  auto sim = first.StartSim(
      {"--robots", "ugv1,ugv2", "--speed", "20", "--duration", "300", "--seed",
       "11", "--link-outage", "100,60", "--warnings-log", warnings.string(),
       // A sanitizer build under load takes a while to come back.
       "--flush-timeout", "60"});
  ASSERT_GE(WaitUntil([&] { return LineCount(warnings) >= 2; }, 30), 0)
      << first.log();
  ASSERT_GE(
      WaitUntil(
          [&] {
            return Get(first, "/api/health")["warnings_stored"].get<int>() >= 1;
          },
          20),
      0);
  const std::size_t stored_by_first = StoredWarnings(first).size();
  first.process().Signal(SIGKILL);
  ASSERT_EQ(first.process().Wait(10), 128 + SIGKILL);
  StationProcess second({"--listen",
                         "127.0.0.1:" + std::to_string(first.port()), "--db",
                         first.db_path()});
  ASSERT_EQ(sim->Wait(90), 0) << "not every warning was acknowledged";
  const auto logged = LoggedWarnings(warnings);
  const auto stored = StoredWarnings(second);
  std::size_t total = 0;
  for (const auto& [key, n] : logged) {
    total += static_cast<std::size_t>(n);
    EXPECT_EQ(stored.count(key) ? stored.at(key) : 0, n) << key;
  }
  EXPECT_EQ(stored.size(), logged.size());  // Nothing the robots did not say.
  EXPECT_GE(total, 4u);
  // The kill came mid-mission: the second station got the rest.
  EXPECT_LT(stored_by_first, stored.size());
  for (const auto& [key, n] : stored) EXPECT_EQ(n, 1) << key;
}

TEST(RobotLinkV1Test, ARobotRestartDeliversItsOutboxFromDisk) {
  StationProcess station;
  const auto warnings = station.dir() / "warnings.jsonl";
  const auto state = station.dir() / "robot-state";
  // The link dies at 100 s and stays dead; warnings pile up in the outbox;
  // then the robot's software is killed.
  auto sim = station.StartSim(
      {"--robots", "ugv1", "--speed", "20", "--duration", "0", "--seed", "7",
       "--link-outage", "100,10000", "--state-dir", state.string(),
       "--warnings-log", warnings.string()});
  // Until a warning has fired during the outage (simulated second >= 100).
  auto during_outage = [&] {
    std::ifstream in(warnings);
    std::string line;
    int n = 0;
    while (std::getline(in, line))
      n += Json::parse(line)["sim_s"].get<double>() >= 100 ? 1 : 0;
    return n;
  };
  ASSERT_GE(WaitUntil([&] { return during_outage() > 0; }, 30), 0)
      << "no warning fired during the outage";
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  sim->Signal(SIGKILL);
  sim->Wait(10);
  const std::size_t produced = LineCount(warnings);
  EXPECT_LT(StoredWarnings(station).size(), produced);  // Some are pending.
  // The robot comes back (same state directory) with a working link.
  auto again = station.StartSim(
      {"--robots", "ugv1", "--speed", "20", "--duration", "5", "--seed", "7",
       "--state-dir", state.string(), "--warnings-log", warnings.string(),
       "--flush-timeout", "45"});
  ASSERT_EQ(again->Wait(60), 0);
  const auto logged = LoggedWarnings(warnings);
  const auto stored = StoredWarnings(station);
  for (const auto& [key, n] : logged)
    EXPECT_EQ(stored.count(key) ? stored.at(key) : 0, n) << key;
  EXPECT_EQ(Get(station, "/api/health")["messages_rejected"], 0);
  std::ifstream sim_log(station.dir() / "sim.log");
  std::stringstream text;
  text << sim_log.rdbuf();
  EXPECT_NE(text.str().find("unacknowledged messages from the last run"),
            std::string::npos);
}

}  // namespace
}  // namespace canary

namespace canary {
namespace {

// A robot sends its cell's raw signal: the station converts it through the
// calibration canary-calibrate stored, keeps the raw signal with the
// reading, and refuses what it cannot convert, naming why; a refused
// signal leaves nothing stored.
TEST(RobotLinkV1Test, RawSignalsAreCalibratedAndBadOnesRefused) {
  StationProcess station;
  {
    auto store = storage::SensorStore::Open(station.db_path());
    ASSERT_TRUE(store) << store.error().message;
    storage::CalibrationRecord c;
    c.robot = "ugv1";
    c.sensor_id = "co";
    c.gas = "CO";
    c.model.kind = mapping::CalibrationKind::kLinear;
    c.model.signal_unit = "uA";
    c.model.zero_signal = 0.4;
    c.model.sensitivity = 0.07;
    c.model.signal_min = -5;
    c.model.signal_max = 100;
    c.created_by = "it";
    c.created = FromUnixSeconds(1797052000);
    ASSERT_TRUE(store->InsertCalibration(c));
  }
  // The station sees what the tool wrote within its 2 s tick.
  for (int i = 0; i < 60; ++i) {
    if (Get(station, "/api/sensors")["robots"].contains("ugv1")) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  WsClient ws(station.port(), "/robot");
  ws.SendText(Hello("ugv1", station.Provision("ugv1")).dump());
  ASSERT_FALSE(ReadType(ws, "welcome").is_null());
  auto raw = [](double ua, const std::string& unit = "uA",
                const std::string& sensor = "co") {
    return Json{
        {"sensor_id", sensor},
        {"gas", "CO"},
        {"unit", "ppm"},
        {"raw", {{"value", ua}, {"unit", unit}, {"temperature_c", 18}}}};
  };
  ws.SendText(Msg("ugv1", "gas", 1, raw(0.4 + 0.07 * 35)).dump());
  ASSERT_FALSE(ReadType(ws, "ack").is_null());
  ws.SendText(Msg("ugv1", "gas", 2, raw(150)).dump());
  EXPECT_EQ(ReadType(ws, "error")["code"], "signal_out_of_range");
  ws.SendText(Msg("ugv1", "gas", 3, raw(3, "mV")).dump());
  EXPECT_EQ(ReadType(ws, "error")["code"], "signal_unit_mismatch");
  ws.SendText(Msg("ugv1", "gas", 4, raw(3, "uA", "co2")).dump());
  EXPECT_EQ(ReadType(ws, "error")["code"], "uncalibrated_signal");

  const Json health = Get(station, "/api/health");
  EXPECT_EQ(health["rejected_by_code"]["signal_out_of_range"], 1);
  EXPECT_EQ(health["rejected_by_code"]["uncalibrated_signal"], 1);
  // Only the good reading is stored, with its raw signal and calibration.
  for (int i = 0; i < 50; ++i) {
    if (HttpGet(station.port(), "/api/readings/export?format=geojson")
            .body.find("\"placement\"") != std::string::npos) {
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  const Json readings = Json::parse(
      HttpGet(station.port(), "/api/readings/export?format=geojson").body);
  ASSERT_EQ(readings["features"].size(), 1u) << readings.dump();
  const auto& p = readings["features"][0]["properties"];
  EXPECT_NEAR(p["value"].get<double>(), 35, 1e-9);
  EXPECT_NEAR(p["raw_value"].get<double>(), 2.85, 1e-9);
  EXPECT_EQ(p["calibration_id"], 1);
  EXPECT_DOUBLE_EQ(p["temperature_c"].get<double>(), 18);
  // Never bump tested: its readings are kept, and flagged.
  EXPECT_NE(p["sensor_flags"].get<std::string>().find("bump_overdue"),
            std::string::npos);
  // The export's parameters are checked, not ignored.
  EXPECT_EQ(HttpGet(station.port(), "/api/readings/export?format=csv&sensr=co")
                .status,
            400);
  EXPECT_EQ(
      HttpGet(station.port(), "/api/readings/export?format=csv&from=yesterday")
          .status,
      400);
  const auto csv = HttpGet(station.port(),
                           "/api/readings/export?format=csv&robot=ugv1&from="
                           "2026-01-01T00%3A00%3A00Z&sensor=co");
  EXPECT_EQ(csv.status, 200);
  EXPECT_NE(csv.body.find(",co,CO,35,ppm,"), std::string::npos) << csv.body;
}

// The readings export as rows of named cells (no field of ours is quoted).
std::vector<std::map<std::string, std::string>> ReadingRows(
    const StationProcess& station, const std::string& query) {
  const std::string body =
      HttpGet(station.port(), "/api/readings/export?format=csv" + query).body;
  std::vector<std::map<std::string, std::string>> rows;
  std::istringstream lines(body);
  std::string line;
  std::vector<std::string> header;
  auto split = [](std::string l) {
    if (!l.empty() && l.back() == '\r') l.pop_back();
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream in(l);
    while (std::getline(in, cell, ',')) cells.push_back(cell);
    if (!l.empty() && l.back() == ',') cells.push_back("");
    return cells;
  };
  if (std::getline(lines, line)) header = split(line);
  while (std::getline(lines, line)) {
    const auto cells = split(line);
    std::map<std::string, std::string> row;
    for (std::size_t i = 0; i < header.size() && i < cells.size(); ++i)
      row[header[i]] = cells[i];
    rows.push_back(std::move(row));
  }
  return rows;
}

// Waits for the ack of 'seq' (or a later one); false on timeout.
bool AckedUpTo(WsClient& ws, uint64_t seq, double timeout_s = 10) {
  const auto deadline =
      std::chrono::steady_clock::now() +
      std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000));
  while (std::chrono::steady_clock::now() < deadline) {
    const Json ack = ReadType(ws, "ack", 1);
    if (!ack.is_null() && ack["seq"].get<uint64_t>() >= seq) return true;
  }
  return false;
}

// Hazard found by a vendor's client written from the document alone: a
// heartbeat numbered like a sequenced message was refused, but moved the
// decided seq, so the robot's next warning (lower-numbered) was dropped as
// a resend: an alarm that never reached anyone. No frame of an unsequenced
// type, and none whose envelope is not whole, may move it (§ 3.7).
TEST(RobotLinkV1Test, ARefusedFrameNeverMakesAWarningADuplicate) {
  StationProcess station;
  WsClient ws(station.port(), "/robot");
  ws.SendText(Hello("ugv1", station.Provision("ugv1")).dump());
  ASSERT_FALSE(ReadType(ws, "welcome").is_null());
  const Json gas = {
      {"sensor_id", "ch4"}, {"gas", "CH4"}, {"value", 0.2}, {"unit", "%vol"}};
  // Each refused, each naming the seq it carried, none deciding it.
  struct Refused {
    std::string text, code;
    uint64_t seq;
  };
  Json no_data = Msg("ugv1", "gas", 60, gas);
  no_data.erase("data");
  const std::vector<Refused> refused = {
      {Msg("ugv1", "heartbeat", 42, Json::object()).dump(), "bad_envelope", 42},
      {[&] {
         Json j = Msg("ugv1", "gas", 50, gas);
         j["v"] = 2;
         return j.dump();
       }(),
       "unsupported_version", 50},
      {Msg("ugv1", "gas", 55, gas, 5e9).dump(), "bad_envelope", 55},
      {no_data.dump(), "bad_envelope", 60},
      {Msg("ugv1", "radar_scan", 70, {{"sensor_id", "radar0"}}).dump(),
       "unknown_type", 70},
      {Msg("ugv1", "gas", 0, gas).dump(), "bad_envelope", 0},
  };
  for (const auto& r : refused) {
    ws.SendText(r.text);
    const Json err = ReadType(ws, "error");
    ASSERT_FALSE(err.is_null()) << r.text;
    EXPECT_EQ(err["code"], r.code) << r.text << " -> " << err.dump();
    EXPECT_EQ(err["seq"], r.seq) << r.text << " -> " << err.dump();
  }
  // The robot's warning 34 is stored and acknowledged.
  const Json warning = {{"sensor_id", "ch4"}, {"gas", "CH4"},
                        {"value", 1.8},       {"unit", "%vol"},
                        {"level", "A2"},      {"threshold", 1.5},
                        {"x_m", 3},           {"y_m", 4}};
  ws.SendText(Msg("ugv1", "warning", 34, warning).dump());
  ASSERT_TRUE(AckedUpTo(ws, 34));
  const Json alarms = Get(station, "/api/alarms?source=robot");
  ASSERT_EQ(alarms["alarms"].size(), 1u) << alarms.dump();
  EXPECT_EQ(alarms["alarms"][0]["seq"], 34);
  EXPECT_EQ(Get(station, "/api/health")["duplicates_dropped"], 0);
  // A NaN from a Python robot's json.dumps: refused by field, with its
  // seq, and decided (a whole envelope), like any bad payload.
  ws.SendText(
      R"({"v":1,"type":"gas","robot":"ugv1","seq":36,"stamp":1797052180,"data":{"sensor_id":"ch4","gas":"CH4","value":NaN,"unit":"%vol"}})");
  const Json nan = ReadType(ws, "error");
  EXPECT_EQ(nan["code"], "bad_field") << nan.dump();
  EXPECT_EQ(nan["seq"], 36);
  EXPECT_NE(nan["message"].get<std::string>().find("data.value"),
            std::string::npos);
  ASSERT_TRUE(AckedUpTo(ws, 36));
  // After a decided refusal a lower seq is a resend: quietly dropped.
  ws.SendText(Msg("ugv1", "warning", 35, warning).dump());
  ASSERT_TRUE(WaitUntil(
                  [&] {
                    return Get(station, "/api/health")["duplicates_dropped"] ==
                           1;
                  },
                  5) >= 0);
  EXPECT_EQ(Get(station, "/api/alarms?source=robot")["alarms"].size(), 1u);
  // The link stayed open through all of it.
  ws.SendText(Msg("ugv1", "heading", 37, {{"yaw_rad", 0.1}}).dump());
  EXPECT_TRUE(AckedUpTo(ws, 37));
}

// A robot driving an arc at 0.5 m/s, well away from the site origin: its
// true pose (which is its odometry: no drift here) at robot time t.
struct Arc {
  double t0 = 1797052180.0;
  Json Pose(double t) const {
    const double a = 0.05 * t;  // 0.5 m/s on a 10 m radius.
    return {{"x_m", 20 + 10 * std::sin(a)},
            {"y_m", 15 + 10 * (1 - std::cos(a))},
            {"yaw_rad", a}};
  }
  Json Gas(double t, bool with_pose, const std::string& sensor) const {
    Json g = {{"sensor_id", sensor},
              {"gas", "CO2"},
              {"value", 400 + t},
              {"unit", "ppm"}};
    if (with_pose) g["odometry_pose"] = Pose(t);
    return g;
  }
};

// Hazard: readings resent after a 4 s cut landed up to 2 m from where they
// were taken (at the robot's pose before the cut). With the robot's own
// odometry pose each one is placed where it was taken; without it, one the
// station cannot place honestly is stored with its position unknown.
TEST(RobotLinkV1Test, ReadingsResentAfterACutArePlacedWhereTheyWereTaken) {
  StationProcess station;
  const std::string token = station.Provision("ugv1");
  const Arc arc;
  uint64_t seq = 1;
  std::vector<std::pair<uint64_t, double>> taken;  // seq, t
  std::vector<Json> held;                          // Sent after the cut.
  auto gas_pair = [&](double t) {
    std::vector<Json> out;
    for (bool with_pose : {true, false}) {
      taken.emplace_back(seq, t);
      out.push_back(Msg("ugv1", "gas", seq++,
                        arc.Gas(t, with_pose, with_pose ? "posed" : "bare"),
                        arc.t0 + t));
    }
    return out;
  };
  {
    WsClient ws(station.port(), "/robot");
    ws.SendText(Hello("ugv1", token).dump());
    ASSERT_FALSE(ReadType(ws, "welcome").is_null());
    for (int i = 0; i <= 50; ++i) {  // 0 .. 5 s live.
      const double t = 0.1 * i;
      ws.SendText(
          Msg("ugv1", "odometry", seq++, arc.Pose(t), arc.t0 + t).dump());
      if (i % 5 == 0)
        for (const Json& g : gas_pair(t)) ws.SendText(g.dump());
    }
    ASSERT_TRUE(AckedUpTo(ws, seq - 1));
  }                               // The link drops.
  for (int i = 1; i <= 8; ++i) {  // 5 .. 9 s: readings held in the outbox.
    for (Json& g : gas_pair(5 + 0.5 * i)) held.push_back(std::move(g));
  }
  WsClient ws(station.port(), "/robot");
  ws.SendText(Hello("ugv1", token).dump());
  ASSERT_FALSE(ReadType(ws, "welcome").is_null());
  // Reliable messages first, as a robot resends its outbox; then odometry
  // goes on (the odometry of the cut is gone: bulk is never resent).
  for (const Json& g : held) ws.SendText(g.dump());
  for (int i = 95; i <= 120; ++i) {
    const double t = 0.1 * i;
    ws.SendText(Msg("ugv1", "odometry", seq++, arc.Pose(t), arc.t0 + t).dump());
    if (i % 5 == 0)
      for (const Json& g : gas_pair(t)) ws.SendText(g.dump());
  }
  ASSERT_TRUE(AckedUpTo(ws, seq - 1));
  std::map<uint64_t, double> when(taken.begin(), taken.end());
  std::vector<std::map<std::string, std::string>> rows;
  ASSERT_GE(WaitUntil(
                [&] {
                  rows = ReadingRows(station, "&robot=ugv1");
                  return rows.size() >= taken.size();
                },
                10),
            0);
  ASSERT_EQ(rows.size(), taken.size());
  int posed = 0, bare_unknown = 0, bare_placed = 0;
  for (const auto& r : rows) {
    EXPECT_EQ(r.at("boot_id"), "b1");
    const uint64_t s = std::stoull(r.at("seq"));
    ASSERT_TRUE(when.count(s)) << s;
    const double t = when.at(s);
    const Json truth = arc.Pose(t);
    const bool cut = t > 5.01 && t < 9.49;
    if (r.at("sensor_id") == "posed") {
      ++posed;
      EXPECT_EQ(r.at("placement"), "robot_pose") << "t " << t;
      ASSERT_FALSE(r.at("x_m").empty()) << "t " << t;
      const double off =
          std::hypot(std::stod(r.at("x_m")) - truth["x_m"].get<double>(),
                     std::stod(r.at("y_m")) - truth["y_m"].get<double>());
      EXPECT_LT(off, 0.1) << "a reading with its pose at t " << t;
    } else if (cut) {
      // No pose, no odometry around its stamp: unknown, not wrong.
      ++bare_unknown;
      EXPECT_EQ(r.at("placement"), "unknown") << "t " << t;
      EXPECT_EQ(r.at("x_m"), "") << "t " << t;
      EXPECT_EQ(r.at("lat_deg"), "") << "t " << t;
    } else {
      ++bare_placed;
      EXPECT_EQ(r.at("placement"), "odometry") << "t " << t;
      ASSERT_FALSE(r.at("x_m").empty()) << "t " << t;
      const double off =
          std::hypot(std::stod(r.at("x_m")) - truth["x_m"].get<double>(),
                     std::stod(r.at("y_m")) - truth["y_m"].get<double>());
      EXPECT_LT(off, 0.1) << "a live reading at t " << t;
    }
    if (!r.at("x_m").empty()) {
      EXPECT_GT(std::hypot(std::stod(r.at("x_m")), std::stod(r.at("y_m"))), 1)
          << "at the site origin, t " << t;
    }
  }
  // 11 live, 8 held, 6 after the cut.
  EXPECT_EQ(posed, 25);
  EXPECT_EQ(bare_unknown, 8);
  EXPECT_EQ(bare_placed, 17);
  const Json health = Get(station, "/api/health");
  EXPECT_EQ(health["gas_readings_unplaced"], 8) << health.dump();
  EXPECT_EQ(health["gas_readings_placed"]["robot_pose"], 25);
  // Kept out of the gas map: only placed readings are in it.
  EXPECT_EQ(Get(station, "/api/gasmaps/CO2")["readings"], 42);
}

// Hazard: readings buffered across a station restart were stored at the
// site origin. The station keeps each boot's odometry correction in its
// database: after the restart a reading that carries the robot's pose is
// placed through the correction of its moment, and the robot's new odometry
// goes on in the same frame.
TEST(RobotLinkV1Test, ReadingsBufferedAcrossAStationRestartArePlacedRight) {
  auto first = std::make_unique<StationProcess>();
  const std::string token = first->Provision("ugv1");
  const unsigned short port = first->port();
  const std::string db = first->db_path();
  const double t0 = 1797052180.0;
  // Odometry that believes it heads along +x while the compass says 0.3
  // rad: the station's fusion turns its path, a correction 10 m from the
  // odometry origin worth metres.
  auto raw = [&](double t) -> Json {
    return {{"x_m", 10 + 0.5 * t}, {"y_m", 8}, {"yaw_rad", 0}};
  };
  uint64_t seq = 1;
  double site_x = 0, site_y = 0;
  {
    WsClient ws(port, "/robot");
    ws.SendText(Hello("ugv1", token).dump());
    ASSERT_FALSE(ReadType(ws, "welcome").is_null());
    for (int i = 0; i <= 150; ++i) {
      const double t = 0.1 * std::min(i, 120);  // Stands still at the end.
      ws.SendText(Msg("ugv1", "odometry", seq++, raw(t), t0 + 0.1 * i).dump());
      ws.SendText(
          Msg("ugv1", "heading", seq++, {{"yaw_rad", 0.3}}, t0 + 0.1 * i)
              .dump());
    }
    ASSERT_TRUE(AckedUpTo(ws, seq - 1));
    const Json pose = RobotJson(*first, "ugv1")["pose"];
    site_x = pose["x_m"].get<double>();
    site_y = pose["y_m"].get<double>();
    // It stands at raw (16, 8); the station has it elsewhere.
    ASSERT_GT(std::hypot(site_x - 16, site_y - 8), 0.5) << pose.dump();
  }
  // The correction as it stood: site = C ∘ raw, C a rotation about the
  // site origin and a shift, found from the last pose (yaw and position).
  const Json last = RobotJson(*first, "ugv1")["pose"];
  const double c_yaw = last["yaw_rad"].get<double>();
  const double c_x = site_x - (std::cos(c_yaw) * 16 - std::sin(c_yaw) * 8);
  const double c_y = site_y - (std::sin(c_yaw) * 16 + std::cos(c_yaw) * 8);
  auto expected = [&](double x, double y) {
    return std::pair{c_x + std::cos(c_yaw) * x - std::sin(c_yaw) * y,
                     c_y + std::sin(c_yaw) * x + std::cos(c_yaw) * y};
  };
  first->process().Signal(SIGTERM);
  ASSERT_EQ(first->process().Wait(15), 0) << first->log();
  // Meanwhile the robot drove on 2 m and took readings, with its pose and
  // without.
  std::vector<Json> held;
  std::map<uint64_t, std::pair<double, double>> raw_at;
  for (int i = 0; i < 8; ++i) {
    const double x = 16 + 0.25 * i, y = 8;
    Json g = {{"sensor_id", "posed"},
              {"gas", "CO2"},
              {"value", 500 + i},
              {"unit", "ppm"},
              {"odometry_pose", {{"x_m", x}, {"y_m", y}, {"yaw_rad", 0}}}};
    raw_at[seq] = {x, y};
    held.push_back(Msg("ugv1", "gas", seq++, g, t0 + 20 + i));
    Json bare = g;
    bare.erase("odometry_pose");
    bare["sensor_id"] = "bare";
    held.push_back(Msg("ugv1", "gas", seq++, bare, t0 + 20 + i));
  }
  StationProcess second(
      {"--listen", "127.0.0.1:" + std::to_string(port), "--db", db});
  WsClient ws(second.port(), "/robot");
  ws.SendText(Hello("ugv1", token).dump());
  ASSERT_FALSE(ReadType(ws, "welcome").is_null());
  for (const Json& g : held) ws.SendText(g.dump());
  ASSERT_TRUE(AckedUpTo(ws, seq - 1));
  std::vector<std::map<std::string, std::string>> rows;
  ASSERT_GE(WaitUntil(
                [&] {
                  rows = ReadingRows(second, "&robot=ugv1");
                  return rows.size() >= held.size();
                },
                10),
            0);
  ASSERT_EQ(rows.size(), held.size());
  for (const auto& r : rows) {
    if (r.at("sensor_id") == "bare") {
      EXPECT_EQ(r.at("placement"), "unknown");
      EXPECT_EQ(r.at("x_m"), "");
      continue;
    }
    EXPECT_EQ(r.at("placement"), "robot_pose");
    ASSERT_FALSE(r.at("x_m").empty());
    const auto [x, y] = raw_at.at(std::stoull(r.at("seq")));
    const auto [ex, ey] = expected(x, y);
    EXPECT_LT(
        std::hypot(std::stod(r.at("x_m")) - ex, std::stod(r.at("y_m")) - ey),
        0.1)
        << "reading " << r.at("seq") << " at (" << r.at("x_m") << ", "
        << r.at("y_m") << "), expected (" << ex << ", " << ey << ")";
    EXPECT_GT(std::hypot(std::stod(r.at("x_m")), std::stod(r.at("y_m"))), 1);
  }
  // The robot's odometry after the restart goes on in the same frame, and
  // its compass (which made the correction) does not turn it twice.
  for (int i = 0; i <= 40; ++i) {
    const double t = 16 + 0.05 * i;  // 1 m further.
    ws.SendText(
        Msg("ugv1", "odometry", seq++, raw(t), t0 + 30 + 0.1 * i).dump());
    ws.SendText(
        Msg("ugv1", "heading", seq++, {{"yaw_rad", 0.3}}, t0 + 30 + 0.1 * i)
            .dump());
  }
  ASSERT_TRUE(AckedUpTo(ws, seq - 1));
  const Json pose = RobotJson(second, "ugv1")["pose"];
  const auto [px, py] = expected(19, 8);
  EXPECT_LT(std::hypot(pose["x_m"].get<double>() - px,
                       pose["y_m"].get<double>() - py),
            0.1)
      << pose.dump() << " expected (" << px << ", " << py << ")";
  EXPECT_NEAR(pose["yaw_rad"].get<double>(), c_yaw, 0.01);
}

}  // namespace
}  // namespace canary
