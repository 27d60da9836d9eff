// canary-replay: streams a CARMEN log (FLASER, ROBOTLASER1, ODOM) to a station
// as a robot over the real robot link, so the station maps real datasets
// exactly as it would a live robot.
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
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
  --station URL     station robot link (default ws://127.0.0.1:8080)
  --robot ID        robot id (default replay1)
  --token-file F    the robot's token (from canary-station robots add ID --kind ugv)
  --speed X         X times faster than the log's own time; 0 = as fast as the link takes it
                    (default 1)
  --max-range M     readings at or beyond M metres are "no return" (default 50; CARMEN writes
                    81.91, 81.83 or 50.0 there)
Messages are stamped with the current time plus the log's time offset.
)";

}  // namespace

int main(int argc, char** argv) {
  std::string log_path, station = "ws://127.0.0.1:8080", robot = "replay1",
                        token_file;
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
        } else if (a == "--token-file") {
          token_file = v;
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
  if (log_path.empty()) {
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
  std::ifstream in(log_path);
  if (!in) {
    std::cerr << "canary-replay: cannot read " << log_path << "\n";
    return 2;
  }
  std::signal(SIGINT, [](int) { stop_requested = 1; });
  std::signal(SIGTERM, [](int) { stop_requested = 1; });

  robot_link::RobotLinkClientOptions options;
  options.station = *url;
  options.robot_id = robot;
  options.hello.kind = robot_link::RobotKind::kUgv;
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
  robot_link::RobotLinkClient link(options);
  if (auto st = link.Start(); !st) {
    std::cerr << "canary-replay: " << st.error().message << "\n";
    return 2;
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
