// The link as it fails in a mine: a robot that goes silent without closing
// (out of radio range) and a station that restarts under a running robot.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "tests/support/durability.h"
#include "tests/support/station_process.h"

namespace canary {
namespace {

using Json = nlohmann::json;
using testing::Health;
using testing::HttpGet;
using testing::StationProcess;
using testing::WaitUntil;

// Polls 'predicate' every 100 ms; returns the seconds it took, or -1.
bool RobotConnected(const StationProcess& s, const std::string& id) {
  const Json body = Json::parse(HttpGet(s.port(), "/api/robots").body);
  for (const auto& r : body["robots"]) {
    if (r["id"] == id) return r["connected"].get<bool>();
  }
  return false;
}

TEST(StationLinkTest, ASilentRobotIsMarkedDisconnectedAndComesBack) {
  StationProcess station;
  auto sim =
      station.StartSim({"--robots", "ugv1", "--speed", "1", "--duration", "0"});
  ASSERT_GE(WaitUntil([&] { return RobotConnected(station, "ugv1"); }, 10), 0);
  // Frozen robot: its TCP connection stays open but nothing moves on it,
  // not even pong replies. The station's idle timeout (10 s) must notice.
  sim->Signal(SIGSTOP);
  const double lost_after =
      WaitUntil([&] { return !RobotConnected(station, "ugv1"); }, 25);
  EXPECT_GE(lost_after, 5.0);  // Not before the timeout ...
  EXPECT_GT(lost_after, 0) << "the station never noticed the silent robot";
  EXPECT_LE(lost_after, 25.0);  // ... and not much after it.
  // The robot wakes up, finds its link dead, reconnects and says hello again.
  const uint64_t before = Health(station)["messages_accepted"];
  sim->Signal(SIGCONT);
  EXPECT_GE(WaitUntil([&] { return RobotConnected(station, "ugv1"); }, 20), 0);
  EXPECT_GE(WaitUntil(
                [&] {
                  return Health(station)["messages_accepted"].get<uint64_t>() >
                         before + 20;
                },
                10),
            0);
  sim->Signal(SIGTERM);
  EXPECT_EQ(sim->Wait(10), 0);
}

TEST(StationLinkTest, RobotsReconnectToARestartedStationAndHistoryStays) {
  StationProcess first;
  auto sim = first.StartSim(
      {"--robots", "ugv1", "--speed", "20", "--duration", "0", "--seed", "5"});
  // 20 x real time: the methane feeder (about 150 simulated seconds in) is
  // reached within 10 s.
  ASSERT_GE(
      WaitUntil([&] { return Health(first)["alarms_total"].get<int>() > 0; },
                30),
      0)
      << first.log();
  const int alarms_before =
      Json::parse(HttpGet(first.port(), "/api/alarms?limit=1").body)["total"]
          .get<int>();
  first.process().Signal(SIGTERM);
  ASSERT_EQ(first.process().Wait(10), 0);

  // A new station on the same port and the same database file.
  StationProcess second({"--listen",
                         "127.0.0.1:" + std::to_string(first.port()), "--db",
                         first.db_path()});
  ASSERT_EQ(second.port(), first.port());
  EXPECT_GE(WaitUntil([&] { return RobotConnected(second, "ugv1"); }, 15), 0)
      << "the robot did not reconnect";
  const Json alarms =
      Json::parse(HttpGet(second.port(), "/api/alarms?limit=1000").body);
  EXPECT_GE(alarms["total"].get<int>(), alarms_before);
  // Robot messages flow into the new station; none is refused as a duplicate
  // of what the old station took (the sequence continues, same boot).
  EXPECT_GE(
      WaitUntil(
          [&] { return Health(second)["messages_accepted"].get<int>() > 100; },
          10),
      0);
  EXPECT_EQ(Health(second)["messages_rejected"], 0) << Health(second).dump();
  sim->Signal(SIGTERM);
  EXPECT_EQ(sim->Wait(10), 0);
}

TEST(StationLinkTest, AGasAlarmRaisedDuringAnOutageArrivesAfterIt) {
  StationProcess station;
  // 20 x real time. The robot reaches the methane feeder about 150 simulated
  // seconds in; the link is down from 120 s to 170 s (2.5 s of wall time).
  auto sim = station.StartSim(
      {"--robots", "ugv1", "--speed", "20", "--duration", "220", "--seed", "7",
       "--link-outage", "120,50", "--flush-timeout", "40"});
  ASSERT_GE(WaitUntil([&] { return RobotConnected(station, "ugv1"); }, 10), 0);
  // The station sees the robot go (the cut sends no close frame: the idle
  // timeout finds it) ...
  EXPECT_GE(WaitUntil([&] { return !RobotConnected(station, "ugv1"); }, 30), 0);
  const int alarms_during_outage = Health(station)["alarms_total"].get<int>();
  // ... and come back, with what it measured meanwhile.
  ASSERT_EQ(sim->Wait(60), 0) << station.log();
  const Json body =
      Json::parse(HttpGet(station.port(), "/api/alarms?limit=100").body);
  ASSERT_GT(body["total"].get<int>(), alarms_during_outage) << body.dump();
  bool methane = false;
  for (const auto& a : body["alarms"]) methane = methane || a["gas"] == "CH4";
  EXPECT_TRUE(methane) << body.dump();
  // Nothing refused, no reliable message lost (the sim exits 0 only when
  // every one is acknowledged). Bulk data of the outage is stale and gone
  // by design.
  const Json robots = Json::parse(HttpGet(station.port(), "/api/robots").body);
  ASSERT_EQ(robots["robots"].size(), 1u);
  EXPECT_EQ(robots["robots"][0]["messages_rejected"], 0) << robots.dump();
  std::ifstream sim_log(station.dir() / "sim.log");
  std::stringstream text;
  text << sim_log.rdbuf();
  EXPECT_NE(text.str().find("outbox dropped 0,"), std::string::npos)
      << text.str();
}

TEST(StationLinkTest, AReadingResentToARestartedStationRaisesItsAlarmOnce) {
  StationProcess first;
  auto hello = Json{{"v", 1},
                    {"type", "hello"},
                    {"robot", "ugv5"},
                    {"seq", 0},
                    {"stamp", 1797052180.0},
                    {"data",
                     {{"kind", "ugv"},
                      {"boot_id", "boot-42"},
                      {"token", first.Provision("ugv5")}}}};
  auto gas = Json{{"v", 1},
                  {"type", "gas"},
                  {"robot", "ugv5"},
                  {"seq", 5},
                  {"stamp", 1797052181.0},
                  {"data",
                   {{"sensor_id", "h2s"},
                    {"gas", "H2S"},
                    {"value", 25.0},
                    {"unit", "ppm"}}}};
  auto until_ack = [](testing::WsClient& ws, uint64_t seq) {
    for (int i = 0; i < 30; ++i) {
      auto frame = ws.Read(1);
      if (!frame) continue;
      const Json j = Json::parse(*frame);
      if (j["type"] == "ack" && j["seq"].get<uint64_t>() >= seq) return true;
    }
    return false;
  };
  {
    testing::WsClient ws(first.port(), "/robot");
    ws.SendText(hello.dump());
    ws.SendText(gas.dump());
    ASSERT_TRUE(until_ack(ws, 5));
  }
  ASSERT_EQ(Health(first)["alarms_total"], 1);
  first.process().Signal(SIGTERM);
  ASSERT_EQ(first.process().Wait(10), 0);
  // The restarted station remembers the last seq of a boot, and would drop
  // the resend at once. To reach the alarms' own (robot, boot, seq) index, a
  // second boot says hello in between, so the station's remembered seq is
  // that boot's; then the robot, back on boot-42, sends the reading again.
  StationProcess second({"--db", first.db_path()});
  {
    Json other = hello;
    other["data"]["boot_id"] = "boot-43";
    testing::WsClient ws(second.port(), "/robot");
    ws.SendText(other.dump());
    ASSERT_TRUE(ws.Read(5).has_value());  // welcome
  }
  testing::WsClient ws(second.port(), "/robot");
  ws.SendText(hello.dump());
  const Json welcome = Json::parse(*ws.Read(5));
  ASSERT_EQ(welcome["last_seq"], 0) << welcome.dump();  // Boot-42 forgotten.
  // Had the alarm still been open, the restarted station would carry it on
  // (it looks for an active alarm of that sensor first). An operator closes
  // it here, so the resend raises anew and meets the index.
  const auto acked =
      testing::HttpPost(second.port(), "/api/alarms/1/ack", "{}");
  ASSERT_EQ(acked.status, 200) << acked.body;
  EXPECT_EQ(Json::parse(acked.body)["alarm"]["state"], "cleared");
  ws.SendText(gas.dump());
  ASSERT_TRUE(until_ack(ws, 5));
  const Json alarms = Json::parse(HttpGet(second.port(), "/api/alarms").body);
  EXPECT_EQ(alarms["total"], 1) << alarms.dump();
  EXPECT_EQ(Health(second)["duplicates_dropped"], 1);
  EXPECT_EQ(Health(second)["storage_errors"], 0);
}

// An alarm open when the station stopped goes on after the restart: the
// same hazard on the same sensor escalates it rather than raising another.
TEST(StationLinkTest, ARestartedStationCarriesOnAnOpenAlarm) {
  StationProcess first;
  auto msg = [](const std::string& type, uint64_t seq, double stamp,
                Json data) {
    return Json{{"v", 1},     {"type", type},   {"robot", "ugv6"},
                {"seq", seq}, {"stamp", stamp}, {"data", std::move(data)}};
  };
  const std::string token = first.Provision("ugv6");  // Kept in the file.
  auto hello = [&](const std::string& boot) {
    return msg("hello", 0, 1797052180.0,
               {{"kind", "ugv"}, {"boot_id", boot}, {"token", token}});
  };
  auto h2s = [&](uint64_t seq, double stamp, double ppm) {
    return msg("gas", seq, stamp,
               {{"sensor_id", "h2s"},
                {"gas", "H2S"},
                {"value", ppm},
                {"unit", "ppm"}});
  };
  auto drain = [](testing::WsClient& ws, uint64_t seq) {
    for (int i = 0; i < 30; ++i) {
      auto frame = ws.Read(1);
      if (!frame) continue;
      const Json j = Json::parse(*frame);
      if (j["type"] == "ack" && j["seq"].get<uint64_t>() >= seq) return true;
    }
    return false;
  };
  {
    testing::WsClient ws(first.port(), "/robot");
    ws.SendText(hello("boot-1").dump());
    ws.SendText(h2s(1, 1797052181.0, 12).dump());  // A1.
    ASSERT_TRUE(drain(ws, 1));
  }
  first.process().Signal(SIGTERM);
  ASSERT_EQ(first.process().Wait(10), 0);
  StationProcess second({"--db", first.db_path()});
  testing::WsClient ws(second.port(), "/robot");
  ws.SendText(hello("boot-2").dump());
  ws.SendText(h2s(1, 1797052190.0, 14).dump());  // Still A1: carried on.
  ws.SendText(h2s(2, 1797052191.0, 26).dump());  // A2: escalated.
  ASSERT_TRUE(drain(ws, 2));
  const Json alarms = Json::parse(HttpGet(second.port(), "/api/alarms").body);
  ASSERT_EQ(alarms["total"], 1) << alarms.dump();
  EXPECT_EQ(alarms["alarms"][0]["level"], "A2");
  EXPECT_EQ(alarms["alarms"][0]["state"], "active");
  const Json one =
      Json::parse(HttpGet(second.port(), "/api/alarms/1").body)["alarm"];
  ASSERT_EQ(one["history"].size(), 2u) << one.dump();
  EXPECT_EQ(one["history"][0]["type"], "raised");
  EXPECT_EQ(one["history"][1]["type"], "escalated");
}

}  // namespace
}  // namespace canary
