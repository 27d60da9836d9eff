// Mission control: plans previewed and confirmed, goals driven, frontiers
// explored, routes replanned when the map changes or the robot is stuck.
// Pipeline-thread state (missions_, plans_); planning runs on the
// PlanningWorker, whose answers come back here through the pipeline.
#include <boost/asio/post.hpp>
#include <boost/beast/http.hpp>
#include <cmath>
#include <limits>

#include "common/logging.h"
#include "common/time.h"
#include "robot-link/protocol/codec.h"
#include "server/app/station.h"
#include "server/core/wall_clock.h"

namespace canary::server {

namespace net = boost::asio;
namespace http = boost::beast::http;
using Json = nlohmann::json;
using mapping::Point2D;

namespace {

constexpr std::size_t kMaxPlans = 64;
constexpr std::size_t kMaxFollowPathPoints = 1000;  // robot-link 7.1.
// A start or goal closer to a wall than the planner's clearance moves to
// the nearest cell the robot may stand on, this far at most.
constexpr double kMaxStartSnapM = 1.0;
constexpr double kMaxGoalSnapM = 0.6;
// Explore: a frontier goal within this of one given up on is skipped;
// one this close to the robot is reached.
constexpr double kFailedGoalRadiusM = 1.0;
constexpr double kReachedGoalRadiusM = 0.75;
// The current frontier goal still counts while a frontier lies this close.
constexpr double kGoalStillFrontierM = 2.0;
// Explore steps in a row that found frontiers but reached none, before
// the area counts as explored as far as it can be.
constexpr int kMaxIdleExploreSteps = 5;
// Extra room asked for after refused routes, and how long a mission waits
// for a new map before it gives up.
constexpr double kMaxExtraMarginM = 0.3;
constexpr auto kMaxWaitForMap = std::chrono::seconds(30);
// Watchdogs: a planning job that never answers, a robot whose link is
// down, a robot that makes no progress along its route; and how often a
// goal mission replans in all (new maps blocking its route included).
constexpr auto kMaxPlanningJob = std::chrono::seconds(30);
constexpr auto kMaxDisconnected = std::chrono::seconds(30);
constexpr auto kMaxNoProgress = std::chrono::seconds(60);
constexpr int kMaxReplansPerMission = 20;
// A route's start this far behind the robot is replaced by where it is.
constexpr double kMovedSincePlannedM = 0.1;
// Driven this far along an accepted route, a mission's run of refused or
// failed routes is over.
constexpr double kProgressEndsFailureRunM = 1.0;

double R3(double v) { return std::round(v * 1000) / 1000; }
Json XyJson(const Point2D& p) {
  return {{"x_m", R3(p.x_m)}, {"y_m", R3(p.y_m)}};
}
Json PathJson(const std::vector<Point2D>& points) {
  Json a = Json::array();
  for (const auto& p : points) a.push_back({R3(p.x_m), R3(p.y_m)});
  return a;
}
std::string_view ShapeKindName(mapping::ObjectShape::Kind k) {
  switch (k) {
    case mapping::ObjectShape::Kind::kEllipse:
      return "ellipse";
    case mapping::ObjectShape::Kind::kSegment:
      return "segment";
    case mapping::ObjectShape::Kind::kBox:
      return "box";
    case mapping::ObjectShape::Kind::kPoint:
      return "point";
  }
  return "point";
}
Json ShapeJson(const mapping::ObjectShape& s) {
  return {{"kind", ShapeKindName(s.kind)},
          {"centre_x_m", R3(s.centre_x_m)},
          {"centre_y_m", R3(s.centre_y_m)},
          {"half_length_m", R3(s.half_length_m)},
          {"half_width_m", R3(s.half_width_m)},
          {"angle_rad", std::round(s.angle_rad * 1e4) / 1e4}};
}

// A {"x_m": X, "y_m": Y} object (both finite, |v| <= 1e5), or an error
// naming 'field'.
std::optional<Point2D> ParseXy(const Json& j, const std::string& field,
                               std::string* error) {
  if (!j.is_object() || !j.contains("x_m") || !j.contains("y_m") ||
      !j["x_m"].is_number() || !j["y_m"].is_number()) {
    *error = "field '" + field + "' must be {\"x_m\": number, \"y_m\": number}";
    return std::nullopt;
  }
  const Point2D p{j["x_m"].get<double>(), j["y_m"].get<double>()};
  if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m) || std::abs(p.x_m) > 1e5 ||
      std::abs(p.y_m) > 1e5) {
    *error = "field '" + field + "' must be finite and within 100 km";
    return std::nullopt;
  }
  return p;
}

double Distance(const Point2D& a, const Point2D& b) {
  return std::hypot(a.x_m - b.x_m, a.y_m - b.y_m);
}

double PathLength(const std::vector<Point2D>& p, std::size_t from) {
  double len = 0;
  for (std::size_t i = from + 1; i < p.size(); ++i)
    len += Distance(p[i - 1], p[i]);
  return len;
}

double DistanceToSegment(const Point2D& p, const Point2D& a, const Point2D& b,
                         double* t_out) {
  const double dx = b.x_m - a.x_m, dy = b.y_m - a.y_m;
  const double l2 = dx * dx + dy * dy;
  double t = l2 > 0 ? ((p.x_m - a.x_m) * dx + (p.y_m - a.y_m) * dy) / l2 : 1;
  t = std::clamp(t, 0.0, 1.0);
  if (t_out) *t_out = t;
  return std::hypot(p.x_m - (a.x_m + t * dx), p.y_m - (a.y_m + t * dy));
}

// A plan from where the robot is: a start or goal just inside the
// planner's clearance of a wall moves to the nearest good cell (the
// robot drives the short way there), so a robot parked by a wall can
// still be sent somewhere. Runs on the planning worker.
struct PlanAttempt {
  Result<mapping::PlanOutcome> outcome =
      MakeError("no_map", "the site map is not ready for planning yet");
  double start_moved_m = 0, goal_moved_m = 0;
};
PlanAttempt PlanFromRobot(const mapping::PathPlanner& planner,
                          const mapping::PlanningMap& map, Point2D start,
                          Point2D goal, const mapping::GasAvoidance* avoid,
                          double extra_margin_m,
                          const std::function<bool()>& cancel) {
  PlanAttempt out;
  mapping::GridPlannerOptions grid = map.options.planner.grid;
  grid.margin_m += extra_margin_m;
  mapping::PlanQuery q{start, goal, avoid, extra_margin_m};
  // Snapped where the plan may go: out of the gas too, if it must be.
  mapping::ClearanceRaster gassy;
  if (avoid) gassy = mapping::ForbidGas(map.raster, *avoid);
  const mapping::ClearanceRaster& allowed = avoid ? gassy : map.raster;
  if (auto s = mapping::NearestPassable(allowed, start, kMaxStartSnapM, grid)) {
    q.start = *s;
  }
  if (auto g = mapping::NearestPassable(allowed, goal, kMaxGoalSnapM, grid)) {
    q.goal = *g;
  }
  out.start_moved_m = Distance(start, q.start);
  out.goal_moved_m = Distance(goal, q.goal);
  out.outcome = planner.Plan(map, q, cancel);
  if (out.outcome && out.start_moved_m > 0) {
    // Drive from where the robot really is; the clearance reported is the
    // whole route's, that first short leg included.
    std::vector<Point2D> pts = std::move(out.outcome->path.points);
    pts.insert(pts.begin(), start);
    const int64_t expansions = out.outcome->path.expansions;
    out.outcome->path = mapping::MeasuredPath(map.raster, std::move(pts));
    out.outcome->path.expansions = expansions;
  }
  return out;
}

// Whether the legs from path[from] on still leave the robot room (its
// radius; the margin is for planning, not for giving up a route).
bool RouteStillClear(const mapping::PlanningMap& map,
                     const std::vector<Point2D>& path, std::size_t from) {
  mapping::GridPlannerOptions o = map.options.planner.grid;
  o.margin_m = 0;
  for (std::size_t i = std::max<std::size_t>(from, 1); i < path.size(); ++i) {
    if (!mapping::SegmentIsClear(map.raster, path[i - 1], path[i], o)) {
      return false;
    }
  }
  return true;
}

}  // namespace

Json PlanningMapJsonOf(const mapping::PlanningMap& map, double build_s) {
  Json objects = Json::array();
  for (std::size_t i = 0; i < map.objects.size(); ++i) {
    const auto& o = map.objects[i];
    std::string change = "static";
    double shift_m = 0;
    if (i < map.changes.size()) {
      const auto& c = map.changes[i];
      change = c.kind == mapping::ObjectChange::Kind::kNew     ? "new"
               : c.kind == mapping::ObjectChange::Kind::kMoved ? "moved"
                                                               : "static";
      shift_m = c.shift_m;
    } else if (map.changes.empty()) {
      change = "first";
    }
    Json parts = Json::array();
    for (const auto& p : o.parts) parts.push_back(ShapeJson(p));
    Json points = Json::array();
    for (const auto& p : o.points) {
      points.push_back(
          {std::round(p.x_m * 100) / 100, std::round(p.y_m * 100) / 100});
    }
    objects.push_back({{"shape", ShapeJson(o.shape)},
                       {"parts", std::move(parts)},
                       {"points", std::move(points)},
                       {"change", change},
                       {"shift_m", R3(shift_m)}});
  }
  Json nodes = Json::array(), kinds = Json::array(), edges = Json::array();
  for (std::size_t i = 0; i < map.graph.nodes.size(); ++i) {
    const auto& n = map.graph.nodes[i];
    nodes.push_back(
        {std::round(n.x_m * 100) / 100, std::round(n.y_m * 100) / 100});
    const auto& s = i < map.graph.node_shapes.size()
                        ? map.graph.node_shapes[i]
                        : std::array<int, 2>{-1, -1};
    kinds.push_back(s[0] < 0 ? "ridge" : s[1] < 0 ? "ring" : "passage");
  }
  for (const auto& [a, b] : map.graph.edges) edges.push_back({a, b});
  const auto& g = map.options.planner.grid;
  return {{"version", map.version},
          {"build_s", std::round(build_s * 1000) / 1000},
          {"robot_radius_m", g.robot_radius_m},
          {"margin_m", g.margin_m},
          {"objects", std::move(objects)},
          {"waypoints", std::move(nodes)},
          {"waypoint_kinds", std::move(kinds)},
          {"edges", std::move(edges)}};
}

// --- Planning map ---

void Station::SubmitPlanningMap() {
  if (!planning_ || site_map_version_ == submitted_map_version_) return;
  const auto now = std::chrono::steady_clock::now();
  if (submitted_map_version_ != 0 &&
      now - last_map_submit_ <
          std::chrono::duration<double>(config_.missions.rebuild_period_s)) {
    return;
  }
  last_map_submit_ = now;
  submitted_map_version_ = site_map_version_;
  planning_->SubmitMap(grid_.CopyOfTiles(grid_.AllTiles()), site_map_version_);
}

void Station::OnPlanningMap(std::shared_ptr<const mapping::PlanningMap> map) {
  planning_map_ = map;
  Broadcast(Dump({{"type", "planning"},
                  {"version", map->version},
                  {"objects", map->objects.size()},
                  {"shapes", map->shapes.size()},
                  {"waypoints", map->graph.nodes.size()},
                  {"edges", map->graph.edges.size()}}),
            false);
  for (auto& [id, m] : missions_) {
    if (m.state != MissionState::kDriving && m.state != MissionState::kWaiting)
      continue;
    if (m.mode == MissionMode::kExplore) {
      ExploreStep(id, "the map changed");
    } else if (m.mode == MissionMode::kGoal &&
               m.state == MissionState::kWaiting) {
      ReplanGoal(id, "a new map after a failed attempt");
    } else if (m.mode == MissionMode::kGoal &&
               m.state == MissionState::kDriving && !m.job_in_flight) {
      // Replan only if the route is now blocked (a dynamic obstacle, a
      // wall SLAM has just drawn).
      const std::string robot_id = id;
      const uint64_t generation = m.generation;
      const std::vector<Point2D> path = m.path;
      const std::size_t from = m.path_index;
      m.job_in_flight = true;
      const bool posted =
          planning_->Post([this, robot_id, generation, path,
                           from](const PlanningWorker::Map& pm) {
            const bool clear = !pm || RouteStillClear(*pm, path, from + 1);
            net::post(pipeline_, [this, robot_id, generation, clear] {
              auto it = missions_.find(robot_id);
              if (it == missions_.end() || it->second.generation != generation)
                return;
              it->second.job_in_flight = false;
              if (!clear)
                ReplanGoal(robot_id, "the map changed: the route is blocked");
            });
          });
      if (!posted) m.job_in_flight = false;
    }
  }
}

HttpResponse Station::PlanningMapResponse(const HttpRequest& request) const {
  std::shared_ptr<const std::string> json;
  {
    MutexLock lock(planning_json_mutex_);
    json = planning_json_;
  }
  if (!json) {
    return ErrorResponse(http::status::not_found, "no_planning_map",
                         "the site map is not ready for planning yet",
                         request.version(), request.keep_alive());
  }
  return JsonResponse(http::status::ok, *json, request.version(),
                      request.keep_alive());
}

// --- Commands ---

Result<storage::CommandRecord> Station::IssueCommand(
    RobotState& robot, const robot_link::CommandArgs& args,
    const Actor& actor) {
  auto c = commands_->Issue(robot.view.id, args, actor.name);
  if (!c) {
    auth_->Audit(
        actor, "command", robot.view.id, "failed",
        std::string(robot_link::CommandName(args)) + ": " + c.error().message,
        Now());
    return c;
  }
  auth_->Audit(
      actor, "command", c->robot, "ok",
      "#" + std::to_string(c->id) + " " + c->command + " " + c->args_json,
      c->created);
  Broadcast(Dump({{"type", "command"}, {"command", CommandJson(*c)}}), true);
  return c;
}

// --- Missions ---

Json Station::MissionJson(const Mission& m) const {
  Json bounds = nullptr;
  if (m.bounds) {
    bounds = {{"min_x_m", m.bounds->min_x_m},
              {"min_y_m", m.bounds->min_y_m},
              {"max_x_m", m.bounds->max_x_m},
              {"max_y_m", m.bounds->max_y_m}};
  }
  return {{"robot", m.robot},
          {"mode", MissionModeName(m.mode)},
          {"state", MissionStateName(m.state)},
          {"message", m.message},
          {"planner", m.planner},
          {"goal", m.goal ? XyJson(*m.goal) : Json(nullptr)},
          {"path", PathJson(m.path)},
          {"length_m", R3(m.length_m)},
          {"remaining_m", R3(m.remaining_m)},
          {"progress_pct", std::round(m.progress_pct * 10) / 10},
          {"eta_s", m.eta_s ? Json(std::round(*m.eta_s)) : Json(nullptr)},
          {"command_id", m.command_id ? Json(m.command_id) : Json(nullptr)},
          {"replans", m.replans},
          {"goals_reached", m.goals_reached},
          {"frontiers", m.frontiers ? Json(*m.frontiers) : Json(nullptr)},
          {"bounds", bounds},
          {"avoid_gas", m.avoid_gas ? *m.avoid_gas : Json(nullptr)},
          {"started_by", m.started_by},
          {"started", FormatIso8601(m.started)},
          {"updated", FormatIso8601(m.updated)}};
}

void Station::ShowMission(Mission& m) {
  m.updated = Now();
  m.last_progress_at = std::chrono::steady_clock::now();
  Broadcast(Dump({{"type", "mission"}, {"mission", MissionJson(m)}}), true);
}

void Station::EndMission(Mission& m, MissionState state,
                         const std::string& message) {
  // A failed mission must not leave the robot on its last route.
  if (state == MissionState::kFailed && m.command_id != 0) {
    auto r = robots_.find(m.robot);
    if (r != robots_.end() && r->second.session_id != 0) {
      if (auto c = IssueCommand(r->second, robot_link::Stop{},
                                {"station (mission failed)", "station"});
          !c) {
        CANARY_LOG(Error) << "could not stop robot " << m.robot << ": "
                          << c.error().message;
      }
    }
  }
  m.command_id = 0;
  m.state = state;
  m.message = message;
  gas_sensors_.MissionEnded(m.robot);
  m.generation++;
  m.job_in_flight = false;
  m.step_again = false;
  m.eta_s.reset();
  if (state == MissionState::kDone) counters_.missions_done++;
  if (state == MissionState::kFailed) counters_.missions_failed++;
  CANARY_LOG(Info) << "mission of robot " << m.robot << " ("
                   << MissionModeName(m.mode)
                   << "): " << MissionStateName(state)
                   << (message.empty() ? "" : ": " + message);
  ShowMission(m);
}

void Station::DispatchMissionPath(Mission& m,
                                  const mapping::PlanOutcome& outcome) {
  auto it = robots_.find(m.robot);
  if (it == robots_.end() || it->second.session_id == 0) {
    return EndMission(m, MissionState::kFailed,
                      "robot '" + m.robot + "' is not connected");
  }
  std::vector<Point2D> pts = outcome.path.points;
  // The robot drove on while the route was planned (a replan while it
  // drives): from where it is now, straight to the route's third point or
  // else its second (it may have passed that too), if that leg is as clear
  // on the newest map as the plan's own legs were on theirs; otherwise
  // back to where it was planned from (below). Gas-aware routes keep
  // their start: the leg is not checked against the gas.
  if (pts.size() >= 2 && it->second.view.pose && planning_map_ &&
      !m.avoid_gas) {
    const Point2D now{it->second.view.pose->x_m, it->second.view.pose->y_m};
    mapping::GridPlannerOptions grid = planning_map_->options.planner.grid;
    grid.margin_m += m.extra_margin_m;
    if (Distance(now, pts[0]) > kMovedSincePlannedM) {
      for (std::size_t k = std::min<std::size_t>(2, pts.size() - 1); k >= 1;
           --k) {
        if (mapping::SegmentIsClear(planning_map_->raster, now, pts[k], grid)) {
          pts.erase(pts.begin() + 1,
                    pts.begin() + static_cast<std::ptrdiff_t>(k));
          pts[0] = now;
          break;
        }
      }
    }
  }
  robot_link::FollowPath fp;
  // In the robot's own odometry frame: the robot knows nothing of the
  // station's map, and its odometry drifts from it by the SLAM correction
  // (a degree of yaw is 0.5 m at 30 m). Moved by the correction now, the
  // path lies where the station planned it, relative to the walls near the
  // robot; a changed correction comes with the next plan.
  std::optional<mapping::Pose2D> odometry_from_site;
  const RobotState& robot = it->second;
  if (robot.last_raw_odometry && robot.view.pose) {
    const auto& raw = *robot.last_raw_odometry;
    const auto& site = *robot.view.pose;
    odometry_from_site =
        mapping::Compose({raw.x_m, raw.y_m, raw.yaw_rad},
                         mapping::Inverse({site.x_m, site.y_m, site.yaw_rad}));
  }
  // Otherwise from where the robot stood when planned: a first leg from
  // where it is now straight to the next waypoint could cut a corner the
  // plan went round.
  for (const auto& p : pts) {
    mapping::Pose2D q{p.x_m, p.y_m, 0};
    if (odometry_from_site) q = mapping::Compose(*odometry_from_site, q);
    fp.path_m.push_back({R3(q.x_m), R3(q.y_m)});
  }
  fp.odometry_frame = odometry_from_site.has_value();
  if (fp.path_m.empty() || fp.path_m.size() > kMaxFollowPathPoints) {
    return EndMission(m, MissionState::kFailed,
                      "the route has no or too many points");
  }
  auto c =
      IssueCommand(it->second, fp, {m.started_by + " (mission)", "station"});
  if (!c) return EndMission(m, MissionState::kFailed, c.error().message);
  counters_.mission_paths_sent++;
  m.command_id = c->id;
  m.length_m = PathLength(pts, 0);
  m.path_index = pts.size() > 1 ? 1 : 0;
  m.path = std::move(pts);
  m.step_again = false;
  m.best_remaining_m = m.length_m;
  m.progress_at = std::chrono::steady_clock::now();
  m.disconnected_since.reset();
  m.remaining_m = m.length_m;
  m.progress_pct = 0;
  m.state = MissionState::kDriving;
  // A mission uses up the bump test before it once it sets off (its first
  // path), whichever way it was started.
  if (!m.bump_counted) {
    m.bump_counted = true;
    gas_sensors_.MissionStarted(m.robot, ToUnixSeconds(m.started));
    // On record, so that a restarted station still knows the bump is used.
    if (sensor_store_) {
      if (auto st = sensor_store_->InsertMissionStart(m.robot, m.started);
          !st) {
        storage_health_.Failed(st.error().message);
      }
    }
  }
  m.planned_on_version = planning_map_ ? planning_map_->version : 0;
  const double speed = m.driving_s > 5 && m.driven_m / m.driving_s > 0.05
                           ? m.driven_m / m.driving_s
                           : config_.missions.default_speed_mps;
  m.eta_s = m.remaining_m / speed;
  ShowMission(m);
}

void Station::OnMissionCommand(const storage::CommandRecord& c) {
  Mission* m = nullptr;
  for (auto& [id, mission] : missions_) {
    if (mission.command_id == c.id &&
        (mission.state == MissionState::kDriving ||
         mission.state == MissionState::kPlanning)) {
      m = &mission;
    }
  }
  if (!m) return;
  const auto state = robot_link::ParseCommandState(c.state);
  if (!state || !robot_link::IsFinal(*state)) return;
  m->command_id = 0;
  if (*state == robot_link::CommandState::kDone) {
    if (m->mode == MissionMode::kGoal) {
      m->remaining_m = 0;
      m->progress_pct = 100;
      return EndMission(*m, MissionState::kDone, "reached the goal");
    }
    m->goals_reached++;
    m->attempts = 0;
    m->extra_margin_m = 0;
    // Been there: if it is still a frontier, the laser cannot see into it
    // from there, and coming back would not help.
    if (m->goal && m->failed_goals.size() < 1024) {
      m->failed_goals.push_back(
          {*m->goal, config_.missions.max_attempts_per_goal});
    }
    return ExploreStep(m->robot, "frontier goal reached");
  }
  if (*state == robot_link::CommandState::kCancelled) {
    // Superseded by a command of ours would have changed command_id first;
    // this is someone else's doing.
    return EndMission(*m, MissionState::kStopped,
                      "the robot cancelled the route");
  }
  // Rejected, failed or no answer: try another way, a few times.
  MissionAttemptFailed(*m, "the robot reported " + c.state +
                               (c.message.empty() ? "" : ": " + c.message));
}

void Station::MissionAttemptFailed(Mission& mission, const std::string& why) {
  Mission* m = &mission;
  if (m->mode == MissionMode::kExplore) {
    if (m->goal) {
      bool known = false;
      for (auto& [g, n] : m->failed_goals) {
        if (Distance(g, *m->goal) < kFailedGoalRadiusM) {
          ++n;
          known = true;
        }
      }
      if (!known && m->failed_goals.size() < 1024) {
        m->failed_goals.push_back({*m->goal, 1});
      }
    }
    if (++m->attempts > config_.missions.max_replans) {
      return EndMission(*m, MissionState::kFailed, why);
    }
  } else if (++m->attempts > config_.missions.max_replans) {
    return EndMission(*m, MissionState::kFailed, why);
  }
  // A robot refuses or gets stuck on a route the map has too close to a
  // wall (wall ends and corners map short): at once again with 10 cm more
  // room, up to kMaxExtraMarginM; after that the same map would give the
  // same route, so wait for the next one (the robot keeps scanning;
  // OnPlanningMap plans again).
  if (m->extra_margin_m + 1e-9 < kMaxExtraMarginM) {
    m->extra_margin_m = std::min(kMaxExtraMarginM, m->extra_margin_m + 0.1);
    if (m->mode == MissionMode::kExplore) return ExploreStep(m->robot, why);
    return ReplanGoal(m->robot, why);
  }
  m->extra_margin_m = 0;
  WaitForNextMap(*m, why + "; planning again on the next map", false);
}

void Station::WaitForNextMap(Mission& m, const std::string& why,
                             bool unreachable) {
  if (m.state != MissionState::kWaiting)
    m.waiting_since = std::chrono::steady_clock::now();
  m.state = MissionState::kWaiting;
  m.waiting_unreachable = unreachable;
  m.message = why;
  ShowMission(m);
}

void Station::TrackMissions() {
  const auto now = std::chrono::steady_clock::now();
  for (auto& [id, m] : missions_) {
    if (m.job_in_flight && now - m.job_started > kMaxPlanningJob) {
      // The planner never answered (it threw, or it was stopped).
      m.job_in_flight = false;
      m.step_again = false;
      if (m.state == MissionState::kPlanning) {
        EndMission(m, MissionState::kFailed, "the planner did not answer");
        continue;
      }
    }
    if (m.state == MissionState::kWaiting && !m.job_in_flight &&
        now - m.waiting_since > kMaxWaitForMap) {
      // The map has not changed (the robot stands still): nothing new to
      // plan on.
      if (m.mode == MissionMode::kExplore && m.frontiers &&
          m.waiting_unreachable) {
        EndMission(m, MissionState::kDone,
                   "explored as far as the robot can reach: " +
                       std::to_string(*m.frontiers) +
                       " frontiers left out of reach");
      } else if (m.mode == MissionMode::kExplore && m.goal) {
        // The robot refused every route to this goal and stands still, so
        // the map will not change: give the goal up and take another
        // frontier (a mission with none left ends; one whose every goal
        // fails ends after max_replans).
        bool known = false;
        for (auto& [g, n] : m.failed_goals) {
          if (Distance(g, *m.goal) < kFailedGoalRadiusM) {
            n = std::max(n, config_.missions.max_attempts_per_goal);
            known = true;
          }
        }
        if (!known && m.failed_goals.size() < 1024) {
          m.failed_goals.push_back(
              {*m.goal, config_.missions.max_attempts_per_goal});
        }
        m.extra_margin_m = 0;
        const std::string why =
            m.message + "; no new map came, so that goal is given up";
        m.state = MissionState::kPlanning;
        ExploreStep(m.robot, why);
      } else {
        EndMission(m, MissionState::kFailed, m.message + "; no new map came");
      }
      continue;
    }
    if (m.state != MissionState::kDriving || m.path.empty()) continue;
    auto r = robots_.find(id);
    if (r == robots_.end()) continue;
    // A robot that went quiet cannot report its route's end.
    if (r->second.session_id == 0) {
      if (!m.disconnected_since) m.disconnected_since = now;
      if (now - *m.disconnected_since > kMaxDisconnected) {
        EndMission(m, MissionState::kFailed,
                   "the robot's link has been down for 30 s");
      }
      continue;
    }
    m.disconnected_since.reset();
    if (!r->second.view.pose) continue;
    const Point2D here{r->second.view.pose->x_m, r->second.view.pose->y_m};
    if (m.last_xy) {
      const double step =
          std::hypot(here.x_m - (*m.last_xy)[0], here.y_m - (*m.last_xy)[1]);
      if (step < 5) m.driven_m += step;  // A jump is a SLAM correction.
      m.driving_s += 0.1;                // The robots tick.
    }
    m.last_xy = std::array<double, 2>{here.x_m, here.y_m};
    // The leg the robot is on: the nearest of this one and the next two.
    std::size_t best = m.path_index;
    double best_d = std::numeric_limits<double>::infinity();
    for (std::size_t i = std::max<std::size_t>(m.path_index, 1);
         i < m.path.size() && i <= m.path_index + 2; ++i) {
      const double d =
          DistanceToSegment(here, m.path[i - 1], m.path[i], nullptr);
      if (d < best_d - 1e-9) {
        best_d = d;
        best = i;
      }
    }
    m.path_index = best;
    const double remaining =
        best < m.path.size()
            ? Distance(here, m.path[best]) + PathLength(m.path, best)
            : 0;
    const double speed = m.driving_s > 5 && m.driven_m / m.driving_s > 0.05
                             ? m.driven_m / m.driving_s
                             : config_.missions.default_speed_mps;
    const double pct =
        m.length_m > 0
            ? std::clamp(100 * (1 - remaining / m.length_m), 0.0, 100.0)
            : 0;
    const double eta = remaining / speed;
    const bool changed = std::abs(pct - m.progress_pct) >= 1 || !m.eta_s ||
                         std::abs(eta - *m.eta_s) >= 2;
    m.remaining_m = remaining;
    m.progress_pct = std::max(m.progress_pct, pct);
    // Stuck without a word from the robot (pushed against something the
    // map does not have): give the route up and plan again.
    if (remaining < m.best_remaining_m - 0.2) {
      m.best_remaining_m = remaining;
      m.progress_at = now;
      // Refused routes count "in a row without progress": a route the
      // robot took and drove along is progress, even if a newer map
      // replaces it before its end (the extra room asked for stays, as the
      // map near here is what was off).
      if (m.length_m - remaining >= kProgressEndsFailureRunM) m.attempts = 0;
    } else if (now - m.progress_at > kMaxNoProgress && !m.job_in_flight) {
      MissionAttemptFailed(m, "no progress along the route for 60 s");
      continue;
    }
    if (changed && now - m.last_progress_at > std::chrono::seconds(1)) {
      m.eta_s = eta;
      ShowMission(m);
    }
  }
}

void Station::ReplanGoal(const std::string& robot_id, const std::string& why) {
  auto it = missions_.find(robot_id);
  if (it == missions_.end() || it->second.mode != MissionMode::kGoal ||
      !it->second.goal)
    return;
  Mission& m = it->second;
  auto r = robots_.find(robot_id);
  if (r == robots_.end() || !r->second.view.pose) {
    return EndMission(m, MissionState::kFailed,
                      "no position for robot '" + robot_id + "'");
  }
  std::string error;
  std::optional<mapping::GasAvoidance> avoid;
  if (m.avoid_gas) {
    avoid = GasAvoidanceFor(*m.avoid_gas, &error);
    if (!avoid) return EndMission(m, MissionState::kFailed, error);
  }
  auto planner = mapping::MakePathPlanner(m.planner);
  if (!planner)
    return EndMission(m, MissionState::kFailed, planner.error().message);
  if (m.replans >= kMaxReplansPerMission) {
    return EndMission(
        m, MissionState::kFailed,
        "replanned " + std::to_string(m.replans) + " times: " + why);
  }
  counters_.mission_replans++;
  m.replans++;
  m.generation++;
  m.state = MissionState::kPlanning;
  m.message = "replanning: " + why;
  m.job_in_flight = true;
  m.job_started = std::chrono::steady_clock::now();
  ShowMission(m);
  const Point2D start{r->second.view.pose->x_m, r->second.view.pose->y_m};
  const Point2D goal = *m.goal;
  const uint64_t generation = m.generation;
  std::shared_ptr<mapping::PathPlanner> p = std::move(planner.value());
  const double extra_margin_m = m.extra_margin_m;
  const bool posted =
      planning_->Post([this, robot_id, generation, start, goal, avoid, p,
                       extra_margin_m](const PlanningWorker::Map& map) {
        PlanAttempt a;
        try {  // The answer must go back, whatever happens here.
          if (map) {
            a = PlanFromRobot(*p, *map, start, goal, avoid ? &*avoid : nullptr,
                              extra_margin_m,
                              [this] { return planning_->stopping(); });
          }
        } catch (const std::exception& e) {
          a.outcome = MakeError("internal", e.what());
        }
        net::post(pipeline_, [this, robot_id, generation, a = std::move(a)] {
          auto mit = missions_.find(robot_id);
          if (mit == missions_.end() || mit->second.generation != generation)
            return;
          Mission& mm = mit->second;
          mm.job_in_flight = false;
          if (!a.outcome) {
            return EndMission(
                mm, MissionState::kFailed,
                "no route to the goal: " + a.outcome.error().message);
          }
          counters_.plans_made++;
          DispatchMissionPath(mm, *a.outcome);
        });
      });
  if (!posted) {
    m.job_in_flight = false;
    WaitForNextMap(m, "the planner is busy; planning again on the next map",
                   false);
  }
}

void Station::ExploreStep(const std::string& robot_id, const std::string& why) {
  auto it = missions_.find(robot_id);
  if (it == missions_.end() || it->second.mode != MissionMode::kExplore) return;
  Mission& m = it->second;
  if (m.job_in_flight) {
    // Once the step under way answers, another, from where the robot is
    // then.
    m.step_again = true;
    return;
  }
  auto r = robots_.find(robot_id);
  if (r == robots_.end() || !r->second.view.pose) {
    return EndMission(m, MissionState::kFailed,
                      "no position for robot '" + robot_id + "'");
  }
  auto planner = mapping::MakePathPlanner(m.planner);
  if (!planner)
    return EndMission(m, MissionState::kFailed, planner.error().message);
  const Point2D here{r->second.view.pose->x_m, r->second.view.pose->y_m};
  // Keeping the current goal is an option only while the robot drives to
  // it.
  const bool driving = m.state == MissionState::kDriving && m.command_id != 0;
  std::optional<Point2D> current_goal = driving ? m.goal : std::nullopt;
  const std::vector<Point2D> current_path =
      driving ? m.path : std::vector<Point2D>{};
  const std::size_t from = m.path_index;
  std::vector<Point2D> given_up;
  for (const auto& [g, n] : m.failed_goals) {
    if (n >= config_.missions.max_attempts_per_goal) given_up.push_back(g);
  }
  const std::optional<mapping::AreaBounds> bounds = m.bounds;
  const MissionOptions& opts = config_.missions;
  const uint64_t generation = m.generation;
  m.job_in_flight = true;
  m.job_started = std::chrono::steady_clock::now();
  CANARY_LOG(Debug) << "explore step for " << robot_id << ": " << why;
  std::shared_ptr<mapping::PathPlanner> p = std::move(planner.value());
  struct StepResult {
    bool have_map = false;
    int frontiers = 0;
    bool keep_current = false;
    std::optional<Point2D> goal;
    std::optional<mapping::PlanOutcome> outcome;
  };
  const double extra_margin_m = m.extra_margin_m;
  const bool posted = planning_->Post([this, robot_id, generation, here,
                                       current_goal, current_path, from,
                                       given_up, bounds, &opts, p,
                                       extra_margin_m](
                                          const PlanningWorker::Map& map) {
    StepResult res;
    try {  // The answer must go back, whatever happens here.
      if (map) {
        res.have_map = true;
        mapping::FrontierOptions fo;
        fo.grid = map->options.planner.grid;
        fo.bounds = bounds;
        auto frontiers = mapping::FindFrontiers(map->raster, fo);
        std::erase_if(frontiers, [&](const mapping::Frontier& f) {
          for (const auto& g : given_up) {
            if (Distance(g, f.goal) < kFailedGoalRadiusM) return true;
          }
          return Distance(here, f.goal) < kReachedGoalRadiusM;
        });
        res.frontiers = static_cast<int>(frontiers.size());
        if (current_goal) {
          bool still = false;
          for (const auto& f : frontiers) {
            still = still ||
                    Distance(f.goal, *current_goal) < kGoalStillFrontierM ||
                    Distance(f.middle, *current_goal) < kGoalStillFrontierM;
          }
          res.keep_current =
              still && RouteStillClear(*map, current_path, from + 1);
        }
        if (!res.keep_current) {
          // Nearest first (Yamauchi): plan to the few nearest, take the
          // shortest route.
          std::sort(
              frontiers.begin(), frontiers.end(),
              [&](const mapping::Frontier& a, const mapping::Frontier& b) {
                return Distance(here, a.goal) < Distance(here, b.goal);
              });
          const auto cancel = [this] { return planning_->stopping(); };
          for (std::size_t i = 0;
               i < frontiers.size() &&
               i < static_cast<std::size_t>(opts.explore_candidates);
               ++i) {
            auto a = PlanFromRobot(*p, *map, here, frontiers[i].goal, nullptr,
                                   extra_margin_m, cancel);
            if (!a.outcome ||
                a.outcome->path.length_m > opts.explore_max_path_m)
              continue;
            if (!res.outcome ||
                a.outcome->path.length_m < res.outcome->path.length_m) {
              res.goal = frontiers[i].goal;
              res.outcome = std::move(a.outcome.value());
            }
          }
        }
      }
    } catch (const std::exception& e) {
      CANARY_LOG(Error) << "explore step failed: " << e.what();
      res = StepResult{};
    }
    net::post(pipeline_, [this, robot_id, generation, res = std::move(res)] {
      auto mit = missions_.find(robot_id);
      if (mit == missions_.end() || mit->second.generation != generation)
        return;
      Mission& mm = mit->second;
      mm.job_in_flight = false;
      mm.frontiers = res.frontiers;
      if (mm.step_again) {
        mm.step_again = false;
        return ExploreStep(robot_id, "asked again while planning");
      }
      if (res.keep_current && mm.command_id != 0) return;  // Still going.
      if (res.outcome) {
        mm.idle_steps = 0;
        mm.goal = res.goal;
        mm.message =
            std::to_string(res.frontiers) + " frontiers; heading for (" +
            std::to_string(static_cast<int>(std::round(res.goal->x_m))) + ", " +
            std::to_string(static_cast<int>(std::round(res.goal->y_m))) + ")";
        counters_.plans_made++;
        return DispatchMissionPath(mm, *res.outcome);
      }
      // On the way to a goal: that route finishes first.
      if (mm.state == MissionState::kDriving && mm.command_id) return;
      if (res.have_map && res.frontiers == 0) {
        return EndMission(mm, MissionState::kDone,
                          "explored: no frontier left in the area");
      }
      if (res.have_map && ++mm.idle_steps >= kMaxIdleExploreSteps) {
        return EndMission(mm, MissionState::kDone,
                          "explored as far as the robot can reach: " +
                              std::to_string(res.frontiers) +
                              " frontiers left out of reach");
      }
      // Wait for the next map (the robot may be standing where nothing
      // can be planned, or the map is not built yet).
      WaitForNextMap(mm,
                     res.have_map ? std::to_string(res.frontiers) +
                                        " frontiers, none reachable yet"
                                  : "waiting for the site map",
                     res.have_map);
    });
  });
  if (!posted) {
    m.job_in_flight = false;
    WaitForNextMap(m, "the planner is busy; planning again on the next map",
                   false);
  }
}

std::optional<mapping::GasAvoidance> Station::GasAvoidanceFor(
    const Json& spec, std::string* error) const {
  if (!spec.is_object() || !spec.contains("gas") || !spec["gas"].is_string() ||
      !spec.contains("above") || !spec["above"].is_number()) {
    *error =
        "field 'avoid_gas' must be {\"gas\": NAME, \"above\": LEVEL, "
        "\"sigmas\": N (optional)}";
    return std::nullopt;
  }
  mapping::GasAvoidance a;
  a.level = spec["above"].get<double>();
  a.sigmas = config_.missions.gas_sigmas;
  if (spec.contains("sigmas")) {
    if (!spec["sigmas"].is_number() || spec["sigmas"].get<double>() < 0 ||
        spec["sigmas"].get<double>() > 5) {
      *error = "field 'avoid_gas.sigmas' must be a number 0..5";
      return std::nullopt;
    }
    a.sigmas = spec["sigmas"].get<double>();
  }
  if (!std::isfinite(a.level) || a.level < 0) {
    *error = "field 'avoid_gas.above' must be a finite level >= 0";
    return std::nullopt;
  }
  // Rendering caches per gas version; the cast is for that cache only.
  auto rendered = const_cast<GasMaps&>(gas_maps_).Render(
      spec["gas"].get<std::string>(), std::numeric_limits<double>::quiet_NaN());
  if (!rendered) {
    *error = "no gas map for '" + spec["gas"].get<std::string>() +
             "': " + rendered.error().message;
    return std::nullopt;
  }
  a.gas = (*rendered)->raster;
  return a;
}

HttpResponse Station::MissionsList(const HttpRequest& request) const {
  Json list = Json::array();
  for (const auto& [id, m] : missions_) list.push_back(MissionJson(m));
  return JsonResponse(http::status::ok, Dump({{"missions", list}}),
                      request.version(), request.keep_alive());
}

void Station::MissionApi(const HttpRequest& request, const ApiCall& call,
                         std::function<void(HttpResponse)> respond) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  auto fail = [&](http::status status, const std::string& code,
                  const std::string& message) {
    counters_.plans_failed++;
    respond(ErrorResponse(status, code, message, v, ka));
  };
  const Json body = request.body().empty()
                        ? Json::object()
                        : Json::parse(request.body(), nullptr, false);
  if (body.is_discarded() || !body.is_object()) {
    return fail(http::status::bad_request, "bad_json",
                "the body must be a JSON object");
  }
  const RouteId route = call.route->id;
  std::string robot_id;
  if (route == RouteId::kPlan) {
    if (!body.contains("robot") || !body["robot"].is_string()) {
      return fail(http::status::bad_request, "bad_field",
                  "field 'robot' must be a robot id");
    }
    robot_id = body["robot"].get<std::string>();
  } else {
    robot_id = call.params.at(0);
  }
  auto rit = robots_.find(robot_id);
  if (!robot_link::IsValidRobotId(robot_id) || rit == robots_.end()) {
    return fail(http::status::not_found, "unknown_robot",
                "no robot '" + robot_id + "' has connected");
  }
  RobotState& robot = rit->second;
  const bool confirm = body.contains("confirm") &&
                       body["confirm"].is_boolean() &&
                       body["confirm"].get<bool>();
  if (body.contains("confirm") && !body["confirm"].is_boolean()) {
    return fail(http::status::bad_request, "bad_field",
                "field 'confirm' must be true or false");
  }
  const bool connected = robot.session_id != 0 && !robot.session.expired();
  // A mission that would drive the robot waits for its gas sensors to be
  // trustworthy, when the station is set so (gas_sensors in the config).
  if (route != RouteId::kPlan && confirm) {
    const auto blockers =
        gas_sensors_.MissionBlockers(robot_id, ToUnixSeconds(Now()));
    if (!blockers.empty()) {
      std::string why;
      for (const auto& b : blockers) why += (why.empty() ? "" : "; ") + b;
      return fail(http::status::conflict, "sensor_not_ready",
                  "robot '" + robot_id +
                      "' has gas sensors that cannot be trusted: " + why +
                      " (bump test or calibrate them: canary-calibrate)");
    }
  }
  // Expired plans go.
  const auto now = std::chrono::steady_clock::now();
  std::erase_if(plans_, [&](const auto& kv) {
    return now - kv.second.created >
           std::chrono::duration<double>(config_.missions.plan_lifetime_s);
  });
  auto start_mission = [&](MissionMode mode) -> Mission& {
    Mission& m = missions_[robot_id];
    if (IsUnderWay(m.state)) {
      EndMission(m, MissionState::kStopped, "superseded by a new mission");
    }
    const uint64_t generation = m.generation + 1;
    m = Mission{};
    m.robot = robot_id;
    m.mode = mode;
    m.generation = generation;
    m.planner = config_.missions.planner;
    m.started_by = call.actor().name;
    m.started = Now();
    auth_->Audit(call.actor(), "mission", robot_id, "ok", MissionModeName(mode),
                 m.started);
    return m;
  };

  if (route == RouteId::kRobotExplore) {
    if (!confirm) {
      return fail(http::status::bad_request, "confirm_required",
                  "explore drives the robot on its own: send "
                  "{\"confirm\": true}");
    }
    if (!connected) {
      return fail(http::status::conflict, "robot_not_connected",
                  "robot '" + robot_id + "' is not connected");
    }
    std::optional<mapping::AreaBounds> bounds = config_.missions.explore_bounds;
    if (body.contains("bounds") && !body["bounds"].is_null()) {
      const Json& b = body["bounds"];
      auto num = [&](const char* k) {
        return b.is_object() && b.contains(k) && b[k].is_number()
                   ? std::optional<double>(b[k].get<double>())
                   : std::nullopt;
      };
      const auto x0 = num("min_x_m"), y0 = num("min_y_m"), x1 = num("max_x_m"),
                 y1 = num("max_y_m");
      if (!x0 || !y0 || !x1 || !y1 || !(*x1 > *x0) || !(*y1 > *y0) ||
          std::abs(*x0) > 1e5 || std::abs(*x1) > 1e5 || std::abs(*y0) > 1e5 ||
          std::abs(*y1) > 1e5) {
        return fail(http::status::bad_request, "bad_field",
                    "field 'bounds' must be {min_x_m, min_y_m, max_x_m, "
                    "max_y_m}, max above min");
      }
      bounds = mapping::AreaBounds{*x0, *y0, *x1, *y1};
    }
    Mission& m = start_mission(MissionMode::kExplore);
    m.bounds = bounds;
    m.state = MissionState::kPlanning;
    m.message = "looking for frontiers";
    ShowMission(m);
    ExploreStep(robot_id, "mission started");
    return respond(JsonResponse(
        http::status::accepted,
        Dump({{"mission", MissionJson(missions_[robot_id])}}), v, ka));
  }

  // A goal by a confirmed plan.
  if (route == RouteId::kRobotGoal && body.contains("plan_id")) {
    if (!body["plan_id"].is_number_integer()) {
      return fail(http::status::bad_request, "bad_field",
                  "field 'plan_id' must be an integer");
    }
    if (!confirm) {
      return fail(http::status::bad_request, "confirm_required",
                  "dispatching moves the robot: send {\"plan_id\": N, "
                  "\"confirm\": true}");
    }
    auto pit = plans_.find(body["plan_id"].get<int64_t>());
    if (pit == plans_.end()) {
      return fail(http::status::not_found, "unknown_plan",
                  "no plan with this id (plans last " +
                      std::to_string(
                          static_cast<int>(config_.missions.plan_lifetime_s)) +
                      " s): plan again");
    }
    const StoredPlan plan = pit->second;
    if (plan.robot != robot_id) {
      return fail(http::status::conflict, "plan_for_other_robot",
                  "plan " + std::to_string(plan.id) + " is for robot '" +
                      plan.robot + "'");
    }
    if (!connected) {
      return fail(http::status::conflict, "robot_not_connected",
                  "robot '" + robot_id + "' is not connected");
    }
    if (!robot.view.pose ||
        Distance({robot.view.pose->x_m, robot.view.pose->y_m}, plan.start) >
            config_.missions.max_start_drift_m) {
      return fail(http::status::conflict, "plan_stale",
                  "the robot has moved since the plan was made: plan again");
    }
    Mission& m = start_mission(MissionMode::kGoal);
    m.goal = plan.goal;
    m.planner = plan.planner;
    if (plan.json.contains("avoid_gas") && !plan.json["avoid_gas"].is_null()) {
      m.avoid_gas = plan.json["avoid_gas"];
    }
    DispatchMissionPath(m, plan.outcome);
    if (m.state != MissionState::kDriving) {
      return fail(http::status::service_unavailable, "not_dispatched",
                  m.message);
    }
    plans_.erase(plan.id);  // Used up, once it went out.
    return respond(JsonResponse(http::status::accepted,
                                Dump({{"mission", MissionJson(m)}}), v, ka));
  }

  // A plan: POST /api/plan, or a goal by position (a preview without
  // confirm, dispatched with it).
  std::string error;
  std::optional<Point2D> goal;
  if (route == RouteId::kPlan) {
    goal = body.contains("goal") ? ParseXy(body["goal"], "goal", &error)
                                 : std::nullopt;
    if (!body.contains("goal")) error = "field 'goal' is required";
  } else {
    goal = ParseXy(body, "x_m/y_m", &error);
  }
  if (!goal) return fail(http::status::bad_request, "bad_field", error);
  std::optional<Point2D> start;
  if (route == RouteId::kPlan && body.contains("start") &&
      !body["start"].is_null()) {
    start = ParseXy(body["start"], "start", &error);
    if (!start) return fail(http::status::bad_request, "bad_field", error);
  } else if (robot.view.pose) {
    start = Point2D{robot.view.pose->x_m, robot.view.pose->y_m};
  } else {
    return fail(http::status::conflict, "no_position",
                "robot '" + robot_id + "' has not reported a position yet");
  }
  std::string planner_name = config_.missions.planner;
  if (body.contains("planner")) {
    if (!body["planner"].is_string()) {
      return fail(http::status::bad_request, "bad_field",
                  "field 'planner' must be \"ellipse\" or \"grid\"");
    }
    planner_name = body["planner"].get<std::string>();
  }
  auto planner = mapping::MakePathPlanner(planner_name);
  if (!planner) {
    return fail(http::status::bad_request, "bad_field",
                "field 'planner': " + planner.error().message);
  }
  std::optional<mapping::GasAvoidance> avoid;
  std::optional<Json> avoid_spec;
  if (body.contains("avoid_gas") && !body["avoid_gas"].is_null()) {
    avoid = GasAvoidanceFor(body["avoid_gas"], &error);
    if (!avoid) return fail(http::status::bad_request, "bad_field", error);
    avoid_spec = body["avoid_gas"];
  }
  const bool dispatch = route == RouteId::kRobotGoal && confirm;
  if (dispatch && !connected) {
    return fail(http::status::conflict, "robot_not_connected",
                "robot '" + robot_id + "' is not connected");
  }
  std::shared_ptr<mapping::PathPlanner> p = std::move(planner.value());
  const Point2D from = *start, to = *goal;
  const std::string actor = call.actor().name;
  auto done = std::make_shared<std::function<void(HttpResponse)>>(respond);
  // A mission started while this plan was made wins over it.
  const auto before = missions_.find(robot_id);
  const uint64_t asked_at =
      before == missions_.end() ? 0 : before->second.generation;
  const bool posted = planning_->Post([this, p, from, to, avoid, avoid_spec,
                                       robot_id, dispatch, planner_name, actor,
                                       done, v, ka, call, asked_at](
                                          const PlanningWorker::Map& map) {
    PlanAttempt a;
    try {  // The HTTP answer must go back, whatever happens here.
      if (map) {
        a = PlanFromRobot(*p, *map, from, to, avoid ? &*avoid : nullptr, 0,
                          [this] { return planning_->stopping(); });
      }
    } catch (const std::exception& e) {
      a.outcome = MakeError("internal", e.what());
    }
    const uint64_t version = map ? map->version : 0;
    std::vector<Json> shapes;
    if (map && a.outcome) {
      for (int s : a.outcome->shapes_used) {
        if (s >= 0 && static_cast<std::size_t>(s) < map->shapes.size()) {
          shapes.push_back(ShapeJson(map->shapes[static_cast<std::size_t>(s)]));
        }
      }
    }
    net::post(pipeline_, [this, a = std::move(a), shapes = std::move(shapes),
                          version, from, to, avoid_spec, robot_id, dispatch,
                          planner_name, actor, done, v, ka, call,
                          asked_at]() mutable {
      auto& respond_ = *done;
      if (!a.outcome) {
        counters_.plans_failed++;
        const std::string& code = a.outcome.error().code;
        const auto status = code == "no_map" ? http::status::service_unavailable
                            : code == "bad_argument" ? http::status::bad_request
                            : code == "internal"
                                ? http::status::internal_server_error
                                : http::status::unprocessable_entity;
        return respond_(
            ErrorResponse(status, code, a.outcome.error().message, v, ka));
      }
      counters_.plans_made++;
      StoredPlan plan;
      plan.id = next_plan_id_++;
      plan.robot = robot_id;
      plan.planner = planner_name;
      plan.start = from;
      plan.goal = to;
      plan.outcome = std::move(a.outcome.value());
      plan.map_version = version;
      plan.created = std::chrono::steady_clock::now();
      const auto& path = plan.outcome.path;
      Json avoid_json = nullptr;
      if (avoid_spec) {
        avoid_json = *avoid_spec;
        avoid_json["cells_forbidden"] = plan.outcome.gas_cells_forbidden;
      }
      plan.json = {{"id", plan.id},
                   {"robot", robot_id},
                   {"planner", planner_name},
                   {"start", XyJson(from)},
                   {"goal", XyJson(to)},
                   {"path", PathJson(path.points)},
                   {"length_m", R3(path.length_m)},
                   {"min_clearance_m", R3(path.min_clearance_m)},
                   {"eta_s", std::round(path.length_m /
                                        config_.missions.default_speed_mps)},
                   {"waypoints_used", plan.outcome.route.size()},
                   {"shapes_used", shapes},
                   {"start_moved_m", R3(a.start_moved_m)},
                   {"goal_moved_m", R3(a.goal_moved_m)},
                   {"avoid_gas", avoid_json},
                   {"map_version", version},
                   {"expires_in_s", config_.missions.plan_lifetime_s}};
      if (!dispatch) {
        if (plans_.size() >= kMaxPlans) plans_.erase(plans_.begin());
        const Json shown = plan.json;
        plans_.emplace(plan.id, std::move(plan));
        return respond_(
            JsonResponse(http::status::ok, Dump({{"plan", shown}}), v, ka));
      }
      const auto now_there = missions_.find(robot_id);
      if ((now_there == missions_.end() ? 0 : now_there->second.generation) !=
          asked_at) {
        return respond_(ErrorResponse(
            http::status::conflict, "superseded",
            "another mission of this robot started meanwhile", v, ka));
      }
      Mission& m = missions_[robot_id];
      if (IsUnderWay(m.state)) {
        EndMission(m, MissionState::kStopped, "superseded by a new mission");
      }
      const uint64_t generation = m.generation + 1;
      m = Mission{};
      m.robot = robot_id;
      m.mode = MissionMode::kGoal;
      m.generation = generation;
      m.planner = planner_name;
      m.started_by = actor;
      m.started = Now();
      m.goal = to;
      m.avoid_gas = avoid_spec;
      auth_->Audit(call.actor(), "mission", robot_id, "ok", "goal", m.started);
      DispatchMissionPath(m, plan.outcome);
      if (m.state != MissionState::kDriving) {
        return respond_(ErrorResponse(http::status::service_unavailable,
                                      "not_dispatched", m.message, v, ka));
      }
      respond_(JsonResponse(
          http::status::accepted,
          Dump({{"plan", plan.json}, {"mission", MissionJson(m)}}), v, ka));
    });
  });
  if (!posted) {
    return fail(http::status::service_unavailable, "planner_busy",
                "too many plans waiting; try again");
  }
}

}  // namespace canary::server
