// The alarm history's queries (GET /api/alarms filters) on a million rows:
// builds a station database of N alarms (default 1,000,000) spread over
// 30 days, 8 robots, 7 gases and a 1 km site, then times each filter's
// first page and its count. Run: build/bin/canary-alarm-history-bench
// [N] [DB path]; figures in docs/BENCHMARKS.md.
#include <sqlite3.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "common/time.h"
#include "storage/station_store.h"

namespace {

using canary::storage::AlarmQuery;
using canary::storage::StationStore;

constexpr int64_t kStartNs = 1797052000LL * 1000000000LL;
constexpr int64_t kSpanNs = 30LL * 86400 * 1000000000LL;

bool Fill(const std::string& path, int64_t n) {
  sqlite3* db = nullptr;
  if (sqlite3_open(path.c_str(), &db) != SQLITE_OK) return false;
  sqlite3_exec(db, "BEGIN", nullptr, nullptr, nullptr);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(
      db,
      "INSERT INTO alarms (time_ns, received_ns, robot, sensor_id, seq, gas, "
      "value, unit, level, threshold, x_m, y_m, z_m, lat_deg, lon_deg, alt_m, "
      "boot_id, source, robot_time_ns, mgrs, acked_by, acked_ns) VALUES (?, ?, "
      "?, ?, ?, ?, ?, 'ppm', ?, 10, ?, ?, 0, 50.93, 13.34, 400, 'b', "
      "'station', ?, '33UUS6860237012', ?, ?)",
      -1, &st, nullptr);
  const char* gases[] = {"CH4", "H2S", "CO", "SO2", "NO2", "CO2", "O2"};
  const char* levels[] = {"A1", "A1", "A1", "A2", "A2", "IDLH"};
  std::mt19937_64 rng(1);
  for (int64_t i = 0; i < n; ++i) {
    const int64_t t = kStartNs + (kSpanNs / n) * i;
    const std::string robot = "ugv" + std::to_string(rng() % 8);
    sqlite3_bind_int64(st, 1, t);
    sqlite3_bind_int64(st, 2, t + 200000000);
    sqlite3_bind_text(st, 3, robot.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, 4, "gas-1", -1, SQLITE_STATIC);
    sqlite3_bind_int64(st, 5, i + 1);
    sqlite3_bind_text(st, 6, gases[rng() % 7], -1, SQLITE_STATIC);
    sqlite3_bind_double(st, 7, 12.5);
    sqlite3_bind_text(st, 8, levels[rng() % 6], -1, SQLITE_STATIC);
    sqlite3_bind_double(st, 9, static_cast<double>(rng() % 1000000) / 1000);
    sqlite3_bind_double(st, 10, static_cast<double>(rng() % 1000000) / 1000);
    sqlite3_bind_int64(st, 11, t);
    // 99 % acknowledged, as an old site's history would be.
    const bool acked = rng() % 100 != 0;
    sqlite3_bind_text(st, 12, acked ? "op" : "", -1, SQLITE_STATIC);
    sqlite3_bind_int64(st, 13, acked ? t + 60000000000LL : 0);
    if (sqlite3_step(st) != SQLITE_DONE) return false;
    sqlite3_reset(st);
    if (i % 100000 == 0) {
      std::fprintf(stderr, "\rfilling: %lld of %lld", static_cast<long long>(i),
                   static_cast<long long>(n));
    }
  }
  sqlite3_finalize(st);
  sqlite3_exec(db, "COMMIT", nullptr, nullptr, nullptr);
  sqlite3_exec(db, "ANALYZE", nullptr, nullptr, nullptr);
  sqlite3_close(db);
  std::fprintf(stderr, "\n");
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  const int64_t n = argc > 1 ? std::stoll(argv[1]) : 1000000;
  const std::string path =
      argc > 2 ? argv[2] : "/tmp/canary-alarm-history-bench.db";
  std::filesystem::remove(path);
  std::filesystem::remove(path + "-wal");
  std::filesystem::remove(path + "-shm");
  {
    auto store = StationStore::Open(path);  // Creates the v5 schema.
    if (!store) {
      std::fprintf(stderr, "%s\n", store.error().message.c_str());
      return 1;
    }
  }
  if (!Fill(path, n)) {
    std::fprintf(stderr, "filling the database failed\n");
    return 1;
  }
  auto store = StationStore::Open(path);
  if (!store) return 1;

  struct Case {
    const char* name;
    AlarmQuery query;
  };
  std::vector<Case> cases;
  cases.push_back({"no filter", {}});
  AlarmQuery q;
  q.gas = "H2S";
  cases.push_back({"gas=H2S", q});
  q.robot = "ugv3";
  cases.push_back({"gas=H2S&robot=ugv3", q});
  q = {};
  q.level = "IDLH";
  cases.push_back({"level=IDLH", q});
  q = {};
  q.acknowledged = false;
  cases.push_back({"state=unacknowledged", q});
  q = {};
  q.from = canary::Time(std::chrono::nanoseconds(kStartNs + kSpanNs / 2));
  q.to = canary::Time(
      std::chrono::nanoseconds(kStartNs + kSpanNs / 2 + 3600LL * 1000000000LL));
  cases.push_back({"from..to (1 h of 30 days)", q});
  q = {};
  q.box = AlarmQuery::Box{100, 100, 150, 150};
  cases.push_back({"bbox 50 x 50 m of 1 km", q});
  q.gas = "CO";
  cases.push_back({"bbox + gas=CO", q});
  q = {};
  q.offset = 500000;
  cases.push_back({"no filter, offset 500000", q});

  std::printf(
      "| query | matches | first page (50) | count |\n|---|---|---|---|\n");
  for (const Case& c : cases) {
    auto t0 = std::chrono::steady_clock::now();
    auto page = store->ListAlarms(c.query);
    auto t1 = std::chrono::steady_clock::now();
    auto count = store->CountAlarms(c.query);
    auto t2 = std::chrono::steady_clock::now();
    if (!page || !count) {
      std::fprintf(stderr, "%s failed\n", c.name);
      return 1;
    }
    std::printf("| %s | %lld | %.2f ms | %.2f ms |\n", c.name,
                static_cast<long long>(*count),
                std::chrono::duration<double, std::milli>(t1 - t0).count(),
                std::chrono::duration<double, std::milli>(t2 - t1).count());
  }
  return 0;
}
