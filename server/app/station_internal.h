// What the station's files share: its limits and small helpers. Internal
// to server/app (the files of class Station); not an interface.
#ifndef CANARY_SERVER_APP_STATION_INTERNAL_H_
#define CANARY_SERVER_APP_STATION_INTERNAL_H_

#include <algorithm>
#include <array>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core/string.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "mapping/slam/rbpf_slam.h"
#include "robot-link/protocol/messages.h"
#include "server/net/http_message.h"
#include "server/net/stream.h"

namespace canary::server::station_internal {

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
using Json = nlohmann::json;
using robot_link::RobotKind;

constexpr int64_t kSnapshotCommands = 100;
constexpr std::size_t kMaxTrajectoryPoints = 50'000;
constexpr std::size_t kSnapshotTrajectoryPoints = 5'000;
constexpr double kTrajectoryStepM = 0.05;
// A SLAM update that moves a past trail point this far redraws the trail.
constexpr double kTrailRedrawM = 0.05;
constexpr std::size_t kTilesPerFrame = 32;
constexpr std::size_t kMaxGasesPerRobot = 16;
constexpr std::size_t kMaxGasSensorsPerRobot = 32;
// Faster than any ground robot or small UAV: odometry implying it is corrupt.
constexpr double kMaxPlausibleSpeedMps = 50.0;
constexpr auto kTimeSyncPeriod = std::chrono::seconds(5);
// At most one ack per link in this time (docs/robot-link.md § 3.7): the
// robots tick is 100 ms, but a tick's work varies, so it alone does not
// space them.
constexpr auto kMinAckInterval = std::chrono::milliseconds(100);
// Scans queued for the pipeline beyond which older ones are shed (~20 ms of
// mapping work at 300 us a scan).
constexpr int kMaxQueuedScans = 64;

// Beast 1.74 has its own string_view.
inline std::string_view Sv(beast::string_view s) {
  return {s.data(), s.size()};
}

// Every n-th point, so a long trajectory still goes out in one frame.
inline std::vector<std::array<double, 2>> Decimate(
    const std::vector<std::array<double, 2>>& in, std::size_t max_points) {
  if (in.size() <= max_points) return in;
  std::vector<std::array<double, 2>> out;
  const double step =
      static_cast<double>(in.size()) / static_cast<double>(max_points);
  for (std::size_t i = 0; i < max_points; ++i) {
    out.push_back(in[static_cast<std::size_t>(i * step)]);
  }
  out.push_back(in.back());
  return out;
}

// Whether the request's Origin is this station (as the browser reached it),
// with only the scheme this station serves: on a TLS port an http:// origin
// is somebody else's.
// Answers an upgrade request with 'response' instead, then closes.
inline void RefuseUpgrade(AnyStream&& any, HttpResponse response) {
  SetSecurityHeaders(response);
  auto res = std::make_shared<HttpResponse>(std::move(response));
  auto stream = std::make_shared<AnyStream>(std::move(any));
  stream->next_layer().expires_after(std::chrono::seconds(10));
  http::async_write(*stream, *res,
                    [stream, res](beast::error_code, std::size_t) {
                      beast::error_code ec;
                      stream->next_layer().socket().shutdown(
                          net::ip::tcp::socket::shutdown_send, ec);
                    });
}

// The pose at t_s on a SLAM trajectory (robot clock, s), between its
// nodes; nullopt outside it, or where its nodes around t_s are more than
// max_gap_s apart. O(log n).
inline std::optional<mapping::Pose2D> PoseOnTrajectory(
    const std::vector<mapping::StampedPose>& trajectory, double t_s,
    double max_gap_s = std::numeric_limits<double>::infinity()) {
  if (trajectory.empty() || !(t_s >= trajectory.front().t_s) ||
      t_s > trajectory.back().t_s) {
    return std::nullopt;
  }
  auto it = std::lower_bound(
      trajectory.begin(), trajectory.end(), t_s,
      [](const mapping::StampedPose& p, double t) { return p.t_s < t; });
  if (it == trajectory.begin()) return it->pose;
  const auto& a = *(it - 1);
  const auto& b = *it;
  const double span = b.t_s - a.t_s;
  if (span > max_gap_s) return std::nullopt;
  return mapping::Interpolate(a.pose, b.pose,
                              span > 0 ? (t_s - a.t_s) / span : 0);
}

// Alarms follow SLAM corrections beyond this (each move is a database write
// and a dashboard frame; gas readings: GasPipelineOptions::min_move_m).
constexpr double kAlarmMoveM = 0.25;

}  // namespace canary::server::station_internal

#endif  // CANARY_SERVER_APP_STATION_INTERNAL_H_
