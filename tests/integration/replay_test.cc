// Real data through the real link: a Radish CARMEN log replayed by
// canary-replay into a real station, which maps it like a live robot.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "tests/support/station_process.h"

namespace canary {
namespace {

using Json = nlohmann::json;
using testing::HttpGet;
using testing::StationProcess;
using testing::WsClient;

TEST(ReplayTest, MitCsailLogBecomesAMap) {
  const std::string log =
      testing::DatasetPath("slam/mit-csail/mit-csail.flaser.clf");
  if (!std::filesystem::exists(log)) GTEST_SKIP() << "no dataset at " << log;
  // As fast as the machine goes (--speed 0) the SLAM filter could take only
  // a few of the scans (it drops what it cannot keep up with, as it would
  // for a robot). This test is about the replay and the map every scan
  // makes, so the station maps at the log's odometry; the station's SLAM is
  // tested on the simulated mission (MissionTest).
  const std::string config = ::testing::TempDir() + "/replay_without_slam.json";
  std::ofstream(config) << R"({"slam": {"enabled": false}})";
  StationProcess station({"--config", config});
  station.Provision("csail");
  testing::ChildProcess replay(
      testing::BinDir() + "/canary-replay",
      {log, "--station", "ws://127.0.0.1:" + std::to_string(station.port()),
       "--robot", "csail", "--speed", "0", "--token-file",
       (station.token_dir() / "csail.token").string()},
      (station.dir() / "replay.log").string());
  ASSERT_EQ(replay.Wait(120), 0) << station.log();

  const Json health = Json::parse(HttpGet(station.port(), "/api/health").body);
  EXPECT_EQ(health["scans_inserted"], 1988)
      << health.dump();  // Every FLASER line.
  EXPECT_EQ(health["messages_rejected"], 0) << health.dump();
  EXPECT_EQ(health["grid_cells_dropped"], 0);

  // The map as a dashboard gets it: a building's worth of walls and floor.
  WsClient live(station.port(), "/live");
  ASSERT_TRUE(live.Read(5).has_value());  // hello
  auto snapshot = live.Read(5);
  ASSERT_TRUE(snapshot.has_value());
  const Json snap = Json::parse(*snapshot);
  ASSERT_EQ(snap["robots"].size(), 1u);
  EXPECT_EQ(snap["robots"][0]["id"], "csail");
  // The log's robot drives 374 m; its trajectory must span the building.
  const Json& trajectory = snap["trajectories"]["csail"];
  ASSERT_GT(trajectory.size(), 500u);
  double min_x = 1e9, max_x = -1e9, min_y = 1e9, max_y = -1e9;
  for (const auto& p : trajectory) {
    min_x = std::min(min_x, p[0].get<double>());
    max_x = std::max(max_x, p[0].get<double>());
    min_y = std::min(min_y, p[1].get<double>());
    max_y = std::max(max_y, p[1].get<double>());
  }
  EXPECT_GT(std::hypot(max_x - min_x, max_y - min_y), 30.0);
  // Tiles changed just before the snapshot may come again; the last wins.
  std::map<std::pair<int64_t, int64_t>, std::string> tile_data;
  while (auto frame = live.Read(1.0)) {
    const Json j = Json::parse(*frame);
    if (j["type"] != "tiles") continue;
    for (const auto& t : j["tiles"]) {
      tile_data[{t["tx"].get<int64_t>(), t["ty"].get<int64_t>()}] = t["data"];
    }
  }
  const int tiles = static_cast<int>(tile_data.size());
  long occupied = 0, free_cells = 0;
  {
    for (const auto& [key, data] : tile_data) {
      // Count from base64 without decoding fully: decode in place.
      std::vector<uint8_t> bytes;
      uint32_t acc = 0;
      int bits = 0;
      for (char c : data) {
        int v = c >= 'A' && c <= 'Z'   ? c - 'A'
                : c >= 'a' && c <= 'z' ? c - 'a' + 26
                : c >= '0' && c <= '9' ? c - '0' + 52
                : c == '+'             ? 62
                : c == '/'             ? 63
                                       : -1;
        if (v < 0) continue;
        acc = (acc << 6) | static_cast<uint32_t>(v);
        bits += 6;
        if (bits >= 8) {
          bits -= 8;
          const uint8_t b = static_cast<uint8_t>((acc >> bits) & 0xff);
          if (b != 255 && b >= 65) ++occupied;
          if (b != 255 && b < 35) ++free_cells;
        }
      }
    }
  }
  std::printf("csail map: %d tiles, %ld occupied and %ld free cells\n", tiles,
              occupied, free_cells);
  EXPECT_GT(tiles, 150);
  EXPECT_GT(occupied, 10000);
  EXPECT_GT(free_cells, 10 * occupied);  // Mostly floor, walls as thin lines.
}

TEST(ReplayTest, EurocStereoPairsTravelAsBinaryFrames) {
  const std::string mav0 =
      testing::DatasetPath("vision/euroc_v1_01/micro_static/mav0");
  if (!std::filesystem::exists(mav0)) GTEST_SKIP() << "no dataset at " << mav0;
  std::uintmax_t bytes = 0;
  int files = 0;
  for (const char* cam : {"cam0", "cam1"}) {
    for (const auto& f :
         std::filesystem::directory_iterator(mav0 + "/" + cam + "/data")) {
      bytes += f.file_size();
      files++;
    }
  }
  StationProcess station;
  station.Provision("mav1", "uav");
  testing::ChildProcess replay(
      testing::BinDir() + "/canary-replay",
      {"--stereo", mav0, "--station",
       "ws://127.0.0.1:" + std::to_string(station.port()), "--robot", "mav1",
       "--kind", "uav", "--speed", "0", "--token-file",
       (station.token_dir() / "mav1.token").string()},
      (station.dir() / "replay.log").string());
  ASSERT_EQ(replay.Wait(60), 0) << station.log();
  const Json robots = Json::parse(HttpGet(station.port(), "/api/robots").body);
  ASSERT_EQ(robots["robots"].size(), 1u);
  const Json& r = robots["robots"][0];
  EXPECT_EQ(r["kind"], "uav");
  EXPECT_EQ(r["stereo_frames"], files / 2);  // Every pair, whole.
  EXPECT_EQ(r["bulk_bytes"], bytes);
  EXPECT_EQ(r["messages_rejected"], 0);
}

TEST(ReplayTest, RefusesAMissingLogAndBadArguments) {
  StationProcess station;
  const std::string url = "ws://127.0.0.1:" + std::to_string(station.port());
  testing::ChildProcess missing(testing::BinDir() + "/canary-replay",
                                {"/no/such/log.clf", "--station", url},
                                (station.dir() / "r1.log").string());
  EXPECT_EQ(missing.Wait(10), 2);
  testing::ChildProcess bad_speed(testing::BinDir() + "/canary-replay",
                                  {"x.clf", "--speed", "-3"},
                                  (station.dir() / "r2.log").string());
  EXPECT_EQ(bad_speed.Wait(10), 2);
}

}  // namespace
}  // namespace canary
