#include "server/app/config.h"

#include <array>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "server/app/config_sections.h"

namespace canary::server {
namespace {

using Json = nlohmann::json;
using config_internal::ApplyGasMapJson;
using config_internal::ApplyGasSensorsJson;
using config_internal::ApplyGridJson;
using config_internal::ApplySiteJson;
using config_internal::ApplySlamJson;
using config_internal::ApplyThresholdsJson;
using config_internal::CheckKeys;
using config_internal::CheckSection;
using config_internal::NumberField;

Status ParseListen(const std::string& text, StationConfig* config) {
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0) {
    return MakeError("bad_config",
                     "--listen wants HOST:PORT, got '" + text + "'");
  }
  const std::string port = text.substr(colon + 1);
  if (port.empty() || port.size() > 5 ||
      port.find_first_not_of("0123456789") != std::string::npos ||
      std::stoi(port) > 65535) {
    return MakeError("bad_config", "bad port in --listen '" + text + "'");
  }
  config->listen_host = text.substr(0, colon);
  config->listen_port = static_cast<uint16_t>(std::stoi(port));
  return OkStatus();
}

// A whole number 1..max given to 'flag' ("FLAG wants 1..MAX" otherwise;
// 'unit' is added to that message).
Result<int> CountFlag(const std::string& flag, const std::string& text, int max,
                      const std::string& unit = "") {
  if (text.empty() || text.size() > 6 ||
      text.find_first_not_of("0123456789") != std::string::npos ||
      std::stoi(text) < 1 || std::stoi(text) > max) {
    return MakeError("bad_config",
                     flag + " wants 1.." + std::to_string(max) + unit);
  }
  return std::stoi(text);
}

}  // namespace

Result<mapping::AreaBounds> ParseAreaBounds(const std::string& text) {
  std::array<double, 4> v{};
  std::istringstream in(text);
  char comma = 0;
  for (int i = 0; i < 4; ++i) {
    if (i > 0 && !(in >> comma && comma == ',')) break;
    if (!(in >> v[static_cast<std::size_t>(i)])) {
      return MakeError("bad_config",
                       "area bounds want MIN_X,MIN_Y,MAX_X,MAX_Y "
                       "in metres, got '" +
                           text + "'");
    }
  }
  in >> std::ws;
  const mapping::AreaBounds b{v[0], v[1], v[2], v[3]};
  if (!in.eof() || !(b.max_x_m > b.min_x_m) || !(b.max_y_m > b.min_y_m) ||
      std::abs(b.min_x_m) > 1e5 || std::abs(b.max_x_m) > 1e5 ||
      std::abs(b.min_y_m) > 1e5 || std::abs(b.max_y_m) > 1e5) {
    return MakeError("bad_config",
                     "area bounds want MIN_X,MIN_Y,MAX_X,MAX_Y "
                     "(max above min, |v| <= 1e5 m), got '" +
                         text + "'");
  }
  return b;
}

Status ApplyMissionsJson(const Json& m, MissionOptions* missions) {
  if (auto s = CheckSection(
          m, "missions",
          {"planner", "robot_radius_m", "margin_m", "explore_bounds",
           "rebuild_period_s", "explore_max_path_m"});
      !s) {
    return s;
  }
  if (m.contains("planner")) {
    if (!m["planner"].is_string())
      return MakeError("bad_config", "missions.planner must be a string");
    const std::string name = m["planner"].get<std::string>();
    if (auto p = mapping::MakePathPlanner(name); !p)
      return MakeError("bad_config", "missions.planner: " + p.error().message);
    missions->planner = name;
  }
  mapping::GridPlannerOptions& grid = missions->map.planner.grid;
  struct Range {
    const char* key;
    double min, max;
    double* field;
  };
  for (const Range& r :
       {Range{"robot_radius_m", 0.05, 5, &grid.robot_radius_m},
        Range{"margin_m", 0, 2, &grid.margin_m},
        Range{"rebuild_period_s", 0.5, 600, &missions->rebuild_period_s},
        Range{"explore_max_path_m", 1, 1e4, &missions->explore_max_path_m}}) {
    if (!m.contains(r.key)) continue;
    auto v = NumberField(m, r.key, "missions");
    if (!v) return Unexpected{v.error()};
    if (*v < r.min || *v > r.max) {
      std::ostringstream msg;
      msg << "missions." << r.key << " must be " << r.min << ".." << r.max;
      return MakeError("bad_config", msg.str());
    }
    *r.field = *v;
  }
  if (m.contains("explore_bounds")) {
    const Json& b = m["explore_bounds"];
    if (b.is_null()) {
      missions->explore_bounds.reset();
    } else if (!b.is_string()) {
      return MakeError("bad_config",
                       "missions.explore_bounds must be \"MIN_X,MIN_Y,MAX_X,"
                       "MAX_Y\" or null");
    } else {
      auto parsed = ParseAreaBounds(b.get<std::string>());
      if (!parsed) return Unexpected{parsed.error()};
      missions->explore_bounds = *parsed;
    }
  }
  return OkStatus();
}

Status ApplyConfigJson(const std::string& text, StationConfig* config) {
  const Json root = Json::parse(text, nullptr, false);
  if (root.is_discarded() || !root.is_object()) {
    return MakeError("bad_config", "config file is not a JSON object");
  }
  if (auto s = CheckKeys(
          root,
          {"listen", "db", "web", "site", "grid", "slam", "thresholds",
           "compass_gain", "gas_map", "missions", "gas_sensors"},
          "");
      !s) {
    return s;
  }
  if (root.contains("listen")) {
    if (!root["listen"].is_string())
      return MakeError("bad_config", "listen must be a string");
    if (auto s = ParseListen(root["listen"].get<std::string>(), config); !s)
      return s;
  }
  for (const auto& [key, field] :
       {std::pair{"db", &config->db_path}, {"web", &config->web_dir}}) {
    if (!root.contains(key)) continue;
    if (!root[key].is_string())
      return MakeError("bad_config", std::string(key) + " must be a string");
    *field = root[key].get<std::string>();
  }
  if (root.contains("site")) {
    if (auto st = ApplySiteJson(root["site"], config); !st) return st;
  }
  if (root.contains("compass_gain")) {
    auto g = NumberField(root, "compass_gain", "");
    if (!g) return Unexpected{g.error()};
    if (*g < 0 || *g > 1)
      return MakeError("bad_config", "compass_gain must be 0..1");
    config->pose_fusion.compass_gain = *g;
  }
  if (root.contains("grid")) {
    if (auto st = ApplyGridJson(root["grid"], config); !st) return st;
  }
  if (root.contains("slam")) {
    if (auto st = ApplySlamJson(root["slam"], config); !st) return st;
  }
  if (root.contains("gas_map")) {
    if (auto st = ApplyGasMapJson(root["gas_map"], config); !st) return st;
  }
  if (root.contains("gas_sensors")) {
    if (auto st = ApplyGasSensorsJson(root["gas_sensors"], config); !st)
      return st;
  }
  if (root.contains("missions")) {
    if (auto st = ApplyMissionsJson(root["missions"], &config->missions); !st)
      return st;
  }
  if (root.contains("thresholds")) {
    if (auto st = ApplyThresholdsJson(root["thresholds"], config); !st)
      return st;
  }
  return OkStatus();
}

std::string UsageText() {
  return R"(canary-station: operator control station for gas-mapping rescue robots

Usage: canary-station [options]
       canary-station robots add ID --kind ugv|uav [--db PATH]   provision a robot; prints its token once
       canary-station robots rotate ID [--db PATH]               give a robot a new token
       canary-station robots list [--db PATH]
       canary-station users add NAME --role viewer|operator|admin [--generate] [--db PATH]
                                         create an account; the password is read from stdin
                                         (or generated and printed with --generate)
       canary-station users set NAME [--role R] [--disable|--enable] [--unlock] [--password]
       canary-station users list [--db PATH]
  --listen HOST:PORT   HTTP and WebSocket endpoint (default 127.0.0.1:8080; port 0 = any free)
  --db PATH            SQLite database file (default var/canary.db; created if missing)
  --web DIR            dashboard files (default: the web/ folder of the source tree)
  --config FILE        JSON configuration (site origin, thresholds, grid); flags override it
  --port-file PATH     write the bound port to PATH once listening
  --capture PATH       append every robot-link frame (in and out) to PATH as JSON Lines
  --threads N          network threads (default 1)
  --tls-cert PEM --tls-key PEM   serve HTTPS and WSS (dashboard and robot link)
  --tls-self-signed    create a self-signed certificate at those paths if missing
  --allow-plain-remote allow plain HTTP on a non-loopback address (not recommended)
  --session-hours H    login sessions last H hours (default 12)
  --http-read-timeout S  a request must arrive within S seconds (default 30)
  --max-connections-per-address N  open HTTP connections per client address (default 128)
  --max-connections N              open HTTP connections in all (default: half the file
                                   descriptor limit, 16..8192)
  --max-robot-links-per-address N  open robot links per client address (default 96)
  --max-dashboards-per-address N   open dashboards (/live) per client address (default 64)
  --max-waiting-robot-links N      robot links waiting for their hello, station-wide;
                                   when full the busiest address's oldest one is closed
                                   (default 64)
  --max-waiting-robot-links-per-address N
                                   the same from one address; then 503 (default 16)
  --hello-timeout S                a robot link's time to say hello (default 10)
  --hello-timeout-under-pressure S the same while half the waiting places are taken
                                   (default 2)
  --planner NAME       mission control's path planner: ellipse (default) or grid
  --explore-bounds MIN_X,MIN_Y,MAX_X,MAX_Y  explore looks for frontiers only in this area
                       (site frame, metres; default: anywhere)
  --verbose            debug logging
  --version            print the version
  --help               this text

Endpoints: see docs/api.md; every one but POST /api/login needs a session
           (log in at /login.html). WebSocket /robot (robot link, token in
           the hello), /live (dashboard feed, session); dashboard at /.
)";
}

Result<ParsedCommandLine> ParseCommandLine(int argc, const char* const* argv) {
  ParsedCommandLine out;
  std::vector<std::string> args(argv + 1, argv + argc);
  // The config file first, so flags override it wherever they appear.
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] != "--config") continue;
    if (i + 1 >= args.size())
      return MakeError("bad_config", "--config needs a file");
    std::ifstream in(args[i + 1]);
    if (!in)
      return MakeError("bad_config", "cannot read config file " + args[i + 1]);
    std::stringstream text;
    text << in.rdbuf();
    if (auto s = ApplyConfigJson(text.str(), &out.config); !s) {
      return MakeError("bad_config", args[i + 1] + ": " + s.error().message);
    }
  }
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&]() -> Result<std::string> {
      if (i + 1 >= args.size())
        return MakeError("bad_config", a + " needs a value");
      return args[++i];
    };
    if (a == "--help" || a == "-h") {
      out.action = CliAction::kHelp;
    } else if (a == "--version") {
      out.action = CliAction::kVersion;
    } else if (a == "--verbose") {
      out.config.verbose = true;
    } else if (a == "--config") {
      ++i;
    } else if (a == "--planner" || a == "--explore-bounds") {
      if (i + 1 >= args.size())
        return MakeError("bad_config", a + " needs a value");
      const std::string text = args[++i];
      if (a == "--planner") {
        if (auto p = mapping::MakePathPlanner(text); !p)
          return MakeError("bad_config", "--planner: " + p.error().message);
        out.config.missions.planner = text;
      } else {
        auto b = ParseAreaBounds(text);
        if (!b) return Unexpected{b.error()};
        out.config.missions.explore_bounds = *b;
      }
    } else if (a == "--tls-self-signed") {
      out.config.tls_self_signed = true;
    } else if (a == "--allow-plain-remote") {
      out.config.allow_plain_remote = true;
    } else if (a == "--tls-cert" || a == "--tls-key") {
      auto v = value();
      if (!v) return Unexpected{v.error()};
      (a == "--tls-cert" ? out.config.tls_cert_path : out.config.tls_key_path) =
          *v;
    } else if (a == "--session-hours") {
      auto v = value();
      if (!v) return Unexpected{v.error()};
      char* end = nullptr;
      const double h = std::strtod(v->c_str(), &end);
      if (v->empty() || *end != '\0' || !std::isfinite(h) || h <= 0 ||
          h > 24 * 30) {
        return MakeError("bad_config", "--session-hours wants (0, 720]");
      }
      out.config.session_hours = h;
    } else if (a == "--http-read-timeout" ||
               a == "--max-connections-per-address" ||
               a == "--max-connections") {
      auto v = value();
      if (!v) return Unexpected{v.error()};
      const bool timeout = a == "--http-read-timeout";
      auto n = CountFlag(a, *v, timeout ? 3600 : 100000);
      if (!n) return Unexpected{n.error()};
      (timeout ? out.config.http_read_timeout_s
       : a == "--max-connections-per-address"
           ? out.config.max_connections_per_address
           : out.config.max_connections) = *n;
    } else if (a == "--hello-timeout" ||
               a == "--hello-timeout-under-pressure") {
      auto v = value();
      if (!v) return Unexpected{v.error()};
      auto n = CountFlag(a, *v, 600, " (seconds)");
      if (!n) return Unexpected{n.error()};
      (a == "--hello-timeout" ? out.config.links.hello_timeout
                              : out.config.links.hello_timeout_under_pressure) =
          std::chrono::seconds(*n);
    } else if (a == "--max-robot-links-per-address" ||
               a == "--max-dashboards-per-address" ||
               a == "--max-waiting-robot-links" ||
               a == "--max-waiting-robot-links-per-address") {
      auto v = value();
      if (!v) return Unexpected{v.error()};
      auto count = CountFlag(a, *v, 10000);
      if (!count) return Unexpected{count.error()};
      LinkLimits& l = out.config.links;
      const std::size_t n = static_cast<std::size_t>(*count);
      if (a == "--max-robot-links-per-address") {
        l.max_robot_links_per_address = n;
      } else if (a == "--max-dashboards-per-address") {
        l.max_dashboards_per_address = n;
      } else if (a == "--max-waiting-robot-links") {
        l.max_waiting_robot_links = n;
      } else {
        l.max_waiting_robot_links_per_address = n;
      }
    } else if (a == "--listen" || a == "--db" || a == "--web" ||
               a == "--port-file" || a == "--threads" || a == "--capture") {
      auto v = value();
      if (!v) return Unexpected{v.error()};
      if (a == "--listen") {
        if (auto s = ParseListen(*v, &out.config); !s)
          return Unexpected{s.error()};
      } else if (a == "--db") {
        out.config.db_path = *v;
      } else if (a == "--web") {
        out.config.web_dir = *v;
      } else if (a == "--port-file") {
        out.config.port_file = *v;
      } else if (a == "--capture") {
        out.config.capture_path = *v;
      } else {
        if (v->empty() ||
            v->find_first_not_of("0123456789") != std::string::npos ||
            v->size() > 2 || std::stoi(*v) < 1) {
          return MakeError("bad_config", "--threads wants 1..99");
        }
        out.config.network_threads = std::stoi(*v);
      }
    } else {
      return MakeError("bad_config", "unknown option '" + a + "' (see --help)");
    }
  }
  if (out.config.tls_cert_path.empty() != out.config.tls_key_path.empty()) {
    return MakeError("bad_config", "--tls-cert and --tls-key go together");
  }
  if (out.config.tls_self_signed && out.config.tls_cert_path.empty()) {
    return MakeError("bad_config",
                     "--tls-self-signed needs --tls-cert and --tls-key (where "
                     "to keep the certificate)");
  }
  return out;
}

}  // namespace canary::server
