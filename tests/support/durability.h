// Test support for durability checks: a station's SQLite file read beside
// (or after) the running station, a simulated robot's on-disk state, and the
// robots' own log of the warnings they raised (canary-sim --warnings-log).
#ifndef CANARY_TESTS_SUPPORT_DURABILITY_H_
#define CANARY_TESTS_SUPPORT_DURABILITY_H_

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <tuple>
#include <vector>

struct sqlite3;

namespace canary::testing {

double SecondsSince(std::chrono::steady_clock::time_point start);
// Polls 'predicate' every 'poll_ms'; the seconds it took, or -1 on timeout.
double WaitUntil(const std::function<bool()>& predicate, double timeout_s,
                 int poll_ms = 50);
std::string ReadText(const std::filesystem::path& path);
// The last 'bytes' of a log file, for failure messages.
std::string Tail(const std::filesystem::path& path, std::size_t bytes = 3000);
std::size_t CountOccurrences(const std::string& text, const std::string& what);
std::size_t LineCount(const std::filesystem::path& file);

// What a robot's state directory says (robot-link/client/outbox_store.h):
// the boot id from 'state' and the highest seq the station acknowledged,
// from 'acked' (0 before the first ack).
struct RobotSide {
  std::string boot_id;
  uint64_t acked = 0;
  bool operator==(const RobotSide&) const = default;
};
RobotSide ReadRobotSide(const std::filesystem::path& dir);

// A connection to an existing database file. It never checkpoints on close,
// so looking at a crashed station's database does not tidy it up for the
// next station.
class Db {
 public:
  explicit Db(const std::filesystem::path& path);
  ~Db();
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;
  // The rows of 'sql', every column as text (NULL as ""); empty and error()
  // set on failure.
  std::vector<std::vector<std::string>> Query(const std::string& sql);
  const std::string& error() const { return error_; }

 private:
  sqlite3* db_ = nullptr;
  std::string error_;
};

// A warning, identified as both sides know it: the robot, its boot, the
// envelope's stamp (the robot's clock, to the nanosecond the station stores),
// the sensor, the gas and the level.
using WarningKey = std::tuple<std::string, std::string, int64_t, std::string,
                              std::string, std::string>;
std::string ToString(const WarningKey& k);
// The robots' warnings log (canary-sim --warnings-log), in order.
std::vector<WarningKey> LoggedWarnings(const std::filesystem::path& log);

struct StoredWarning {
  WarningKey key;
  uint64_t seq = 0;
};
// The robots' own warnings in the alarms table (source 'robot').
std::vector<StoredWarning> StoredWarnings(Db& db);
// "ok\n" for a sound file.
std::string IntegrityCheck(Db& db);
// (robot, boot_id, seq) held by more than one alarm, station alarms too.
std::vector<std::string> DuplicateAlarms(Db& db);

}  // namespace canary::testing

#endif  // CANARY_TESTS_SUPPORT_DURABILITY_H_
