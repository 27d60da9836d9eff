#include "server/app/traffic_capture.h"

#include <chrono>
#include <nlohmann/json.hpp>

#include "common/logging.h"
#include "common/time.h"
#include "server/views/json_views.h"

namespace canary::server {

using Json = nlohmann::json;

Result<std::unique_ptr<TrafficCapture>> TrafficCapture::Open(
    const std::string& path) {
  auto capture = std::make_unique<TrafficCapture>();
  {
    MutexLock lock(capture->mutex_);  // Nobody else has it yet.
    capture->out_.open(path, std::ios::app | std::ios::binary);
    if (!capture->out_)
      return MakeError("bad_config", "cannot open capture file " + path);
  }
  return capture;
}

void TrafficCapture::RecordText(bool from_robot, uint64_t session,
                                std::string_view text) {
  std::string recorded(text);
  // A capture file must not hand out robot tokens.
  if (from_robot && text.find("\"token\"") != std::string_view::npos) {
    Json frame = Json::parse(text, nullptr, false);
    if (frame.is_object() && frame.contains("data") &&
        frame["data"].is_object() && frame["data"].contains("token")) {
      frame["data"]["token"] = "<redacted, 64 characters>";
      recorded = Dump(frame);
    }
  }
  Json j = {{"t", ToUnixSeconds(
                      std::chrono::time_point_cast<std::chrono::nanoseconds>(
                          std::chrono::system_clock::now()))},
            {"dir", from_robot ? "rx" : "tx"},
            {"session", session},
            {"text", recorded}};
  Write(Dump(j));
}

void TrafficCapture::RecordBinary(uint64_t session, std::string_view frame) {
  std::string header;
  std::size_t blob = 0;
  if (frame.size() >= 8) {
    const auto* u = reinterpret_cast<const unsigned char*>(frame.data());
    const std::size_t n = std::size_t{u[4]} | (std::size_t{u[5]} << 8) |
                          (std::size_t{u[6]} << 16) | (std::size_t{u[7]} << 24);
    if (n <= frame.size() - 8) {
      header = std::string(frame.substr(8, n));
      blob = frame.size() - 8 - n;
    }
  }
  Json j = {{"t", ToUnixSeconds(
                      std::chrono::time_point_cast<std::chrono::nanoseconds>(
                          std::chrono::system_clock::now()))},
            {"dir", "rx"},
            {"session", session},
            {"binary_header", header},
            {"blob_bytes", blob},
            {"frame_bytes", frame.size()}};
  Write(Dump(j));
}

void TrafficCapture::Write(const std::string& line) {
  MutexLock lock(mutex_);
  if (failed_) return;
  out_ << line << '\n';
  out_.flush();
  if (!out_) {
    failed_ = true;
    CANARY_LOG(Error) << "traffic capture failed; capturing stops";
  }
}

}  // namespace canary::server
