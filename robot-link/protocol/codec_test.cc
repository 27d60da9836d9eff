#include "robot-link/protocol/codec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>

namespace canary::robot_link {
namespace {

using Json = nlohmann::json;

Json Envelope(const std::string& type, Json data) {
  return {{"v", 1},   {"type", type},          {"robot", "ugv1"},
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

constexpr char kToken[] = "0123456789abcdef0123456789abcdef";

LaserScanMessage SmallScan() {
  LaserScanMessage scan_msg;
  scan_msg.sensor_id = "laser0";
  scan_msg.scan.angle_min_rad = -1;
  scan_msg.scan.angle_max_rad = 1;
  scan_msg.scan.angle_increment_rad = 1;
  scan_msg.scan.range_min_m = 0.1;
  scan_msg.scan.range_max_m = 30;
  scan_msg.scan.ranges_m = {1.5f, std::numeric_limits<float>::infinity(),
                            2.25f};
  return scan_msg;
}

std::vector<Payload> OneOfEach() {
  Hello hello;
  hello.token = kToken;
  hello.boot_id = "boot-1";
  hello.sensors = {{"gas0", "gas", "CH4", "%vol", "ndir"},
                   {"laser0", "laser", "", "", ""},
                   {"radar0", "radar", "", "", ""},
                   {"gas1", "gas", "H2S", "ppm", "electrochemical",
                    OnboardCalibration{1790000000.0, 1797000000.0, false}}};
  RobotStatus status;
  status.battery_pct = 87.5;
  status.link_quality_pct = 40;
  status.mode = RobotMode::kReturning;
  status.faults = {"laser_timeout"};
  Imu imu;
  imu.orientation_xyzw = std::array<double, 4>{0, 0, 0.6, 0.8};
  imu.angular_velocity_radps = {0.01, -0.02, 0.3};
  imu.linear_acceleration_mps2 = {0.1, 0, 9.81};
  Warning warning{
      "gas0",       "CH4",
      1.2,          "%vol",
      "A1",         1.0,
      12.5,         -3.0,
      0.0,          std::nullopt,
      std::nullopt, ReportedPose{12.4, -3.1, 0.2, 0.5, std::nullopt}};
  GasReading gas{"gas0", "H2S", 12.5, "ppm", "electrochemical"};
  gas.odometry_pose =
      ReportedPose{1.5, -2.0, 0, 0.3,
                   std::array<double, 9>{0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.001}};
  StereoFrame stereo;
  stereo.camera_id = "stereo0";
  stereo.calibration = "euroc_v1_01";
  stereo.width = 4;
  stereo.height = 2;
  stereo.left = {1, 2, 3, 4, 5, 6, 7, 8};
  stereo.right = {8, 7, 6, 5, 4, 3, 2, 1};
  PointCloud cloud;
  cloud.sensor_id = "kinect";
  cloud.values = {1.0f, 2.0f, 0.5f, std::nanf(""), 0.0f, 0.0f};
  return {
      hello,
      Heartbeat{12.5},
      TimeReply{1797052180.0, 1797052180.1, 1797052180.2},
      status,
      Odometry{1.5, -2.0, 0, 0.3, 0.4, 0.05},
      SmallScan(),
      imu,
      Heading{1.25},
      GpsFix{
          GpsStatus::kFix, 50.93, 13.34, 401.5, {4, 0, 0, 0, 4, 0, 0, 0, 9}, 2},
      gas,
      warning,
      CommandStateReport{"17", CommandState::kRunning, "", 40.0},
      stereo,
      cloud};
}

TEST(CodecTest, RoundTripsEveryMessageType) {
  const std::vector<Payload> payloads = OneOfEach();
  ASSERT_EQ(payloads.size(), std::variant_size_v<Payload>);
  uint64_t seq = 1;
  for (const auto& p : payloads) {
    RobotMessage m{{kProtocolVersion, std::string(TypeName(p)), "ugv1",
                    IsSequenced(p) ? seq++ : 0, FromUnixSeconds(1797052180.25)},
                   p};
    const std::string bytes = Encode(m);
    auto back = IsBinary(p) ? DecodeBinary(bytes) : Decode(bytes);
    ASSERT_TRUE(back.has_value())
        << TypeName(p) << ": " << back.error().message;
    EXPECT_EQ(back->envelope.type, TypeName(p));
    EXPECT_EQ(back->envelope.seq, m.envelope.seq);
    EXPECT_EQ(back->payload.index(), p.index());
    EXPECT_NEAR(ToUnixSeconds(back->envelope.stamp), 1797052180.25, 1e-6);
    // Encoding what was decoded gives the same bytes: nothing is lost.
    EXPECT_EQ(Encode(*back), bytes) << TypeName(p);
  }
  auto scan_back = Decode(
      Encode({{kProtocolVersion, "laser_scan", "ugv1", 1, FromUnixSeconds(1)},
              SmallScan()}));
  ASSERT_TRUE(scan_back.has_value());
  const auto& s = std::get<LaserScanMessage>(scan_back->payload).scan;
  ASSERT_EQ(s.ranges_m.size(), 3u);
  EXPECT_FLOAT_EQ(s.ranges_m[0], 1.5f);
  EXPECT_TRUE(std::isinf(s.ranges_m[1]));
  const auto& cloud = std::get<PointCloud>(payloads.back());
  auto cloud_back = DecodeBinary(
      Encode({{kProtocolVersion, "point_cloud", "ugv1", 3, FromUnixSeconds(1)},
              cloud}));
  ASSERT_TRUE(cloud_back.has_value());
  const auto& c = std::get<PointCloud>(cloud_back->payload);
  ASSERT_EQ(c.points(), 2u);
  EXPECT_FLOAT_EQ(c.values[1], 2.0f);
  EXPECT_TRUE(std::isnan(c.values[3]));  // The invalid point stays invalid.
}

TEST(CodecTest, UnsequencedMessagesCarrySeqZeroAndOthersDoNot) {
  Json hello = {{"kind", "ugv"}, {"token", kToken}, {"boot_id", "b1"}};
  Json j = {{"v", 1},   {"type", "hello"}, {"robot", "ugv1"},
            {"seq", 0}, {"stamp", 1.0e9},  {"data", hello}};
  EXPECT_TRUE(Decode(j.dump()).has_value());
  j["seq"] = 4;
  EXPECT_EQ(Decode(j.dump()).error().code, "bad_envelope");
  j = {{"v", 1},   {"type", "heading"}, {"robot", "ugv1"},
       {"seq", 0}, {"stamp", 1.0e9},    {"data", {{"yaw_rad", 0}}}};
  EXPECT_EQ(Decode(j.dump()).error().code, "bad_envelope");
}

TEST(CodecTest, HelloNeedsTokenAndBootId) {
  Json hello = {{"kind", "ugv"}, {"token", kToken}, {"boot_id", "b1"}};
  auto decode = [](Json data) {
    Json j = {{"v", 1},   {"type", "hello"}, {"robot", "ugv1"},
              {"seq", 0}, {"stamp", 1.0e9},  {"data", std::move(data)}};
    auto r = Decode(j.dump());
    return r ? std::string("ok") : r.error().message;
  };
  EXPECT_EQ(decode(hello), "ok");
  Json h = hello;
  h.erase("token");
  EXPECT_NE(decode(h).find("data.token"), std::string::npos);
  h = hello;
  h["token"] = "short";
  EXPECT_NE(decode(h).find("data.token"), std::string::npos);
  h = hello;
  h["boot_id"] = "has space";
  EXPECT_NE(decode(h).find("data.boot_id"), std::string::npos);
  h = hello;
  h["sensors"] = Json::array({{{"id", "g"}, {"type", "electronic nose"}}});
  EXPECT_NE(decode(h).find("sensors[0].type"), std::string::npos);
}

TEST(CodecTest, RejectsBadNewMessages) {
  EXPECT_EQ(
      ErrorCode(Envelope("status", {{"battery_pct", 120}, {"mode", "idle"}})),
      "bad_field");
  EXPECT_EQ(
      ErrorCode(Envelope("status", {{"battery_pct", 50}, {"mode", "dancing"}})),
      "bad_field");
  EXPECT_EQ(
      ErrorCode(Envelope("imu", {{"orientation_xyzw", {0, 0, 0, 2}},
                                 {"angular_velocity_radps", {0, 0, 0}},
                                 {"linear_acceleration_mps2", {0, 0, 9.8}}})),
      "bad_field");  // Not a unit quaternion.
  EXPECT_EQ(
      ErrorCode(Envelope("imu", {{"angular_velocity_radps", {0, 0}},
                                 {"linear_acceleration_mps2", {0, 0, 9.8}}})),
      "bad_field");
  Json warning = {{"sensor_id", "g"}, {"gas", "CH4"},  {"value", 1.2},
                  {"unit", "%vol"},   {"level", "A1"}, {"threshold", 1.0},
                  {"x_m", 3},         {"y_m", 4}};
  EXPECT_EQ(ErrorCode(Envelope("warning", warning)), "ok");
  warning["level"] = "A9";
  EXPECT_EQ(ErrorCode(Envelope("warning", warning)), "bad_field");
  EXPECT_EQ(ErrorCode(Envelope("command_state",
                               {{"command_id", "1"}, {"state", "timeout"}})),
            "bad_field");  // Station-side states are not the robot's to say.
  EXPECT_EQ(ErrorCode(Envelope("gas", {{"sensor_id", "g"},
                                       {"gas", "CO"},
                                       {"value", 3},
                                       {"unit", "ppm"},
                                       {"sensor_kind", "magic"}})),
            "bad_field");
  EXPECT_EQ(ErrorCode(Envelope("stereo_frame", Json::object())),
            "unknown_type");  // Binary-only.
}

std::string BinaryFrame(const Json& header, const std::string& blob,
                        int64_t claimed_header_len = -1) {
  const std::string h = header.dump();
  const uint32_t n = claimed_header_len >= 0
                         ? static_cast<uint32_t>(claimed_header_len)
                         : static_cast<uint32_t>(h.size());
  std::string out = "CNRY";
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>(n >> (8 * i)));
  return out + h + blob;
}

TEST(CodecTest, RejectsMalformedBinaryFrames) {
  const Json stereo = Envelope("stereo_frame", {{"camera_id", "cam"},
                                                {"calibration", "rig"},
                                                {"encoding", "mono8"},
                                                {"width", 2},
                                                {"height", 2},
                                                {"left_bytes", 4},
                                                {"right_bytes", 4}});
  EXPECT_TRUE(DecodeBinary(BinaryFrame(stereo, std::string(8, 'x'))));
  // Truncated blob, extra bytes, wrong magic, short frame, lying header
  // length, header that is not JSON.
  EXPECT_EQ(DecodeBinary(BinaryFrame(stereo, std::string(7, 'x'))).error().code,
            "bad_binary");
  EXPECT_EQ(DecodeBinary(BinaryFrame(stereo, std::string(9, 'x'))).error().code,
            "bad_binary");
  std::string wrong = BinaryFrame(stereo, std::string(8, 'x'));
  wrong[0] = 'X';
  EXPECT_EQ(DecodeBinary(wrong).error().code, "bad_binary");
  EXPECT_EQ(DecodeBinary("CNR").error().code, "bad_binary");
  EXPECT_EQ(DecodeBinary(BinaryFrame(stereo, "", 1u << 30)).error().code,
            "bad_binary");
  EXPECT_EQ(
      DecodeBinary("CNRY\x05\0\0\0{{{{{" + std::string(3, 'x')).error().code,
      "bad_binary");
  // mono8 sizes must match the image size.
  Json bad = stereo;
  bad["data"]["left_bytes"] = 3;
  EXPECT_EQ(DecodeBinary(BinaryFrame(bad, std::string(7, 'x'))).error().code,
            "bad_field");
  // A billion-point claim is refused before anything is allocated.
  const Json cloud = Envelope("point_cloud", {{"sensor_id", "k"},
                                              {"frame", "base"},
                                              {"fields", "xyz"},
                                              {"points", 1000000000}});
  EXPECT_EQ(DecodeBinary(BinaryFrame(cloud, "")).error().code, "bad_field");
  // Infinite coordinates are refused.
  Json small = cloud;
  small["data"]["points"] = 1;
  const float inf[3] = {std::numeric_limits<float>::infinity(), 0, 0};
  EXPECT_EQ(
      DecodeBinary(
          BinaryFrame(small, std::string(reinterpret_cast<const char*>(inf),
                                         sizeof(inf))))
          .error()
          .code,
      "bad_field");
}

TEST(CodecTest, StationFramesRoundTrip) {
  auto welcome = DecodeStationFrame(
      EncodeWelcome({"0.2.0", "ugv1", 41, FromUnixSeconds(1797052180)}));
  ASSERT_TRUE(welcome.has_value());
  EXPECT_EQ(std::get<Welcome>(*welcome).last_seq, 41u);
  auto ack = DecodeStationFrame(EncodeAck(99));
  ASSERT_TRUE(ack.has_value());
  EXPECT_EQ(std::get<Ack>(*ack).seq, 99u);
  auto sync = DecodeStationFrame(EncodeTimeSync(1797052180.5));
  ASSERT_TRUE(sync.has_value());
  EXPECT_DOUBLE_EQ(std::get<TimeSync>(*sync).t1_s, 1797052180.5);
  auto err = DecodeStationFrame(EncodeError({"bad_field", "x"}, 5));
  ASSERT_TRUE(err.has_value());
  EXPECT_EQ(std::get<ErrorFrame>(*err).error.code, "bad_field");
  EXPECT_EQ(std::get<ErrorFrame>(*err).seq, 5u);

  const std::vector<CommandArgs> commands = {
      GoToPose{1, 2, 0.5},
      FollowPath{{{0, 0}, {1, 1}, {2, 0}}},
      Stop{},
      ReturnHome{},
      Explore{Bounds{0, 0, 10, 5}},
      SetThresholds{{{"CH4", "%vol", 0.5, 1.0, std::nullopt}}}};
  for (const auto& args : commands) {
    Command c{"17", args, FromUnixSeconds(1797052180)};
    auto back = DecodeStationFrame(EncodeCommand(c));
    ASSERT_TRUE(back.has_value())
        << CommandName(args) << ": " << back.error().message;
    const auto& cb = std::get<Command>(*back);
    EXPECT_EQ(cb.command_id, "17");
    EXPECT_EQ(cb.args.index(), args.index());
    EXPECT_EQ(EncodeCommand(cb), EncodeCommand(c));
    auto again = DecodeCommandArgs(CommandName(args), EncodeCommandArgs(args));
    ASSERT_TRUE(again.has_value());
    EXPECT_EQ(EncodeCommandArgs(*again), EncodeCommandArgs(args));
  }
}

TEST(CodecTest, RejectsBadCommandArgs) {
  EXPECT_EQ(DecodeCommandArgs("self_destruct", "{}").error().code,
            "bad_command");
  EXPECT_EQ(DecodeCommandArgs("go_to_pose", R"({"x_m":1})").error().code,
            "bad_field");
  EXPECT_EQ(
      DecodeCommandArgs("go_to_pose", R"({"x_m":"a","y_m":1})").error().code,
      "bad_field");
  EXPECT_EQ(DecodeCommandArgs("follow_path", R"({"path":[]})").error().code,
            "bad_field");
  EXPECT_EQ(DecodeCommandArgs("follow_path", R"({"path":[[1]]})").error().code,
            "bad_field");
  EXPECT_EQ(
      DecodeCommandArgs("follow_path", R"({"path":[[1,2]],"frame":"map"})")
          .error()
          .code,
      "bad_field");
  // The frame round-trips; site is the default and is not written.
  auto odom = DecodeCommandArgs("follow_path",
                                R"({"path":[[1,2]],"frame":"odometry"})");
  ASSERT_TRUE(odom);
  EXPECT_TRUE(std::get<FollowPath>(*odom).odometry_frame);
  EXPECT_EQ(EncodeCommandArgs(*odom),
            R"({"frame":"odometry","path":[[1.0,2.0]]})");
  auto site = DecodeCommandArgs("follow_path", R"({"path":[[1,2]]})");
  ASSERT_TRUE(site);
  EXPECT_FALSE(std::get<FollowPath>(*site).odometry_frame);
  EXPECT_EQ(EncodeCommandArgs(*site), R"({"path":[[1.0,2.0]]})");
  EXPECT_EQ(
      DecodeCommandArgs("explore", R"({"bounds":{"min_x_m":5,"min_y_m":0,)"
                                   R"("max_x_m":1,"max_y_m":3}})")
          .error()
          .code,
      "bad_field");
  EXPECT_EQ(
      DecodeCommandArgs("set_thresholds", R"({"thresholds":[]})").error().code,
      "bad_field");
  EXPECT_EQ(DecodeCommandArgs("stop", "[").error().code, "bad_json");
}

TEST(CodecTest, AcceptsAWellFormedScan) {
  EXPECT_EQ(ErrorCode(Envelope("laser_scan", GoodScan())), "ok");
}

TEST(CodecTest, RejectsMalformedJson) {
  EXPECT_EQ(Decode("{\"v\":1,").error().code, "bad_json");
  EXPECT_EQ(Decode("[1,2,3]").error().code, "bad_json");
  EXPECT_EQ(Decode("").error().code, "bad_json");
  // JSON has no NaN, but the field that carried it is named (below).
  EXPECT_EQ(Decode("{\"v\":NaN}").error().code, "bad_envelope");
  EXPECT_EQ(Decode("{\"v\":NaN,").error().code, "bad_json");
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
  Json tank = Envelope("hello", {{"kind", "tank"}});
  tank["seq"] = 0;
  EXPECT_EQ(ErrorCode(tank), "bad_field");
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

// A cell's raw signal travels with or instead of the concentration.
TEST(CodecTest, GasReadingsCarryRawSignals) {
  GasReading g{"co", "CO", 0, "ppm", "electrochemical"};
  g.has_value = false;
  g.raw = RawGasSignal{7.42, "uA", 21.5, std::nullopt, 600.0};
  RobotMessage m{
      {kProtocolVersion, "gas", "ugv1", 3, FromUnixSeconds(1797052180.25)}, g};
  const std::string bytes = Encode(m);
  EXPECT_EQ(bytes.find("\"value\":0"), std::string::npos) << bytes;
  auto back = Decode(bytes);
  ASSERT_TRUE(back) << back.error().message;
  const auto& b = std::get<GasReading>(back->payload);
  EXPECT_FALSE(b.has_value);
  ASSERT_TRUE(b.raw);
  EXPECT_DOUBLE_EQ(b.raw->value, 7.42);
  EXPECT_EQ(b.raw->unit, "uA");
  EXPECT_DOUBLE_EQ(*b.raw->temperature_c, 21.5);
  EXPECT_FALSE(b.raw->humidity_pct);
  EXPECT_DOUBLE_EQ(*b.raw->uptime_s, 600);

  const Json base = {{"sensor_id", "co"}, {"gas", "CO"}, {"unit", "ppm"}};
  EXPECT_EQ(ErrorCode(Envelope("gas", base)), "bad_field");  // Neither.
  Json bad_unit = base;
  bad_unit["raw"] = {{"value", 3}, {"unit", "mA"}};
  EXPECT_EQ(ErrorCode(Envelope("gas", bad_unit)), "bad_field");
  Json hot = base;
  hot["raw"] = {{"value", 3}, {"unit", "uA"}, {"temperature_c", 400}};
  auto r = Decode(Envelope("gas", hot).dump());
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("data.raw.temperature_c"), std::string::npos)
      << r.error().message;
  Json both = base;
  both["value"] = 12.5;
  both["raw"] = {{"value", 1.27}, {"unit", "uA"}};
  auto with_value = Decode(Envelope("gas", both).dump());
  ASSERT_TRUE(with_value);
  EXPECT_TRUE(std::get<GasReading>(with_value->payload).has_value);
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

// Found by the fuzzer: stamps drifted by an ulp per re-encode, and refused
// values reached integer casts.
TEST(CodecTest, ReencodingIsStableForAnyStamp) {
  for (double stamp : {1797052180.6, 1797052180.123456789, 4102444800.0, 0.001,
                       1234567890.987654}) {
    Json j = Envelope("heading", {{"yaw_rad", 0.5}});
    j["stamp"] = stamp;
    auto first = Decode(j.dump());
    ASSERT_TRUE(first.has_value()) << stamp;
    const std::string once = Encode(*first);
    auto second = Decode(once);
    ASSERT_TRUE(second.has_value()) << once;
    EXPECT_EQ(Encode(*second), once) << stamp;
  }
  Json tiny = Envelope("heading", {{"yaw_rad", 0.5}});
  tiny["stamp"] = 1e-10;  // Rounds to 0 ns: no time at all.
  EXPECT_EQ(ErrorCode(tiny), "bad_envelope");
}

TEST(CodecTest, RefusedNumbersNeverReachCasts) {
  EXPECT_EQ(
      ErrorCode(Envelope(
          "gps",
          {{"status", 1e10}, {"lat_deg", 0}, {"lon_deg", 0}, {"alt_m", 0}})),
      "bad_field");
  EXPECT_EQ(ErrorCode(Envelope("gps", {{"status", 0},
                                       {"lat_deg", 0},
                                       {"lon_deg", 0},
                                       {"alt_m", 0},
                                       {"covariance_type", -1e300}})),
            "bad_field");
  Json scan = GoodScan();
  scan["angle_min_rad"] = 1;
  scan["angle_max_rad"] = -1;
  scan["angle_increment_rad"] = 1e-20;  // Implies -2e20 beams.
  EXPECT_EQ(ErrorCode(Envelope("laser_scan", scan)), "bad_field");
  auto frame = DecodeStationFrame(
      R"({"v":1,"type":"command","command_id":"1","command":"stop","args":{},"issued":179705218440.2})");
  ASSERT_FALSE(frame.has_value());
  EXPECT_EQ(frame.error().code, "bad_field");
  EXPECT_FALSE(
      DecodeStationFrame(
          R"({"v":1,"type":"welcome","version":"x","robot":"r","last_seq":0,"server_time":1e300})")
          .has_value());
}

// What the station reads of a frame it refuses: the seq for the error
// frame, and whether the refusal decides that seq (docs/robot-link.md
// § 3.7): only a payload refused under a whole envelope of a known,
// sequenced type may, so a broken frame never makes the station skip a
// warning.
TEST(CodecTest, OnlyAWholeEnvelopeDecidesItsSeq) {
  struct Case {
    std::string what, text, code;
    std::optional<uint64_t> seq;
    bool decides;
  };
  const std::string gas_data =
      R"("data":{"sensor_id":"g","gas":"CH4","value":1,"unit":"%LEL"})";
  const std::vector<Case> cases = {
      {"a heartbeat numbered like a sequenced message",
       R"({"v":1,"type":"heartbeat","robot":"ugv1","seq":42,"stamp":1.8e9,"data":{}})",
       "bad_envelope", 42, false},
      {"a gas reading numbered 0",
       R"({"v":1,"type":"gas","robot":"ugv1","seq":0,"stamp":1.8e9,)" +
           gas_data + "}",
       "bad_envelope", 0, false},
      {"another protocol version",
       R"({"v":2,"type":"gas","robot":"ugv1","seq":50,"stamp":1.8e9,)" +
           gas_data + "}",
       "unsupported_version", 50, false},
      {"a stamp beyond 2100",
       R"({"v":1,"type":"gas","robot":"ugv1","seq":51,"stamp":5e9,)" +
           gas_data + "}",
       "bad_envelope", 51, false},
      {"no data",
       R"({"v":1,"type":"gas","robot":"ugv1","seq":52,"stamp":1.8e9})",
       "bad_envelope", 52, false},
      {"a bad robot id",
       R"({"v":1,"type":"gas","robot":"u g v","seq":53,"stamp":1.8e9,)" +
           gas_data + "}",
       "bad_envelope", 53, false},
      {"an unknown type",
       R"({"v":1,"type":"radar_scan","robot":"ugv1","seq":54,"stamp":1.8e9,"data":{}})",
       "unknown_type", 54, false},
      {"a binary type in a text frame",
       R"({"v":1,"type":"point_cloud","robot":"ugv1","seq":55,"stamp":1.8e9,"data":{}})",
       "unknown_type", 55, false},
      {"a fractional seq",
       R"({"v":1,"type":"gas","robot":"ugv1","seq":56.5,"stamp":1.8e9,)" +
           gas_data + "}",
       "bad_envelope", std::nullopt, false},
      {"a NaN in an unknown envelope field",
       R"({"v":1,"type":"gas","robot":"ugv1","seq":57,"stamp":1.8e9,"x":NaN,)" +
           gas_data + "}",
       "bad_envelope", 57, false},
      {"a bad payload under a whole envelope",
       R"({"v":1,"type":"gas","robot":"ugv1","seq":58,"stamp":1.8e9,"data":{"gas":"CH4"}})",
       "bad_field", 58, true},
      {"not JSON at all", R"({"v":1,"type":"gas","seq":59,)", "bad_json",
       std::nullopt, false},
  };
  for (const auto& c : cases) {
    FrameFacts facts;
    auto r = Decode(c.text, &facts);
    ASSERT_FALSE(r.has_value()) << c.what;
    EXPECT_EQ(r.error().code, c.code) << c.what << ": " << r.error().message;
    EXPECT_EQ(facts.seq, c.seq) << c.what;
    EXPECT_EQ(facts.decides_seq, c.decides) << c.what;
  }
  // A good frame's facts are its envelope's.
  FrameFacts facts;
  ASSERT_TRUE(
      Decode(R"({"v":1,"type":"gas","robot":"ugv1","seq":60,"stamp":1.8e9,)" +
                 gas_data + "}",
             &facts));
  EXPECT_EQ(facts.seq, 60u);
  EXPECT_EQ(facts.robot, "ugv1");
  EXPECT_EQ(facts.type, "gas");
  // A binary frame's header alike: a bad blob under a whole envelope
  // decides, a text type in a binary frame does not.
  Json cloud = Envelope("point_cloud", {{"sensor_id", "k"},
                                        {"frame", "base"},
                                        {"fields", "xyz"},
                                        {"points", 1}});
  std::string header = cloud.dump();
  std::string frame = "CNRY";
  for (int i = 0; i < 4; ++i)
    frame.push_back(static_cast<char>((header.size() >> (8 * i)) & 0xff));
  frame += header + "short";
  ASSERT_FALSE(DecodeBinary(frame, &facts));
  EXPECT_TRUE(facts.decides_seq);
  EXPECT_EQ(facts.seq, 7u);
  Json text_type = Envelope("heading", {{"yaw_rad", 0}});
  header = text_type.dump();
  frame = "CNRY";
  for (int i = 0; i < 4; ++i)
    frame.push_back(static_cast<char>((header.size() >> (8 * i)) & 0xff));
  frame += header;
  auto r = DecodeBinary(frame, &facts);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "unknown_type");
  EXPECT_FALSE(facts.decides_seq);
}

// NaN, Infinity and 1e999 are not JSON, but robots' JSON writers emit them:
// the station names the field (§ 2), and the seq, so the message is decided
// like any other bad payload.
TEST(CodecTest, NonFiniteNumbersAreRefusedByName) {
  const std::string head =
      R"({"v":1,"type":"gas","robot":"ugv1","seq":17,"stamp":1.8e9,"data":{"sensor_id":"g","gas":"CH4","unit":"ppm","value":)";
  for (const std::string bad : {"NaN", "Infinity", "-Infinity", "1e999",
                                "-1E+400", "nan", "inf", "-inf", "+Infinity"}) {
    FrameFacts facts;
    auto r = Decode(head + bad + "}}", &facts);
    ASSERT_FALSE(r.has_value()) << bad;
    EXPECT_EQ(r.error().code, "bad_field") << bad;
    EXPECT_NE(r.error().message.find("'data.value'"), std::string::npos)
        << r.error().message;
    EXPECT_NE(r.error().message.find(bad), std::string::npos)
        << r.error().message;
    EXPECT_EQ(facts.seq, 17u) << bad;
    EXPECT_TRUE(facts.decides_seq) << bad;
  }
  // In the envelope: bad_envelope, and a NaN seq is no seq.
  FrameFacts facts;
  auto r = Decode(
      R"({"v":1,"type":"heading","robot":"ugv1","seq":NaN,"stamp":1.8e9,"data":{"yaw_rad":0}})",
      &facts);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "bad_envelope");
  EXPECT_NE(r.error().message.find("'seq'"), std::string::npos);
  EXPECT_FALSE(facts.seq.has_value());
  r = Decode(
      R"({"v":1,"type":"heading","robot":"ugv1","seq":3,"stamp":Infinity,"data":{"yaw_rad":0}})",
      &facts);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "bad_envelope");
  EXPECT_EQ(facts.seq, 3u);
  // In an array, and in a field the station does not read.
  r = Decode(
      R"({"v":1,"type":"imu","robot":"ugv1","seq":4,"stamp":1.8e9,"data":{"angular_velocity_radps":[0,NaN,0],"linear_acceleration_mps2":[0,0,9.8]}})");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "bad_field");
  EXPECT_NE(r.error().message.find("angular_velocity_radps"),
            std::string::npos);
  r = Decode(
      R"({"v":1,"type":"heading","robot":"ugv1","seq":5,"stamp":1.8e9,"data":{"yaw_rad":0,"extra":{"list":[1,-Infinity]}}})");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "bad_field");
  EXPECT_NE(r.error().message.find("'data.extra.list[1]'"), std::string::npos)
      << r.error().message;
  // Inside strings they are text, and strict JSON is never rewritten: a
  // string that looks like a mark is only a string.
  EXPECT_TRUE(Decode(
      R"({"v":1,"type":"status","robot":"ugv1","seq":6,"stamp":1.8e9,"data":{"battery_pct":50,"mode":"idle","faults":["NaN","1e999","Infinity \"x\" NaN"]}})"));
  {
    auto strict = Decode(Envelope("heading", {{"yaw_rad", "\u0001NaN"}}).dump());
    ASSERT_FALSE(strict);
    EXPECT_EQ(strict.error().code, "bad_field");
    // A string, as strict JSON says: not taken for a marked NaN.
    EXPECT_NE(strict.error().message.find("must be a number"),
              std::string::npos)
        << strict.error().message;
    EXPECT_EQ(strict.error().message.find("NaN"), std::string::npos);
  }
  EXPECT_TRUE(Decode(
      R"({"v":1,"type":"heading","robot":"ugv1","seq":6,"stamp":1.8e9,"data":{"yaw_rad":0,"note":"\u0001NaN"}})"));
  // A binary frame's header alike.
  const std::string header =
      R"({"v":1,"type":"point_cloud","robot":"ugv1","seq":8,"stamp":1.8e9,"data":{"sensor_id":"k","frame":"base","fields":"xyz","points":NaN}})";
  std::string frame = "CNRY";
  for (int i = 0; i < 4; ++i)
    frame.push_back(static_cast<char>((header.size() >> (8 * i)) & 0xff));
  frame += header;
  r = DecodeBinary(frame, &facts);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "bad_field");
  EXPECT_NE(r.error().message.find("'data.points'"), std::string::npos);
  EXPECT_EQ(facts.seq, 8u);
}

// A NaN where a key stands is no JSON at all; a NaN nested as deep as the
// frame allows is found without recursion (a frame of a few hundred KiB
// must not take the stack or gigabytes with it).
TEST(CodecTest, NonFiniteNumbersInKeysAndDeepNestingAreHandled) {
  FrameFacts facts;
  auto r = Decode(
      R"({"v":1,"type":"heading","robot":"ugv1","seq":5,"stamp":1.8e9,"data":{"yaw_rad":0,NaN:1}})",
      &facts);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "bad_json");
  EXPECT_FALSE(facts.decides_seq);
  const std::size_t depth = 120'000;  // Under 256 KiB of brackets.
  const std::string deep = std::string(depth, '[') + "NaN" +
                           std::string(depth, ']');
  const std::string text =
      R"({"v":1,"type":"heartbeat","robot":"ugv1","seq":0,"stamp":1.8e9,"data":{},"x":)" +
      deep + "}";
  ASSERT_LT(text.size(), kMaxMessageBytes);
  r = Decode(text, &facts);
  ASSERT_FALSE(r);
  // Either way refused and undecided; JSON this deep may be beyond the
  // parser (bad_json), else the mark is found (bad_envelope: not in data).
  EXPECT_TRUE(r.error().code == "bad_json" || r.error().code == "bad_envelope")
      << r.error().code;
  EXPECT_FALSE(facts.decides_seq);
}

TEST(CodecTest, HelloSensorsAreOptionalAndMayBeOfNewTypes) {
  auto hello = [](const std::string& data) {
    return Decode(
        R"({"v":1,"type":"hello","robot":"ugv1","seq":0,"stamp":1.8e9,"data":)" +
        data + "}");
  };
  const std::string base =
      R"("kind":"ugv","token":"0123456789abcdef","boot_id":"b1")";
  auto r = hello("{" + base + "}");
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_TRUE(std::get<Hello>(r->payload).sensors.empty());
  r = hello(
      "{" + base +
      R"(,"sensors":[{"id":"radar0","type":"radar","range_m":80},{"id":"l","type":"laser"}]})");
  ASSERT_TRUE(r) << r.error().message;
  const auto& sensors = std::get<Hello>(r->payload).sensors;
  ASSERT_EQ(sensors.size(), 2u);
  EXPECT_EQ(sensors[0].type, "radar");
  EXPECT_FALSE(IsKnownSensorType(sensors[0].type));
  EXPECT_TRUE(IsKnownSensorType(sensors[1].type));
  // A type is still a name, not anything at all.
  r = hello("{" + base + R"(,"sensors":[{"id":"x","type":"a b"}]})");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("data.sensors[0].type"), std::string::npos);
  r = hello("{" + base + R"(,"sensors":[{"id":"x","type":7}]})");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "bad_field");
}

TEST(CodecTest, GasSensorsMayBeCalibratedOnTheRobot) {
  auto hello = [](const std::string& sensor) {
    return Decode(
        R"({"v":1,"type":"hello","robot":"ugv1","seq":0,"stamp":1.8e9,"data":{"kind":"ugv","token":"0123456789abcdef","boot_id":"b1","sensors":[)" +
        sensor + "]}}");
  };
  auto r = hello(
      R"({"id":"g","type":"gas","gas":"CO","unit":"ppm","onboard_calibration":{"calibrated_at":1790000000,"bump_tested_at":1797000000,"bump_passed":false}})");
  ASSERT_TRUE(r) << r.error().message;
  const auto& oc =
      std::get<Hello>(r->payload).sensors.at(0).onboard_calibration;
  ASSERT_TRUE(oc.has_value());
  EXPECT_EQ(oc->calibrated_at_s, 1790000000.0);
  EXPECT_EQ(oc->bump_tested_at_s, 1797000000.0);
  EXPECT_FALSE(oc->bump_passed);
  r = hello(R"({"id":"g","type":"gas","onboard_calibration":{}})");
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_TRUE(std::get<Hello>(r->payload).sensors.at(0).onboard_calibration);
  for (
      const std::string bad :
      {R"({"id":"l","type":"laser","onboard_calibration":{}})",
       R"({"id":"g","type":"gas","onboard_calibration":true})",
       R"({"id":"g","type":"gas","onboard_calibration":{"calibrated_at":-5}})",
       R"({"id":"g","type":"gas","onboard_calibration":{"bump_passed":true}})",
       R"({"id":"g","type":"gas","onboard_calibration":{"bump_tested_at":1.7e9,"bump_passed":"yes"}})"}) {
    r = hello(bad);
    ASSERT_FALSE(r) << bad;
    EXPECT_EQ(r.error().code, "bad_field") << bad;
    EXPECT_NE(r.error().message.find("onboard_calibration"), std::string::npos)
        << r.error().message;
  }
}

TEST(CodecTest, ReadingsMayCarryTheRobotsOdometryPose) {
  Json data = {
      {"sensor_id", "g"},
      {"gas", "CH4"},
      {"value", 1},
      {"unit", "%LEL"},
      {"odometry_pose", {{"x_m", 3.5}, {"y_m", -1}, {"yaw_rad", 0.2}}}};
  auto r = Decode(Envelope("gas", data).dump());
  ASSERT_TRUE(r) << r.error().message;
  const auto& pose = std::get<GasReading>(r->payload).odometry_pose;
  ASSERT_TRUE(pose.has_value());
  EXPECT_EQ(pose->x_m, 3.5);
  EXPECT_EQ(pose->y_m, -1);
  EXPECT_EQ(pose->z_m, 0);
  EXPECT_EQ(pose->yaw_rad, 0.2);
  EXPECT_FALSE(pose->covariance);
  data["odometry_pose"] = nullptr;  // Optional fields may be null.
  r = Decode(Envelope("gas", data).dump());
  ASSERT_TRUE(r);
  EXPECT_FALSE(std::get<GasReading>(r->payload).odometry_pose);
  for (const Json& bad :
       {Json(5), Json{{"y_m", 1}}, Json{{"x_m", 1}, {"y_m", 2e5}},
        Json{{"x_m", 1}, {"y_m", 1}, {"covariance", {1, 0, 0}}},
        Json{{"x_m", 1},
             {"y_m", 1},
             {"covariance", {-1, 0, 0, 0, 1, 0, 0, 0, 1}}}}) {
    data["odometry_pose"] = bad;
    EXPECT_EQ(ErrorCode(Envelope("gas", data)), "bad_field") << bad.dump();
  }
  Json w = {{"sensor_id", "g"},
            {"gas", "CH4"},
            {"value", 30},
            {"unit", "%LEL"},
            {"level", "A1"},
            {"threshold", 20},
            {"x_m", 1},
            {"y_m", 2},
            {"odometry_pose", {{"x_m", 1.1}, {"y_m", 2.1}}}};
  r = Decode(Envelope("warning", w).dump());
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(std::get<Warning>(r->payload).odometry_pose->y_m, 2.1);
}

}  // namespace
}  // namespace canary::robot_link
