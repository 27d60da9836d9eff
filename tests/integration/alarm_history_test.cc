// The alarm history's exports against the real station: 1,200 alarms (more
// than one spool page) from a robot's warnings, exported in each format
// over HTTP and read back with independent parsers (nlohmann for GeoJSON,
// xmllint for KML, xmllint with the OASIS schema for CAP 1.2).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <thread>

#include "tests/support/shell.h"
#include "tests/support/station_process.h"

namespace canary {
namespace {

using Json = nlohmann::json;
using testing::HttpGet;
using testing::RunShell;
using testing::StationProcess;
using testing::WsClient;

constexpr int kAlarms = 1200;

class AlarmHistoryTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    station_ = new StationProcess();
    WsClient ws(station_->port(), "/robot");
    auto msg = [](const std::string& type, uint64_t seq, Json data) {
      return Json{{"v", 1},
                  {"type", type},
                  {"robot", "ugv9"},
                  {"seq", seq},
                  {"stamp", 1797052180.0 + seq},
                  {"data", std::move(data)}};
    };
    ws.SendText(msg("hello", 0,
                    {{"kind", "ugv"},
                     {"boot_id", "history-boot"},
                     {"token", station_->Provision("ugv9")}})
                    .dump());
    ASSERT_TRUE(ws.Read(5).has_value());
    for (int i = 1; i <= kAlarms; ++i) {
      const bool h2s = i % 2 == 0;
      ws.SendText(msg("warning", static_cast<uint64_t>(i),
                      {{"sensor_id", h2s ? "gas-H2S" : "gas-CO"},
                       {"gas", h2s ? "H2S" : "CO"},
                       {"value", h2s ? 23.5 : 80.0},
                       {"unit", "ppm"},
                       {"level", "A2"},
                       {"threshold", h2s ? 20.0 : 70.0},
                       {"x_m", 0.1 * i},
                       {"y_m", -4.0}})
                      .dump());
    }
    // Stored one by one; wait for the last.
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (std::chrono::steady_clock::now() < deadline) {
      while (ws.Read(0.01)) {
      }
      const auto res = HttpGet(station_->port(), "/api/alarms?limit=1");
      if (res.status == 200 && Json::parse(res.body)["total"] == kAlarms) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }
  static void TearDownTestSuite() {
    delete station_;
    station_ = nullptr;
  }
  void SetUp() override {
    ASSERT_EQ(
        Json::parse(
            HttpGet(station_->port(), "/api/alarms?limit=1").body)["total"],
        kAlarms);
    dir_ = std::filesystem::temp_directory_path() /
           ("canary-history-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Save(const std::string& name, const std::string& text) {
    const auto p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }
  static StationProcess* station_;
  std::filesystem::path dir_;
};
StationProcess* AlarmHistoryTest::station_ = nullptr;

TEST_F(AlarmHistoryTest, CsvHasEveryAlarmOnceNewestFirst) {
  const auto res = HttpGet(station_->port(), "/api/alarms/export?format=csv");
  ASSERT_EQ(res.status, 200) << res.body.substr(0, 300);
  EXPECT_NE(res.content_type.find("text/csv"), std::string::npos);
  EXPECT_NE(res.headers.at("content-disposition").find("attachment"),
            std::string::npos);
  EXPECT_EQ(res.headers.count("x-canary-spool-file"), 0u);  // Internal.
  std::istringstream lines(res.body);
  std::string line;
  std::getline(lines, line);
  EXPECT_EQ(line.substr(0, 17), "id,time,received,");
  std::set<int64_t> ids;
  int64_t last = INT64_MAX;
  while (std::getline(lines, line)) {
    const int64_t id = std::stoll(line.substr(0, line.find(',')));
    EXPECT_LT(id, last);
    last = id;
    ids.insert(id);
  }
  EXPECT_EQ(ids.size(), static_cast<std::size_t>(kAlarms));
}

TEST_F(AlarmHistoryTest, GeoJsonTakesTheFilters) {
  const auto res = HttpGet(station_->port(),
                           "/api/alarms/export?format=geojson&gas=CO&bbox=0,"
                           "-5,10.05,-3");  // x 0.1 i <= 10.05: i <= 100.
  ASSERT_EQ(res.status, 200) << res.body.substr(0, 300);
  EXPECT_EQ(res.content_type, "application/geo+json");
  const Json doc = Json::parse(res.body);
  ASSERT_EQ(doc["features"].size(), 50u);  // The odd i up to 100.
  for (const Json& f : doc["features"]) {
    EXPECT_EQ(f["properties"]["gas"], "CO");
    EXPECT_EQ(f["geometry"]["coordinates"].size(), 3u);
  }
}

TEST_F(AlarmHistoryTest, KmlAndCapReadBackAndCapIsValid) {
  std::string out;
  const auto kml = HttpGet(station_->port(), "/api/alarms/export?format=kml");
  ASSERT_EQ(kml.status, 200);
  const std::string kml_path = Save("a.kml", kml.body);
  ASSERT_EQ(
      RunShell("xmllint --xpath \"count(//*[local-name()='Placemark'])\" " +
                   kml_path,
               &out),
      0)
      << out;
  EXPECT_EQ(std::stoi(out), kAlarms);

  const std::string schema = std::string(CANARY_TEST_SOURCE_DIR) +
                             "/../shared/standards/cap-1.2/cap12.xsd";
  if (!std::filesystem::exists(schema)) {
    GTEST_SKIP() << "../shared/standards is not next to the checkout";
  }
  const auto cap =
      HttpGet(station_->port(), "/api/alarms/export?format=cap&gas=H2S");
  ASSERT_EQ(cap.status, 200);
  const std::string cap_path = Save("h2s.cap.xml", cap.body);
  EXPECT_EQ(
      RunShell("xmllint --noout --schema " + schema + " " + cap_path, &out), 0)
      << out;
  ASSERT_EQ(RunShell("xmllint --xpath \"count(//*[local-name()='info'])\" " +
                         cap_path,
                     &out),
            0);
  EXPECT_EQ(std::stoi(out), kAlarms / 2);
  // One alarm as its own alert.
  const auto one = HttpGet(station_->port(), "/api/alarms/7/cap");
  ASSERT_EQ(one.status, 200) << one.body;
  const std::string one_path = Save("one.cap.xml", one.body);
  EXPECT_EQ(
      RunShell("xmllint --noout --schema " + schema + " " + one_path, &out), 0)
      << out;
  EXPECT_NE(one.body.find("<identifier>canary-station-alarm-7</identifier>"),
            std::string::npos);
  EXPECT_EQ(HttpGet(station_->port(), "/api/alarms/999999/cap").status, 404);
}

TEST_F(AlarmHistoryTest, ABadExportRequestIsRefusedAndCounted) {
  const Json before =
      Json::parse(HttpGet(station_->port(), "/api/health").body);
  for (const char* target :
       {"/api/alarms/export", "/api/alarms/export?format=xlsx",
        "/api/alarms/export?format=csv&limit=5",
        "/api/alarms/export?format=csv&level=A9"}) {
    const auto res = HttpGet(station_->port(), target);
    EXPECT_EQ(res.status, 400) << target << ": " << res.body;
    EXPECT_FALSE(Json::parse(res.body)["message"].get<std::string>().empty());
  }
  const Json after = Json::parse(HttpGet(station_->port(), "/api/health").body);
  EXPECT_EQ(after["api_bad_parameters"].get<int>() -
                before["api_bad_parameters"].get<int>(),
            4);
  EXPECT_EQ(after["alarm_exports_failed"], 0);
  // Nothing was left behind in the spool directory.
  int spools = 0;
  for (const auto& e : std::filesystem::directory_iterator(
           std::filesystem::temp_directory_path())) {
    if (e.is_regular_file() &&
        e.path().filename().string().rfind("canary-export-", 0) == 0) {
      ++spools;
    }
  }
  EXPECT_EQ(spools, 0);
}

}  // namespace
}  // namespace canary
