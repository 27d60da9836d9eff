// End to end with raw gas signals: the simulated team's cells calibrated on
// the (simulated) rig with canary-calibrate and bump tested, ugv2's H2S
// cell failing its bump, as scripts/run has it; then a mission on raw
// signals only. The station converts every signal through its calibration,
// takes the H2S answer out of the CO cell, and flags the failed sensor's
// readings and alarms through to every export; a mission with that robot
// is refused.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/support/shell.h"
#include "tests/support/station_process.h"

namespace canary {
namespace {

using Json = nlohmann::json;
using testing::HttpGet;
using testing::HttpPost;
using testing::StationProcess;

std::vector<std::vector<std::string>> ReadCsvRows(const std::string& text) {
  // The export quotes nothing these rows hold (ids, numbers, flags).
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::vector<std::string> cells;
    std::stringstream l(line);
    std::string cell;
    while (std::getline(l, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    rows.push_back(std::move(cells));
  }
  return rows;
}

class GasSensorMissionTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const std::string config = ::testing::TempDir() + "/gas_sensors.json";
    std::ofstream(config)
        << R"({"gas_sensors": {"refuse_mission_when_flagged": true}})";
    station_ = new StationProcess({"--config", config});
    station_->Provision("ugv1");
    station_->Provision("ugv2");
    std::string out;
    records_status_ = testing::RunShell(
        "CANARY_BIN=" + testing::BinDir() + " " + CANARY_TEST_SOURCE_DIR +
            "/scripts/sim-sensor-records " + station_->db_path() +
            " ugv1,ugv2 3 2>&1",
        &out);
    records_log_ = out;
    // The station reads what canary-calibrate wrote within its 2 s tick.
    // All of it before the robots set off: a reload during the script can
    // show both robots with only some of their records (then the first
    // seconds of raw signals would be refused as uncalibrated).
    const auto all_loaded = [] {
      const Json s = Json::parse(HttpGet(station_->port(), "/api/sensors").body,
                                 nullptr, false);
      if (!s.is_object() || !s.contains("robots") || s["robots"].size() != 2) {
        return false;
      }
      for (const auto& [id, sensors] : s["robots"].items()) {
        if (sensors.size() != 4) return false;  // CH4, H2S, O2, CO.
        for (const auto& sensor : sensors) {
          if (sensor["calibration"].is_null() || sensor["last_bump"].is_null())
            return false;
        }
      }
      return true;
    };
    for (int i = 0; i < 300 && !all_loaded(); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    sim_status_ = station_->RunSim(
        {"--scenario", "mine", "--robots", "ugv1,ugv2", "--duration", "150",
         "--speed", "5", "--seed", "3", "--gas-signals", "raw"},
        90);
  }
  static void TearDownTestSuite() {
    delete station_;
    station_ = nullptr;
  }
  // The stored readings as the CSV export has them, by column name.
  static std::vector<std::map<std::string, std::string>> Readings(
      const std::string& query = "") {
    const auto res =
        HttpGet(station_->port(), "/api/readings/export?format=csv" + query);
    EXPECT_EQ(res.status, 200) << res.body.substr(0, 300);
    const auto rows = ReadCsvRows(res.body);
    std::vector<std::map<std::string, std::string>> out;
    for (size_t i = 1; i < rows.size(); ++i) {
      std::map<std::string, std::string> r;
      for (size_t c = 0; c < rows[0].size() && c < rows[i].size(); ++c) {
        r[rows[0][c]] = rows[i][c];
      }
      out.push_back(std::move(r));
    }
    return out;
  }
  static StationProcess* station_;
  static int records_status_, sim_status_;
  static std::string records_log_;
};
StationProcess* GasSensorMissionTest::station_ = nullptr;
int GasSensorMissionTest::records_status_ = -1;
int GasSensorMissionTest::sim_status_ = -1;
std::string GasSensorMissionTest::records_log_;

// Every reading came as a raw signal and has a value only through the
// station's calibration: oxygen reads 20.9 %vol in the mine's air.
TEST_F(GasSensorMissionTest, RawSignalsAreConvertedThroughTheCalibrations) {
  ASSERT_EQ(records_status_, 0) << records_log_;
  ASSERT_EQ(sim_status_, 0) << station_->log();
  const auto rows = Readings();
  ASSERT_GT(rows.size(), 500u);
  size_t o2 = 0;
  for (const auto& r : rows) {
    ASSERT_FALSE(r.at("raw_value").empty()) << r.at("id");
    ASSERT_NE(r.at("calibration_id"), "0") << r.at("id");
    if (r.at("gas") == "O2") {
      ++o2;
      EXPECT_NEAR(std::stod(r.at("value")), 20.9, 0.4) << r.at("raw_value");
      EXPECT_EQ(r.at("raw_unit"), "uA");
    }
    if (r.at("gas") == "CH4") {
      EXPECT_EQ(r.at("raw_unit"), "mV");
    }
  }
  EXPECT_GT(o2, 100u);
  const Json health =
      Json::parse(HttpGet(station_->port(), "/api/health").body);
  EXPECT_FALSE(health["rejected_by_code"].contains("uncalibrated_signal"))
      << health["rejected_by_code"].dump();
  EXPECT_FALSE(health["rejected_by_code"].contains("signal_out_of_range"));
  EXPECT_GT(health["gas_readings_stored"].get<uint64_t>(), 500u);
}

// ugv2 passes the H2S sump: its CO cell answers the H2S (0.25 ppm per ppm),
// and the correction from its calibration's cross-sensitivity takes that out.
TEST_F(GasSensorMissionTest, TheCoCellsAnswerToH2sIsTakenOut) {
  double apparent = 0, corrected = 0;
  for (const auto& r : Readings("&sensor=gas-CO")) {
    const double v = std::stod(r.at("value"));
    apparent = std::max(apparent, v + std::stod(r.at("cross_correction")));
    corrected = std::max(corrected, v);
  }
  EXPECT_GT(apparent, 2.0);   // What the cell alone says near the sump.
  EXPECT_LT(corrected, 1.0);  // There is no CO in the mine.
}

TEST_F(GasSensorMissionTest, AFailedBumpFlagsItsReadingsInEveryExport) {
  const auto flagged = Readings("&robot=ugv2&sensor=gas-H2S");
  ASSERT_GT(flagged.size(), 50u);
  for (const auto& r : flagged) {
    EXPECT_NE(r.at("sensor_flags").find("bump_failed"), std::string::npos);
  }
  // The others are trusted once warmed up (a minute after power-on).
  size_t trusted = 0;
  for (const auto& r : Readings("&robot=ugv1")) {
    if (std::stod(r.at("uptime_s")) < 61) continue;
    EXPECT_EQ(r.at("sensor_flags"), "") << r.at("sensor_id");
    ++trusted;
  }
  EXPECT_GT(trusted, 100u);
  const Json geo = Json::parse(
      HttpGet(station_->port(),
              "/api/readings/export?format=geojson&robot=ugv2&sensor=gas-H2S")
          .body);
  ASSERT_FALSE(geo["features"].empty());
  EXPECT_FALSE(geo["features"][0]["properties"]["sensor_trusted"].get<bool>());

  // Its alarms carry the flag into the alarm exports.
  const Json alarms = Json::parse(
      HttpGet(station_->port(),
              "/api/alarms/export?format=geojson&robot=ugv2&gas=H2S")
          .body);
  size_t station_alarms = 0;
  for (const auto& f : alarms["features"]) {
    if (f["properties"]["source"] != "station") continue;
    ++station_alarms;
    EXPECT_NE(
        f["properties"]["sensor_flags"].get<std::string>().find("bump_failed"),
        std::string::npos);
  }
  ASSERT_GT(station_alarms, 0u) << alarms.dump().substr(0, 500);
  const auto cap = HttpGet(station_->port(),
                           "/api/alarms/export?format=cap&robot=ugv2&gas=H2S");
  EXPECT_NE(
      cap.body.find("<valueName>sensor_flags</valueName><value>bump_failed"),
      std::string::npos);
  const auto csv = HttpGet(station_->port(), "/api/alarms/export?format=csv");
  EXPECT_NE(csv.body.find("bump_failed"), std::string::npos);

  // The robot panel says so.
  const Json sensors =
      Json::parse(HttpGet(station_->port(), "/api/sensors").body);
  bool shown = false;
  for (const auto& s : sensors["robots"]["ugv2"]) {
    if (s["sensor_id"] != "gas-H2S") continue;
    shown = true;
    EXPECT_EQ(s["state"], "flagged");
    EXPECT_FALSE(s["last_bump"]["passed"].get<bool>());
    EXPECT_EQ(s["calibration"]["version"], 1);
  }
  EXPECT_TRUE(shown);
}

// The station is set to refuse missions with flagged sensors: ugv2 may not
// start one (its H2S cell failed), ugv1 gets past that check.
TEST_F(GasSensorMissionTest, AMissionWithAFlaggedSensorIsRefused) {
  const auto refused = HttpPost(station_->port(), "/api/robots/ugv2/explore",
                                R"({"confirm": true})");
  EXPECT_EQ(refused.status, 409) << refused.body;
  EXPECT_NE(refused.body.find("sensor_not_ready"), std::string::npos);
  EXPECT_NE(refused.body.find("gas-H2S (H2S): bump_failed"), std::string::npos)
      << refused.body;
  const auto other = HttpPost(station_->port(), "/api/robots/ugv1/explore",
                              R"({"confirm": true})");
  EXPECT_EQ(other.body.find("sensor_not_ready"), std::string::npos)
      << other.body;
}

}  // namespace
}  // namespace canary
