// canary-sim: drives simulated robots through a scenario and streams their
// telemetry to a station over the real robot link: odometry, laser, compass,
// IMU, GPS, gas readings, status and the robot's own gas warnings; it obeys
// the station's commands and reports their states. Simulated time runs
// --speed times faster than the wall clock; messages carry simulated stamps.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "common/geo/local_frame.h"
#include "common/logging.h"
#include "mapping/features/known_rigs.h"
#include "robot-link/client/robot_link_client.h"
#include "robot-link/protocol/codec.h"
#include "sim/gas_cell.h"
#include "sim/mission_recorder.h"
#include "sim/robot_model.h"
#include "sim/robot_warnings.h"
#include "sim/scenario.h"
#include "sim/stereo_renderer.h"
#include "sim/uav_model.h"

using namespace canary;

namespace {

volatile std::sig_atomic_t stop_requested = 0;

struct SimArgs {
  std::string station = "ws://127.0.0.1:8080";
  std::string scenario = "mine";
  std::vector<std::string> robots = {"ugv1"};
  double duration_s = 0;  // 0: until interrupted.
  double speed = 1;
  uint64_t seed = 1;
  geo::SiteOrigin site{{50.9296, 13.3400, 400.0}, 0.0};
  double link_drop = 0;  // Probability a message is lost.
  // How long the end of a run waits for everything to be acknowledged.
  double flush_timeout_s = 10;
  double outage_start_s = -1;  // Simulated time the link is cut, or -1.
  double outage_duration_s = 0;
  std::string token_dir;     // Holds ID.token per robot.
  std::string state_dir;     // Per-robot outbox and sequence; "" = memory.
  std::string warnings_log;  // JSON Lines of every warning produced.
  std::string ca_file;       // wss://: certificates to trust; "" = system's.
  // Load test: extra robot-side warnings per robot per simulated second from
  // the storm channel (kStormSensorId); 0 = off.
  double warning_storm_hz = 0;
  // --record: no station; the first robot's mission goes to this CARMEN log
  // (and its truth and relations beside it).
  std::string record;
  // --start: "route" drives the scenario's route at once (as if told to
  // explore); "idle" waits for the station's commands.
  bool drive_route_at_start = true;
  // Ground robots send a stereo pair this often (simulated seconds; 0: no
  // camera).
  double stereo_period_s = 0;
  // --gas-signals raw: gas readings carry the cells' raw signals and no
  // value (the station calibrates them); "values" (default): values only.
  bool raw_gas_signals = false;
  // --reading-poses on|off: each gas reading and warning carries the
  // robot's odometry pose (docs/robot-link.md § 3.10), so the station
  // places it where it was taken however late it arrives; off behaves as
  // a robot written before the field existed.
  bool reading_poses = true;
  // --calibration-rig DIR: write each robot's cells' rig sessions there
  // and exit.
  std::string calibration_rig;
};

// The storm channel (--warning-storm): a CH4 sensor whose reading swings
// across the robot's CH4 thresholds and back, one swing per storm event.
constexpr const char* kStormSensorId = "gas-storm";
constexpr double kMaxWarningStormHz = 1000;

const char* kUsage =
    R"(canary-sim: simulated robots streaming to a Canary station

Usage: canary-sim [options]
  --station URL     station robot link: ws://HOST[:PORT][/PATH], or wss://... for TLS (default
                    ws://127.0.0.1:8080; port 80, 443 for wss; path /robot)
  --ca-file PEM     wss: trust the station certificates in PEM (its CA, or for a self-signed
                    station its certificate file, which pins it); default: the system's CAs.
                    The station's certificate is always verified against the URL's host
  --scenario NAME   scenario: mine, drift or plant (default mine)
  --robots LIST     comma-separated robot ids, ground robots (default ugv1)
  --duration S      simulated seconds to run (default 0: until Ctrl-C)
  --speed X         simulated seconds per wall-clock second (default 1)
  --seed N          random seed; the same seed gives the same telemetry (default 1)
  --site LAT,LON,ALT[,HEADING_DEG]
                    WGS84 of the site origin and the site x axis from east
                    (counter-clockwise), for GPS fixes (default
                    50.9296,13.34,400,0)
  --start MODE      route: each robot drives the scenario's route at once (default); idle: it
                    waits for the station's commands (goals, explore)
  --flush-timeout S at the end of the run, wait up to S seconds for the station to acknowledge
                    everything (default 10; exit status 1 if it did not)
  --link-drop P     fault injection: lose each message with probability P (0..1)
  --link-outage S,D fault injection: cut every robot's link at simulated second S for D seconds
  --token-dir DIR   robot tokens: DIR/ID.token (from canary-station robots add ID ...)
  --state-dir DIR   keep each robot's outbox and sequence in DIR/ID (survives restarts)
  --warnings-log F  append each gas warning the robots raise to F (JSON Lines: robot, boot_id,
                    stamp (the envelope's, round-trip precision), sim_s, sensor, gas, level, value)
  --warning-storm HZ  load test: each robot also raises HZ warnings per simulated second from a
                    test CH4 channel (sensor gas-storm) whose reading swings across its A1/A2
                    thresholds and back; they are judged by the robot's warning rules and go
                    through its outbox and link like any other warning (default 0: off)
  --stereo-period S  ground robots send a rendered stereo pair (640 x 480 mono8, rig
                    canary-sim-stereo-v1: 12 cm baseline, 0.5 m up) every S simulated
                    seconds (default 0: no cameras; about 0.1 s of CPU per pair)
  --gas-signals raw|values  raw: each gas reading carries its cell's raw signal instead of a
                    value (CH4 a solid-electrolyte cell in mV, H2S, O2 and an extra CO cell
                    amperometric in uA; first-order response, zero drift, CO answering H2S,
                    noise), for the station to calibrate (default values)
  --reading-poses on|off  on (default): every gas reading and warning carries the robot's
                    odometry pose (odometry_pose), so the station places it where it was
                    taken even when it arrives late; off: as a robot without the field
  --calibration-rig DIR  no station: write, per robot of --robots and cell, a calibration
                    rig's session DIR/ROBOT.gas-GAS.rig.csv (zero and span gases stepped up
                    and down: time_s, signal, reference, temperature_c) and the first step
                    in full, DIR/ROBOT.gas-GAS.step.csv (time_s, signal; the step at 90 s),
                    for canary-calibrate, and the cell's true transfer, DIR/ROBOT.gas-GAS.truth.json;
                    then exit
  --record LOG.clf  no station: drive the first robot's route once, as fast as the machine
                    goes, and write a CARMEN log (raw odometry in the pose fields, as a real
                    log) with its ground truth beside it: LOG.truth.txt (t x y theta per scan),
                    LOG.local.relations and LOG.loops.relations (Kuemmerle et al. 2009
                    relations between true poses: along the path, and at loop closures),
                    and per gas LOG.GAS.gas.txt (x y value t at the true positions, for
                    canary-gasmap) with the true sources in LOG.gas_sources.json, and
                    the true walls as a map_server map, LOG.walls.yaml and .pgm.
                    --duration caps the simulated time (default: until the route is done)
)";

std::vector<std::string> Split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    const auto p = s.find(sep, start);
    out.push_back(s.substr(
        start, p == std::string::npos ? std::string::npos : p - start));
    if (p == std::string::npos) break;
    start = p + 1;
  }
  return out;
}

bool ParseArgs(int argc, char** argv, SimArgs* a, int* exit_code) {
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    if (k == "--help" || k == "-h") {
      std::cout << kUsage << "Scenarios:";
      for (const auto& n : sim::ScenarioNames()) std::cout << " " << n;
      std::cout << "\n";
      *exit_code = 0;
      return false;
    }
    if (i + 1 >= argc) {
      std::cerr << "canary-sim: " << k << " needs a value (see --help)\n";
      return false;
    }
    const std::string v = argv[++i];
    try {
      std::size_t used = 0;
      if (k == "--station") {
        a->station = v;
      } else if (k == "--scenario") {
        a->scenario = v;
      } else if (k == "--robots") {
        a->robots = Split(v, ',');
      } else if (k == "--duration") {
        a->duration_s = std::stod(v, &used);
      } else if (k == "--speed") {
        a->speed = std::stod(v, &used);
      } else if (k == "--seed") {
        a->seed = std::stoull(v, &used);
      } else if (k == "--flush-timeout") {
        a->flush_timeout_s = std::stod(v, &used);
        if (!(a->flush_timeout_s >= 0 && a->flush_timeout_s <= 3600))
          throw std::invalid_argument(v);
      } else if (k == "--link-drop") {
        a->link_drop = std::stod(v, &used);
        if (!(a->link_drop >= 0 && a->link_drop <= 1))
          throw std::invalid_argument(v);
      } else if (k == "--link-outage") {
        const auto parts = Split(v, ',');
        if (parts.size() != 2) throw std::invalid_argument("S,D");
        a->outage_start_s = std::stod(parts[0]);
        a->outage_duration_s = std::stod(parts[1]);
        if (!(a->outage_start_s >= 0 && a->outage_duration_s > 0))
          throw std::invalid_argument(v);
      } else if (k == "--token-dir") {
        a->token_dir = v;
      } else if (k == "--state-dir") {
        a->state_dir = v;
      } else if (k == "--warnings-log") {
        a->warnings_log = v;
      } else if (k == "--ca-file") {
        a->ca_file = v;
      } else if (k == "--warning-storm") {
        a->warning_storm_hz = std::stod(v, &used);
        if (!(a->warning_storm_hz >= 0 &&
              a->warning_storm_hz <= kMaxWarningStormHz))
          throw std::invalid_argument(v);
      } else if (k == "--record") {
        a->record = v;
      } else if (k == "--stereo-period") {
        a->stereo_period_s = std::stod(v);
        if (!(a->stereo_period_s >= 0 && a->stereo_period_s <= 3600))
          throw std::invalid_argument(v);
      } else if (k == "--reading-poses") {
        if (v != "on" && v != "off") throw std::invalid_argument(v);
        a->reading_poses = v == "on";
      } else if (k == "--gas-signals") {
        if (v != "raw" && v != "values") throw std::invalid_argument(v);
        a->raw_gas_signals = v == "raw";
      } else if (k == "--calibration-rig") {
        a->calibration_rig = v;
      } else if (k == "--start") {
        if (v != "route" && v != "idle") throw std::invalid_argument(v);
        a->drive_route_at_start = v == "route";
      } else if (k == "--site") {
        const auto parts = Split(v, ',');
        if (parts.size() != 3 && parts.size() != 4)
          throw std::invalid_argument("LAT,LON,ALT[,HEADING_DEG]");
        a->site.origin = {std::stod(parts[0]), std::stod(parts[1]),
                          std::stod(parts[2])};
        if (parts.size() == 4)
          a->site.x_axis_from_east_rad = std::stod(parts[3]) * M_PI / 180;
      } else {
        std::cerr << "canary-sim: unknown option " << k << " (see --help)\n";
        return false;
      }
      if (used != 0 && used != v.size()) throw std::invalid_argument(v);
    } catch (const std::exception&) {
      std::cerr << "canary-sim: bad value for " << k << ": '" << v << "'\n";
      return false;
    }
  }
  if (!(a->speed > 0) || !std::isfinite(a->speed) || a->speed > 1000) {
    std::cerr << "canary-sim: --speed must be in (0, 1000]\n";
    return false;
  }
  if (!(a->duration_s >= 0) || !std::isfinite(a->duration_s)) {
    std::cerr << "canary-sim: --duration must be >= 0\n";
    return false;
  }
  for (const auto& id : a->robots) {
    if (!robot_link::IsValidRobotId(id)) {
      std::cerr << "canary-sim: bad robot id '" << id
                << "' (1..32 of A-Z a-z 0-9 _ -)\n";
      return false;
    }
  }
  return true;
}

struct SimRobot {
  std::string id;
  // One of the two: a ground robot or (ids starting "uav") a UAV.
  std::unique_ptr<sim::SimulatedRobot> model;
  std::unique_ptr<sim::SimulatedUav> uav;
  std::unique_ptr<robot_link::RobotLinkClient> link;
  sim::RobotWarnings warnings;
  double next_odom_s = 0, next_scan_s = 0, next_gas_s = 0, next_gps_s = 0,
         next_status_s = 0;
  uint64_t storm_events = 0;  // --warning-storm events so far.
  std::string boot_id;        // The link's, for the warnings log.
  uint64_t scans_sent = 0;
  double next_stereo_s = 0;
  std::unique_ptr<sim::StereoRenderer> stereo;
  // --gas-signals raw: the robot's cells by gas.
  std::map<std::string, sim::GasCell> cells;
  bool reading_poses = true;  // --reading-poses.
  // Commands arrive on the link's I/O thread; the model steps on this one.
  std::shared_ptr<std::mutex> inbox_mutex = std::make_shared<std::mutex>();
  std::shared_ptr<std::vector<robot_link::Command>> inbox =
      std::make_shared<std::vector<robot_link::Command>>();
};

std::optional<std::string> ReadToken(const std::string& dir,
                                     const std::string& id) {
  std::ifstream in(dir + "/" + id + ".token");
  if (!in) return std::nullopt;
  std::string token;
  in >> token;  // Trims whitespace and the newline.
  if (token.empty()) return std::nullopt;
  return token;
}

Time RobotNow(const SimRobot& r) {
  return r.uav ? r.uav->Now() : r.model->Now();
}

// A UAV's motion commands; the others it rejects with a reason.
void ExecuteUavMotion(SimRobot& r, const robot_link::Command& c) {
  std::visit(
      [&](const auto& a) {
        using T = std::decay_t<decltype(a)>;
        if constexpr (std::is_same_v<T, robot_link::GoToPose>) {
          r.uav->GoToPose(c.command_id, a.x_m, a.y_m);
        } else if constexpr (std::is_same_v<T, robot_link::Stop>) {
          r.uav->Stop(c.command_id);
        } else if constexpr (std::is_same_v<T, robot_link::ReturnHome>) {
          r.uav->ReturnHome(c.command_id);
        } else if constexpr (std::is_same_v<T, robot_link::FollowPath>) {
          r.uav->FollowPath(c.command_id, a.path_m);
        } else if constexpr (std::is_same_v<T, robot_link::Explore>) {
          r.uav->Reject(c.command_id, "the UAV does not explore on its own");
        }
      },
      c.args);
}

// Runs one station command on the model. The model queues the resulting
// states (accepted, running, ...) for TakeCommandEvents().
void Execute(SimRobot& r, const robot_link::Command& c) {
  if (r.uav && !std::holds_alternative<robot_link::SetThresholds>(c.args)) {
    ExecuteUavMotion(r, c);
    return;
  }
  std::visit(
      [&](const auto& a) {
        using T = std::decay_t<decltype(a)>;
        if constexpr (std::is_same_v<T, robot_link::GoToPose>) {
          r.model->GoToPose(c.command_id, {a.x_m, a.y_m}, a.yaw_rad);
        } else if constexpr (std::is_same_v<T, robot_link::FollowPath>) {
          std::vector<sim::Point2> path;
          for (const auto& p : a.path_m) path.push_back({p[0], p[1]});
          r.model->FollowPath(c.command_id, std::move(path), a.odometry_frame);
        } else if constexpr (std::is_same_v<T, robot_link::Stop>) {
          r.model->Stop(c.command_id);
        } else if constexpr (std::is_same_v<T, robot_link::ReturnHome>) {
          r.model->ReturnHome(c.command_id);
        } else if constexpr (std::is_same_v<T, robot_link::Explore>) {
          r.model->Explore(c.command_id);
        } else if constexpr (std::is_same_v<T, robot_link::SetThresholds>) {
          // Not a motion: answered here, at once.
          std::vector<sim::WarningThresholds> list;
          for (const auto& t : a.thresholds) {
            list.push_back(
                sim::MakeWarningThresholds(t.gas, t.unit, t.a1, t.a2, t.idlh));
          }
          const auto st = r.warnings.SetThresholds(list);
          if (st) {
            r.link->Send(
                robot_link::CommandStateReport{
                    c.command_id, robot_link::CommandState::kAccepted, "",
                    std::nullopt},
                RobotNow(r));
          }
          r.link->Send(
              robot_link::CommandStateReport{
                  c.command_id,
                  st ? robot_link::CommandState::kDone
                     : robot_link::CommandState::kRejected,
                  st ? "" : st.error().message, std::nullopt},
              RobotNow(r));
        }
      },
      c.args);
}

std::string LowerCase(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return s;
}

// Sends robot-side warning 'w' stamped 'stamp' and appends it to the
// warnings log (if any).
void SendWarning(SimRobot& r, const sim::RobotWarning& w, Time stamp,
                 double sim_s, std::ofstream* log) {
  robot_link::Warning warning{w.sensor_id,  w.gas,       w.value,
                              w.unit,       w.level,     w.threshold,
                              w.x_m,        w.y_m,       w.z_m.value_or(0.0),
                              std::nullopt, std::nullopt};
  // The position it warns at is its odometry's: the station corrects it.
  if (r.reading_poses) {
    warning.odometry_pose = robot_link::ReportedPose{
        w.x_m, w.y_m, w.z_m.value_or(0.0), std::nullopt, std::nullopt};
  }
  r.link->Send(std::move(warning), stamp);
  if (log == nullptr) return;
  // The stamp as the envelope carries it (a double of Unix seconds), with
  // round-trip precision: the station's robot_time is exactly this value.
  char stamp_text[40];
  std::snprintf(stamp_text, sizeof stamp_text, "%.17g", ToUnixSeconds(stamp));
  *log << "{\"robot\":\"" << r.id << "\",\"boot_id\":\"" << r.boot_id
       << "\",\"stamp\":" << stamp_text << ",\"sim_s\":" << sim_s
       << ",\"sensor\":\"" << w.sensor_id << "\",\"gas\":\"" << w.gas
       << "\",\"level\":\"" << w.level << "\",\"value\":" << w.value << "}"
       << std::endl;
}

// --warning-storm: the storm events of 'r' due by simulated time 'sim_t'
// (the robot's clock reads 'now' then), each stamped at its own simulated
// time within the step just taken. Every event feeds the storm channel one
// reading above a CH4 threshold (A1 and A2 in turn), which the robot's own
// rules turn into a warning, and then one clear reading (half of A1), which
// resets them for the next event.
void RunWarningStorm(SimRobot& r, double storm_hz, double sim_t, Time now,
                     std::ofstream* log) {
  std::optional<sim::WarningThresholds> ch4;
  for (auto& t : r.warnings.thresholds())
    if (t.gas == "CH4") ch4 = std::move(t);
  // The storm sensor reads %vol, whatever unit the rules are in.
  auto percent_vol = [&](double v) {
    const Result<double> pv =
        mapping::ConvertGasConcentration("CH4", v, ch4->unit, "%vol");
    return pv ? std::min(*pv, 100.0) : -1.0;
  };
  while (true) {
    const double event_s = static_cast<double>(r.storm_events) / storm_hz;
    if (event_s > sim_t) break;
    r.storm_events++;
    if (!ch4) continue;  // No CH4 rules: nothing would warn.
    const double top = ch4->idlh.value_or(2 * ch4->a2);
    const double high = percent_vol(r.storm_events % 2 == 1
                                        ? ch4->a1 + 0.25 * (ch4->a2 - ch4->a1)
                                        : ch4->a2 + 0.5 * (top - ch4->a2));
    const double clear = percent_vol(0.5 * ch4->a1);
    if (high < 0 || clear < 0) continue;
    const Time stamp =
        now - std::chrono::duration_cast<std::chrono::nanoseconds>(
                  std::chrono::duration<double>(sim_t - event_s));
    const auto& pose = r.model->odometry_pose();
    if (auto w = r.warnings.Feed(
            {kStormSensorId, "CH4", "%vol", high, pose.x_m, pose.y_m, 0.0})) {
      SendWarning(r, *w, stamp, event_s, log);
    }
    r.warnings.Feed(
        {kStormSensorId, "CH4", "%vol", clear, pose.x_m, pose.y_m, 0.0});
  }
}

// The hello's sensor list: the navigation sensors, then every gas channel
// (with --gas-signals raw a ground robot also has its CO cell).
robot_link::Hello HelloFor(robot_link::RobotKind kind,
                           const std::vector<sim::GasSensor>& gas_sensors,
                           bool storm, bool co_cell) {
  robot_link::Hello h;
  h.kind = kind;
  h.software = "canary-sim " CANARY_SIM_VERSION;
  h.sensors.push_back({"odom", "odometry", "", "", ""});
  if (kind == robot_link::RobotKind::kUgv) {
    h.sensors.push_back({"laser0", "laser", "", "", ""});
  }
  h.sensors.push_back({"compass0", "compass", "", "", ""});
  h.sensors.push_back({"imu0", "imu", "", "", ""});
  h.sensors.push_back({"depth0", "depth", "", "", ""});
  h.sensors.push_back({"gps0", "gps", "", "", ""});
  for (const auto& s : gas_sensors) {
    h.sensors.push_back({"gas-" + s.spec().gas, "gas", s.spec().gas,
                         s.spec().unit, LowerCase(s.spec().technology)});
  }
  if (co_cell) {
    h.sensors.push_back({"gas-CO", "gas", "CO", "ppm", "electrochemical"});
  }
  if (storm)
    h.sensors.push_back({kStormSensorId, "gas", "CH4", "%vol", "ndir"});
  return h;
}

// Each robot's cells differ a little, the same way every run.
double CellVariation(uint64_t seed, std::size_t robot, const std::string& gas) {
  uint64_t h = seed * 1000003 + robot * 7919;
  for (char c : gas) h = h * 131 + static_cast<unsigned char>(c);
  return std::sin(static_cast<double>(h % 100000));
}

// The span gases and response time a rig uses per cell.
std::vector<double> SpanGases(const std::string& gas) {
  if (gas == "CH4") return {0.5, 1.0, 2.5};   // %vol.
  if (gas == "O2") return {5.0, 12.0, 20.9};  // %vol.
  if (gas == "CO") return {50, 100, 200};     // ppm.
  return {10, 25, 50};                        // H2S, ppm.
}
double CellTimeConstant(const std::string& gas) {
  if (gas == "CH4") return 3.0;
  if (gas == "O2") return 4.0;
  if (gas == "CO") return 6.0;
  return 5.0;
}

std::map<std::string, sim::GasCell> MakeCells(uint64_t seed,
                                              std::size_t robot) {
  std::map<std::string, sim::GasCell> cells;
  for (const std::string& gas : sim::SimulatedCellGases()) {
    cells.emplace(gas, sim::GasCell(sim::SimulatedCell(
                                        gas, CellVariation(seed, robot, gas)),
                                    seed * 7777 + robot * 31 + gas.size()));
  }
  return cells;
}

int WriteCalibrationRigs(const SimArgs& args) {
  std::filesystem::create_directories(args.calibration_rig);
  for (std::size_t i = 0; i < args.robots.size(); ++i) {
    for (const std::string& gas : sim::SimulatedCellGases()) {
      const sim::GasCellSpec cell =
          sim::SimulatedCell(gas, CellVariation(args.seed, i, gas));
      const std::string base =
          args.calibration_rig + "/" + args.robots[i] + ".gas-" + gas;
      std::ofstream rig(base + ".rig.csv");
      rig << sim::CalibrationRigCsv(cell, SpanGases(gas), 90,
                                    CellTimeConstant(gas), 20,
                                    args.seed * 1000 + i);
      // The first step in full, for the response time.
      sim::GasCellSpec quiet = cell;
      quiet.zero_drift_per_h = 0;
      sim::GasCell bench(quiet, args.seed * 1000 + i + 1);
      std::ofstream step(base + ".step.csv");
      step << "time_s,signal\n";
      double lagged = 0;
      const double span = SpanGases(gas)[1];
      // Sampled before each second's response: at 90 + d the cell has
      // had d seconds of the span gas.
      for (int t = 0; t < 300; ++t) {
        step << t << ',' << bench.Signal(lagged, {}, 0, 20).value << '\n';
        const double target = t < 90 ? 0 : span;
        lagged +=
            (1 - std::exp(-1 / CellTimeConstant(gas))) * (target - lagged);
      }
      // The cell's true transfer, to judge a fitted calibration by.
      const mapping::SensorCalibration& t = cell.truth;
      std::ofstream truth(base + ".truth.json");
      truth << nlohmann::json{{"kind", std::string(mapping::CalibrationKindName(
                                           t.kind))},
                              {"signal_unit", t.signal_unit},
                              {"unit", t.unit},
                              {"reference_temperature_c",
                               t.reference_temperature_c},
                              {"zero_signal", t.zero_signal},
                              {"sensitivity", t.sensitivity},
                              {"e0_mv", t.e0_mv},
                              {"slope_mv_per_decade", t.slope_mv_per_decade},
                              {"time_constant_s", CellTimeConstant(gas)},
                              {"t90_s", CellTimeConstant(gas) * std::log(10.0)},
                              {"step_at_s", 90},
                              {"cross_sensitivity", cell.cross}}
                   .dump(2)
            << "\n";
      if (!rig || !step || !truth) {
        std::cerr << "canary-sim: cannot write " << base << ".*\n";
        return 2;
      }
    }
  }
  std::cout << "canary-sim: calibration rig sessions of " << args.robots.size()
            << " robot(s) in " << args.calibration_rig << "\n";
  return 0;
}

// A gas reading as the robot sends it: its value, or (--gas-signals raw)
// its cell's raw signal at the sensor's lagged truth.
robot_link::GasReading MakeGasReading(
    SimRobot& r, const std::string& sensor_id, const sim::GasReading& reading,
    const std::string& technology, double lagged,
    const std::map<std::string, double>& others, double sim_t, bool raw) {
  robot_link::GasReading g{sensor_id, reading.gas, reading.value, reading.unit,
                           technology};
  // Where it was taken, as the robot's own odometry has it.
  if (r.reading_poses) {
    if (r.uav) {
      const sim::Pose3& p = r.uav->odometry_pose();
      g.odometry_pose = robot_link::ReportedPose{p.x_m, p.y_m, p.z_m, p.yaw_rad,
                                                 std::nullopt};
    } else if (r.model) {
      const mapping::Pose2D& p = r.model->odometry_pose();
      g.odometry_pose =
          robot_link::ReportedPose{p.x_m, p.y_m, 0, p.yaw_rad, std::nullopt};
    }
  }
  const auto cell = r.cells.find(reading.gas);
  if (!raw || cell == r.cells.end()) return g;
  // The mine's air, a little warmer where the robot's electronics are.
  const double temperature_c = 14 + 0.5 * std::sin(sim_t / 300);
  const sim::CellSignal s =
      cell->second.Signal(lagged, others, sim_t, temperature_c);
  g.has_value = false;
  g.value = 0;
  g.unit = cell->second.spec().truth.unit;
  g.sensor_kind =
      cell->second.spec().truth.kind == mapping::CalibrationKind::kNernst
          ? "other"
          : "electrochemical";
  g.raw = robot_link::RawGasSignal{s.value, s.unit, s.temperature_c,
                                   std::nullopt, sim_t};
  return g;
}

// What the ground robot and the UAV send alike: their commands' state
// changes, their status mode, a GPS fix.
void SendCommandEvents(SimRobot& r,
                       const std::vector<sim::CommandEvent>& events, Time now) {
  for (const auto& e : events) {
    r.link->Send(robot_link::CommandStateReport{e.command_id, e.state,
                                                e.message, e.progress_pct},
                 now);
  }
}

robot_link::RobotMode RobotModeOf(std::string_view mode) {
  return mode == "autonomous"  ? robot_link::RobotMode::kAutonomous
         : mode == "returning" ? robot_link::RobotMode::kReturning
         : mode == "stopped"   ? robot_link::RobotMode::kStopped
                               : robot_link::RobotMode::kIdle;
}

// A fix at site (x_m, y_m, z_m): its east and north variance sigma^2, up
// 4 sigma^2, as a diagonal known covariance.
void SendGpsFix(SimRobot& r, const geo::LocalFrame& frame, double x_m,
                double y_m, double z_m, double sigma_m, Time now) {
  const auto g = frame.ToGeodetic(x_m, y_m, z_m);
  const double var = sigma_m * sigma_m;
  r.link->Send(robot_link::GpsFix{robot_link::GpsStatus::kFix,
                                  g.lat_deg,
                                  g.lon_deg,
                                  g.alt_m,
                                  {var, 0, 0, 0, var, 0, 0, 0, 4 * var},
                                  2},
               now);
}

// One simulation step of a UAV and what its sensors send: odometry with
// height, heading and attitude at 10 Hz, gas at 2 Hz, a depth cloud, GPS
// (under open sky) and status at 1 Hz.
void StepUav(SimRobot& r, bool raw_gas_signals, double step_s, double sim_t,
             const geo::LocalFrame& frame, std::ofstream* warnings_log) {
  constexpr double kOdomPeriodS = 0.1, kGasPeriodS = 0.5, kCloudPeriodS = 1.0,
                   kStatusPeriodS = 1.0;
  sim::SimulatedUav& uav = *r.uav;
  uav.Step(step_s);
  const Time now = uav.Now();
  SendCommandEvents(r, uav.TakeCommandEvents(), now);
  if (sim_t >= r.next_status_s) {
    r.next_status_s += kStatusPeriodS;
    robot_link::RobotStatus st;
    st.battery_pct = uav.battery_pct();
    st.mode = RobotModeOf(uav.StatusMode());
    r.link->Send(st, now);
  }
  if (sim_t >= r.next_odom_s) {
    r.next_odom_s += kOdomPeriodS;
    const sim::Pose3& p = uav.odometry_pose();
    r.link->Send(robot_link::Odometry{p.x_m, p.y_m, p.z_m, p.yaw_rad,
                                      uav.speed_mps(), uav.yaw_rate_radps()},
                 now);
    const double yaw = uav.ReadCompassYaw();
    r.link->Send(robot_link::Heading{yaw}, now);
    // The 3D compass: level flight, so roll and pitch stay near zero.
    robot_link::Imu imu;
    const double true_yaw = uav.true_pose().yaw_rad;
    imu.orientation_xyzw = std::array<double, 4>{0, 0, std::sin(true_yaw / 2),
                                                 std::cos(true_yaw / 2)};
    imu.angular_velocity_radps = {0, 0, uav.yaw_rate_radps()};
    imu.linear_acceleration_mps2 = {0, 0, 9.81};
    r.link->Send(imu, now);
  }
  if (sim_t >= r.next_scan_s) {
    r.next_scan_s += kCloudPeriodS;
    robot_link::PointCloud cloud;
    cloud.sensor_id = "depth0";
    for (const auto& p : uav.ReadDepthCloud()) {
      cloud.values.insert(cloud.values.end(), p.begin(), p.end());
    }
    if (!cloud.values.empty()) r.link->Send(std::move(cloud), now);
  }
  if (sim_t >= r.next_gas_s) {
    r.next_gas_s += kGasPeriodS;
    const auto readings = uav.ReadGasSensors();
    const sim::Pose3& pose = uav.odometry_pose();
    std::map<std::string, double> lagged;
    for (const auto& sensor : uav.gas_sensors()) {
      lagged[sensor.spec().gas] = sensor.response();
    }
    for (std::size_t k = 0; k < readings.size(); ++k) {
      const auto& spec = uav.gas_sensors()[k].spec();
      const std::string sensor_id = "gas-" + readings[k].gas;
      r.link->Send(MakeGasReading(
                       r, sensor_id, readings[k], LowerCase(spec.technology),
                       lagged[readings[k].gas], lagged, sim_t, raw_gas_signals),
                   now);
      if (auto w = r.warnings.Feed({sensor_id, readings[k].gas,
                                    readings[k].unit, readings[k].value,
                                    pose.x_m, pose.y_m, pose.z_m})) {
        SendWarning(r, *w, now, sim_t, warnings_log);
      }
    }
  }
  if (sim_t >= r.next_gps_s) {
    r.next_gps_s += 1.0;
    if (auto fix = uav.ReadGps()) {
      SendGpsFix(r, frame, fix->x_m, fix->y_m, fix->z_m, fix->sigma_m, now);
    }
  }
}

}  // namespace

// The last path component of 'path'.
static std::string fs_basename(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

// --record: the mission of args.robots[0] to a CARMEN log and its truth.
static int RecordToFiles(const SimArgs& args, const sim::Scenario& scenario) {
  std::string stem = args.record;
  if (stem.size() > 4 && stem.compare(stem.size() - 4, 4, ".clf") == 0)
    stem.resize(stem.size() - 4);
  const std::string paths[4] = {args.record, stem + ".truth.txt",
                                stem + ".local.relations",
                                stem + ".loops.relations"};
  std::ofstream files[4];
  for (int i = 0; i < 4; ++i) {
    files[i].open(paths[i], std::ios::binary | std::ios::trunc);
    if (!files[i]) {
      std::cerr << "canary-sim: cannot write " << paths[i] << "\n";
      return 1;
    }
  }
  sim::RobotOptions options;
  options.seed = args.seed * 1000;  // As the first robot of a live run.
  sim::SimulatedRobot robot(scenario, options);
  // Gas: one "x y value t" file per gas at the true positions, for
  // canary-gasmap, and the true sources beside them.
  std::map<std::string, std::ofstream> gas_files;
  bool gas_failed = false;
  auto record_gas = [&](const sim::GasReading& g, const mapping::Pose2D& p,
                        double t_s) {
    auto it = gas_files.find(g.gas);
    if (it == gas_files.end()) {
      const std::string path = stem + "." + g.gas + ".gas.txt";
      it = gas_files.emplace(g.gas, std::ofstream(path, std::ios::trunc)).first;
      if (!it->second) gas_failed = true;
      it->second << "# x_m y_m value t_s: " << g.gas << " in " << g.unit
                 << " at the robot's true position, canary-sim --record "
                    "(scenario "
                 << scenario.name << "); true sources in " << fs_basename(stem)
                 << ".gas_sources.json\n";
    }
    char line[160];
    std::snprintf(line, sizeof line, "%.3f %.3f %.6g %.2f\n", p.x_m, p.y_m,
                  g.value, t_s);
    it->second << line;
  };
  {
    nlohmann::json sources = nlohmann::json::array();
    for (const sim::GasSource& src : scenario.gas_sources) {
      sources.push_back({{"type", src.gas},
                         {"label", src.label},
                         {"x", src.x_m},
                         {"y", src.y_m},
                         {"peak_excess", src.peak_concentration},
                         {"unit", src.unit}});
    }
    std::ofstream out(stem + ".gas_sources.json", std::ios::trunc);
    out << nlohmann::json{{"artifacts", sources}}.dump(2) << "\n";
    if (!out) {
      std::cerr << "canary-sim: cannot write " << stem << ".gas_sources.json\n";
      return 1;
    }
  }
  {
    // The true walls as a map_server map, for canary-gasmap --walls and
    // to compare SLAM maps with.
    const mapping::MapServerImage walls = sim::TrueWallsImage(scenario, 0.1);
    std::ofstream pgm(stem + ".walls.pgm", std::ios::binary | std::ios::trunc);
    mapping::WritePgm(walls, pgm);
    std::ofstream yaml(stem + ".walls.yaml", std::ios::trunc);
    mapping::WriteMapServerYaml(walls, fs_basename(stem) + ".walls.pgm", yaml);
    if (!pgm || !yaml) {
      std::cerr << "canary-sim: cannot write " << stem << ".walls.*\n";
      return 1;
    }
  }
  sim::RecordOptions record;
  if (args.duration_s > 0) record.max_duration_s = args.duration_s;
  const double expected_s = sim::RouteLength(scenario) / 0.5;
  const sim::RecordStats stats = sim::RecordMission(
      &robot, record, &files[0], &files[1], &files[2], &files[3],
      [expected_s](double t_s) {
        if (static_cast<int>(t_s) % 10 != 0) return;
        std::fprintf(
            stderr,
            "\rcanary-sim: recording, %.0f s simulated (route about %.0f s)",
            t_s, expected_s);
      },
      record_gas);
  std::fprintf(stderr, "\n");
  for (auto& [gas, f] : gas_files) {
    f.close();
    if (!f) gas_failed = true;
  }
  if (gas_failed) {
    std::cerr << "canary-sim: writing the gas readings failed\n";
    return 1;
  }
  for (std::ofstream& f : files) {
    f.close();
    if (!f) {
      std::cerr << "canary-sim: writing the recording failed\n";
      return 1;
    }
  }
  std::printf(
      "recorded %s: %zu scans, %.1f s simulated, %.1f m driven%s; "
      "%zu local and %zu loop-closure relations\n",
      args.record.c_str(), stats.scans, stats.duration_s, stats.distance_m,
      stats.route_done ? "" : " (route not finished)", stats.local_relations,
      stats.loop_relations);
  if (stats.collision_steps > 0)
    std::printf("the bumper stopped the robot %d times\n",
                stats.collision_steps);
  return 0;
}

int main(int argc, char** argv) {
  SimArgs args;
  int exit_code = 2;
  if (!ParseArgs(argc, argv, &args, &exit_code)) return exit_code;
  auto scenario = sim::ScenarioByName(args.scenario);
  if (!scenario) {
    std::cerr << "canary-sim: unknown scenario '" << args.scenario << "'\n";
    return 2;
  }
  if (!args.record.empty()) return RecordToFiles(args, *scenario);
  if (!args.calibration_rig.empty()) return WriteCalibrationRigs(args);
  auto url = robot_link::ParseWsUrl(args.station);
  if (!url) {
    std::cerr << "canary-sim: " << url.error().message << "\n";
    return 2;
  }
  if (!args.ca_file.empty() && !url->tls) {
    std::cerr << "canary-sim: --ca-file needs a wss:// station (got "
              << args.station << ")\n";
    return 2;
  }
  auto frame = geo::LocalFrame::Create(args.site);
  if (!frame) {
    std::cerr << "canary-sim: " << frame.error().message << "\n";
    return 2;
  }
  std::signal(SIGINT, [](int) { stop_requested = 1; });
  std::signal(SIGTERM, [](int) { stop_requested = 1; });

  const Time start_time =
      std::chrono::time_point_cast<std::chrono::nanoseconds>(
          std::chrono::system_clock::now());
  const auto wall_start = std::chrono::steady_clock::now();
  // The robots' clock for time replies and heartbeats: simulated time, read
  // from any thread (the model's own clock is the main thread's).
  const double speed = args.speed;
  auto sim_clock = [start_time, wall_start, speed] {
    const double elapsed_s = std::chrono::duration<double>(
                                 std::chrono::steady_clock::now() - wall_start)
                                 .count();
    return start_time + std::chrono::nanoseconds(
                            static_cast<int64_t>(elapsed_s * speed * 1e9));
  };
  std::unique_ptr<std::ofstream> warnings_log;
  if (!args.warnings_log.empty()) {
    warnings_log =
        std::make_unique<std::ofstream>(args.warnings_log, std::ios::app);
    if (!*warnings_log) {
      std::cerr << "canary-sim: cannot write " << args.warnings_log << "\n";
      return 2;
    }
  }
  std::vector<SimRobot> robots;
  int uavs = 0;
  for (std::size_t i = 0; i < args.robots.size(); ++i) {
    sim::Scenario sc = *scenario;
    // Every second robot drives the loop the other way round, so a team
    // spreads out instead of queueing (the route starts and ends at the
    // portal).
    if (i % 2 == 1) std::reverse(sc.route.begin(), sc.route.end());
    sim::RobotOptions options;
    options.seed = args.seed * 1000 + i;
    options.start_time = start_time;
    options.drive_route_at_start = args.drive_route_at_start;
    SimRobot r;
    r.id = args.robots[i];
    r.cells = MakeCells(args.seed, i);
    r.reading_poses = args.reading_poses;
    if (r.id.rfind("uav", 0) == 0) {
      sim::UavOptions uav_options;
      uav_options.seed = options.seed;
      uav_options.start_time = start_time;
      uav_options.fly_route_at_start = args.drive_route_at_start;
      // Beside the ground robots' start, a metre apart per UAV.
      uav_options.start_offset_y_m = -2.0 - static_cast<double>(uavs++);
      r.uav = std::make_unique<sim::SimulatedUav>(std::move(sc), uav_options);
      // Gas after the first poses, so the station can place the readings.
      r.next_gas_s = 0.25;
    } else {
      r.model = std::make_unique<sim::SimulatedRobot>(std::move(sc), options);
      if (args.stereo_period_s > 0) {
        sim::StereoRenderOptions render;
        render.seed = options.seed;
        r.stereo = std::make_unique<sim::StereoRenderer>(
            *scenario, mapping::SimStereoRig(), render);
        r.next_stereo_s = 0.5 + 0.37 * static_cast<double>(i);  // Staggered.
      }
    }
    robot_link::RobotLinkClientOptions link;
    link.station = *url;
    link.ca_file = args.ca_file;
    link.robot_id = r.id;
    link.hello =
        r.uav ? HelloFor(robot_link::RobotKind::kUav, r.uav->gas_sensors(),
                         false, false)
              : HelloFor(robot_link::RobotKind::kUgv, r.model->gas_sensors(),
                         args.warning_storm_hz > 0, args.raw_gas_signals);
    if (r.stereo)
      link.hello.sensors.push_back({"stereo0", "camera", "", "", ""});
    link.drop_probability = args.link_drop;
    link.fault_seed = args.seed * 7919 + i;
    link.clock = sim_clock;
    if (!args.state_dir.empty()) link.state_dir = args.state_dir + "/" + r.id;
    if (args.token_dir.empty()) {
      std::cerr << "canary-sim: --token-dir is required (provision robots with "
                   "canary-station robots add ID --kind ugv|uav)\n";
      return 2;
    }
    auto token = ReadToken(args.token_dir, r.id);
    if (!token) {
      std::cerr << "canary-sim: no token for " << r.id << " in "
                << args.token_dir << "/" << r.id << ".token\n";
      return 2;
    }
    link.hello.token = *token;
    r.link = std::make_unique<robot_link::RobotLinkClient>(std::move(link));
    r.link->set_on_command(
        [inbox = r.inbox, mutex = r.inbox_mutex](const robot_link::Command& c) {
          std::lock_guard<std::mutex> lock(*mutex);
          inbox->push_back(c);
        });
    if (auto st = r.link->Start(); !st) {
      std::cerr << "canary-sim: " << r.id << ": " << st.error().message << "\n";
      return 2;
    }
    r.boot_id = r.link->stats().boot_id;
    robots.push_back(std::move(r));
  }
  CANARY_LOG(Info) << "canary-sim: scenario " << scenario->name << ", "
                   << robots.size() << " robot(s), seed " << args.seed
                   << ", speed x" << args.speed << ", duration "
                   << (args.duration_s > 0
                           ? std::to_string(args.duration_s) + " s"
                           : "until Ctrl-C")
                   << ", station " << args.station;

  constexpr double kStepS = 0.05;
  constexpr double kOdomPeriodS = 0.1, kScanPeriodS = 0.2, kGasPeriodS = 0.5,
                   kGpsPeriodS = 1.0, kStatusPeriodS = 1.0;
  double sim_t = 0;
  auto next_progress = wall_start;
  bool link_cut = false;
  while (!stop_requested && (args.duration_s == 0 || sim_t < args.duration_s)) {
    sim_t += kStepS;
    if (args.outage_start_s >= 0) {
      const bool cut = sim_t >= args.outage_start_s &&
                       sim_t < args.outage_start_s + args.outage_duration_s;
      if (cut != link_cut) {
        link_cut = cut;
        for (auto& r : robots) r.link->SetLinkDown(cut);
      }
    }
    for (auto& r : robots) {
      std::vector<robot_link::Command> commands;
      {
        std::lock_guard<std::mutex> lock(*r.inbox_mutex);
        commands.swap(*r.inbox);
      }
      for (const auto& c : commands) Execute(r, c);
      if (r.uav) {
        StepUav(r, args.raw_gas_signals, kStepS, sim_t, *frame,
                warnings_log.get());
        continue;
      }
      r.model->Step(kStepS);
      const Time now = r.model->Now();
      // First, so its stamps (within the step just taken) follow the
      // previous step's messages.
      if (args.warning_storm_hz > 0) {
        RunWarningStorm(r, args.warning_storm_hz, sim_t, now,
                        warnings_log.get());
      }
      SendCommandEvents(r, r.model->TakeCommandEvents(), now);
      if (sim_t >= r.next_status_s) {
        r.next_status_s += kStatusPeriodS;
        robot_link::RobotStatus st;
        st.battery_pct = r.model->battery_pct();
        st.battery_v = r.model->battery_voltage_v();
        st.link_quality_pct = r.model->link_quality_pct();
        st.mode = RobotModeOf(r.model->StatusMode());
        r.link->Send(st, now);
      }
      if (sim_t >= r.next_odom_s) {
        r.next_odom_s += kOdomPeriodS;
        const auto& p = r.model->odometry_pose();
        r.link->Send(
            robot_link::Odometry{p.x_m, p.y_m, 0.0, p.yaw_rad,
                                 r.model->odometry_linear_velocity_mps(),
                                 r.model->odometry_angular_velocity_radps()},
            now);
        const double compass_yaw = r.model->ReadCompassYaw();
        r.link->Send(robot_link::Heading{compass_yaw}, now);
        robot_link::Imu imu;
        const double yaw = r.model->true_pose().yaw_rad;
        imu.orientation_xyzw =
            std::array<double, 4>{0, 0, std::sin(yaw / 2), std::cos(yaw / 2)};
        imu.angular_velocity_radps = {0, 0, r.model->angular_velocity_radps()};
        imu.linear_acceleration_mps2 = {0, 0, 9.81};
        r.link->Send(imu, now);
      }
      if (sim_t >= r.next_scan_s) {
        r.next_scan_s += kScanPeriodS;
        mapping::LaserScan scan = r.model->ScanLaser();
        // Once a second a depth camera's cloud of the walls ahead: the mine's
        // walls are vertical, so the laser's hits stacked at four heights
        // (base frame, float32 binary frame).
        if (++r.scans_sent % 5 == 0) {
          robot_link::PointCloud cloud;
          cloud.sensor_id = "depth0";
          for (std::size_t b = 0; b < scan.ranges_m.size(); b += 2) {
            const float range = scan.ranges_m[b];
            if (!std::isfinite(range) || range > 8.0f) continue;
            const double a = scan.angle_min_rad +
                             static_cast<double>(b) * scan.angle_increment_rad;
            for (float z : {0.3f, 0.8f, 1.3f, 1.8f}) {
              cloud.values.push_back(range * static_cast<float>(std::cos(a)));
              cloud.values.push_back(range * static_cast<float>(std::sin(a)));
              cloud.values.push_back(z);
            }
          }
          if (!cloud.values.empty()) r.link->Send(std::move(cloud), now);
        }
        r.link->Send(robot_link::LaserScanMessage{"laser0", std::move(scan)},
                     now);
      }
      if (r.stereo && sim_t >= r.next_stereo_s) {
        r.next_stereo_s += args.stereo_period_s;
        // The cameras see the true world from the true pose.
        const auto& truth = r.model->true_pose();
        auto [left, right] =
            r.stereo->Render(truth.x_m, truth.y_m, 0.0, truth.yaw_rad);
        robot_link::StereoFrame pair;
        pair.camera_id = "stereo0";
        pair.calibration = std::string(mapping::kSimStereoRig);
        pair.encoding = robot_link::ImageEncoding::kMono8;
        pair.width = left.width;
        pair.height = left.height;
        pair.left = std::move(left.pixels);
        pair.right = std::move(right.pixels);
        r.link->Send(std::move(pair), now);
      }
      if (sim_t >= r.next_gas_s) {
        r.next_gas_s += kGasPeriodS;
        const auto readings = r.model->ReadGasSensors();
        std::map<std::string, double> lagged;
        for (const auto& sensor : r.model->gas_sensors()) {
          lagged[sensor.spec().gas] = sensor.response();
        }
        if (args.raw_gas_signals) {
          // The extra CO cell: no CO in the scenario, so what it reads is
          // its answer to H2S (and its drift and noise).
          r.link->Send(
              MakeGasReading(r, "gas-CO", {"CO", "ppm", 0}, "electrochemical",
                             0, lagged, sim_t, true),
              now);
        }
        for (std::size_t k = 0; k < readings.size(); ++k) {
          const auto& spec = r.model->gas_sensors()[k].spec();
          const std::string sensor_id = "gas-" + readings[k].gas;
          r.link->Send(MakeGasReading(r, sensor_id, readings[k],
                                      LowerCase(spec.technology),
                                      lagged[readings[k].gas], lagged, sim_t,
                                      args.raw_gas_signals),
                       now);
          // The robot's own warning: where it believes it is, and how much.
          const auto& pose = r.model->odometry_pose();
          if (auto w = r.warnings.Feed({sensor_id, readings[k].gas,
                                        readings[k].unit, readings[k].value,
                                        pose.x_m, pose.y_m, 0.0})) {
            SendWarning(r, *w, now, sim_t, warnings_log.get());
          }
        }
      }
      if (sim_t >= r.next_gps_s) {
        r.next_gps_s += kGpsPeriodS;
        if (auto fix = r.model->ReadGps()) {
          SendGpsFix(r, *frame, fix->x_m, fix->y_m, 0.0, fix->sigma_m, now);
        }
      }
    }
    // Progress every 10 s of wall time, whatever the speed.
    if (std::chrono::steady_clock::now() >= next_progress) {
      next_progress += std::chrono::seconds(10);
      for (const auto& r : robots) {
        const auto s = r.link->stats();
        const double px =
            r.uav ? r.uav->true_pose().x_m : r.model->true_pose().x_m;
        const double py =
            r.uav ? r.uav->true_pose().y_m : r.model->true_pose().y_m;
        const bool done =
            r.uav ? r.uav->StatusMode() == "idle" : r.model->route_done();
        std::fprintf(stderr,
                     "sim t=%6.1f s  %s at (%6.2f, %6.2f)  %s  sent %llu  "
                     "dropped %llu  errors %llu%s\n",
                     sim_t, r.id.c_str(), px, py,
                     s.connected ? "linked " : "no link",
                     static_cast<unsigned long long>(s.sent),
                     static_cast<unsigned long long>(s.dropped),
                     static_cast<unsigned long long>(s.errors_received),
                     done ? "  (route done)" : "");
      }
    }
    // Pace simulated time against the wall clock.
    const auto due =
        wall_start +
        std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            std::chrono::duration<double>(sim_t / args.speed));
    std::this_thread::sleep_until(due);
  }

  // Interrupted: the station may be going down too, so do not linger.
  const double flush_timeout_s = stop_requested
                                     ? std::min(2.0, args.flush_timeout_s)
                                     : args.flush_timeout_s;
  bool all_delivered = true;
  for (auto& r : robots) {
    if (!r.link->Flush(flush_timeout_s)) {
      all_delivered = false;
      CANARY_LOG(Error) << r.id
                        << ": not everything was delivered before the deadline";
    }
    r.link->Stop();
    const auto s = r.link->stats();
    if (s.auth_failures > 0) {
      all_delivered = false;
      CANARY_LOG(Error) << r.id << ": the station refused its token "
                        << s.auth_failures << " time(s)";
    }
    if (s.tls_verify_failures > 0) {
      CANARY_LOG(Error) << r.id << ": the station's TLS certificate did not "
                        << "verify " << s.tls_verify_failures << " time(s)"
                        << (args.ca_file.empty() ? " (no --ca-file given)"
                                                 : "");
    }
    CANARY_LOG(Info) << r.id << ": sent " << s.sent << " messages, dropped "
                     << s.dropped << " (bulk), outbox dropped "
                     << s.outbox_dropped << ", station errors "
                     << s.errors_received << ", "
                     << (r.uav ? "flew " : "drove ")
                     << (r.uav ? r.uav->distance_flown_m()
                               : r.model->distance_travelled_m())
                     << " m";
  }
  return all_delivered ? 0 : 1;
}
