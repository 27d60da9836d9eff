#include "robot-link/protocol/codec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

namespace canary::robot_link {
namespace {

using Json = nlohmann::json;

Json Envelope(const std::string& type, Json data) {
  return {{"v", 0},   {"type", type},          {"robot", "ugv1"},
          {"seq", 7}, {"stamp", 1797052180.5}, {"data", std::move(data)}};
}

Json GoodScan() {
  return {{"sensor_id", "laser0"},
          {"angle_min_rad", -M_PI / 2},
          {"angle_max_rad", M_PI / 2},
          {"angle_increment_rad", M_PI / 180},
          {"range_min_m", 0.1},
          {"range_max_m", 30.0},
          {"ranges_m", Json(std::vector<double>(181, 4.5))}};
}

std::string ErrorCode(const Json& j) {
  auto r = Decode(j.dump());
  return r ? "ok" : r.error().code;
}

TEST(CodecTest, RoundTripsEveryMessageType) {
  RobotMessage hello{
      {0, "hello", "ugv1", 1, FromUnixSeconds(1797052180)},
      Hello{RobotKind::kUgv,
            {{"gas0", "gas", "CH4", "%vol"}, {"laser0", "laser", "", ""}},
            "boot-1"}};
  LaserScanMessage scan_msg;
  scan_msg.sensor_id = "laser0";
  scan_msg.scan.angle_min_rad = -1;
  scan_msg.scan.angle_max_rad = 1;
  scan_msg.scan.angle_increment_rad = 1;
  scan_msg.scan.range_min_m = 0.1;
  scan_msg.scan.range_max_m = 30;
  scan_msg.scan.ranges_m = {1.5f, std::numeric_limits<float>::infinity(),
                            2.25f};
  const std::vector<Payload> payloads = {
      hello.payload,
      Odometry{1.5, -2.0, 0, 0.3, 0.4, 0.05},
      scan_msg,
      GasReading{"gas0", "H2S", 12.5, "ppm", "electrochemical"},
      GpsFix{
          GpsStatus::kFix, 50.93, 13.34, 401.5, {4, 0, 0, 0, 4, 0, 0, 0, 9}, 2},
      Heading{1.25}};
  uint64_t seq = 1;
  for (const auto& p : payloads) {
    RobotMessage m{{0, std::string(TypeName(p)), "ugv1", seq++,
                    FromUnixSeconds(1797052180.25)},
                   p};
    auto back = Decode(Encode(m));
    ASSERT_TRUE(back.has_value()) << Encode(m) << ": " << back.error().message;
    EXPECT_EQ(back->envelope.type, TypeName(p));
    EXPECT_EQ(back->envelope.seq, m.envelope.seq);
    EXPECT_EQ(back->payload.index(), p.index());
    EXPECT_NEAR(ToUnixSeconds(back->envelope.stamp), 1797052180.25, 1e-6);
  }
  auto scan_back = Decode(Encode({{0, "laser_scan", "ugv1", 1, {}}, scan_msg}));
  ASSERT_TRUE(scan_back.has_value());
  const auto& s = std::get<LaserScanMessage>(scan_back->payload).scan;
  ASSERT_EQ(s.ranges_m.size(), 3u);
  EXPECT_FLOAT_EQ(s.ranges_m[0], 1.5f);
  EXPECT_TRUE(std::isinf(s.ranges_m[1]));
  auto gas = Decode(Encode({{0, "gas", "ugv1", 1, {}}, payloads[3]}));
  EXPECT_EQ(std::get<GasReading>(gas->payload).gas, "H2S");
  EXPECT_DOUBLE_EQ(std::get<GasReading>(gas->payload).value, 12.5);
}

TEST(CodecTest, AcceptsAWellFormedScan) {
  EXPECT_EQ(ErrorCode(Envelope("laser_scan", GoodScan())), "ok");
}

TEST(CodecTest, RejectsMalformedJson) {
  EXPECT_EQ(Decode("{\"v\":0,").error().code, "bad_json");
  EXPECT_EQ(Decode("[1,2,3]").error().code, "bad_json");
  EXPECT_EQ(Decode("").error().code, "bad_json");
  EXPECT_EQ(Decode("{\"v\":NaN}").error().code,
            "bad_json");  // JSON has no NaN.
}

TEST(CodecTest, RejectsBadEnvelopes) {
  Json j = Envelope("heading", {{"yaw_rad", 0.1}});
  j["v"] = 9;
  EXPECT_EQ(ErrorCode(j), "unsupported_version");
  j = Envelope("heading", {{"yaw_rad", 0.1}});
  j["robot"] = "ugv 1; drop table";
  EXPECT_EQ(ErrorCode(j), "bad_envelope");
  j = Envelope("heading", {{"yaw_rad", 0.1}});
  j["seq"] = -1;
  EXPECT_EQ(ErrorCode(j), "bad_envelope");
  j = Envelope("heading", {{"yaw_rad", 0.1}});
  j["seq"] = "7";
  EXPECT_EQ(ErrorCode(j), "bad_envelope");
  j = Envelope("heading", {{"yaw_rad", 0.1}});
  j.erase("stamp");
  EXPECT_EQ(ErrorCode(j), "bad_envelope");
  j = Envelope("heading", {{"yaw_rad", 0.1}});
  j["data"] = 5;
  EXPECT_EQ(ErrorCode(j), "bad_envelope");
}

TEST(CodecTest, RejectsUnknownTypes) {
  EXPECT_EQ(ErrorCode(Envelope("self_destruct", Json::object())),
            "unknown_type");
}

TEST(CodecTest, RejectsWrongTypesAndRanges) {
  EXPECT_EQ(ErrorCode(Envelope("heading", {{"yaw_rad", "north"}})),
            "bad_field");
  EXPECT_EQ(ErrorCode(Envelope("heading", {{"yaw_rad", 1e300}})), "bad_field");
  EXPECT_EQ(ErrorCode(Envelope("odometry", {{"x_m", 1}, {"y_m", 2}})),
            "bad_field");  // No yaw.
  EXPECT_EQ(ErrorCode(Envelope("gas", {{"sensor_id", "g"},
                                       {"gas", "CH4"},
                                       {"value", -1},
                                       {"unit", "%vol"}})),
            "bad_field");
  EXPECT_EQ(ErrorCode(Envelope("gas", {{"sensor_id", "g"},
                                       {"gas", "CH4"},
                                       {"value", 150},
                                       {"unit", "%vol"}})),
            "bad_field");
  EXPECT_EQ(ErrorCode(Envelope("gas", {{"sensor_id", "g"},
                                       {"gas", "CH4"},
                                       {"value", 1},
                                       {"unit", "bananas"}})),
            "bad_field");
  EXPECT_EQ(ErrorCode(Envelope(
                "gps",
                {{"status", 5}, {"lat_deg", 0}, {"lon_deg", 0}, {"alt_m", 0}})),
            "bad_field");
  EXPECT_EQ(
      ErrorCode(Envelope(
          "gps",
          {{"status", 0}, {"lat_deg", 95}, {"lon_deg", 0}, {"alt_m", 0}})),
      "bad_field");
  EXPECT_EQ(ErrorCode(Envelope("hello", {{"kind", "tank"}})), "bad_field");
}

TEST(CodecTest, RejectsBadScans) {
  Json scan = GoodScan();
  scan["ranges_m"] = Json::array();
  EXPECT_EQ(ErrorCode(Envelope("laser_scan", scan)), "bad_field");
  scan = GoodScan();
  scan["ranges_m"] = Json(std::vector<double>(kMaxLaserBeams + 1, 1.0));
  EXPECT_EQ(ErrorCode(Envelope("laser_scan", scan)), "bad_field");
  scan = GoodScan();
  scan["ranges_m"] = Json(std::vector<double>(90, 1.0));  // Angles say 181.
  EXPECT_EQ(ErrorCode(Envelope("laser_scan", scan)), "bad_field");
  scan = GoodScan();
  scan["ranges_m"][3] = -2.0;
  EXPECT_EQ(ErrorCode(Envelope("laser_scan", scan)), "bad_field");
  scan = GoodScan();
  scan["ranges_m"][3] = "far";
  EXPECT_EQ(ErrorCode(Envelope("laser_scan", scan)), "bad_field");
  scan = GoodScan();
  scan["angle_increment_rad"] = 0;
  EXPECT_EQ(ErrorCode(Envelope("laser_scan", scan)), "bad_field");
  scan = GoodScan();
  scan["range_max_m"] = 0.05;
  EXPECT_EQ(ErrorCode(Envelope("laser_scan", scan)), "bad_field");
}

TEST(CodecTest, ErrorMessagesNameTheField) {
  auto r = Decode(Envelope("gas", {{"sensor_id", "g"},
                                   {"gas", "CH4"},
                                   {"value", "lots"},
                                   {"unit", "ppm"}})
                      .dump());
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("data.value"), std::string::npos)
      << r.error().message;
}

TEST(CodecTest, RejectsOversizedMessages) {
  EXPECT_EQ(Decode(std::string(kMaxMessageBytes + 1, ' ')).error().code,
            "too_large");
}

TEST(CodecTest, ErrorFrameIsValidJsonEvenWithBinaryGarbage) {
  const std::string frame =
      EncodeError({"unknown_type", std::string("type '\xff\xfe'")}, 3);
  const Json j = Json::parse(frame);
  EXPECT_EQ(j["type"], "error");
  EXPECT_EQ(j["code"], "unknown_type");
  EXPECT_EQ(j["seq"], 3);
  EXPECT_TRUE(Json::parse(EncodeError({"bad_json", "x"}, std::nullopt))["seq"]
                  .is_null());
}

}  // namespace
}  // namespace canary::robot_link
