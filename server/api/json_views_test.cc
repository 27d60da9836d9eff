#include "server/api/json_views.h"

#include <gtest/gtest.h>

namespace canary::server {
namespace {

TEST(JsonViewsTest, Base64MatchesRfc4648Vectors) {
  auto b = [](const std::string& s) {
    return Base64Encode(std::vector<uint8_t>(s.begin(), s.end()));
  };
  EXPECT_EQ(b(""), "");
  EXPECT_EQ(b("f"), "Zg==");
  EXPECT_EQ(b("fo"), "Zm8=");
  EXPECT_EQ(b("foo"), "Zm9v");
  EXPECT_EQ(b("foob"), "Zm9vYg==");
  EXPECT_EQ(b("fooba"), "Zm9vYmE=");
  EXPECT_EQ(b("foobar"), "Zm9vYmFy");
  EXPECT_EQ(Base64Encode({255, 0, 100}), "/wBk");
}

TEST(JsonViewsTest, TileFramesSplitAndCarryEveryTile) {
  mapping::OccupancyGrid grid({});
  std::vector<mapping::TileIndex> tiles;
  for (int i = 0; i < 5; ++i) tiles.push_back({i, -i});
  const auto frames = TileFrames(grid, tiles, 2);
  ASSERT_EQ(frames.size(), 3u);
  std::size_t total = 0;
  for (const auto& f : frames) {
    const auto j = nlohmann::json::parse(f);
    EXPECT_EQ(j["type"], "tiles");
    total += j["tiles"].size();
    // 64 x 64 unknown bytes encode to 5464 base64 characters.
    EXPECT_EQ(j["tiles"][0]["data"].get<std::string>().size(), 5464u);
  }
  EXPECT_EQ(total, 5u);
}

TEST(JsonViewsTest, RobotWithoutPoseHasNullPose) {
  RobotView r;
  r.id = "ugv1";
  const auto j = RobotJson(r);
  EXPECT_TRUE(j["pose"].is_null());
  EXPECT_TRUE(j["gps"].is_null());
  EXPECT_EQ(j["kind"], "ugv");
}

}  // namespace
}  // namespace canary::server
