#include "tests/support/durability.h"

#include <sqlite3.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "common/time.h"

namespace canary::testing {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

double WaitUntil(const std::function<bool()>& predicate, double timeout_s,
                 int poll_ms) {
  const auto start = Clock::now();
  while (true) {
    if (predicate()) return SecondsSince(start);
    if (SecondsSince(start) > timeout_s) return -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(poll_ms));
  }
}

std::string ReadText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string Tail(const fs::path& path, std::size_t bytes) {
  const std::string text = ReadText(path);
  return "--- " + path.string() + " (end) ---\n" +
         (text.size() > bytes ? text.substr(text.size() - bytes) : text);
}

std::size_t CountOccurrences(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto p = text.find(what); p != std::string::npos;
       p = text.find(what, p + what.size())) {
    ++n;
  }
  return n;
}

RobotSide ReadRobotSide(const fs::path& dir) {
  RobotSide out;
  std::istringstream state(ReadText(dir / "state"));
  std::string key, value;
  while (state >> key >> value) {
    if (key == "boot_id") out.boot_id = value;
  }
  const std::string acked = ReadText(dir / "acked");
  if (!acked.empty()) out.acked = std::stoull(acked);
  return out;
}

Db::Db(const fs::path& path) {
  if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE, nullptr) !=
      SQLITE_OK) {
    error_ = db_ != nullptr ? sqlite3_errmsg(db_) : "out of memory";
    return;
  }
  sqlite3_busy_timeout(db_, 10000);
  sqlite3_db_config(db_, SQLITE_DBCONFIG_NO_CKPT_ON_CLOSE, 1, nullptr);
}

Db::~Db() { sqlite3_close(db_); }

std::vector<std::vector<std::string>> Db::Query(const std::string& sql) {
  std::vector<std::vector<std::string>> rows;
  if (!error_.empty()) return rows;
  sqlite3_stmt* stmt = nullptr;
  if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &stmt, nullptr) != SQLITE_OK) {
    error_ = sqlite3_errmsg(db_);
    return rows;
  }
  int rc = SQLITE_ROW;
  while ((rc = sqlite3_step(stmt)) == SQLITE_ROW) {
    std::vector<std::string> row;
    for (int c = 0; c < sqlite3_column_count(stmt); ++c) {
      const auto* text = sqlite3_column_text(stmt, c);
      row.emplace_back(text != nullptr ? reinterpret_cast<const char*>(text)
                                       : "");
    }
    rows.push_back(std::move(row));
  }
  if (rc != SQLITE_DONE) {
    error_ = sqlite3_errmsg(db_);
    rows.clear();
  }
  sqlite3_finalize(stmt);
  return rows;
}

std::string ToString(const WarningKey& k) {
  return std::get<0>(k) + " boot " + std::get<1>(k) + " robot_time_ns " +
         std::to_string(std::get<2>(k)) + " " + std::get<3>(k) + " " +
         std::get<4>(k) + " " + std::get<5>(k);
}

std::vector<WarningKey> LoggedWarnings(const fs::path& log) {
  std::vector<WarningKey> out;
  std::istringstream in(ReadText(log));
  std::string line;
  while (std::getline(in, line)) {
    const Json j = Json::parse(line);
    out.emplace_back(
        j.at("robot").get<std::string>(), j.at("boot_id").get<std::string>(),
        FromUnixSeconds(j.at("stamp").get<double>()).time_since_epoch().count(),
        j.at("sensor").get<std::string>(), j.at("gas").get<std::string>(),
        j.at("level").get<std::string>());
  }
  return out;
}

std::vector<StoredWarning> StoredWarnings(Db& db) {
  std::vector<StoredWarning> out;
  for (const auto& r : db.Query(
           "SELECT robot, boot_id, robot_time_ns, sensor_id, gas, level, seq "
           "FROM alarms WHERE source = 'robot' ORDER BY id")) {
    out.push_back(
        {{r[0], r[1], std::stoll(r[2]), r[3], r[4], r[5]}, std::stoull(r[6])});
  }
  return out;
}

std::string IntegrityCheck(Db& db) {
  std::string out;
  for (const auto& r : db.Query("PRAGMA integrity_check")) out += r[0] + "\n";
  return db.error().empty() ? out : "error: " + db.error();
}

std::vector<std::string> DuplicateAlarms(Db& db) {
  std::vector<std::string> out;
  for (const auto& r :
       db.Query("SELECT robot, boot_id, seq, COUNT(*) FROM alarms GROUP BY "
                "robot, boot_id, seq HAVING COUNT(*) > 1")) {
    out.push_back(r[0] + " " + r[1] + " seq " + r[2] + ": " + r[3] + " times");
  }
  return out;
}

std::size_t LineCount(const fs::path& file) {
  const std::string text = ReadText(file);
  return CountOccurrences(text, "\n");
}

}  // namespace canary::testing
