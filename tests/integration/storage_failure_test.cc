// A full disk under a running station (issue 4): a simulated robot raises a
// steady stream of its own gas warnings while the station's file writes fail,
// as they do when the disk fills. The station must say so (log, /api/health,
// the dashboard's feed), keep showing the alarms it could not store, hold the
// robot's acknowledgement so the robot keeps them, and once there is room
// again store every one of them exactly once.
//
// The disk is "filled" with RLIMIT_FSIZE 0 on the station process (prlimit):
// every write to a regular file then fails with EFBIG, the same failure path
// in SQLite as ENOSPC, and it needs no privileges or small file system. The
// station's log goes through a pipe (StationProcess relay_log), so the limit
// does not silence the log as well.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/resource.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "tests/support/durability.h"
#include "tests/support/station_process.h"

namespace canary {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using testing::Db;
using testing::Health;
using testing::ReadRobotSide;
using testing::StationProcess;
using testing::Tail;
using testing::WaitUntil;

// Sets the station's file-size limit (the soft one; the hard one stays
// unlimited so it can be raised again).
void SetFileSizeLimit(pid_t pid, rlim_t bytes) {
  const rlimit limit{bytes, RLIM_INFINITY};
  ASSERT_EQ(prlimit(pid, RLIMIT_FSIZE, &limit, nullptr), 0)
      << std::strerror(errno);
}

// Checks that every warning the robot logged is in the database at
// 'db_path' exactly once and nothing else is; returns how many it logged.
std::size_t ExpectEachWarningStoredOnce(const fs::path& db_path,
                                        const fs::path& warnings) {
  const auto logged = testing::LoggedWarnings(warnings);
  Db db(db_path);
  EXPECT_EQ(db.error(), "");
  if (!db.error().empty()) return logged.size();
  EXPECT_EQ(testing::DuplicateAlarms(db), std::vector<std::string>{});
  std::map<testing::WarningKey, int> stored;
  for (const auto& w : testing::StoredWarnings(db)) stored[w.key]++;
  std::size_t missing = 0;
  for (const auto& key : logged) {
    if (stored[key] != 1 && ++missing <= 10)
      ADD_FAILURE() << "stored " << stored[key]
                    << " times: " << testing::ToString(key);
  }
  EXPECT_EQ(missing, 0u);
  EXPECT_EQ(stored.size(), logged.size());
  return logged.size();
}

TEST(StorageFailureTest, AFullDiskHoldsAlarmsVisiblyAndLosesNone) {
  StationProcess station({}, /*relay_log=*/true);
  const fs::path state = station.dir() / "robot-state";
  const fs::path warnings = station.dir() / "warnings.jsonl";
  const fs::path sim_log = station.dir() / "sim.log";
  const fs::path station_log = station.dir() / "station.log";
  // 60 simulated seconds at 4x (15 s of wall time), two storm warnings a
  // simulated second: eight a second reach the station.
  auto sim =
      station.StartSim({"--robots", "ugv1", "--speed", "4", "--duration", "60",
                        "--seed", "5", "--warning-storm", "2", "--state-dir",
                        state.string(), "--warnings-log", warnings.string()});
  ASSERT_GE(
      WaitUntil(
          [&] { return Health(station).value("warnings_stored", 0) >= 8; }, 20),
      0)
      << "no warnings stored\n"
      << Tail(station_log) << Tail(sim_log);
  const Json before = Health(station);
  EXPECT_EQ(before.value("status", ""), "ok") << before.dump();
  EXPECT_EQ(before["storage"].value("failing", true), false);

  // The disk is full.
  SetFileSizeLimit(station.process().pid(), 0);
  Json failing;
  ASSERT_GE(WaitUntil(
                [&] {
                  failing = Health(station);
                  return failing["storage"].value("failing", false) &&
                         failing["storage"].value("alarms_unstored", 0) >= 3;
                },
                10),
            0)
      << "the station did not notice\n"
      << failing.dump() << Tail(station_log);
  EXPECT_EQ(failing.value("status", ""), "degraded");
  EXPECT_TRUE(failing["storage"]["last_error"].is_string()) << failing.dump();
  EXPECT_GT(failing.value("storage_errors", 0), 0);
  const std::string log_failing = testing::ReadText(station_log);
  EXPECT_NE(log_failing.find("DATABASE FAILING"), std::string::npos)
      << Tail(station_log);
  EXPECT_NE(log_failing.find("ALARM NOT STORED"), std::string::npos);

  // What the station has not stored, it has not acknowledged: the robot's
  // ack stands still (its outbox keeps the warnings).
  const uint64_t acked_while_failing = ReadRobotSide(state / "ugv1").acked;
  std::this_thread::sleep_for(std::chrono::seconds(2));
  EXPECT_EQ(ReadRobotSide(state / "ugv1").acked, acked_while_failing);

  // A dashboard opened now sees the unstored alarms, flagged.
  {
    testing::WsClient live(station.port(), "/live");
    Json snapshot = Json::object();
    for (int i = 0; i < 5 && snapshot.value("type", "") != "snapshot"; ++i) {
      const auto frame = live.Read(5);
      ASSERT_TRUE(frame.has_value());
      snapshot = Json::parse(*frame);  // "hello" comes first.
    }
    ASSERT_EQ(snapshot.value("type", ""), "snapshot");
    int unstored = 0;
    for (const auto& a : snapshot["alarms"])
      if (a.value("stored", true) == false && a["id"].is_null()) unstored++;
    EXPECT_GE(unstored, 3) << snapshot.dump();
  }

  // Room again: the held alarms are stored, the robot's ack moves on, and
  // the robot ends its run with everything acknowledged.
  SetFileSizeLimit(station.process().pid(), RLIM_INFINITY);
  Json recovered;
  ASSERT_GE(WaitUntil(
                [&] {
                  recovered = Health(station);
                  return !recovered["storage"].value("failing", true) &&
                         recovered["storage"].value("alarms_unstored", 1) == 0;
                },
                15),
            0)
      << recovered.dump() << Tail(station_log);
  // The station's acks reach the robot a moment after it has stored.
  EXPECT_GE(WaitUntil(
                [&] {
                  return ReadRobotSide(state / "ugv1").acked >
                         acked_while_failing;
                },
                10),
            0)
      << "the robot's ack did not move on";
  const auto sim_status = sim->Wait(60);
  ASSERT_TRUE(sim_status.has_value()) << Tail(sim_log);
  EXPECT_EQ(*sim_status, 0) << "not every warning was acknowledged\n"
                            << Tail(sim_log) << Tail(station_log);
  // The history had a gap while it lasted: the station keeps saying so.
  const Json after = Health(station);
  EXPECT_EQ(after.value("status", ""), "degraded");
  EXPECT_TRUE(after["storage"]["last_error"].is_string());
  EXPECT_NE(testing::ReadText(station_log).find("database writes work again"),
            std::string::npos);

  // Every warning the robot raised is in the database exactly once.
  {
    Db db(station.db_path());
    ASSERT_EQ(db.error(), "");
    EXPECT_EQ(testing::IntegrityCheck(db), "ok\n");
  }
  EXPECT_GE(ExpectEachWarningStoredOnce(station.db_path(), warnings), 100u)
      << "the storm was short";
}

// Issue 26, defect 8: a database that cannot be written at start-up (a disk
// remounted read-only after errors, a full disk, a file the station may not
// write) made the station exit with 2. It now starts, says so, shows what
// the robots send and stores it once it can: nothing the robots raised is
// lost. (The station is started through prlimit with RLIMIT_FSIZE 0: its
// writes fail from the first, as they would on a read-only disk.)
TEST(StorageFailureTest, ADatabaseThatCannotBeWrittenAtStartUpRunsDegraded) {
  StationProcess station({}, /*relay_log=*/true);
  const fs::path state = station.dir() / "robot-state";
  const fs::path warnings = station.dir() / "warnings.jsonl";
  const fs::path sim_log = station.dir() / "sim.log";
  const fs::path station_log = station.dir() / "station.log";
  station.Provision("ugv1");
  station.Restart({"/usr/bin/prlimit", "--fsize=0:unlimited"});
  Json health = Health(station);
  ASSERT_TRUE(health["storage"].value("failing", false)) << health.dump();
  EXPECT_NE(health["storage"].value("last_error", "").find("read-only"),
            std::string::npos)
      << health.dump();
  EXPECT_EQ(health.value("status", ""), "degraded");
  EXPECT_NE(testing::ReadText(station_log).find("DATABASE READ-ONLY"),
            std::string::npos)
      << Tail(station_log);

  // A robot's warnings are shown, held, never acknowledged.
  auto sim =
      station.StartSim({"--robots", "ugv1", "--speed", "4", "--duration", "20",
                        "--seed", "7", "--warning-storm", "2", "--state-dir",
                        state.string(), "--warnings-log", warnings.string()});
  ASSERT_GE(WaitUntil(
                [&] {
                  health = Health(station);
                  return health["storage"].value("alarms_unstored", 0) >= 3;
                },
                20),
            0)
      << health.dump() << Tail(station_log) << Tail(sim_log);
  const auto alarms = testing::HttpGet(station.port(), "/api/alarms?limit=5");
  EXPECT_EQ(alarms.status, 200) << alarms.body;
  EXPECT_EQ(ReadRobotSide(state / "ugv1").acked, 0u);

  // The disk is writable again: a restart stores every warning once.
  station.Restart();
  const auto sim_status = sim->Wait(90);
  ASSERT_TRUE(sim_status.has_value()) << Tail(sim_log);
  EXPECT_EQ(*sim_status, 0) << "not every warning was acknowledged\n"
                            << Tail(sim_log) << Tail(station_log);
  EXPECT_GE(ExpectEachWarningStoredOnce(station.db_path(), warnings), 20u)
      << "the storm was short";
}

// Issue 26, defect 2: another process holding BEGIN EXCLUSIVE for 10 s while
// warnings arrived made /api/health take 9.8 s and stalled the live feed:
// every write on the pipeline waited out the 5 s busy timeout in turn. Now
// the pipeline waits once a second at most, the live picture goes on, the
// alarms are shown unstored and held, and stored once each afterwards.
TEST(StorageFailureTest, AnotherProcessHoldingTheWriteLockFreezesNothing) {
  StationProcess station({}, /*relay_log=*/true);
  const fs::path state = station.dir() / "robot-state";
  const fs::path warnings = station.dir() / "warnings.jsonl";
  const fs::path sim_log = station.dir() / "sim.log";
  const fs::path station_log = station.dir() / "station.log";
  auto sim =
      station.StartSim({"--robots", "ugv1", "--speed", "4", "--duration", "40",
                        "--seed", "9", "--warning-storm", "2", "--state-dir",
                        state.string(), "--warnings-log", warnings.string()});
  ASSERT_GE(
      WaitUntil(
          [&] { return Health(station).value("warnings_stored", 0) >= 4; }, 20),
      0)
      << Tail(station_log) << Tail(sim_log);
  testing::WsClient live(station.port(), "/live");

  sqlite3* other = nullptr;
  ASSERT_EQ(sqlite3_open(station.db_path().c_str(), &other), SQLITE_OK);
  sqlite3_busy_timeout(other, 5000);
  ASSERT_EQ(sqlite3_exec(other, "BEGIN EXCLUSIVE", nullptr, nullptr, nullptr),
            SQLITE_OK)
      << sqlite3_errmsg(other);
  double slowest_s = 0;
  int frames = 0, health_answers = 0;
  Json during;
  const auto locked_at = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - locked_at <
         std::chrono::seconds(8)) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto h = testing::HttpGet(station.port(), "/api/health");
    slowest_s = std::max(slowest_s, std::chrono::duration<double>(
                                        std::chrono::steady_clock::now() - t0)
                                        .count());
    if (h.status == 200) {
      ++health_answers;
      during = Json::parse(h.body);
    }
    const auto read_until =
        std::chrono::steady_clock::now() + std::chrono::milliseconds(250);
    while (std::chrono::steady_clock::now() < read_until)
      frames += live.Read(0.05).has_value() ? 1 : 0;
  }
  const uint64_t acked_while_locked = ReadRobotSide(state / "ugv1").acked;
  ASSERT_EQ(sqlite3_exec(other, "COMMIT", nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(other);

  // Generous bounds (a loaded machine): without the gate it was 14.8 s.
  EXPECT_LT(slowest_s, 3.0) << "the pipeline stalled";
  EXPECT_GE(health_answers, 10);
  EXPECT_GE(frames, 20) << "the live feed stalled";
  EXPECT_TRUE(during["storage"].value("failing", false)) << during.dump();
  EXPECT_GE(during["storage"].value("alarms_unstored", 0), 1) << during.dump();
  EXPECT_NE(during["storage"].value("last_error", "").find("locked"),
            std::string::npos)
      << during.dump();

  // Afterwards every warning is stored once and the robot's ack moves on.
  const auto sim_status = sim->Wait(90);
  ASSERT_TRUE(sim_status.has_value()) << Tail(sim_log);
  EXPECT_EQ(*sim_status, 0) << "not every warning was acknowledged\n"
                            << Tail(sim_log) << Tail(station_log);
  EXPECT_GT(ReadRobotSide(state / "ugv1").acked, acked_while_locked);
  ExpectEachWarningStoredOnce(station.db_path(), warnings);
}

}  // namespace
}  // namespace canary
