// canary-replay: streams a CARMEN log (FLASER, ROBOTLASER1, ODOM) to a station
// as a robot over the real robot link, so the station maps real datasets
// exactly as it would a live robot.
#include <cctype>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>

#include "common/logging.h"
#include "mapping/sensor/carmen_log.h"
#include "robot-link/client/robot_link_client.h"
#include "robot-link/protocol/codec.h"

using namespace canary;

namespace {

volatile std::sig_atomic_t stop_requested = 0;

const char* kUsage =
    R"(canary-replay: a CARMEN log streamed to a Canary station as a robot

Usage: canary-replay LOG.clf [options]
       canary-replay --stereo MAV0_DIR [options]
  --station URL     station robot link: ws://HOST[:PORT][/PATH], or wss://... for TLS (default
                    ws://127.0.0.1:8080; port 80, 443 for wss; path /robot)
  --ca-file PEM     wss: trust the station certificates in PEM (its CA, or for a self-signed
                    station its certificate file, which pins it); default: the system's CAs
  --robot ID        robot id (default replay1)
  --token-file F    the robot's token (from canary-station robots add ID --kind K)
  --kind K          ugv (default) or uav, as provisioned
  --speed X         X times faster than the log's own time; 0 = as fast as the link takes it
                    (default 1)
  --max-range M     readings at or beyond M metres are "no return" (default 50; CARMEN writes
                    81.91, 81.83 or 50.0 there)
  --stereo DIR      instead of a laser log, stream the stereo pairs of an EuRoC-layout folder
                    (DIR/cam0/data.csv, DIR/cam0/data/*.png, DIR/cam1/data/*.png) as binary
                    stereo_frame messages, calibration "euroc_v1_01"
Messages are stamped with the current time plus the log's time offset.
)";

std::optional<std::string> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Width and height from a PNG's IHDR chunk (bytes 16..23, big-endian).
std::optional<std::pair<int, int>> PngSize(const std::string& png) {
  if (png.size() < 24 || png.compare(1, 3, "PNG") != 0) return std::nullopt;
  auto be32 = [&](std::size_t at) {
    const auto* u = reinterpret_cast<const unsigned char*>(png.data() + at);
    return (uint32_t{u[0]} << 24) | (uint32_t{u[1]} << 16) |
           (uint32_t{u[2]} << 8) | uint32_t{u[3]};
  };
  return std::pair<int, int>(static_cast<int>(be32(16)),
                             static_cast<int>(be32(20)));
}

// Streams the stereo pairs listed in DIR/cam0/data.csv; returns the number
// sent, or -1 on a missing or unreadable file.
long ReplayStereo(const std::string& dir, robot_link::RobotLinkClient& link,
                  double speed) {
  std::ifstream csv(dir + "/cam0/data.csv");
  if (!csv) {
    std::cerr << "canary-replay: cannot read " << dir << "/cam0/data.csv\n";
    return -1;
  }
  const auto wall_start = std::chrono::steady_clock::now();
  const Time stamp_base =
      std::chrono::time_point_cast<std::chrono::nanoseconds>(
          std::chrono::system_clock::now());
  std::optional<int64_t> t0_ns;
  std::string line;
  long sent = 0;
  while (!stop_requested && std::getline(csv, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto comma = line.find(',');
    if (comma == std::string::npos) continue;
    const int64_t t_ns = std::stoll(line.substr(0, comma));
    std::string name = line.substr(comma + 1);
    while (!name.empty() &&
           std::isspace(static_cast<unsigned char>(name.back())))
      name.pop_back();
    auto left = ReadFile(dir + "/cam0/data/" + name);
    auto right = ReadFile(dir + "/cam1/data/" + name);
    const auto size = left ? PngSize(*left) : std::nullopt;
    if (!left || !right || !size) {
      std::cerr << "canary-replay: cannot read the pair " << name << "\n";
      return -1;
    }
    if (!t0_ns) t0_ns = t_ns;
    const double t_s = static_cast<double>(t_ns - *t0_ns) * 1e-9;
    if (speed > 0) {
      std::this_thread::sleep_until(
          wall_start +
          std::chrono::duration_cast<std::chrono::steady_clock::duration>(
              std::chrono::duration<double>(t_s / speed)));
    }
    robot_link::StereoFrame frame;
    frame.camera_id = "stereo0";
    frame.calibration = "euroc_v1_01";
    frame.encoding = robot_link::ImageEncoding::kPng;
    frame.width = size->first;
    frame.height = size->second;
    frame.left.assign(left->begin(), left->end());
    frame.right.assign(right->begin(), right->end());
    link.Send(std::move(frame),
              stamp_base + std::chrono::nanoseconds(t_ns - *t0_ns));
    ++sent;
    // Each pair is ~0.7 MB: let the station take it before the next one
    // when replaying as fast as it acknowledges.
    if (speed == 0 && !link.Flush(30.0)) return sent;
  }
  return sent;
}

}  // namespace

int main(int argc, char** argv) {
  std::string log_path, station = "ws://127.0.0.1:8080", robot = "replay1",
                        token_file, stereo_dir, kind = "ugv", ca_file;
  double speed = 1, max_range_m = 50;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << kUsage;
      return 0;
    }
    if (a.rfind("--", 0) == 0) {
      if (i + 1 >= argc) {
        std::cerr << "canary-replay: " << a << " needs a value\n";
        return 2;
      }
      const std::string v = argv[++i];
      try {
        if (a == "--station") {
          station = v;
        } else if (a == "--robot") {
          robot = v;
        } else if (a == "--speed") {
          speed = std::stod(v);
        } else if (a == "--kind") {
          if (v != "ugv" && v != "uav") throw std::invalid_argument(v);
          kind = v;
        } else if (a == "--stereo") {
          stereo_dir = v;
        } else if (a == "--token-file") {
          token_file = v;
        } else if (a == "--ca-file") {
          ca_file = v;
        } else if (a == "--max-range") {
          max_range_m = std::stod(v);
        } else {
          std::cerr << "canary-replay: unknown option " << a << "\n";
          return 2;
        }
      } catch (const std::exception&) {
        std::cerr << "canary-replay: bad value for " << a << ": '" << v
                  << "'\n";
        return 2;
      }
    } else {
      log_path = a;
    }
  }
  if (log_path.empty() == stereo_dir.empty()) {
    std::cerr << kUsage;
    return 2;
  }
  if (!(speed >= 0) || !(max_range_m > 0)) {
    std::cerr << "canary-replay: --speed must be >= 0 and --max-range > 0\n";
    return 2;
  }
  if (!robot_link::IsValidRobotId(robot)) {
    std::cerr << "canary-replay: bad robot id '" << robot << "'\n";
    return 2;
  }
  auto url = robot_link::ParseWsUrl(station);
  if (!url) {
    std::cerr << "canary-replay: " << url.error().message << "\n";
    return 2;
  }
  if (!ca_file.empty() && !url->tls) {
    std::cerr << "canary-replay: --ca-file needs a wss:// station (got "
              << station << ")\n";
    return 2;
  }
  std::ifstream in(log_path);
  if (stereo_dir.empty() && !in) {
    std::cerr << "canary-replay: cannot read " << log_path << "\n";
    return 2;
  }
  std::signal(SIGINT, [](int) { stop_requested = 1; });
  std::signal(SIGTERM, [](int) { stop_requested = 1; });

  robot_link::RobotLinkClientOptions options;
  options.station = *url;
  options.ca_file = ca_file;
  options.robot_id = robot;
  options.hello.kind =
      kind == "uav" ? robot_link::RobotKind::kUav : robot_link::RobotKind::kUgv;
  options.hello.sensors = {{"odom", "odometry", "", "", ""},
                           {"laser0", "laser", "", "", ""}};
  options.hello.software = "canary-replay";
  {
    std::ifstream token_in(token_file);
    token_in >> options.hello.token;
    if (token_file.empty() || options.hello.token.empty()) {
      std::cerr << "canary-replay: --token-file with the robot's token is "
                   "required\n";
      return 2;
    }
  }
  if (!stereo_dir.empty())
    options.hello.sensors = {{"stereo0", "camera", "", "", ""}};
  robot_link::RobotLinkClient link(options);
  if (auto st = link.Start(); !st) {
    std::cerr << "canary-replay: " << st.error().message << "\n";
    return 2;
  }
  if (!stereo_dir.empty()) {
    const long pairs = ReplayStereo(stereo_dir, link, speed);
    const bool delivered = link.Flush(stop_requested ? 2.0 : 30.0);
    link.Stop();
    const auto s = link.stats();
    CANARY_LOG(Info) << "replayed " << pairs << " stereo pairs from "
                     << stereo_dir << "; sent " << s.sent << ", dropped "
                     << s.dropped << ", station errors " << s.errors_received;
    if (pairs < 0) return 2;
    return delivered && s.dropped == 0 && s.errors_received == 0 ? 0 : 1;
  }

  const auto wall_start = std::chrono::steady_clock::now();
  const Time stamp_base =
      std::chrono::time_point_cast<std::chrono::nanoseconds>(
          std::chrono::system_clock::now());
  std::optional<double> log_t0;
  std::string line;
  long line_no = 0, scans = 0, odoms = 0, bad_lines = 0;
  auto next_progress = wall_start;
  while (!stop_requested && std::getline(in, line)) {
    ++line_no;
    auto parsed = mapping::ParseCarmenLine(line, max_range_m);
    if (!parsed) {
      if (++bad_lines <= 10) {
        CANARY_LOG(Warning)
            << log_path << ":" << line_no << ": " << parsed.error().message;
      }
      continue;
    }
    if (!parsed->has_value()) continue;
    const double t = std::visit(
        [](const auto& r) { return r.logger_timestamp_s; }, **parsed);
    if (!log_t0) log_t0 = t;
    const Time stamp =
        stamp_base + std::chrono::nanoseconds(static_cast<int64_t>(
                         std::llround((t - *log_t0) * 1e9)));
    if (speed > 0) {
      std::this_thread::sleep_until(
          wall_start +
          std::chrono::duration_cast<std::chrono::steady_clock::duration>(
              std::chrono::duration<double>((t - *log_t0) / speed)));
    }
    if (const auto* laser = std::get_if<mapping::CarmenLaser>(&**parsed)) {
      // The laser's own pose stands in for odometry (FLASER's x y theta is
      // the laser in the odometry frame, and the station maps at the base).
      link.Send(
          robot_link::Odometry{laser->laser_pose.x_m, laser->laser_pose.y_m, 0,
                               laser->laser_pose.yaw_rad, 0, 0},
          stamp);
      mapping::LaserScan scan = laser->scan;
      scan.stamp = stamp;
      link.Send(robot_link::LaserScanMessage{"laser0", std::move(scan)}, stamp);
      ++scans;
    } else {
      const auto& o = std::get<mapping::CarmenOdometry>(**parsed);
      link.Send(robot_link::Odometry{o.pose.x_m, o.pose.y_m, 0, o.pose.yaw_rad,
                                     o.linear_mps, o.angular_radps},
                stamp);
      ++odoms;
    }
    // As fast as the station takes it: now and then wait until it has
    // decided everything sent (its ack), so nothing is dropped or shed.
    if (speed == 0 && (scans + odoms) % 128 == 0 && !link.Flush(30.0)) {
      CANARY_LOG(Error) << "the station is not taking messages; giving up";
      break;
    }
    if (std::chrono::steady_clock::now() >= next_progress) {
      next_progress += std::chrono::seconds(5);
      std::fprintf(
          stderr,
          "replay %s: line %ld, log time %.1f s, %ld scans, %ld odometry\n",
          robot.c_str(), line_no, t - *log_t0, scans, odoms);
    }
  }
  const bool delivered = link.Flush(stop_requested ? 2.0 : 30.0);
  link.Stop();
  const auto s = link.stats();
  CANARY_LOG(Info) << "replayed " << scans << " scans and " << odoms
                   << " odometry records from " << log_path << " (" << bad_lines
                   << " bad lines); sent " << s.sent << ", dropped "
                   << s.dropped << ", station errors " << s.errors_received;
  return delivered && s.dropped == 0 ? 0 : 1;
}
