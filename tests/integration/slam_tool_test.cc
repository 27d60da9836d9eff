// canary-slam, the offline SLAM tool, as a user runs it: on a log recorded
// by canary-sim --record (with its ground truth), and on broken logs, which
// must give a clear error with the line number and never a crash.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tests/support/station_process.h"
#include "tests/support/tool_test.h"

namespace canary {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

class SlamToolTest : public testing::ToolTest {
 protected:
  int RunSlam(const std::vector<std::string>& args, std::string* output) {
    return RunTool("canary-slam", args, output);
  }
};

std::string Flaser(int beams, const std::string& range, double x, double t) {
  std::ostringstream line;
  line << "FLASER " << beams;
  for (int i = 0; i < beams; ++i) line << " " << range;
  line << " " << x << " 0 0 " << x << " 0 0 " << t << " host " << t;
  return line.str();
}

// The mine mission, recorded with its truth and mapped, and scored against
// it: local and loop-closure relations, each within a few centimetres.
// (On this simulated laser, whose noise grows 5 mm per metre of range, the
// local error is about 5 cm where odometry alone gives 1 cm: a known gap,
// see docs/BENCHMARKS.md.)
TEST_F(SlamToolTest, MapsARecordedMissionAgainstItsGroundTruth) {
  const std::string log = (dir_ / "mine.clf").string();
  testing::ChildProcess record(
      testing::BinDir() + "/canary-sim",
      {"--record", log, "--scenario", "mine", "--seed", "2"},
      (dir_ / "record.out").string());
  ASSERT_EQ(record.Wait(120), 0);
  ASSERT_TRUE(fs::exists(dir_ / "mine.truth.txt"));
  std::string output;
  ASSERT_EQ(RunSlam({log, "--out", (dir_ / "out").string(), "--particles", "10",
                     "--relations", (dir_ / "mine.local.relations").string(),
                     "--relations", (dir_ / "mine.loops.relations").string(),
                     "--loop-closer", "--quiet"},
                    &output),
            0)
      << output;
  std::ifstream summary_file(dir_ / "out" / "summary.json");
  const Json summary = Json::parse(summary_file);
  EXPECT_GT(summary["processed_scans"].get<int>(), 100);
  // Simulated seconds are real timestamps: a real-time factor.
  EXPECT_GT(summary["real_time_factor"].get<double>(), 1.0);
  const Json& local = summary["relations"]["mine.local.relations"];
  EXPECT_GT(local["relations"].get<int>(), 100);
  EXPECT_EQ(local["unmatched"], 0);
  EXPECT_LT(local["translation_m"]["mean"].get<double>(), 0.1) << summary;
  EXPECT_LT(local["rotation_deg"]["mean"].get<double>(), 1.0) << summary;
  const Json& loops = summary["relations"]["mine.loops.relations"];
  EXPECT_EQ(loops["unmatched"], 0);
  EXPECT_LT(loops["translation_m"]["mean"].get<double>(), 0.3) << summary;
  // The loop closer ran behind the filter (--loop-closer): the mine's
  // 173 m make several submaps.
  const Json& closer = summary["loop_closer"];
  ASSERT_TRUE(closer.is_object()) << summary;
  EXPECT_GT(closer["submaps"].get<int>(), 5);
  EXPECT_GE(closer["searches"].get<int>(), closer["matches"].get<int>());
  // The outputs a user opens.
  for (const char* f : {"map.pgm", "map.yaml", "map.png", "trajectory.txt"})
    EXPECT_GT(fs::file_size(dir_ / "out" / f), 100u) << f;
  std::ifstream yaml(dir_ / "out" / "map.yaml");
  std::stringstream y;
  y << yaml.rdbuf();
  EXPECT_NE(y.str().find("resolution: 0.05"), std::string::npos) << y.str();
  EXPECT_NE(y.str().find("occupied_thresh"), std::string::npos);
}

TEST_F(SlamToolTest, ATruncatedLineIsAnErrorWithItsNumber) {
  std::string text;
  for (int i = 0; i < 5; ++i) text += Flaser(181, "3.0", 0.1 * i, i) + "\n";
  const std::string full = Flaser(181, "3.0", 0.6, 6);
  text += full.substr(0, full.size() / 2) + "\n";  // Line 6.
  std::string output;
  EXPECT_EQ(RunSlam({Write("cut.clf", text), "--out", (dir_ / "o").string(),
                     "--quiet"},
                    &output),
            1);
  EXPECT_NE(output.find("cut.clf:6:"), std::string::npos) << output;
}

TEST_F(SlamToolTest, NanRangesAreAnErrorWithTheLineNumber) {
  std::string text = "# a comment\n";
  text += Flaser(181, "3.0", 0, 0) + "\n";
  text += Flaser(181, "nan", 0.1, 1) + "\n";  // Line 3.
  std::string output;
  EXPECT_EQ(RunSlam({Write("nan.clf", text), "--out", (dir_ / "o").string(),
                     "--quiet"},
                    &output),
            1);
  EXPECT_NE(output.find("nan.clf:3:"), std::string::npos) << output;
}

TEST_F(SlamToolTest, ALogWithoutLaserLinesSaysSo) {
  const std::string text =
      "PARAM robot_frontlaser_max 30.0 host 0\n"
      "ODOM 0 0 0 0 0 0 1.0 host 1.0\nODOM 0.1 0 0 0 0 0 1.1 host 1.1\n";
  std::string output;
  EXPECT_EQ(RunSlam({Write("odom.clf", text), "--out", (dir_ / "o").string(),
                     "--quiet"},
                    &output),
            1);
  EXPECT_NE(output.find("no laser lines"), std::string::npos) << output;
}

TEST_F(SlamToolTest, BadArgumentsAndMissingFilesAreRefused) {
  std::string output;
  EXPECT_EQ(
      RunSlam({"/nonexistent/x.clf", "--out", (dir_ / "o").string()}, &output),
      1);
  EXPECT_NE(output.find("cannot read"), std::string::npos) << output;
  const std::string log = Write("ok.clf", Flaser(181, "3.0", 0, 0) + "\n");
  EXPECT_EQ(RunSlam({log, "--out", (dir_ / "o").string(), "--particles", "0"},
                    &output),
            2);
  EXPECT_NE(output.find("usage"), std::string::npos) << output;
  EXPECT_EQ(RunSlam({log, "--out", (dir_ / "o").string(), "--relations",
                     Write("bad.relations", "1 2 x\n")},
                    &output),
            1);
  EXPECT_NE(output.find("bad.relations"), std::string::npos) << output;
}

}  // namespace
}  // namespace canary
