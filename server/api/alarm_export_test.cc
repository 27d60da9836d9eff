#include "server/api/alarm_export.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "server/views/json_views.h"
#include "tests/support/shell.h"

namespace canary::server {
namespace {

using testing::RunShell;

using Json = nlohmann::json;

storage::AlarmRecord Alarm(int64_t id, const std::string& gas,
                           const std::string& level, double value) {
  storage::AlarmRecord a;
  a.id = id;
  a.time = FromUnixSeconds(1797052000.25 + id);
  a.received = FromUnixSeconds(1797052000.5 + id);
  a.robot = "ugv1";
  a.sensor_id = "gas-" + gas;
  a.gas = gas;
  a.value = value;
  a.unit = gas == "CH4" ? "%vol" : "ppm";
  a.level = level;
  a.threshold = gas == "CH4" ? 1.5 : 20;
  a.x_m = 12.5 + id;
  a.y_m = -3.25;
  a.z_m = 0;
  a.lat_deg = 50.9296123 + 1e-5 * id;
  a.lon_deg = 13.3400456;
  a.alt_m = 400.5;
  a.mgrs = "33UUS6860237012";
  return a;
}

std::vector<storage::AlarmRecord> Sample() {
  std::vector<storage::AlarmRecord> alarms = {Alarm(1, "H2S", "A2", 25.5),
                                              Alarm(2, "CH4", "A1", 1.1),
                                              Alarm(3, "CO", "IDLH", 1300)};
  // Text that needs quoting and escaping, and a formula for a spreadsheet.
  alarms[1].robot = "ugv, \"north\" <b>&";
  alarms[2].acked_by = "=HYPERLINK(\"x\")";
  alarms[2].acked = FromUnixSeconds(1797052100);
  alarms[2].state = storage::AlarmState::kCleared;
  alarms[2].cleared = FromUnixSeconds(1797052160);
  alarms[2].peak_value = 1450;
  // Raised by a sensor that failed its last bump test.
  alarms[0].sensor_flags = "bump_failed";
  alarms[0].calibration_id = 4;
  return alarms;
}

std::string Export(ExportFormat format,
                   const std::vector<storage::AlarmRecord>& alarms) {
  std::ostringstream out;
  ExportContext context;
  context.sender = "canary-test";
  context.now = FromUnixSeconds(1797052200.75);
  auto writer = MakeAlarmExportWriter(format, context, &out);
  writer->Begin();
  for (const auto& a : alarms) writer->Write(a);
  writer->End();
  return out.str();
}

// An RFC 4180 reader written for this test, not shared with the writer.
std::vector<std::vector<std::string>> ReadCsv(const std::string& text) {
  std::vector<std::vector<std::string>> rows(1);
  std::string field;
  bool quoted = false, in_field = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') {
        field += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        field += c;
      }
    } else if (c == '"' && !in_field) {
      quoted = in_field = true;
    } else if (c == ',') {
      rows.back().push_back(field);
      field.clear();
      in_field = false;
    } else if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') {
      rows.back().push_back(field);
      field.clear();
      in_field = false;
      rows.emplace_back();
      ++i;
    } else {
      field += c;
      in_field = true;
    }
  }
  if (rows.back().empty()) rows.pop_back();
  return rows;
}

TEST(AlarmExportTest, CsvReadsBackRowByRow) {
  const auto rows = ReadCsv(Export(ExportFormat::kCsv, Sample()));
  ASSERT_EQ(rows.size(), 4u);
  const auto& header = rows[0];
  // The API's own names for every quantity (docs/api.md, Export columns).
  const std::vector<std::string> expected = {"id",
                                             "time",
                                             "received",
                                             "robot",
                                             "boot_id",
                                             "seq",
                                             "source",
                                             "sensor_id",
                                             "gas",
                                             "value",
                                             "unit",
                                             "level",
                                             "threshold",
                                             "condition",
                                             "state",
                                             "position_known",
                                             "x_m",
                                             "y_m",
                                             "z_m",
                                             "lat_deg",
                                             "lon_deg",
                                             "alt_m",
                                             "mgrs",
                                             "georef",
                                             "peak_value",
                                             "peak_x_m",
                                             "peak_y_m",
                                             "peak_z_m",
                                             "peak_time",
                                             "cleared_at",
                                             "acked_by",
                                             "acked_at",
                                             "robot_time",
                                             "sensor_flags",
                                             "sensor_trusted",
                                             "calibration_id"};
  EXPECT_EQ(header, expected);
  // Each is a key of the alarm's JSON in /api/alarms.
  const Json j = AlarmJson(Sample()[0]);
  for (const auto& name : header) EXPECT_TRUE(j.contains(name)) << name;
  for (const auto& row : rows) EXPECT_EQ(row.size(), header.size());
  auto column = [&](const std::string& name) {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (header[i] == name) return i;
    }
    ADD_FAILURE() << name;
    return std::size_t{0};
  };
  EXPECT_EQ(rows[1][column("time")], "2026-12-12T05:06:41.250Z");
  EXPECT_EQ(rows[1][column("gas")], "H2S");
  EXPECT_EQ(rows[1][column("value")], "25.5");
  EXPECT_EQ(rows[1][column("lat_deg")], "50.9296223");
  EXPECT_EQ(rows[1][column("x_m")], "13.5");
  EXPECT_EQ(rows[1][column("position_known")], "true");
  EXPECT_EQ(rows[1][column("mgrs")], "33UUS6860237012");
  EXPECT_EQ(rows[2][column("robot")], "ugv, \"north\" <b>&");
  EXPECT_EQ(rows[2][column("acked_by")], "");
  // A formula is defused with a leading quote mark.
  EXPECT_EQ(rows[3][column("acked_by")], "'=HYPERLINK(\"x\")");
  EXPECT_EQ(rows[3][column("acked_at")], "2026-12-12T05:08:20.000Z");
  EXPECT_EQ(rows[3][column("state")], "cleared");
  EXPECT_EQ(rows[3][column("peak_value")], "1450");
  EXPECT_EQ(rows[3][column("cleared_at")], "2026-12-12T05:09:20.000Z");
  EXPECT_EQ(rows[1][column("state")], "active");
  EXPECT_EQ(rows[1][column("cleared_at")], "");
}

TEST(AlarmExportTest, GeoJsonIsAFeatureCollectionOfLonLatPoints) {
  const Json doc = Json::parse(Export(ExportFormat::kGeoJson, Sample()));
  EXPECT_EQ(doc["type"], "FeatureCollection");
  ASSERT_EQ(doc["features"].size(), 3u);
  const Json& f = doc["features"][0];
  EXPECT_EQ(f["type"], "Feature");
  EXPECT_EQ(f["geometry"]["type"], "Point");
  const Json& c = f["geometry"]["coordinates"];
  ASSERT_EQ(c.size(), 3u);
  EXPECT_DOUBLE_EQ(c[0].get<double>(), 13.3400456);  // Longitude first.
  EXPECT_DOUBLE_EQ(c[1].get<double>(), 50.9296223);
  EXPECT_DOUBLE_EQ(c[2].get<double>(), 400.5);
  EXPECT_EQ(f["properties"]["level"], "A2");
  EXPECT_EQ(f["properties"]["time"], "2026-12-12T05:06:41.250Z");
  EXPECT_EQ(doc["features"][1]["properties"]["robot"], "ugv, \"north\" <b>&");
  // An empty history is still a valid collection.
  const Json empty = Json::parse(Export(ExportFormat::kGeoJson, {}));
  EXPECT_TRUE(empty["features"].empty());
}

class XmlExportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("canary-xml-test-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Save(const std::string& name, const std::string& text) {
    const auto p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }
  std::filesystem::path dir_;
};

// KML read back with xmllint (libxml2), an independent parser.
TEST_F(XmlExportTest, KmlReadsBackWithItsCoordinatesTimesAndData) {
  const std::string path = Save("a.kml", Export(ExportFormat::kKml, Sample()));
  std::string out;
  ASSERT_EQ(RunShell("xmllint --noout " + path, &out), 0) << out;
  auto xpath = [&](const std::string& expr) {
    EXPECT_EQ(RunShell("xmllint --xpath \"" + expr + "\" " + path, &out), 0)
        << out;
    while (!out.empty() && out.back() == '\n') out.pop_back();
    return out;
  };
  const std::string pm = "//*[local-name()='Placemark']";
  EXPECT_EQ(xpath("count(" + pm + ")"), "3");
  EXPECT_EQ(xpath("string(" + pm +
                  "[1]/*[local-name()='Point']/"
                  "*[local-name()='coordinates'])"),
            "13.3400456,50.9296223,400.5");
  EXPECT_EQ(xpath("string(" + pm +
                  "[1]/*[local-name()='TimeStamp']/"
                  "*[local-name()='when'])"),
            "2026-12-12T05:06:41.250Z");
  EXPECT_EQ(xpath("string(" + pm + "[3]/*[local-name()='styleUrl'])"),
            "#level-IDLH");
  EXPECT_EQ(xpath("string(" + pm +
                  "[2]//*[local-name()='Data'][@name='robot']"
                  "/*[local-name()='value'])"),
            "ugv, \"north\" <b>&");
  EXPECT_EQ(xpath("string(//*[local-name()='kml']/namespace::*[.='http://"
                  "www.opengis.net/kml/2.2'])"),
            "http://www.opengis.net/kml/2.2");
}

std::string CapSchema() {
  return std::string(CANARY_TEST_SOURCE_DIR) +
         "/../shared/standards/cap-1.2/cap12.xsd";
}

// CAP validated against the OASIS CAP 1.2 XML schema.
TEST_F(XmlExportTest, CapIsValidAgainstTheCap12Schema) {
  if (!std::filesystem::exists(CapSchema())) {
    GTEST_SKIP() << "../shared/standards is not next to the checkout";
  }
  const std::string text = Export(ExportFormat::kCap, Sample());
  const std::string path = Save("a.cap.xml", text);
  std::string out;
  EXPECT_EQ(
      RunShell("xmllint --noout --schema " + CapSchema() + " " + path, &out), 0)
      << out << text;
  EXPECT_NE(text.find("<sent>2026-12-12T05:10:00-00:00</sent>"),
            std::string::npos);
  EXPECT_NE(text.find("<severity>Extreme</severity>"), std::string::npos);
  // The cleared IDLH alarm: over, all clear.
  EXPECT_NE(text.find("<responseType>AllClear</responseType>"),
            std::string::npos);
  EXPECT_NE(text.find("<urgency>Past</urgency>"), std::string::npos);
  EXPECT_NE(text.find("<circle>50.9296223,13.3400456 0.01</circle>"),
            std::string::npos);
  // The schema check can fail: without <scope> the same alert is refused.
  std::string broken = text;
  broken.erase(broken.find("  <scope>"),
               std::string("  <scope>Restricted</scope>\n").size());
  const std::string bad = Save("bad.cap.xml", broken);
  EXPECT_NE(
      RunShell("xmllint --noout --schema " + CapSchema() + " " + bad, &out), 0);
  // No alarms: an alert without info blocks, still valid.
  const std::string empty =
      Save("empty.cap.xml", Export(ExportFormat::kCap, {}));
  EXPECT_EQ(
      RunShell("xmllint --noout --schema " + CapSchema() + " " + empty, &out),
      0)
      << out;
}

// A flagged sensor's alarm says so in every format; a trusted one's does
// not.
TEST(AlarmExportTest, AFlaggedSensorIsFlaggedInEveryFormat) {
  const auto rows = ReadCsv(Export(ExportFormat::kCsv, Sample()));
  const auto& header = rows[0];
  const auto column = [&](const std::string& name) {
    return static_cast<size_t>(std::find(header.begin(), header.end(), name) -
                               header.begin());
  };
  ASSERT_LT(column("sensor_flags"), header.size());
  EXPECT_EQ(rows[1][column("sensor_flags")], "bump_failed");
  EXPECT_EQ(rows[1][column("calibration_id")], "4");
  EXPECT_EQ(rows[2][column("sensor_flags")], "");
  const Json geo = Json::parse(Export(ExportFormat::kGeoJson, Sample()));
  EXPECT_EQ(geo["features"][0]["properties"]["sensor_flags"], "bump_failed");
  EXPECT_FALSE(geo["features"][0]["properties"]["sensor_trusted"].get<bool>());
  EXPECT_TRUE(geo["features"][1]["properties"]["sensor_trusted"].get<bool>());
  const std::string cap = Export(ExportFormat::kCap, Sample());
  EXPECT_NE(cap.find("<valueName>sensor_flags</valueName><value>bump_failed"),
            std::string::npos);
  EXPECT_NE(cap.find("SENSOR FLAGGED (bump_failed)"), std::string::npos);
  EXPECT_EQ(cap.find("SENSOR FLAGGED"), cap.rfind("SENSOR FLAGGED"));
  const std::string kml = Export(ExportFormat::kKml, Sample());
  EXPECT_NE(kml.find("<Data name=\"sensor_flags\"><value>bump_failed"),
            std::string::npos);
}

// An alarm whose reading the station could not place (docs/robot-link.md
// § 3.10): unknown in every format, never at the site origin.
TEST_F(XmlExportTest, AnAlarmOfUnknownPositionIsUnknownInEveryFormat) {
  auto alarms = Sample();
  storage::AlarmRecord& a = alarms[1];
  a.position_known = a.peak_position_known = false;
  a.x_m = a.y_m = a.z_m = a.lat_deg = a.lon_deg = a.alt_m = 0;
  a.peak_x_m = a.peak_y_m = 0;
  a.mgrs.clear();
  const auto rows = ReadCsv(Export(ExportFormat::kCsv, alarms));
  const auto& header = rows[0];
  const auto column = [&](const std::string& name) {
    return static_cast<size_t>(std::find(header.begin(), header.end(), name) -
                               header.begin());
  };
  for (const char* c : {"x_m", "y_m", "z_m", "lat_deg", "lon_deg", "alt_m",
                        "mgrs", "peak_x_m", "peak_y_m"}) {
    EXPECT_EQ(rows[2][column(c)], "") << c;
    EXPECT_NE(rows[1][column(c)], "") << c;  // The placed one has them.
  }
  EXPECT_EQ(rows[2][column("position_known")], "false");
  const Json geo = Json::parse(Export(ExportFormat::kGeoJson, alarms));
  EXPECT_TRUE(geo["features"][1]["geometry"].is_null());
  EXPECT_TRUE(geo["features"][1]["properties"]["x_m"].is_null());
  EXPECT_FALSE(geo["features"][1]["properties"]["position_known"].get<bool>());
  EXPECT_EQ(geo["features"][0]["geometry"]["type"], "Point");
  // KML: the Placemark is there, without a Point; still well-formed.
  const std::string kml_path =
      Save("u.kml", Export(ExportFormat::kKml, alarms));
  std::string out;
  ASSERT_EQ(RunShell("xmllint --noout " + kml_path, &out), 0) << out;
  EXPECT_EQ(RunShell("xmllint --xpath \"count(//*[local-name()='Placemark'][2]"
                     "/*[local-name()='Point'])\" " +
                         kml_path,
                     &out),
            0);
  EXPECT_EQ(out.substr(0, 1), "0");
  const std::string kml = Export(ExportFormat::kKml, alarms);
  EXPECT_NE(kml.find("position unknown"), std::string::npos);
  // CAP: no area for it (optional in CAP 1.2), and still valid.
  const std::string cap = Export(ExportFormat::kCap, alarms);
  std::size_t areas = 0;
  for (std::size_t at = cap.find("<area>"); at != std::string::npos;
       at = cap.find("<area>", at + 1))
    ++areas;
  EXPECT_EQ(areas, 2u);
  EXPECT_NE(cap.find("(A1) position unknown"), std::string::npos);
  EXPECT_EQ(cap.find("<circle>0.0000000,0.0000000"), std::string::npos);
  if (std::filesystem::exists(CapSchema())) {
    const std::string path = Save("u.cap.xml", cap);
    EXPECT_EQ(
        RunShell("xmllint --noout --schema " + CapSchema() + " " + path, &out),
        0)
        << out;
  }
}

// A sensor calibrated on the robot is trusted: its advisory flag is shown,
// never as "SENSOR FLAGGED".
TEST(AlarmExportTest, ASensorCalibratedOnTheRobotIsNotFlagged) {
  auto alarms = Sample();
  alarms[1].sensor_flags = "calibrated_on_robot";
  const Json geo = Json::parse(Export(ExportFormat::kGeoJson, alarms));
  EXPECT_TRUE(geo["features"][1]["properties"]["sensor_trusted"].get<bool>());
  const std::string cap = Export(ExportFormat::kCap, alarms);
  EXPECT_EQ(cap.find("SENSOR FLAGGED"), cap.rfind("SENSOR FLAGGED"));
  EXPECT_NE(cap.find("sensor calibrated_on_robot"), std::string::npos);
  const auto rows = ReadCsv(Export(ExportFormat::kCsv, alarms));
  const auto& header = rows[0];
  const auto trusted = static_cast<size_t>(
      std::find(header.begin(), header.end(), "sensor_trusted") -
      header.begin());
  EXPECT_EQ(rows[1][trusted], "false");  // bump_failed
  EXPECT_EQ(rows[2][trusted], "true");
}

TEST(AlarmExportTest, FormatsAreNamedAndUnknownOnesRefused) {
  EXPECT_EQ(*ParseExportFormat("kml"), ExportFormat::kKml);
  EXPECT_EQ(ParseExportFormat("xlsx").error().code, "bad_parameter");
  EXPECT_EQ(ExportContentType(ExportFormat::kGeoJson), "application/geo+json");
  EXPECT_EQ(CapTime(FromUnixSeconds(1797052200.75)),
            "2026-12-12T05:10:00-00:00");
}

}  // namespace
}  // namespace canary::server
