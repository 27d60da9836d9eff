#include "server/app/config.h"

#include <array>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

namespace canary::server {
namespace {

using Json = nlohmann::json;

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

Result<double> NumberField(const Json& obj, const char* key,
                           const std::string& where) {
  auto it = obj.find(key);
  if (it == obj.end() || !it->is_number() ||
      !std::isfinite(it->get<double>())) {
    return MakeError("bad_config",
                     where + "." + key + " must be a finite number");
  }
  return it->get<double>();
}

Status CheckKeys(const Json& obj, std::initializer_list<const char*> allowed,
                 const std::string& where) {
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    bool ok = false;
    for (const char* a : allowed) ok = ok || it.key() == a;
    if (!ok)
      return MakeError("bad_config", "unknown key '" + where + it.key() + "'");
  }
  return OkStatus();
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
  if (!m.is_object())
    return MakeError("bad_config", "missions must be an object");
  if (auto s =
          CheckKeys(m,
                    {"planner", "robot_radius_m", "margin_m", "explore_bounds",
                     "rebuild_period_s", "explore_max_path_m"},
                    "missions.");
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
    const Json& site = root["site"];
    if (!site.is_object())
      return MakeError("bad_config", "site must be an object");
    if (auto s = CheckKeys(site,
                           {"lat_deg", "lon_deg", "alt_m",
                            "x_axis_from_east_deg", "fit_from_gps"},
                           "site.");
        !s) {
      return s;
    }
    auto lat = NumberField(site, "lat_deg", "site");
    auto lon = NumberField(site, "lon_deg", "site");
    if (!lat) return Unexpected{lat.error()};
    if (!lon) return Unexpected{lon.error()};
    config->site.origin.lat_deg = *lat;
    config->site.origin.lon_deg = *lon;
    if (site.contains("alt_m")) {
      auto alt = NumberField(site, "alt_m", "site");
      if (!alt) return Unexpected{alt.error()};
      config->site.origin.alt_m = *alt;
    }
    if (site.contains("x_axis_from_east_deg")) {
      auto h = NumberField(site, "x_axis_from_east_deg", "site");
      if (!h) return Unexpected{h.error()};
      config->site.x_axis_from_east_rad = *h * M_PI / 180.0;
    }
    if (site.contains("fit_from_gps")) {
      if (!site["fit_from_gps"].is_boolean()) {
        return MakeError("bad_config",
                         "site.fit_from_gps must be true or false");
      }
      config->site_fit.enabled = site["fit_from_gps"].get<bool>();
    }
    if (auto frame = geo::LocalFrame::Create(config->site); !frame) {
      return MakeError("bad_config", frame.error().message);
    }
  }
  if (root.contains("compass_gain")) {
    auto g = NumberField(root, "compass_gain", "");
    if (!g) return Unexpected{g.error()};
    if (*g < 0 || *g > 1)
      return MakeError("bad_config", "compass_gain must be 0..1");
    config->pose_fusion.compass_gain = *g;
  }
  if (root.contains("grid")) {
    const Json& grid = root["grid"];
    if (!grid.is_object())
      return MakeError("bad_config", "grid must be an object");
    if (auto s = CheckKeys(grid, {"resolution_m", "max_tiles"}, "grid."); !s)
      return s;
    if (grid.contains("resolution_m")) {
      auto r = NumberField(grid, "resolution_m", "grid");
      if (!r) return Unexpected{r.error()};
      if (*r < 0.01 || *r > 1.0)
        return MakeError("bad_config", "grid.resolution_m must be 0.01..1");
      config->grid.resolution_m = *r;
    }
    if (grid.contains("max_tiles")) {
      auto t = NumberField(grid, "max_tiles", "grid");
      if (!t) return Unexpected{t.error()};
      if (*t < 1 || *t > 1e6)
        return MakeError("bad_config", "grid.max_tiles must be 1..1e6");
      config->grid.max_tiles = static_cast<int>(*t);
    }
  }
  if (root.contains("slam")) {
    const Json& slam = root["slam"];
    if (!slam.is_object())
      return MakeError("bad_config", "slam must be an object");
    if (auto s = CheckKeys(slam,
                           {"enabled", "particles", "seed", "linear_update_m",
                            "angular_update_rad"},
                           "slam.");
        !s) {
      return s;
    }
    if (slam.contains("enabled")) {
      if (!slam["enabled"].is_boolean())
        return MakeError("bad_config", "slam.enabled must be true or false");
      config->slam_enabled = slam["enabled"].get<bool>();
    }
    struct Range {
      const char* key;
      double min, max;
    };
    for (const Range& r : {Range{"particles", 1, 500}, Range{"seed", 0, 1e15},
                           Range{"linear_update_m", 0.01, 10},
                           Range{"angular_update_rad", 0.01, 3.2}}) {
      if (!slam.contains(r.key)) continue;
      auto v = NumberField(slam, r.key, "slam");
      if (!v) return Unexpected{v.error()};
      if (*v < r.min || *v > r.max) {
        std::ostringstream m;
        m << "slam." << r.key << " must be " << r.min << ".." << r.max;
        return MakeError("bad_config", m.str());
      }
      const std::string key = r.key;
      if (key == "particles")
        config->slam.slam.particles = static_cast<int>(*v);
      if (key == "seed") config->slam.slam.seed = static_cast<uint64_t>(*v);
      if (key == "linear_update_m") config->slam.slam.linear_update_m = *v;
      if (key == "angular_update_rad")
        config->slam.slam.angular_update_rad = *v;
    }
  }
  if (root.contains("gas_map")) {
    const Json& gm = root["gas_map"];
    if (!gm.is_object())
      return MakeError("bad_config", "gas_map must be an object");
    if (auto s = CheckKeys(
            gm, {"kernel_width_m", "cell_size_m", "recency_decay_per_s"},
            "gas_map.");
        !s) {
      return s;
    }
    mapping::KernelDmvOptions k = config->gas_maps.kernel;
    struct Range {
      const char* key;
      double min, max;
      double* field;
    };
    for (const Range& r :
         {Range{"kernel_width_m", 0.05, 50, &k.kernel_width_m},
          Range{"cell_size_m", 0.01, 10, &k.cell_size_m},
          Range{"recency_decay_per_s", 0, 1, &k.recency_decay_per_s}}) {
      if (!gm.contains(r.key)) continue;
      auto v = NumberField(gm, r.key, "gas_map");
      if (!v) return Unexpected{v.error()};
      if (*v < r.min || *v > r.max) {
        std::ostringstream m;
        m << "gas_map." << r.key << " must be " << r.min << ".." << r.max;
        return MakeError("bad_config", m.str());
      }
      *r.field = *v;
    }
    // The same checks the map makes, now rather than at the first reading.
    if (auto map = mapping::KernelDmvMap::Create(k); !map) {
      return MakeError("bad_config", "gas_map: " + map.error().message);
    }
    config->gas_maps.kernel = k;
  }
  if (root.contains("gas_sensors")) {
    const Json& gs = root["gas_sensors"];
    if (!gs.is_object())
      return MakeError("bad_config", "gas_sensors must be an object");
    if (auto s = CheckKeys(
            gs,
            {"calibration_interval_days", "bump_interval_hours",
             "bump_before_mission", "warm_up_s", "refuse_mission_when_flagged"},
            "gas_sensors.");
        !s) {
      return s;
    }
    mapping::SensorPolicy& p = config->gas_sensors.policy;
    struct Range {
      const char* key;
      double min, max;
      double* field;
    };
    for (const Range& r :
         {Range{"calibration_interval_days", 1, 3650,
                &p.calibration_interval_days},
          Range{"bump_interval_hours", 0, 24 * 365, &p.bump_interval_hours},
          Range{"warm_up_s", 0, 86400, &p.warm_up_s}}) {
      if (!gs.contains(r.key)) continue;
      auto v = NumberField(gs, r.key, "gas_sensors");
      if (!v) return Unexpected{v.error()};
      if (*v < r.min || *v > r.max) {
        std::ostringstream m;
        m << "gas_sensors." << r.key << " must be " << r.min << ".." << r.max;
        return MakeError("bad_config", m.str());
      }
      *r.field = *v;
    }
    for (const char* key :
         {"bump_before_mission", "refuse_mission_when_flagged"}) {
      if (!gs.contains(key)) continue;
      if (!gs[key].is_boolean()) {
        return MakeError("bad_config", std::string("gas_sensors.") + key +
                                           " must be true or false");
      }
    }
    if (gs.contains("bump_before_mission")) {
      p.bump_before_mission = gs["bump_before_mission"].get<bool>();
    }
    if (gs.contains("refuse_mission_when_flagged")) {
      config->gas_sensors.refuse_mission_when_flagged =
          gs["refuse_mission_when_flagged"].get<bool>();
    }
  }
  if (root.contains("missions")) {
    if (auto st = ApplyMissionsJson(root["missions"], &config->missions); !st)
      return st;
  }
  if (root.contains("thresholds")) {
    const Json& th = root["thresholds"];
    if (!th.is_object())
      return MakeError("bad_config", "thresholds must be an object");
    for (auto it = th.begin(); it != th.end(); ++it) {
      const std::string where = "thresholds." + it.key();
      if (!it->is_object())
        return MakeError("bad_config", where + " must be an object");
      if (auto s = CheckKeys(*it,
                             {"unit", "a1", "a2", "idlh", "twa", "stel",
                              "hysteresis_fraction"},
                             where + ".");
          !s) {
        return s;
      }
      mapping::GasThresholds t;
      t.gas = it.key();
      t.oxygen = it.key() == "O2";
      for (const auto& d : config->thresholds) {
        if (d.gas == t.gas) t = d;
      }
      if (it->contains("unit")) {
        if (!(*it)["unit"].is_string())
          return MakeError("bad_config", where + ".unit must be a string");
        t.unit = (*it)["unit"].get<std::string>();
      }
      if (!mapping::ConvertConcentration(1.0, t.unit, "ppm")) {
        return MakeError("bad_config",
                         where + ".unit must be ppm, ppb or %vol");
      }
      for (const char* key : {"a1", "a2"}) {
        if (!it->contains(key)) {
          if (t.unit.empty() || (t.a1 == 0 && t.a2 == 0)) {
            return MakeError("bad_config",
                             where + "." + key + " is required for a new gas");
          }
          continue;
        }
        auto v = NumberField(*it, key, where);
        if (!v) return Unexpected{v.error()};
        (std::string(key) == "a1" ? t.a1 : t.a2) = *v;
      }
      if (it->contains("idlh")) {
        auto v = NumberField(*it, "idlh", where);
        if (!v) return Unexpected{v.error()};
        t.idlh = *v;
      }
      // Exposure limits (8 h TWA, 15 min STEL); null removes a default.
      for (const char* key : {"twa", "stel"}) {
        if (!it->contains(key)) continue;
        std::optional<double>& limit =
            std::string(key) == "twa" ? t.twa : t.stel;
        if ((*it)[key].is_null()) {
          limit.reset();
          continue;
        }
        auto v = NumberField(*it, key, where);
        if (!v) return Unexpected{v.error()};
        if (!(*v > 0))
          return MakeError("bad_config",
                           where + "." + key + " must be above 0");
        limit = *v;
      }
      if (it->contains("hysteresis_fraction")) {
        auto v = NumberField(*it, "hysteresis_fraction", where);
        if (!v) return Unexpected{v.error()};
        if (*v < 0 || *v > 0.5)
          return MakeError("bad_config",
                           where + ".hysteresis_fraction must be 0..0.5");
        t.hysteresis_fraction = *v;
      }
      if (!t.oxygen && !(t.a1 < t.a2))
        return MakeError("bad_config", where + ": a1 must be below a2");
      if (t.idlh && *t.idlh <= t.a2)
        return MakeError("bad_config", where + ": idlh must be above a2");
      bool replaced = false;
      for (auto& d : config->thresholds) {
        if (d.gas == t.gas) {
          d = t;
          replaced = true;
        }
      }
      if (!replaced) config->thresholds.push_back(t);
    }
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
               a == "--max-connections-per-address") {
      auto v = value();
      if (!v) return Unexpected{v.error()};
      const bool timeout = a == "--http-read-timeout";
      const int max = timeout ? 3600 : 100000;
      if (v->empty() || v->size() > 6 ||
          v->find_first_not_of("0123456789") != std::string::npos ||
          std::stoi(*v) < 1 || std::stoi(*v) > max) {
        return MakeError("bad_config", a + " wants 1.." + std::to_string(max));
      }
      (timeout ? out.config.http_read_timeout_s
               : out.config.max_connections_per_address) = std::stoi(*v);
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
