// canary-station's configuration: defaults, then the --config JSON file, then
// command-line flags. Parsed once at start-up (exceptions are fine there, but
// these return errors so main can print them plainly).
#ifndef CANARY_SERVER_APP_CONFIG_H_
#define CANARY_SERVER_APP_CONFIG_H_

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/geo/local_frame.h"
#include "common/result.h"
#include "mapping/gas/gas_alarm_rules.h"
#include "mapping/grid/occupancy_grid.h"
#include "mapping/pose/odometry_compass_fusion.h"
#include "mapping/pose/site_frame_fit.h"
#include "server/core/gas_maps.h"
#include "server/core/gas_sensors.h"
#include "server/core/site_frame_service.h"
#include "server/link/link_limits.h"
#include "server/workers/planning_worker.h"
#include "server/workers/slam_worker.h"

namespace canary::server {

struct StationConfig {
  std::string listen_host = "127.0.0.1";
  uint16_t listen_port = 8080;  // 0 picks a free port (see port_file).
  std::string db_path = "var/canary.db";
  std::string web_dir;    // Empty: the web/ folder of the source tree.
  std::string port_file;  // If set, the bound port is written here.
  // If set, every robot-link frame in and out is appended here as JSON
  // Lines (for schema validation and debugging; see docs/robot-link.md).
  std::string capture_path;
  // Default site: the portal of the Reiche Zeche research mine, Freiberg.
  geo::SiteOrigin site{{50.9296, 13.3400, 400.0}, 0.0};
  // Ties the site frame to WGS84 from the robots' GPS fixes along their
  // SLAM tracks (mapping/pose/site_frame_fit.h) once they pin it down
  // better than the configured origin and heading, which hold until then.
  // (server/core/site_frame_service.h)
  SiteFrameOptions site_fit;
  std::vector<mapping::GasThresholds> thresholds =
      mapping::DefaultGasThresholds();
  mapping::OccupancyGridOptions grid;
  // Laser SLAM per ground robot (its grid options are 'grid'); off, scans
  // go into the map at their odometry poses.
  bool slam_enabled = true;
  SlamWorkerOptions slam;
  // The site's gas distribution maps (Kernel DM+V).
  GasMapsOptions gas_maps;
  // Calibration and bump-test intervals, warm-up, and whether a mission
  // refuses to start with a flagged sensor ("gas_sensors" in the file).
  GasSensorOptions gas_sensors;
  mapping::OdometryCompassFusionOptions pose_fusion;
  // Mission control: planning, goals, exploration.
  MissionOptions missions;
  int network_threads = 1;
  bool verbose = false;
  // Login sessions end this long after the login (one shift).
  double session_hours = 12;
  // TLS for the dashboard and the robot link (PEM files). With
  // tls_self_signed and no files yet, a certificate is created at these
  // paths on first start.
  std::string tls_cert_path;
  std::string tls_key_path;
  bool tls_self_signed = false;
  // Plain HTTP is refused on anything but loopback unless this is set.
  bool allow_plain_remote = false;
  // A request (header and body) must arrive within this; slow senders are
  // cut off.
  int http_read_timeout_s = 30;
  // Open HTTP connections one address may hold (browsers use about 6).
  int max_connections_per_address = 128;
  // Open HTTP connections in all; 0: half the process's file descriptor
  // limit (RLIMIT_NOFILE), at least 16 and at most 8192, leaving the rest
  // to WebSockets, the database and files.
  int max_connections = 0;
  // WebSockets before authentication: robot links waiting for their hello,
  // robot links and dashboards per address, refused hellos per address.
  LinkLimits links;
};

// What the command line asked for besides running.
enum class CliAction { kRun, kHelp, kVersion };

struct ParsedCommandLine {
  CliAction action = CliAction::kRun;
  StationConfig config;
};

// Parses argv (argv[0] is skipped). Reads --config FILE when given, and lets
// flags override it.
Result<ParsedCommandLine> ParseCommandLine(int argc, const char* const* argv);

// Applies a JSON config document to 'config' (unknown keys are errors, so a
// typo does not silently leave a default in force).
Status ApplyConfigJson(const std::string& text, StationConfig* config);

// "MIN_X,MIN_Y,MAX_X,MAX_Y" in metres (site frame), max above min.
Result<mapping::AreaBounds> ParseAreaBounds(const std::string& text);
Status ApplyMissionsJson(const nlohmann::json& missions, MissionOptions* out);

std::string UsageText();

}  // namespace canary::server

#endif  // CANARY_SERVER_APP_CONFIG_H_
