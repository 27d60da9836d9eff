// The site frame tied to WGS84 from GPS: a station configured with a wrong
// origin and heading (a guess from a site plan) fits the true tie from the
// robot's GPS fixes along its SLAM track, re-references the stored alarms,
// and keeps the fit across a restart.
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "common/geo/local_frame.h"
#include "common/geo/mgrs.h"
#include "tests/support/durability.h"
#include "tests/support/station_process.h"

namespace canary {
namespace {

using Json = nlohmann::json;
using testing::Health;
using testing::HttpGet;
using testing::StationProcess;
using testing::WaitUntil;
using testing::WsClient;

// Where the simulator's GPS puts the site (its default), and the station's
// guess: about 22 m north, 21 m east and 4° off.
const geo::SiteOrigin kTrueSite{{50.9296, 13.3400, 400.0}, 0.0};
constexpr double kGuessLat = 50.9298, kGuessLon = 13.3403, kGuessHeadingDeg = 4;

std::string GuessConfig(const std::string& name, double lat) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream(path) << R"({"slam": {"particles": 15}, "site": {"lat_deg": )"
                      << lat << R"(, "lon_deg": )" << kGuessLon
                      << R"(, "alt_m": 395, "x_axis_from_east_deg": )"
                      << kGuessHeadingDeg << "}}";
  return path;
}

class PlantMissionTest : public ::testing::Test {
 protected:
  // The whole plant route (285 m, about 600 simulated seconds) at 10 times
  // real time, GPS everywhere.
  static void SetUpTestSuite() {
    station_ = new StationProcess(
        {"--config", GuessConfig("plant_guess.json", kGuessLat)});
    sim_status_ =
        station_->RunSim({"--scenario", "plant", "--robots", "ugv1",
                          "--duration", "640", "--speed", "10", "--seed", "3"},
                         150);
    // The stored alarms are re-referenced a page per pipeline turn.
    WaitUntil(
        [] {
          return !Health(*station_)["site_frame"]["regeoreferencing"]
                      .get<bool>();
        },
        10);
  }
  static void TearDownTestSuite() {
    delete station_;
    station_ = nullptr;
  }
  static StationProcess* station_;
  static int sim_status_;
};
StationProcess* PlantMissionTest::station_ = nullptr;
int PlantMissionTest::sim_status_ = -1;

// Metres between two WGS84 points near the site.
double MetresApart(double lat1, double lon1, double lat2, double lon2) {
  auto frame = geo::LocalFrame::Create(kTrueSite);
  double x1, y1, z1, x2, y2, z2;
  frame->ToLocal({lat1, lon1, 400}, &x1, &y1, &z1);
  frame->ToLocal({lat2, lon2, 400}, &x2, &y2, &z2);
  return std::hypot(x1 - x2, y1 - y2);
}

TEST_F(PlantMissionTest, TheFitFindsTheTrueTieFromTheFixes) {
  ASSERT_EQ(sim_status_, 0) << station_->log();
  const Json health = Health(*station_);
  const Json& site = health["site_frame"];
  ASSERT_EQ(site["source"], "gps_fit") << site.dump() << station_->log();
  EXPECT_GE(health["gps_fixes_paired"].get<int>(), 100);
  EXPECT_GE(health["site_frame_changes"].get<int>(), 1);
  // The guess was 30 m and 4° off; the fit is within a few metres and a
  // degree or two of the truth (2 m GPS error, wandering over 20 s).
  const double origin_error_m =
      MetresApart(site["lat_deg"], site["lon_deg"], kTrueSite.origin.lat_deg,
                  kTrueSite.origin.lon_deg);
  EXPECT_LT(origin_error_m, 3.0) << site.dump();
  const double heading_error_deg =
      std::abs(site["x_axis_from_east_rad"].get<double>()) * 180 / M_PI;
  EXPECT_LT(heading_error_deg, 2.0) << site.dump();
  EXPECT_NEAR(site["alt_m"].get<double>(), 400, 10);
  // Its own account of its uncertainty is consistent with the truth.
  const Json& fit = site["fit"];
  EXPECT_LT(heading_error_deg, 3 * fit["x_axis_sigma_deg"].get<double>() + 0.1)
      << fit.dump();
  EXPECT_LT(origin_error_m, 3 * fit["origin_sigma_m"].get<double>() + 0.1)
      << fit.dump();
  EXPECT_GE(fit["correspondences"].get<int>(), 100);
  std::cout << "site frame fit: origin " << origin_error_m << " m and heading "
            << heading_error_deg << " deg from the truth; " << fit.dump()
            << ", " << health["site_frame_changes"] << " change(s)\n";

  // The dashboards got the new tie.
  WsClient live(station_->port(), "/live");
  auto hello = live.Read(5);
  ASSERT_TRUE(hello.has_value());
  const Json h = Json::parse(*hello);
  EXPECT_EQ(h["site"]["source"], "gps_fit");
  EXPECT_EQ(h["site"]["lat_deg"], site["lat_deg"]);
}

TEST_F(PlantMissionTest, StoredAlarmsAreWhereTheTrueTiePutsThem) {
  ASSERT_EQ(sim_status_, 0);
  const Json site = Health(*station_)["site_frame"];
  auto fitted = geo::LocalFrame::Create(
      {{site["lat_deg"], site["lon_deg"], site["alt_m"]},
       site["x_axis_from_east_rad"]});
  auto truth = geo::LocalFrame::Create(kTrueSite);
  ASSERT_TRUE(fitted && truth);
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(station_->db_path().c_str(), &db,
                            SQLITE_OPEN_READONLY, nullptr),
            SQLITE_OK);
  sqlite3_stmt* stmt = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db,
                               "SELECT x_m, y_m, z_m, lat_deg, lon_deg, mgrs, "
                               "georef FROM alarms",
                               -1, &stmt, nullptr),
            SQLITE_OK);
  int rows = 0;
  while (sqlite3_step(stmt) == SQLITE_ROW) {
    ++rows;
    const double x = sqlite3_column_double(stmt, 0),
                 y = sqlite3_column_double(stmt, 1),
                 z = sqlite3_column_double(stmt, 2);
    const double lat = sqlite3_column_double(stmt, 3),
                 lon = sqlite3_column_double(stmt, 4);
    const std::string mgrs =
        reinterpret_cast<const char*>(sqlite3_column_text(stmt, 5));
    EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(stmt, 6)),
                 "site_frame");
    // Exactly where the fitted tie puts its site position (raised before
    // the fit or after, it was re-referenced)...
    const auto g = fitted->ToGeodetic(x, y, z);
    EXPECT_NEAR(lat, g.lat_deg, 1e-7);
    EXPECT_NEAR(lon, g.lon_deg, 1e-7);
    EXPECT_EQ(mgrs, geo::ToMgrs(lat, lon).value_or("?"));
    // ...which is within a few metres of where it really is.
    const auto t = truth->ToGeodetic(x, y, z);
    EXPECT_LT(MetresApart(lat, lon, t.lat_deg, t.lon_deg), 4.0);
  }
  sqlite3_finalize(stmt);
  sqlite3_close(db);
  EXPECT_GE(rows, 2);  // The H2S flange and the CH4 valve.
}

TEST_F(PlantMissionTest, ARestartKeepsTheFitUnlessTheSiteIsConfiguredAnew) {
  ASSERT_EQ(sim_status_, 0);
  const Json before = Health(*station_)["site_frame"];
  station_->process().Signal(SIGTERM);
  ASSERT_EQ(station_->process().Wait(10), 0);
  {
    StationProcess same({"--config", GuessConfig("plant_guess.json", kGuessLat),
                         "--db", station_->db_path()});
    const Json site = Health(same)["site_frame"];
    EXPECT_EQ(site["source"], "gps_fit") << site.dump();
    EXPECT_EQ(site["lat_deg"], before["lat_deg"]);
    EXPECT_EQ(site["x_axis_from_east_rad"], before["x_axis_from_east_rad"]);
  }
  // A newly surveyed origin: the crew's word stands until new fixes come.
  StationProcess resurveyed(
      {"--config", GuessConfig("plant_resurveyed.json", kGuessLat + 0.0001),
       "--db", station_->db_path()});
  const Json site = Health(resurveyed)["site_frame"];
  EXPECT_EQ(site["source"], "configured") << site.dump();
  EXPECT_DOUBLE_EQ(site["lat_deg"].get<double>(), kGuessLat + 0.0001);
}

// A station stopped while it re-referenced alarms to a new tie finishes
// the job at the next start: the pending range is in the database.
TEST(SiteFrameTest, AnInterruptedRereferencingFinishesAtTheNextStart) {
  std::string db_path;
  std::filesystem::path keep;
  {
    StationProcess first;
    db_path = first.db_path();
    keep = std::filesystem::path(::testing::TempDir()) / "resume.db";
    first.process().Signal(SIGTERM);
    ASSERT_EQ(first.process().Wait(10), 0);
    for (const char* suffix : {"", "-wal", "-shm"}) {  // An earlier run's.
      std::filesystem::remove(keep.string() + suffix);
    }
    std::filesystem::copy_file(db_path, keep);
  }
  // Three alarms at known site positions with stale WGS84 positions; the
  // new tie's record says alarms (1, 3] are still to be done.
  const geo::SiteOrigin tie{{50.9300, 13.3410, 401.0}, 0.1};
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(keep.c_str(), &db), SQLITE_OK);
  for (int i = 1; i <= 3; ++i) {
    const std::string sql =
        "INSERT INTO alarms (time_ns, received_ns, robot, sensor_id, seq, "
        "gas, value, unit, level, threshold, x_m, y_m, z_m, lat_deg, "
        "lon_deg, alt_m, boot_id, source, robot_time_ns, mgrs) VALUES (1, 1, "
        "'ugv1', 's', " +
        std::to_string(i) + ", 'CO', 50, 'ppm', 'A1', 35, " +
        std::to_string(10.0 * i) + ", 5, 0, 1, 2, 3, 'b', 'station', 1, 'x')";
    ASSERT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr),
              SQLITE_OK)
        << sqlite3_errmsg(db);
  }
  std::ostringstream record;
  record.precision(17);
  record << "INSERT INTO site_frame VALUES (1, " << tie.origin.lat_deg << ", "
         << tie.origin.lon_deg << ", " << tie.origin.alt_m << ", "
         << tie.x_axis_from_east_rad
         << ", 50.9296, 13.34, 400, 0, 2, 0.01, 0.5, 100, 1, 1, 3)";
  ASSERT_EQ(sqlite3_exec(db, record.str().c_str(), nullptr, nullptr, nullptr),
            SQLITE_OK)
      << sqlite3_errmsg(db);
  sqlite3_close(db);

  StationProcess second({"--db", keep.string()});
  ASSERT_GE(WaitUntil(
                [&] {
                  return !Health(second)["site_frame"]["regeoreferencing"]
                              .get<bool>();
                },
                10),
            0);
  const Json alarms =
      Json::parse(HttpGet(second.port(), "/api/alarms?limit=10").body);
  ASSERT_EQ(alarms["alarms"].size(), 3u) << alarms;
  auto frame = geo::LocalFrame::Create(tie);
  ASSERT_TRUE(frame);
  for (const auto& a : alarms["alarms"]) {
    if (a["id"] == 1) {  // Before the range: as it was.
      EXPECT_EQ(a["lat_deg"], 1) << a;
      continue;
    }
    const auto g = frame->ToGeodetic(a["x_m"], a["y_m"], a["z_m"]);
    EXPECT_NEAR(a["lat_deg"].get<double>(), g.lat_deg, 1e-7) << a;  // 8 places.
    EXPECT_NEAR(a["lon_deg"].get<double>(), g.lon_deg, 1e-7) << a;
    EXPECT_EQ(a["mgrs"], geo::ToMgrs(g.lat_deg, g.lon_deg).value_or("?"));
  }
  // Done, and said so: the record has nothing pending any more.
  ASSERT_EQ(sqlite3_open_v2(keep.c_str(), &db, SQLITE_OPEN_READONLY, nullptr),
            SQLITE_OK);
  sqlite3_stmt* stmt = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "SELECT pending_until_id FROM site_frame",
                               -1, &stmt, nullptr),
            SQLITE_OK);
  ASSERT_EQ(sqlite3_step(stmt), SQLITE_ROW);
  EXPECT_EQ(sqlite3_column_int64(stmt, 0), 0);
  sqlite3_finalize(stmt);
  sqlite3_close(db);
}

}  // namespace
}  // namespace canary
