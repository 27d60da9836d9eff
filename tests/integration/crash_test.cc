// Durability end to end (issue 4): three simulated robots raise a storm of
// their own gas warnings (canary-sim --warning-storm) through their on-disk
// outboxes and the real robot link; the station is killed with SIGKILL
// mid-storm, once each robot has had many warnings acknowledged, and a new
// station takes over the same database file and port while the robots keep
// going. Checked straight in SQLite, not through the HTTP API:
//  - every warning the station had acknowledged before it died (seq <= the
//    robot's 'acked' file, robot-link/client/outbox_store.h) is in the
//    database exactly as the dead station left it;
//  - once the robots' outboxes have drained, every warning the robots logged
//    (--warnings-log) is in the alarms table exactly once, nothing else is,
//    no (robot, boot_id, seq) is there twice, and the file passes
//    PRAGMA integrity_check, after the crash and at the end.
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "common/time.h"
#include "tests/support/durability.h"
#include "tests/support/station_process.h"

namespace canary {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using testing::BinDir;
using testing::ChildProcess;
using testing::CountOccurrences;
using testing::Db;
using testing::DuplicateAlarms;
using testing::IntegrityCheck;
using testing::LineCount;
using testing::LoggedWarnings;
using testing::ReadRobotSide;
using testing::ReadText;
using testing::RobotSide;
using testing::SecondsSince;
using testing::StationProcess;
using testing::StoredWarning;
using testing::StoredWarnings;
using testing::Tail;
using testing::ToString;
using testing::WaitUntil;
using testing::WarningKey;

const std::vector<std::string> kRobots = {"ugv1", "ugv2", "ugv3"};
// Simulated time runs 4 x the wall clock for 64 s (16 s of wall time); each
// robot raises 15 storm warnings per simulated second (60 a second of wall
// time, 180 for the team, each one an fsynced outbox append at the robot and
// a committed transaction at the station), besides the warnings of the
// scenario's own gas sources.
constexpr const char* kSpeed = "4";
constexpr const char* kDurationS = "64";
constexpr const char* kStormHz = "15";
// The station is killed once each robot has this many warnings acknowledged.
constexpr std::size_t kAckedPerRobotBeforeKill = 100;

using Clock = std::chrono::steady_clock;

std::map<std::string, RobotSide> ReadRobotSides(const fs::path& state_dir) {
  std::map<std::string, RobotSide> out;
  for (const auto& id : kRobots) out[id] = ReadRobotSide(state_dir / id);
  return out;
}

// Starts canary-station on 127.0.0.1:'port' with the database 'db' (an
// existing one: StationProcess always makes a fresh one) and waits until it
// listens. The port was the dead station's and is normally free at once; if
// something else holds it for a moment, tries again, up to 'timeout_s'.
std::unique_ptr<ChildProcess> StartStationOn(unsigned short port,
                                             const fs::path& db,
                                             const fs::path& dir,
                                             double timeout_s,
                                             std::string* why) {
  const auto start = Clock::now();
  const fs::path log = dir / "station-restarted.log";
  for (int attempt = 1;; ++attempt) {
    const fs::path port_file =
        dir / ("restarted.port." + std::to_string(attempt));
    auto station = std::make_unique<ChildProcess>(
        BinDir() + "/canary-station",
        std::vector<std::string>{
            "--listen", "127.0.0.1:" + std::to_string(port), "--port-file",
            port_file.string(), "--db", db.string()},
        log.string());
    while (SecondsSince(start) < timeout_s) {
      std::ifstream in(port_file);
      int written = 0;
      if (in >> written && written == port) return station;
      if (station->Wait(0).has_value()) break;  // Exited: try again.
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (SecondsSince(start) >= timeout_s) {
      *why = "canary-station did not start on port " + std::to_string(port) +
             " within " + std::to_string(timeout_s) + " s (" +
             std::to_string(attempt) + " attempts)\n" + Tail(log);
      return nullptr;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
}

TEST(CrashTest, AcknowledgedWarningsSurviveSigkillAndAllAreStoredOnce) {
  const auto test_start = Clock::now();
  StationProcess first;
  const fs::path warnings = first.dir() / "warnings.jsonl";
  const fs::path state = first.dir() / "robot-state";
  const fs::path sim_log = first.dir() / "sim.log";
  auto sim = first.StartSim(
      {"--robots", "ugv1,ugv2,ugv3", "--speed", kSpeed, "--duration",
       kDurationS, "--seed", "3", "--warning-storm", kStormHz, "--state-dir",
       state.string(), "--warnings-log", warnings.string()});

  // Until every robot has had at least kAckedPerRobotBeforeKill of its
  // warnings acknowledged (by its own 'acked' file; the seqs from the live
  // database, read beside the running station).
  auto count_warnings = [](Db& db, const std::string& robot,
                           const RobotSide& side,
                           const char* seq_vs_ack) -> std::size_t {
    if (side.boot_id.empty()) return 0;
    const auto rows = db.Query(
        "SELECT COUNT(*) FROM alarms WHERE source = 'robot' AND robot = '" +
        robot + "' AND boot_id = '" + side.boot_id + "' AND seq " + seq_vs_ack +
        " " + std::to_string(side.acked));
    return rows.empty() ? 0 : std::stoull(rows[0][0]);
  };
  const double ready_s = WaitUntil(
      [&] {
        Db db(first.db_path());
        const auto sides = ReadRobotSides(state);
        for (const auto& id : kRobots) {
          if (count_warnings(db, id, sides.at(id), "<=") <
              kAckedPerRobotBeforeKill)
            return false;
        }
        return true;
      },
      30);
  ASSERT_GE(ready_s, 0) << "the robots' warnings were not acknowledged\n"
                        << first.log().substr(0, 3000) << Tail(sim_log);

  // The crash: no shutdown, no checkpoint, mid-storm, and between two of the
  // station's acks (it acknowledges every 100 ms) while the database holds
  // warnings it has stored but not yet acknowledged. Those come again after
  // the restart and must not be stored twice.
  std::size_t logged_before_kill = 0;
  bool killed = false;
  const auto kill_start = Clock::now();
  while (!killed && SecondsSince(kill_start) < 20) {
    ASSERT_FALSE(sim->Wait(0).has_value()) << "the sims ended before the kill\n"
                                           << Tail(sim_log);
    const auto before = ReadRobotSides(state);
    // An ack arrives: the station's tick has just gone by.
    if (WaitUntil([&] { return ReadRobotSides(state) != before; }, 2, 2) < 0)
      continue;
    const auto tick = Clock::now();
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    const auto acked = ReadRobotSides(state);  // That tick's acks, all robots.
    Db db(first.db_path());
    while (SecondsSince(tick) < 0.075 && ReadRobotSides(state) == acked) {
      std::size_t stored_unacked = 0;
      for (const auto& id : kRobots)
        stored_unacked += count_warnings(db, id, acked.at(id), ">");
      if (stored_unacked > 0) {
        logged_before_kill = LineCount(warnings);
        first.process().Signal(SIGKILL);
        killed = true;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  ASSERT_TRUE(killed) << "no moment with stored but unacknowledged warnings";
  ASSERT_EQ(first.process().Wait(10), 128 + SIGKILL);
  const double killed_at_s = SecondsSince(test_start);
  // Acks the station wrote just before it died may still sit in the robots'
  // sockets: read the robots' side once it has settled (they are all acks of
  // the dead station; none can come from anywhere else now).
  auto at_kill = ReadRobotSides(state);
  for (int i = 0; i < 40; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
    auto again = ReadRobotSides(state);
    if (again == at_kill) break;
    at_kill = std::move(again);
  }
  for (const auto& id : kRobots) {
    ASSERT_FALSE(at_kill.at(id).boot_id.empty()) << id;
    ASSERT_GT(at_kill.at(id).acked, 0u) << id;
  }

  // The database exactly as the dead station left it, copied (main file,
  // WAL and shared-memory index) so that looking at it, which replays the
  // WAL, leaves the original to the next station.
  const fs::path crashed = first.dir() / "crashed";
  fs::create_directories(crashed);
  for (const char* suffix : {"", "-wal", "-shm"}) {
    const fs::path from = first.db_path() + suffix;
    if (fs::exists(from))
      fs::copy_file(from, crashed / ("canary.db" + std::string(suffix)));
  }
  // Per robot: the (boot_id, seq) of its warnings the dead station stored.
  std::map<std::string, std::set<std::pair<std::string, uint64_t>>>
      stored_at_kill;
  std::size_t stored_at_kill_total = 0;
  {
    Db db(crashed / "canary.db");
    ASSERT_EQ(db.error(), "");
    EXPECT_EQ(IntegrityCheck(db), "ok\n") << "after the crash";
    EXPECT_EQ(DuplicateAlarms(db), std::vector<std::string>{});
    for (const auto& w : StoredWarnings(db)) {
      stored_at_kill[std::get<0>(w.key)].insert({std::get<1>(w.key), w.seq});
      stored_at_kill_total++;
    }
    ASSERT_EQ(db.error(), "");
  }

  // A new station on the same database file and port; the robots, still
  // running, reconnect by themselves and resend what was not acknowledged.
  std::string why;
  auto second =
      StartStationOn(first.port(), first.db_path(), first.dir(), 20, &why);
  ASSERT_NE(second, nullptr) << why;
  const double restarted_at_s = SecondsSince(test_start);
  const fs::path second_log = first.dir() / "station-restarted.log";

  // The sims end their run and wait (10 s at most) until the station has
  // acknowledged everything: exit status 0.
  const auto sim_status = sim->Wait(60);
  ASSERT_TRUE(sim_status.has_value()) << "the sims did not finish\n"
                                      << Tail(sim_log) << Tail(second_log);
  ASSERT_EQ(*sim_status, 0) << "not every warning was acknowledged\n"
                            << Tail(sim_log) << Tail(second_log);

  // Everything the robots logged against what the database holds.
  const std::vector<WarningKey> logged = LoggedWarnings(warnings);
  Db db(first.db_path());
  ASSERT_EQ(db.error(), "");
  EXPECT_EQ(IntegrityCheck(db), "ok\n") << "at the end";
  EXPECT_EQ(DuplicateAlarms(db), std::vector<std::string>{});
  const std::vector<StoredWarning> stored = StoredWarnings(db);
  ASSERT_EQ(db.error(), "");

  std::map<WarningKey, std::size_t> logged_count;
  for (const auto& k : logged) logged_count[k]++;
  std::map<WarningKey, std::vector<uint64_t>> stored_seqs;
  for (const auto& w : stored) stored_seqs[w.key].push_back(w.seq);
  // The log names each warning once (else the comparison below would be
  // blind to a duplicate).
  for (const auto& [key, n] : logged_count)
    ASSERT_EQ(n, 1u) << "logged twice: " << ToString(key);
  std::size_t missing = 0, duplicated = 0, unexpected = 0;
  for (const auto& [key, n] : logged_count) {
    const auto it = stored_seqs.find(key);
    if (it == stored_seqs.end()) {
      // Lost: the robots had it acknowledged (their outboxes drained).
      if (++missing <= 10) ADD_FAILURE() << "not stored: " << ToString(key);
    } else if (it->second.size() != 1) {
      if (++duplicated <= 10)
        ADD_FAILURE() << "stored " << it->second.size()
                      << " times: " << ToString(key);
    }
  }
  for (const auto& [key, seqs] : stored_seqs) {
    if (!logged_count.contains(key) && ++unexpected <= 10)
      ADD_FAILURE() << "stored but never raised: " << ToString(key);
  }
  EXPECT_EQ(missing, 0u);
  EXPECT_EQ(duplicated, 0u);
  EXPECT_EQ(unexpected, 0u);
  EXPECT_EQ(stored.size(), logged.size());

  // What the dead station had acknowledged, it had stored: each warning
  // whose seq (from the final table: the robots resend a warning with its
  // own seq) is at or below its robot's ack at the kill is in the crashed
  // copy. And the kill came mid-storm: many acknowledged, some raised before
  // the kill but not yet acknowledged, many more delivered to the new
  // station.
  std::size_t acked_total = 0, lost_after_ack = 0,
              raised_before_kill_unacked = 0, stored_unacked_at_kill = 0;
  std::map<std::string, std::size_t> acked_per_robot, storm_per_robot;
  for (std::size_t i = 0; i < logged.size(); ++i) {
    const WarningKey& key = logged[i];
    const std::string& robot = std::get<0>(key);
    if (std::get<3>(key) == "gas-storm") storm_per_robot[robot]++;
    const auto it = stored_seqs.find(key);
    if (it == stored_seqs.end()) continue;  // Failed above.
    const uint64_t seq = it->second.front();
    const RobotSide& side = at_kill.at(robot);
    const bool same_boot = std::get<1>(key) == side.boot_id;
    const bool was_stored =
        stored_at_kill[robot].contains({std::get<1>(key), seq});
    if (same_boot && seq <= side.acked) {
      acked_total++;
      acked_per_robot[robot]++;
      if (!was_stored && ++lost_after_ack <= 10) {
        ADD_FAILURE() << "acknowledged (robot's ack " << side.acked
                      << ") but not in the database after the kill: seq " << seq
                      << " " << ToString(key);
      }
    } else {
      if (i < logged_before_kill) raised_before_kill_unacked++;
      if (was_stored) stored_unacked_at_kill++;
    }
  }
  EXPECT_EQ(lost_after_ack, 0u);
  for (const auto& id : kRobots) {
    EXPECT_GE(acked_per_robot[id], kAckedPerRobotBeforeKill) << id;
    // The storm ran its whole course: 15 a simulated second for 64 s.
    EXPECT_GE(storm_per_robot[id], 900u) << id;
  }
  EXPECT_GT(raised_before_kill_unacked, 0u)
      << "nothing was in flight at the kill";
  EXPECT_GT(stored_unacked_at_kill, 0u)
      << "nothing stored but unacknowledged at the kill";
  EXPECT_GT(logged.size(), stored_at_kill_total + 100)
      << "the new station had little to do";
  // The dead station's copy holds nothing the robots did not raise.
  EXPECT_LE(stored_at_kill_total, logged.size());

  const std::string restarted_log = ReadText(second_log);
  const std::size_t resent_duplicates = CountOccurrences(
      restarted_log, "already stored (resent after a restart)");
  EXPECT_EQ(CountOccurrences(restarted_log, "ALARM NOT STORED"), 0u);
  std::cout << "[ crash    ] " << logged.size() << " warnings raised ("
            << logged_before_kill << " before the kill at " << killed_at_s
            << " s); acknowledged before the kill: " << acked_total << " (ugv1 "
            << acked_per_robot["ugv1"] << ", ugv2 " << acked_per_robot["ugv2"]
            << ", ugv3 " << acked_per_robot["ugv3"]
            << "); raised before the kill and not acknowledged: "
            << raised_before_kill_unacked
            << "; stored but not acknowledged at the kill: "
            << stored_unacked_at_kill
            << " (resends dropped as duplicates: " << resent_duplicates
            << "); in the database after the kill: " << stored_at_kill_total
            << "; delivered after the restart (at " << restarted_at_s
            << " s): " << logged.size() - stored_at_kill_total
            << "; stored in the end: " << stored.size() << "; "
            << SecondsSince(test_start) << " s in all\n";
}

}  // namespace
}  // namespace canary
