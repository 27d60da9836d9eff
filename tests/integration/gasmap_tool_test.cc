// canary-gasmap, the offline gas-mapping tool, as a user runs it: on the gas
// readings canary-sim --record writes with the mission's true sources, and
// on broken files, which must give a clear error with the line number.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>

#include "tests/support/tool_test.h"

namespace canary {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

class GasmapToolTest : public testing::ToolTest {
 protected:
  // The mine mission of seed 2 recorded into the scratch directory:
  // mine.GAS.gas.txt, mine.gas_sources.json, mine.walls.yaml.
  bool RecordMine(std::string* output) {
    return RunTool("canary-sim",
                   {"--record", (dir_ / "mine.clf").string(), "--scenario",
                    "mine", "--seed", "2"},
                   output) == 0;
  }
};

// The mine mission's CH4 and H2S readings (the sensors' lag and noise
// included) mapped with the kernel width chosen by cross-validation: the
// suspected sources land within a few metres of the feeder and the sump.
TEST_F(GasmapToolTest, FindsTheSimulatedMinesSources) {
  std::string output;
  ASSERT_TRUE(RecordMine(&output)) << output;
  const std::string truth = (dir_ / "mine.gas_sources.json").string();
  struct Case {
    const char* gas;
    const char* unit;
    double max_distance_m;  // Measured 1.0 and 3.0 m (docs/BENCHMARKS.md).
  };
  for (const Case& c : {Case{"CH4", "%vol", 2.0}, Case{"H2S", "ppm", 4.0}}) {
    SCOPED_TRACE(c.gas);
    const fs::path out = dir_ / c.gas;
    ASSERT_EQ(
        RunTool("canary-gasmap",
                {(dir_ / (std::string("mine.") + c.gas + ".gas.txt")).string(),
                 "--columns", "xyvt", "--unit", c.unit, "--out", out.string(),
                 "--truth-json", truth, "--truth-type", c.gas, "--sigmas",
                 "0.5,1,2,4", "--quiet"},
                &output),
        0)
        << output;
    std::ifstream summary_file(out / "summary.json");
    const Json summary = Json::parse(summary_file);
    EXPECT_GT(summary["readings"].get<int>(), 500);
    EXPECT_EQ(summary["true_sources"].size(), 1u) << summary;
    const Json& mean_spots = summary["suspected_sources_mean"];
    ASSERT_GE(mean_spots.size(), 1u) << summary;
    EXPECT_LT(mean_spots[0]["distance_to_nearest_true_source_m"].get<double>(),
              c.max_distance_m)
        << summary;
    // The map predicts held-out stretches of the mission far better than
    // chance: normalised NLPD well below zero.
    EXPECT_LT(summary["nlpd"]["blocks"]["nlpd_normalised"].get<double>(), -1.0)
        << summary;
    const Json& cv = summary["cross_validation"];
    EXPECT_EQ(cv.size(), 4u);
    for (const char* f :
         {"mean.png", "variance.png", "confidence.png", "source_mean.png",
          "source_variance.png", "grid.json"}) {
      EXPECT_GT(fs::file_size(out / f), 1000u) << f;
    }
    std::ifstream grid_file(out / "grid.json");
    const Json grid = Json::parse(grid_file);
    EXPECT_EQ(grid["mean"].size(), grid["width"].get<std::size_t>() *
                                       grid["height"].get<std::size_t>());
  }
}

TEST_F(GasmapToolTest, ABadLineIsAnErrorWithItsNumber) {
  std::string output;
  const std::string out = (dir_ / "o").string();
  EXPECT_EQ(RunTool("canary-gasmap",
                    {Write("neg.txt", "0 0 1\n1 0 2\n2 0 -3\n"), "--out", out},
                    &output),
            1);
  EXPECT_NE(output.find("neg.txt: line 3: negative concentration"),
            std::string::npos)
      << output;
  EXPECT_EQ(
      RunTool("canary-gasmap",
              {Write("nan.txt", "0 0 1\n1 nan 2\n"), "--out", out}, &output),
      1);
  EXPECT_NE(output.find("line 2: field 2 is not finite"), std::string::npos)
      << output;
  EXPECT_EQ(RunTool("canary-gasmap",
                    {Write("four.txt", "0 0 1 5\n"), "--out", out}, &output),
            1);
  EXPECT_NE(output.find("line 1: 4 fields could be"), std::string::npos)
      << output;
  EXPECT_FALSE(fs::exists(dir_ / "o" / "summary.json"));
}

TEST_F(GasmapToolTest, BadArgumentsAndMissingFilesAreRefused) {
  std::string output;
  const std::string readings = Write("ok.txt", "0 0 1\n1 0 2\n");
  EXPECT_EQ(RunTool("canary-gasmap", {readings}, &output), 2);
  EXPECT_NE(output.find("--out DIR is required"), std::string::npos) << output;
  EXPECT_EQ(RunTool("canary-gasmap",
                    {readings, "--out", (dir_ / "o").string(), "--sigma", "-1"},
                    &output),
            2);
  EXPECT_NE(output.find("usage"), std::string::npos) << output;
  EXPECT_EQ(
      RunTool("canary-gasmap",
              {readings, "--out", (dir_ / "o").string(), "--columns", "xy"},
              &output),
      2);
  EXPECT_EQ(
      RunTool("canary-gasmap",
              {"/nonexistent/r.txt", "--out", (dir_ / "o").string()}, &output),
      1);
  EXPECT_NE(output.find("cannot read"), std::string::npos) << output;
  EXPECT_EQ(RunTool("canary-gasmap",
                    {readings, "--out", (dir_ / "o").string(), "--truth-json",
                     Write("gt.json", "{\"artifacts\": 3}")},
                    &output),
            1);
  EXPECT_NE(output.find("not an artifact file"), std::string::npos) << output;
}

// With the walls, a reading's kernel stays in its roadway: the inside of a
// pillar, which no kernel can reach round its ribs, has no confidence,
// while the map without walls extrapolates into the rock.
TEST_F(GasmapToolTest, WallsKeepTheKernelsInTheirRoadways) {
  std::string output;
  ASSERT_TRUE(RecordMine(&output)) << output;
  // canary-sim --record writes the true walls beside the log.
  const std::string walls = (dir_ / "mine.walls.yaml").string();
  auto run = [&](const std::string& name, bool with_walls) {
    std::vector<std::string> args = {(dir_ / "mine.CH4.gas.txt").string(),
                                     "--columns",
                                     "xyvt",
                                     "--unit",
                                     "%vol",
                                     "--out",
                                     (dir_ / name).string(),
                                     "--sigma",
                                     "2",
                                     "--truth-json",
                                     (dir_ / "mine.gas_sources.json").string(),
                                     "--truth-type",
                                     "CH4",
                                     "--quiet"};
    if (with_walls) {
      args.push_back("--walls");
      args.push_back(walls);
    }
    EXPECT_EQ(RunTool("canary-gasmap", args, &output), 0) << output;
    std::ifstream grid_file(dir_ / name / "grid.json");
    return Json::parse(grid_file);
  };
  const Json open = run("open", false);
  const Json walled = run("walled", true);
  auto confidence = [](const Json& g, double x, double y) {
    const double c = g["cell_size_m"].get<double>();
    const int col =
        static_cast<int>(std::floor((x - g["origin_x_m"].get<double>()) / c));
    const int row =
        static_cast<int>(std::floor((y - g["origin_y_m"].get<double>()) / c));
    return g["confidence"][row * g["width"].get<int>() + col].get<double>();
  };
  // The centre of the pillar x 18..26, y 5..13, 4 m from any roadway.
  EXPECT_GT(confidence(open, 22, 9), 0.01);
  EXPECT_EQ(confidence(walled, 22, 9), 0.0);
  // In the roadways the maps agree on where the gas was measured.
  EXPECT_GT(confidence(walled, 15.5, 15.5), 0.5);
  std::ifstream summary_file(dir_ / "walled" / "summary.json");
  const Json summary = Json::parse(summary_file);
  EXPECT_GT(summary["wall_cells"].get<int>(), 1000);
  const Json& spots = summary["suspected_sources_mean"];
  ASSERT_GE(spots.size(), 1u) << summary;
  EXPECT_LT(spots[0]["distance_to_nearest_true_source_m"].get<double>(), 3.0)
      << spots;
  // A walls file that is not one: a clear error.
  EXPECT_EQ(RunTool("canary-gasmap",
                    {(dir_ / "mine.CH4.gas.txt").string(), "--columns", "xyvt",
                     "--out", (dir_ / "bad").string(), "--walls",
                     Write("bad.yaml", "resolution: 0.1\n")},
                    &output),
            1);
  EXPECT_NE(output.find("no image"), std::string::npos) << output;
}

// A leak that moves (one valve closed, another opened): the map of the
// past predicts the future better when old readings fade, and --decay
// auto finds that out from the data.
TEST_F(GasmapToolTest, ChoosesATimeDecayWhenTheGasMoves) {
  std::ostringstream text;
  double t = 0;
  for (int pass = 0; pass < 10; ++pass) {
    const double sx = pass < 5 ? 2 : 8, sy = pass < 5 ? 2 : 8;
    for (int row = 0; row <= 10; ++row) {
      for (int col = 0; col <= 10; ++col) {
        const double x = col, y = pass % 2 == 0 ? row : 10 - row;
        const double d2 = (x - sx) * (x - sx) + (y - sy) * (y - sy);
        text << x << ' ' << y << ' ' << 1 + 30 * std::exp(-d2 / 4) << ' ' << t
             << '\n';
        t += 1;
      }
    }
  }
  const std::string readings = Write("moving.txt", text.str());
  std::string output;
  const fs::path out = dir_ / "moving";
  ASSERT_EQ(RunTool("canary-gasmap",
                    {readings, "--columns", "xyvt", "--out", out.string(),
                     "--sigma", "1", "--decay", "auto", "--decays",
                     "0,0.001,0.01,0.1", "--quiet"},
                    &output),
            0)
      << output;
  std::ifstream summary_file(out / "summary.json");
  const Json summary = Json::parse(summary_file);
  const Json& search = summary["decay_search"];
  ASSERT_EQ(search.size(), 4u) << summary;
  double best = 1e9, chosen_nlpd = 1e9, at_zero = 0;
  for (const auto& c : search) {
    const double nlpd = c["nlpd_first_80_last_20"].get<double>();
    best = std::min(best, nlpd);
    if (c["recency_decay_per_s"] == summary["recency_decay_per_s"]) {
      chosen_nlpd = nlpd;
    }
    if (c["recency_decay_per_s"].get<double>() == 0) at_zero = nlpd;
  }
  EXPECT_EQ(chosen_nlpd, best);
  EXPECT_GT(summary["recency_decay_per_s"].get<double>(), 0) << search;
  EXPECT_LT(best, at_zero - 0.5) << search;
  EXPECT_EQ(
      RunTool("canary-gasmap",
              {readings, "--out", out.string(), "--decays", "0,-1"}, &output),
      2);
}

// Readings at height (a UAV's): methane pooling under a 4 m roof above a
// floor feeder at (8, 4), densest at 3.5 m. The voxel map puts the
// suspected source in the feeder's column, near the roof.
TEST_F(GasmapToolTest, MapsReadingsAtHeightInThreeDimensions) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> xy(0, 12), z(0.3, 3.9);
  std::normal_distribution<double> noise(0, 0.02);
  std::ostringstream text;
  text << "# x y z value (%vol)\n";
  for (int i = 0; i < 3000; ++i) {
    const double x = xy(rng), y = xy(rng), h = z(rng);
    const double d2 = (x - 8) * (x - 8) + (y - 4) * (y - 4);
    const double v = std::max(
        0.0, 0.05 + 2 * std::exp(-d2 / 4) * std::exp(-(3.5 - h) * (3.5 - h)) +
                 noise(rng));
    text << x << ' ' << y << ' ' << h << ' ' << v << '\n';
  }
  const std::string readings = Write("pool.txt", text.str());
  const fs::path out = dir_ / "pool";
  std::string output;
  ASSERT_EQ(RunTool("canary-gasmap",
                    {readings, "--columns", "xyzv", "--3d", "--out",
                     out.string(), "--truth", "8,4,3.5", "--sigmas", "0.5,1,2",
                     "--sigma-z", "0.5", "--unit", "%vol"},
                    &output),
            0)
      << output;
  EXPECT_NE(output.find("suspected source 1"), std::string::npos) << output;
  std::ifstream summary_file(out / "summary.json");
  const Json summary = Json::parse(summary_file);
  EXPECT_EQ(summary["dimensions"], 3);
  EXPECT_EQ(summary["readings"], 3000);
  EXPECT_EQ(summary["cross_validation"].size(), 3u);
  EXPECT_LT(summary["nlpd"]["blocks"]["nlpd_normalised"].get<double>(), -1.0)
      << summary;
  const Json& spots = summary["suspected_sources"];
  ASSERT_GE(spots.size(), 1u) << summary;
  EXPECT_LT(std::hypot(spots[0]["x_m"].get<double>() - 8,
                       spots[0]["y_m"].get<double>() - 4),
            0.6)
      << spots;
  // Up under the roof, where the gas pools, not on the floor. Kernel
  // DM+V's mean leans to the edge of the measured volume where the field
  // peaks at it (as at the end of a rising 2-D track): measured 4.6 m, the
  // highest voxel within the 1 m support of a reading at 3.9 m.
  EXPECT_GT(spots[0]["z_m"].get<double>(), 3.0) << spots;
  EXPECT_LT(spots[0]["distance_to_nearest_true_source_m"].get<double>(), 1.5);
  for (const char* f : {"mean_top.png", "mean_side.png", "voxels.json"}) {
    EXPECT_GT(fs::file_size(out / f), 1000u) << f;
  }
  std::ifstream voxels_file(out / "voxels.json");
  const Json voxels = Json::parse(voxels_file);
  const auto& size = voxels["size"];
  EXPECT_EQ(voxels["mean"].size(), size[0].get<std::size_t>() *
                                       size[1].get<std::size_t>() *
                                       size[2].get<std::size_t>());

  // Readings without z cannot make a 3-D map: a clear error.
  EXPECT_EQ(RunTool("canary-gasmap",
                    {Write("flat.txt", "0 0 1\n1 0 2\n"), "--3d", "--out",
                     (dir_ / "flat").string()},
                    &output),
            1);
  EXPECT_NE(output.find("--3d needs readings with z"), std::string::npos)
      << output;
}

}  // namespace
}  // namespace canary
