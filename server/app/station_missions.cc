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
#include "server/app/station_missions_internal.h"
#include "server/core/wall_clock.h"

namespace canary::server {

namespace net = boost::asio;
namespace http = boost::beast::http;
using Json = nlohmann::json;
using mapping::Point2D;
using mission_internal::GasAvoidanceJson;
using mission_internal::kGoalStillFrontierM;
using mission_internal::kMaxDisconnected;
using mission_internal::kMaxExtraMarginM;
using mission_internal::kMaxFollowPathPoints;
using mission_internal::kMaxIdleExploreSteps;
using mission_internal::kMaxNoProgress;
using mission_internal::kMaxPlanningJob;
using mission_internal::kMaxReplansPerMission;
using mission_internal::kMaxWaitForMap;
using mission_internal::kProgressEndsFailureRunM;
using mission_internal::kReachedGoalRadiusM;
using mission_internal::PathJson;
using mission_internal::PlanAttempt;
using mission_internal::PlanFromRobot;
using mission_internal::RouteStillClear;
using mission_internal::XyJson;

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
  live_.Broadcast(Dump({{"type", "planning"},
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
  live_.Broadcast(Dump({{"type", "command"}, {"command", CommandJson(*c)}}),
                  true);
  return c;
}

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
          {"length_m", RoundToPlaces(m.length_m, 3)},
          {"remaining_m", RoundToPlaces(m.remaining_m, 3)},
          {"progress_pct", std::round(m.progress_pct * 10) / 10},
          {"eta_s", m.eta_s ? Json(std::round(*m.eta_s)) : Json(nullptr)},
          {"command_id", m.command_id ? Json(m.command_id) : Json(nullptr)},
          {"replans", m.replans},
          {"goals_reached", m.goals_reached},
          {"frontiers", m.frontiers ? Json(*m.frontiers) : Json(nullptr)},
          {"bounds", bounds},
          {"avoid_gas",
           [&] {
             if (!m.avoid_gas) return Json(nullptr);
             Json j = GasAvoidanceJson(*m.avoid_gas);
             if (m.avoid_gas_cells_forbidden)
               j["cells_forbidden"] = *m.avoid_gas_cells_forbidden;
             return j;
           }()},
          {"started_by", m.started_by},
          {"started", FormatIso8601(m.started)},
          {"updated", FormatIso8601(m.updated)}};
}

void Station::ShowMission(Mission& m) {
  m.updated = Now();
  m.last_progress_at = std::chrono::steady_clock::now();
  live_.Broadcast(Dump({{"type", "mission"}, {"mission", MissionJson(m)}}),
                  true);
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
  // The robot drove on while the route was planned: from where it is now,
  // if that leg is as clear on the newest map as the plan's own legs were
  // on theirs (RouteFromHere, core/mission.h). Gas-aware routes keep their
  // start: the leg is not checked against the gas.
  if (it->second.view.pose && planning_map_ && !m.avoid_gas) {
    mapping::GridPlannerOptions grid = planning_map_->options.planner.grid;
    grid.margin_m += m.extra_margin_m;
    pts = RouteFromHere(std::move(pts),
                        {it->second.view.pose->x_m, it->second.view.pose->y_m},
                        planning_map_->raster, grid);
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
  fp.path_m = RouteInOdometryFrame(pts, odometry_from_site);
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
  m.eta_s = m.remaining_m / EtaSpeedMps(m, config_.missions.default_speed_mps);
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
    if (m->goal)
      RememberGoal(*m, *m->goal, config_.missions.max_attempts_per_goal);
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
    if (m->goal) CountFailedGoal(*m, *m->goal);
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
        GiveUpGoal(m, *m.goal, config_.missions.max_attempts_per_goal);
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
    const RouteProgress progress =
        ProgressAlong(m, here, config_.missions.default_speed_mps);
    m.path_index = progress.leg;
    const double remaining = progress.remaining_m;
    m.remaining_m = remaining;
    m.progress_pct = std::max(m.progress_pct, progress.progress_pct);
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
    if (progress.changed &&
        now - m.last_progress_at > std::chrono::seconds(1)) {
      m.eta_s = progress.eta_s;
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
  const std::vector<Point2D> given_up =
      GivenUpGoals(m, config_.missions.max_attempts_per_goal);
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

}  // namespace canary::server
