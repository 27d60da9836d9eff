// canary-load: robot -> station -> dashboard latency and throughput
// over the real robot link. N robots (RobotLinkClient, as a real robot would
// link it) send at realistic rates: odometry, laser scans, gas readings and
// robot-side warnings; M dashboard clients on /live receive the station's
// `gas` and `alarm` frames. Each probe reading carries a unique value, so
// its latency is the time from Send() on the robot side to the frame
// arriving at a dashboard. Every warning must reach every dashboard.
// Usage: see kUsage; bench/load.sh runs a station and this.
#include <algorithm>
#include <atomic>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include "robot-link/client/robot_link_client.h"

namespace {

using namespace canary;
using Clock = std::chrono::steady_clock;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = boost::asio::ip::tcp;

const char* kUsage =
    R"(canary-load: N robots and M dashboards against one station

Usage: canary-load --station ws://HOST:PORT --token-dir DIR --cookie C [options]
  --cookie C      the dashboards' session cookie ("canary_session=..."; log in
                  first, see bench/load.sh)
  --robots N      robots ugv1..ugvN, each provisioned with DIR/ugvK.token (default 4)
  --duration S    seconds of sending (default 20)
  --laser-hz F    laser scans per second per robot (default 20)
  --beams B       beams per scan (default 361)
  --odom-hz F     odometry per second per robot (default 50)
  --gas-hz F      gas readings per second per robot (default 5)
  --dashboards M  dashboard clients on /live, each timing every probe (default 1)
  --warning-hz F  robot-side gas warnings per second per robot (default 1);
                  every dashboard must receive every one
  --addresses A   spread robots and dashboards over A loopback addresses,
                  127.0.0.2 onwards (a fleet behind several gateways; the
                  station limits what one address may open); default 0, the
                  system's choice
)";

struct Args {
  std::string station;
  std::string token_dir;
  int robots = 4;
  double duration_s = 20, laser_hz = 20, odom_hz = 50, gas_hz = 5;
  int beams = 361;
  int dashboards = 1;
  double warning_hz = 1;
  std::string cookie;
  int addresses = 0;  // 0: connect from the system's choice.
};

// Client k's address among 'n' loopback ones, 127.0.0.2 onwards.
std::string LocalAddress(int k, int n) {
  return "127.0.0." + std::to_string(2 + k % n);
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(
      v.size() - 1, static_cast<std::size_t>(std::ceil(p * v.size()) - 1));
  return v[i];
}

Time WallNow() {
  return std::chrono::time_point_cast<std::chrono::nanoseconds>(
      std::chrono::system_clock::now());
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--station")
      a.station = v;
    else if (k == "--token-dir")
      a.token_dir = v;
    else if (k == "--robots")
      a.robots = std::stoi(v);
    else if (k == "--duration")
      a.duration_s = std::stod(v);
    else if (k == "--laser-hz")
      a.laser_hz = std::stod(v);
    else if (k == "--beams")
      a.beams = std::stoi(v);
    else if (k == "--odom-hz")
      a.odom_hz = std::stod(v);
    else if (k == "--gas-hz")
      a.gas_hz = std::stod(v);
    else if (k == "--dashboards")
      a.dashboards = std::stoi(v);
    else if (k == "--warning-hz")
      a.warning_hz = std::stod(v);
    else if (k == "--cookie")
      a.cookie = v;
    else if (k == "--addresses")
      a.addresses = std::stoi(v);
    else {
      std::cerr << kUsage;
      return 2;
    }
  }
  auto url = robot_link::ParseWsUrl(a.station);
  if (!url || a.token_dir.empty() || a.robots < 1 || a.beams < 2 ||
      a.dashboards < 1 || a.cookie.empty() || !(a.warning_hz > 0)) {
    std::cerr << kUsage;
    return 2;
  }

  // Probe send times: [robot][k], steady clock; received latencies.
  std::mutex mutex;
  std::vector<std::vector<Clock::time_point>> sent(a.robots);
  std::vector<double> latencies_ms;
  std::atomic<bool> stop_live{false};
  std::atomic<uint64_t> live_frames{0};

  // The dashboards: each one times every probe it receives.
  boost::asio::io_context ioc;
  tcp::resolver resolver(ioc);
  const auto endpoint = *resolver.resolve(url->host, url->port).begin();
  std::vector<std::unique_ptr<websocket::stream<beast::tcp_stream>>> lives;
  for (int d = 0; d < a.dashboards; ++d) {
    auto live = std::make_unique<websocket::stream<beast::tcp_stream>>(ioc);
    if (a.addresses > 0) {
      auto& socket = live->next_layer().socket();
      socket.open(endpoint.endpoint().protocol());
      socket.bind(
          {boost::asio::ip::make_address(LocalAddress(d, a.addresses)), 0});
      socket.connect(endpoint.endpoint());
    } else {
      live->next_layer().connect(endpoint);
    }
    live->set_option(websocket::stream_base::decorator(
        [cookie = a.cookie](websocket::request_type& req) {
          req.set(beast::http::field::cookie, cookie);
        }));
    live->handshake(url->host + ":" + url->port, "/live");
    live->read_message_max(128 << 20);
    lives.push_back(std::move(live));
  }
  std::vector<std::size_t> seen_per_dashboard(a.dashboards, 0);
  std::vector<std::size_t> alarms_per_dashboard(a.dashboards, 0);
  std::vector<std::thread> live_threads;
  for (int d = 0; d < a.dashboards; ++d) {
    live_threads.emplace_back([&, d] {
      auto& live = *lives[d];
      beast::flat_buffer buffer;
      while (!stop_live) {
        beast::error_code ec;
        live.read(buffer, ec);
        if (ec) break;
        const auto now = Clock::now();
        live_frames++;
        const std::string text = beast::buffers_to_string(buffer.data());
        buffer.consume(buffer.size());
        if (text.find("\"type\":\"alarm\"") != std::string::npos &&
            text.find("\"load-warning\"") != std::string::npos) {
          std::lock_guard<std::mutex> lock(mutex);
          alarms_per_dashboard[d]++;
          continue;
        }
        if (text.find("\"type\":\"gas\"") == std::string::npos) continue;
        const auto j = nlohmann::json::parse(text, nullptr, false);
        if (j.is_discarded() || j.value("gas", "") != "Ar") continue;
        const std::string robot = j.value("robot", "");
        const int r = std::atoi(robot.c_str() + 3) - 1;
        const auto k = static_cast<std::size_t>(j.value("value", -1.0));
        std::lock_guard<std::mutex> lock(mutex);
        if (r >= 0 && r < a.robots && k < sent[r].size()) {
          latencies_ms.push_back(
              std::chrono::duration<double, std::milli>(now - sent[r][k])
                  .count());
          seen_per_dashboard[d]++;
        }
      }
    });
  }

  std::vector<std::unique_ptr<robot_link::RobotLinkClient>> clients;
  for (int r = 0; r < a.robots; ++r) {
    const std::string id = "ugv" + std::to_string(r + 1);
    std::ifstream in(a.token_dir + "/" + id + ".token");
    robot_link::RobotLinkClientOptions o;
    o.station = *url;
    o.robot_id = id;
    in >> o.hello.token;
    o.hello.sensors = {{"odom", "odometry", "", "", ""},
                       {"laser0", "laser", "", "", ""},
                       {"probe", "gas", "Ar", "ppm", "other"},
                       {"load-warning", "gas", "CO", "ppm", "other"}};
    o.hello.software = "canary-load";
    if (a.addresses > 0) o.local_address = LocalAddress(r, a.addresses);
    clients.push_back(std::make_unique<robot_link::RobotLinkClient>(o));
    if (auto st = clients.back()->Start(); !st) {
      std::cerr << st.error().message << "\n";
      return 2;
    }
  }
  // Wait for every robot to be linked.
  for (int i = 0; i < 100; ++i) {
    bool all = true;
    for (auto& c : clients) all = all && c->stats().connected;
    if (all) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));

  mapping::LaserScan scan;
  scan.angle_min_rad = -std::numbers::pi;
  scan.angle_max_rad = std::numbers::pi;
  scan.angle_increment_rad = 2 * std::numbers::pi / (a.beams - 1);
  scan.range_min_m = 0.1;
  scan.range_max_m = 30;
  scan.scan_time_s = 1 / a.laser_hz;
  for (int i = 0; i < a.beams; ++i)
    scan.ranges_m.push_back(3.0f +
                            2.0f * std::sin(0.1f * static_cast<float>(i)));

  struct Next {
    Clock::time_point odom, laser, gas, warning;
  };
  const auto start = Clock::now();
  const auto end = start + std::chrono::milliseconds(
                               static_cast<int64_t>(a.duration_s * 1000));
  std::vector<Next> next(a.robots);
  for (int r = 0; r < a.robots; ++r) {
    // Robots out of phase, as a real fleet is.
    const auto phase = std::chrono::microseconds(r * 7919 % 20000);
    next[r] = {start + phase, start + phase, start + phase, start + phase};
  }
  auto period = [](double hz) {
    return std::chrono::nanoseconds(static_cast<int64_t>(1e9 / hz));
  };
  uint64_t messages = 0, warnings = 0;
  // Each robot's own distance along a 50 m drift, there and back (a jump
  // back to the start would be refused as implausible motion).
  std::vector<double> along_m(a.robots, 0.0);
  while (true) {
    const auto now = Clock::now();
    if (now >= end) break;
    Clock::time_point soonest = end;
    for (int r = 0; r < a.robots; ++r) {
      auto& n = next[r];
      auto& c = *clients[r];
      if (now >= n.odom) {
        along_m[r] += 0.5 / a.odom_hz;  // 0.5 m/s.
        const double x_m = 25.0 - std::abs(std::fmod(along_m[r], 100.0) - 50.0);
        c.Send(robot_link::Odometry{x_m, 1.0, 0, 0.1, 0.5, 0}, WallNow());
        n.odom += period(a.odom_hz);
        messages++;
      }
      if (now >= n.laser) {
        c.Send(robot_link::LaserScanMessage{"laser0", scan}, WallNow());
        n.laser += period(a.laser_hz);
        messages++;
      }
      if (now >= n.gas) {
        double k;
        {
          std::lock_guard<std::mutex> lock(mutex);
          k = static_cast<double>(sent[r].size());
          sent[r].push_back(Clock::now());
        }
        c.Send(robot_link::GasReading{"probe", "Ar", k, "ppm", "other"},
               WallNow());
        n.gas += period(a.gas_hz);
        messages++;
      }
      if (now >= n.warning) {
        c.Send(
            robot_link::Warning{"load-warning", "CO", 80.0, "ppm", "A2", 70.0,
                                1.0 + r, 2.0, 0.0, std::nullopt, std::nullopt},
            WallNow());
        n.warning += period(a.warning_hz);
        messages++;
        warnings++;
      }
      soonest = std::min({soonest, n.odom, n.laser, n.gas, n.warning});
    }
    std::this_thread::sleep_until(soonest);
  }
  const double send_s =
      std::chrono::duration<double>(Clock::now() - start).count();
  bool delivered = true;
  uint64_t bulk_dropped = 0, wire_sent = 0;
  // Every robot flushes at once: one after the other, fifty robots could
  // take ten seconds each.
  {
    std::vector<char> flushed(clients.size(), 0);
    std::vector<std::thread> flushers;
    for (std::size_t i = 0; i < clients.size(); ++i)
      flushers.emplace_back([&, i] { flushed[i] = clients[i]->Flush(10); });
    for (auto& t : flushers) t.join();
    for (const char f : flushed) delivered = delivered && f != 0;
  }
  for (auto& c : clients) {
    const auto s = c->stats();
    bulk_dropped += s.dropped;
    wire_sent += s.sent;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // Last frames.
  for (auto& c : clients) c->Stop();
  stop_live = true;
  for (auto& live : lives) {
    beast::error_code ec;
    live->next_layer().socket().shutdown(tcp::socket::shutdown_both, ec);
  }
  for (auto& t : live_threads) t.join();

  std::size_t probes = 0;
  for (const auto& v : sent) probes += v.size();
  std::lock_guard<std::mutex> lock(mutex);
  std::size_t least_seen = probes;
  for (std::size_t n : seen_per_dashboard) least_seen = std::min(least_seen, n);
  std::size_t least_alarms = warnings;
  for (std::size_t n : alarms_per_dashboard)
    least_alarms = std::min(least_alarms, n);
  std::printf(
      "robots=%d laser=%gHz x %d beams odom=%gHz gas=%gHz dashboards=%d "
      "duration=%.1fs\n"
      "  offered %llu msgs (%.0f msg/s), written %llu, bulk dropped %llu\n"
      "  gas probes %zu, timings %zu (every dashboard saw at least %zu); "
      "latency ms p50 %.2f p90 %.2f p99 %.2f max %.2f; all reliable "
      "acknowledged: %s\n"
      "  warnings %llu, alarms dropped %llu (the dashboard that saw fewest "
      "saw %zu)\n",
      a.robots, a.laser_hz, a.beams, a.odom_hz, a.gas_hz, a.dashboards, send_s,
      static_cast<unsigned long long>(messages), messages / send_s,
      static_cast<unsigned long long>(wire_sent),
      static_cast<unsigned long long>(bulk_dropped), probes,
      latencies_ms.size(), least_seen, Percentile(latencies_ms, 0.5),
      Percentile(latencies_ms, 0.9), Percentile(latencies_ms, 0.99),
      Percentile(latencies_ms, 1.0), delivered ? "yes" : "NO",
      static_cast<unsigned long long>(warnings),
      static_cast<unsigned long long>(warnings - least_alarms), least_alarms);
  return delivered && least_seen == probes && least_alarms == warnings ? 0 : 1;
}
