#include "server/views/json_views.h"

#include <gtest/gtest.h>

namespace canary::server {
namespace {

using Json = nlohmann::json;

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

// The panel as the dashboard reads it (docs/api.md, GET /api/sensors): the
// state from the flags, dates in ISO 8601, the latest reading rounded, and
// null for what is not known.
TEST(JsonViewsTest, SensorPanelShowsStateDatesAndLatest) {
  constexpr double kNow = 1.8e9;
  SensorPanel p;
  p.sensor_id = "co";
  p.gas = "CO";
  p.kind = "electrochemical";
  p.health.calibration_due_s = kNow + 170 * 86400;
  storage::CalibrationRecord c;
  c.id = 7;
  c.version = 2;
  c.model.kind = mapping::CalibrationKind::kLinear;
  c.created_by = "maria";
  p.calibration = c;
  storage::SensorEventRecord bump;
  bump.type = "bump";
  bump.passed = true;
  p.last_bump = bump;
  p.latest = SensorPanel::Latest{
      12.000049, kNow, "ppm", 7,
      robot_link::RawGasSignal{1.24, "uA", 22.0, std::nullopt, std::nullopt}};
  Json j = SensorPanelJson(p);
  EXPECT_EQ(j["sensor_id"], "co");
  EXPECT_EQ(j["state"], "ok");
  EXPECT_EQ(j["flags"], Json::array());
  EXPECT_EQ(j["calibration"]["version"], 2);
  EXPECT_EQ(j["calibration"]["model"], "linear");
  EXPECT_EQ(j["calibration"]["by"], "maria");
  EXPECT_TRUE(j["last_bump"]["passed"].get<bool>());
  EXPECT_TRUE(j["last_calibration"].is_null());
  EXPECT_TRUE(j["calibrated_on_robot"].is_null());
  EXPECT_EQ(j["calibration_due"],
            FormatIso8601(FromUnixSeconds(kNow + 170 * 86400)));
  EXPECT_TRUE(j["bump_due"].is_null());
  EXPECT_DOUBLE_EQ(j["latest"]["value"].get<double>(), 12.0);
  EXPECT_EQ(j["latest"]["raw_unit"], "uA");
  EXPECT_EQ(j["latest"]["calibration_id"], 7);

  p.health.flags = mapping::kCalibratedOnRobot;
  p.onboard = robot_link::OnboardCalibration{kNow - 86400, std::nullopt, true};
  p.latest.reset();
  j = SensorPanelJson(p);
  EXPECT_EQ(j["state"], "ok");  // Calibrated on the robot is trusted.
  EXPECT_EQ(j["flags"], Json::array({"calibrated_on_robot"}));
  EXPECT_EQ(j["calibrated_on_robot"]["calibrated_at"],
            FormatIso8601(FromUnixSeconds(kNow - 86400)));
  EXPECT_TRUE(j["calibrated_on_robot"]["bump_passed"].is_null());
  EXPECT_TRUE(j["latest"].is_null());

  p.health.flags = mapping::kBumpOverdue;
  EXPECT_EQ(SensorPanelJson(p)["state"], "flagged");
  EXPECT_EQ(SensorPanelsJson({p, p}).size(), 2u);
}

}  // namespace
}  // namespace canary::server
