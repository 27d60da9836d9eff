// canary-calibrate as a user runs it on a real station database: a rig's
// CSV fitted and stored as a calibration version, a bump test recorded,
// history recomputed (old values kept), a comparison with a reference
// instrument; bad input refused with a clear message and nothing written.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>

#include "storage/sensor_store.h"
#include "tests/support/tool_test.h"

namespace canary {
namespace {

using Json = nlohmann::json;

class CalibrateToolTest : public testing::ToolTest {
 protected:
  std::string Db() const { return (dir_ / "station.db").string(); }
  // A CO cell (0.4 uA zero, 70 nA per ppm) stepped through span gases,
  // first-order with tau 10 s; the settled samples of each step.
  std::string Rig() {
    std::mt19937 rng(5);
    std::normal_distribution<double> noise(0, 0.01);
    std::ostringstream csv;
    csv << "time_s,signal,reference,temperature_c\n";
    double t = 0, previous = 0;
    for (double ppm : {0.0, 50.0, 100.0, 200.0, 100.0, 0.0}) {
      for (int i = 0; i < 90; ++i, t += 1) {
        const double c = ppm + (previous - ppm) * std::exp(-i / 10.0);
        if (i >= 60) {
          csv << t << "," << 0.4 + 0.07 * c + noise(rng) << "," << ppm
              << ",22\n";
        }
      }
      previous = ppm;
    }
    return Write("rig.csv", csv.str());
  }
  std::string Run(const std::vector<std::string>& args, int expect = 0) {
    std::string output;
    EXPECT_EQ(RunTool("canary-calibrate", args, &output), expect) << output;
    return output;
  }
};

TEST_F(CalibrateToolTest, FitsStoresAndAppliesACalibration) {
  const std::string out = Run({"fit",
                               "--csv",
                               Rig(),
                               "--model",
                               "linear",
                               "--range-max",
                               "500",
                               "--db",
                               Db(),
                               "--robot",
                               "ugv1",
                               "--sensor",
                               "co",
                               "--gas",
                               "CO",
                               "--by",
                               "maria",
                               "--cross",
                               "H2=0.2,H2S=0.3",
                               "--json",
                               (dir_ / "fit.json").string()});
  EXPECT_NE(out.find("stored as calibration 1, version 1"), std::string::npos)
      << out;
  std::ifstream in(dir_ / "fit.json");
  const Json fit = Json::parse(in);
  EXPECT_NEAR(fit["model"]["sensitivity"].get<double>(), 0.07, 0.0005);
  EXPECT_NEAR(fit["model"]["zero_signal"].get<double>(), 0.4, 0.01);
  EXPECT_LT(fit["rms_residual"].get<double>(), 0.5);  // ppm.

  // Readings stored through that calibration, then a new one applied.
  auto store = storage::SensorStore::Open(Db());
  ASSERT_TRUE(store);
  std::vector<storage::GasReadingRecord> readings;
  for (uint64_t seq = 1; seq <= 20; ++seq) {
    storage::GasReadingRecord r;
    r.robot = "ugv1";
    r.boot_id = "b";
    r.seq = seq;
    r.sensor_id = "co";
    r.gas = "CO";
    r.time = FromUnixSeconds(1.8e9 + static_cast<double>(seq));
    r.raw_value = 0.4 + 0.07 * 10 * static_cast<double>(seq);
    r.raw_unit = "uA";
    r.value = 10 * static_cast<double>(seq);
    r.unit = "ppm";
    r.calibration_id = 1;
    readings.push_back(r);
  }
  ASSERT_TRUE(store->InsertReadings(readings));

  Run({"bump", "--db", Db(), "--robot", "ugv1", "--sensor", "co", "--gas", "CO",
       "--applied", "100", "--response", "62", "--by", "maria"});
  const auto bumps = store->LatestEvents("bump");
  ASSERT_EQ(bumps->size(), 1u);
  EXPECT_FALSE((*bumps)[0].passed);  // 38 % low: outside 20 %.

  // A recalibration after the failed bump: the cell lost 20 %.
  std::ostringstream rig2;
  rig2 << "signal,reference\n";
  for (double ppm : {0.0, 100.0, 200.0}) {
    rig2 << 0.4 + 0.056 * ppm << "," << ppm << "\n";
  }
  const std::string applied =
      Run({"fit", "--csv", Write("rig2.csv", rig2.str()), "--model", "linear",
           "--db", Db(), "--robot", "ugv1", "--sensor", "co", "--gas", "CO",
           "--by", "maria", "--apply-to-history"});
  EXPECT_NE(applied.find("version 2"), std::string::npos) << applied;
  EXPECT_NE(applied.find("20 readings recomputed"), std::string::npos)
      << applied;
  const auto after = store->ListReadings({});
  ASSERT_EQ(after->size(), 20u);
  EXPECT_NEAR((*after)[4].value, 50 * 0.07 / 0.056, 1e-6);
  EXPECT_EQ((*after)[4].revisions, 1);
  EXPECT_NEAR((*store->ListRevisions((*after)[4].id))[0].value, 50, 1e-9);

  const std::string listed = Run({"list", "--db", Db()});
  EXPECT_NE(listed.find("ugv1/co CO: calibration 2 v2"), std::string::npos)
      << listed;
  EXPECT_NE(listed.find("bump FAILED"), std::string::npos) << listed;
}

TEST_F(CalibrateToolTest, MeasuresT90FromAStep) {
  std::ostringstream csv;
  csv << "time_s,signal\n";
  for (int i = 0; i < 200; ++i) {
    const double c = i < 20 ? 0 : 100 * (1 - std::exp(-(i - 20) / 12.0));
    csv << i << "," << 0.4 + 0.07 * c << "\n";
  }
  const std::string out =
      Run({"t90", "--csv", Write("step.csv", csv.str()), "--step-time", "20"});
  EXPECT_NE(out.find("t90 27.6"), std::string::npos) << out;
}

TEST_F(CalibrateToolTest, ComparesStoredReadingsWithAReference) {
  auto store = storage::SensorStore::Open(Db());
  ASSERT_TRUE(store);
  std::vector<storage::GasReadingRecord> readings;
  std::ostringstream ref;
  ref << "time,value\n";
  auto plume = [](double t) {
    return 10 + 30 * std::exp(-std::pow((t - 600) / 90, 2));
  };
  for (int i = 0; i < 1200; ++i) {
    const double t = 1.8e9 + i;
    storage::GasReadingRecord r;
    r.robot = "ugv1";
    r.boot_id = "b";
    r.seq = static_cast<uint64_t>(i + 1);
    r.sensor_id = "co";
    r.gas = "CO";
    r.time = FromUnixSeconds(t);
    r.value = plume(i - 6) + 1.5;  // 6 s late, 1.5 ppm high.
    r.unit = "ppm";
    readings.push_back(r);
    if (i % 2 == 0)
      ref << FormatIso8601(FromUnixSeconds(t)) << "," << plume(i) << "\n";
  }
  ASSERT_TRUE(store->InsertReadings(readings));
  const std::string out =
      Run({"compare", "--db", Db(), "--robot", "ugv1", "--sensor", "co",
           "--reference-csv", Write("ref.csv", ref.str()), "--json",
           (dir_ / "cmp.json").string()});
  std::ifstream in(dir_ / "cmp.json");
  const Json c = Json::parse(in);
  EXPECT_NEAR(c["lag_s"].get<double>(), 6, 1) << out;
  EXPECT_NEAR(c["bias"].get<double>(), 1.5, 0.1);
  EXPECT_GT(c["correlation"].get<double>(), 0.99);
  EXPECT_GT(c["series"].size(), 500u);
}

TEST_F(CalibrateToolTest, BadInputIsRefusedAndNothingIsWritten) {
  Run({"fit", "--csv", Rig(), "--model", "linear", "--db", Db(), "--robot",
       "ugv1", "--sensor", "co", "--gas", "CO", "--by", "maria"});
  auto store = storage::SensorStore::Open(Db());
  const int64_t before = *store->ChangeCounter();
  // A falling signal: a non-positive sensitivity.
  std::string out = Run(
      {"fit", "--csv", Write("neg.csv", "signal,reference\n5,0\n3,50\n1,100\n"),
       "--model", "linear", "--db", Db(), "--robot", "ugv1", "--sensor", "co",
       "--gas", "CO", "--by", "maria"},
      1);
  EXPECT_NE(out.find("sensitivity must be positive"), std::string::npos) << out;
  out = Run({"fit", "--csv", Write("bad.csv", "signal,reference\n1,0\n2,x\n"),
             "--model", "linear"},
            1);
  EXPECT_NE(out.find("bad.csv: line 3: 'x' in reference"), std::string::npos)
      << out;
  out = Run({"compare", "--db", Db(), "--robot", "ugv1", "--sensor", "co",
             "--reference-csv",
             Write("ref.csv", "time,value\n2026-12-22T10:00:00Z,3\nsoon,4\n")},
            1);
  EXPECT_NE(out.find("line 3: 'soon' in time"), std::string::npos) << out;
  out = Run({"fit", "--csv", Rig(), "--model", "linear", "--sensitivity", "3"},
            1);
  EXPECT_NE(out.find("unknown option '--sensitivity'"), std::string::npos);
  out = Run({"bump", "--db", Db(), "--robot", "ugv1", "--sensor", "co", "--gas",
             "CO", "--applied", "-100", "--response", "62", "--by", "maria"},
            1);
  EXPECT_NE(out.find("not negative"), std::string::npos) << out;
  EXPECT_EQ(*store->ChangeCounter(), before);
}

}  // namespace
}  // namespace canary
