// Keeps the seed corpora honest. A seed's name says what decoding it must
// give: "ok.WHAT.EXT" decodes, "CODE.WHAT.EXT" is refused with error code
// CODE. Extensions: .json a text frame (corpus/decode) or a station frame
// (corpus/station), .bin a binary frame, .args "COMMAND\nARGS_JSON".
//   seed_tool check CORPUS_DIR   checks decode/ and station/ (scripts/fuzz)
//   seed_tool write CORPUS_DIR   (re)writes the seeds built with the encoder:
//                                binary frames and valid station frames
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <limits>
#include <string>
#include <string_view>

#include "robot-link/protocol/codec.h"

namespace {

using namespace canary;
using namespace canary::robot_link;
namespace fs = std::filesystem;

std::string Read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

void Write(const fs::path& p, std::string_view bytes) {
  std::ofstream(p, std::ios::binary)
      .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// "ok" or the error code.
template <typename R>
std::string Outcome(const R& r) {
  return r ? std::string("ok") : r.error().code;
}

std::string Decoded(const fs::path& p, bool station) {
  const std::string bytes = Read(p);
  const std::string ext = p.extension().string();
  if (ext == ".bin") return Outcome(DecodeBinary(bytes));
  if (ext == ".args") {
    const auto nl = bytes.find('\n');
    if (nl == std::string::npos) return "(no newline)";
    return Outcome(DecodeCommandArgs(std::string_view(bytes).substr(0, nl),
                                     std::string_view(bytes).substr(nl + 1)));
  }
  return station ? Outcome(DecodeStationFrame(bytes)) : Outcome(Decode(bytes));
}

int Check(const fs::path& root) {
  int bad = 0, n = 0;
  for (const char* dir : {"decode", "station"}) {
    for (const auto& entry : fs::directory_iterator(root / dir)) {
      const std::string name = entry.path().filename().string();
      const std::string expect = name.substr(0, name.find('.'));
      const std::string got =
          Decoded(entry.path(), std::string_view(dir) == "station");
      ++n;
      if (got != expect) {
        std::cerr << "seed " << dir << "/" << name << ": expected " << expect
                  << ", got " << got << "\n";
        ++bad;
      }
    }
  }
  std::cout << "seed_tool: " << n - bad << " of " << n
            << " seeds decode as named\n";
  return bad == 0 ? 0 : 1;
}

Envelope Env(std::string type, uint64_t seq) {
  return {kProtocolVersion, std::move(type), "ugv1", seq,
          FromUnixSeconds(1797052180.25)};
}

// A binary frame with a hand-made header (for the refusals).
std::string Frame(std::string_view header, std::string_view blob,
                  uint32_t claimed_len) {
  std::string out = "CNRY";
  for (int i = 0; i < 4; ++i)
    out.push_back(static_cast<char>(claimed_len >> (8 * i)));
  return out.append(header).append(blob);
}

void WriteSeeds(const fs::path& root) {
  const fs::path dec = root / "decode", st = root / "station";
  fs::create_directories(dec);
  fs::create_directories(st);

  StereoFrame mono;
  mono.camera_id = "stereo0";
  mono.calibration = "euroc_v1_01";
  mono.width = 4;
  mono.height = 2;
  mono.left = {1, 2, 3, 4, 5, 6, 7, 8};
  mono.right = {8, 7, 6, 5, 4, 3, 2, 1};
  const std::string stereo = Encode({Env("stereo_frame", 5), mono});
  Write(dec / "ok.stereo-mono8.bin", stereo);
  StereoFrame png = mono;
  png.encoding = ImageEncoding::kPng;
  png.width = 640;
  png.height = 480;
  png.left = {0x89, 'P', 'N', 'G'};
  png.right = {0x89, 'P', 'N', 'G', 0};
  Write(dec / "ok.stereo-png.bin", Encode({Env("stereo_frame", 6), png}));

  PointCloud xyz;
  xyz.sensor_id = "lidar0";
  xyz.values = {1.0f, 2.0f, 0.5f, -3.0f, 0.25f, 1.5f};
  Write(dec / "ok.cloud-xyz.bin", Encode({Env("point_cloud", 7), xyz}));
  PointCloud organized;  // 2 x 2, xyzi, site frame, one invalid point.
  organized.sensor_id = "depth0";
  organized.in_site_frame = true;
  organized.has_intensity = true;
  organized.width = 2;
  organized.height = 2;
  organized.values = {1, 1, 1, 10, std::nanf(""), 0, 0, 0, 2, 2, 2, 20,
                      3, 3, 3, 30};
  Write(dec / "ok.cloud-xyzi-organized.bin",
        Encode({Env("point_cloud", 8), organized}));

  // Refusals: each breaks one rule of a valid frame.
  const std::string header = stereo.substr(8, stereo.size() - 8 - 16);
  const std::string blob = stereo.substr(stereo.size() - 16);
  const auto len = static_cast<uint32_t>(header.size());
  Write(dec / "bad_binary.blob-short.bin", Frame(header, blob.substr(1), len));
  Write(dec / "bad_binary.header-beyond-frame.bin",
        Frame(header, blob, 1u << 20));
  Write(dec / "bad_binary.header-not-json.bin", Frame("{{{{{", "xxx", 5));
  std::string magic = stereo;
  magic[3] = 'X';
  Write(dec / "bad_binary.magic.bin", magic);
  PointCloud far = xyz;
  far.values[4] = 1e4f;
  Write(dec / "bad_field.cloud-beyond-1km.bin",
        Encode({Env("point_cloud", 9), far}));
  PointCloud lying = organized;
  lying.width = 3;
  Write(dec / "bad_field.cloud-width-height.bin",
        Encode({Env("point_cloud", 10), lying}));
  const std::string text_type =
      R"({"v":1,"type":"heading","robot":"ugv1","seq":3,"stamp":1797052180.5,"data":{"yaw_rad":1}})";
  Write(dec / "unknown_type.text-type-in-binary.bin",
        Frame(text_type, "", static_cast<uint32_t>(text_type.size())));

  // Valid station frames, as the station writes them.
  Write(st / "ok.welcome.json",
        EncodeWelcome({"0.2.0", "ugv1", 41, FromUnixSeconds(1797052180.5)}));
  Write(st / "ok.ack.json", EncodeAck(42));
  Write(st / "ok.error.json",
        EncodeError({"bad_field", "field 'data.value' must be a number"}, 17));
  Write(st / "ok.error-no-seq.json",
        EncodeError({"bad_json", "not JSON"}, std::nullopt));
  Write(st / "ok.time_sync.json", EncodeTimeSync(1797052185.125));
  const Time issued = FromUnixSeconds(1797052180.2);
  const CommandArgs commands[] = {
      GoToPose{12.0, 4.5, 1.57},
      FollowPath{{{0, 0}, {1.5, 1}, {3, -0.5}}},
      Stop{},
      ReturnHome{},
      Explore{Bounds{-10, -5, 10, 5}},
      SetThresholds{{{"CH4", "%vol", 0.5, 1.0, std::nullopt},
                     {"H2S", "ppm", 5, 10, 50}}}};
  int id = 17;
  for (const auto& args : commands) {
    const std::string name(CommandName(args));
    Write(st / ("ok.command-" + name + ".json"),
          EncodeCommand({std::to_string(id++), args, issued}));
    Write(st / ("ok." + name + ".args"), name + "\n" + EncodeCommandArgs(args));
  }
  Write(st / "ok.command-explore-unbounded.json",
        EncodeCommand({"23", Explore{}, issued}));
}

}  // namespace

int main(int argc, char** argv) {
  const std::string_view mode = argc == 3 ? argv[1] : "";
  if (mode == "check") return Check(argv[2]);
  if (mode == "write") {
    WriteSeeds(argv[2]);
    return Check(argv[2]);
  }
  std::cerr << "usage: seed_tool check|write CORPUS_DIR\n";
  return 2;
}
