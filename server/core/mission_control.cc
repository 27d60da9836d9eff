#include "server/core/mission_control.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <utility>
#include <vector>

#include "common/logging.h"
#include "mapping/planning/frontiers.h"
#include "robot-link/protocol/codec.h"

namespace canary::server {

using mapping::Point2D;

namespace {

constexpr std::size_t kMaxPlans = 64;
constexpr std::size_t kMaxFollowPathPoints = 1000;  // robot-link 7.1.
// A start or goal closer to a wall than the planner's clearance moves to
// the nearest cell the robot may stand on, this far at most.
constexpr double kMaxStartSnapM = 1.0;
constexpr double kMaxGoalSnapM = 0.6;
// Explore: a frontier goal this close to the robot is reached (one near a
// goal given up on is skipped: kFailedGoalRadiusM, mission.h).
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
// Driven this far along an accepted route, a mission's run of refused or
// failed routes is over.
constexpr double kProgressEndsFailureRunM = 1.0;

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

Point2D XyOf(const mapping::Pose2D& p) { return {p.x_m, p.y_m}; }

}  // namespace

MissionControl::MissionControl(const MissionOptions& options,
                               PlanningWorker* planner, const Clock* clock,
                               Hooks hooks)
    : options_(options),
      planner_(planner),
      clock_(clock),
      hooks_(std::move(hooks)) {}

Mission& MissionControl::Start(const std::string& robot, MissionMode mode,
                               const std::string& planner,
                               const MissionOperator& by) {
  Mission& m = missions_[robot];
  if (IsUnderWay(m.state)) {
    End(m, MissionState::kStopped, "superseded by a new mission");
  }
  const uint64_t generation = m.generation + 1;
  m = Mission{};
  m.robot = robot;
  m.mode = mode;
  m.generation = generation;
  m.planner = planner;
  m.started_by = by.name;
  m.started = clock_->Now();
  hooks_.started(by, m);
  return m;
}

void MissionControl::Show(Mission& m) {
  m.updated = clock_->Now();
  m.last_progress_at = clock_->SteadyNow();
  hooks_.show(m);
}

void MissionControl::End(Mission& m, MissionState state,
                         const std::string& message) {
  // A failed mission must not leave the robot on its last route.
  if (state == MissionState::kFailed && m.command_id != 0) {
    const auto r = hooks_.robot(m.robot);
    if (r && r->linked) {
      if (auto c = hooks_.issue_command(m.robot, robot_link::Stop{},
                                        "station (mission failed)");
          !c) {
        CANARY_LOG(Error) << "could not stop robot " << m.robot << ": "
                          << c.error().message;
      }
    }
  }
  m.command_id = 0;
  m.state = state;
  m.message = message;
  hooks_.ended(m.robot);
  m.generation++;
  m.job_in_flight = false;
  m.step_again = false;
  m.eta_s.reset();
  if (state == MissionState::kDone) counters_.done++;
  if (state == MissionState::kFailed) counters_.failed++;
  CANARY_LOG(Info) << "mission of robot " << m.robot << " ("
                   << MissionModeName(m.mode)
                   << "): " << MissionStateName(state)
                   << (message.empty() ? "" : ": " + message);
  Show(m);
}

void MissionControl::Dispatch(Mission& m, const mapping::PlanOutcome& outcome) {
  const auto robot = hooks_.robot(m.robot);
  if (!robot || !robot->linked) {
    return End(m, MissionState::kFailed,
               "robot '" + m.robot + "' is not connected");
  }
  std::vector<Point2D> pts = outcome.path.points;
  // The robot drove on while the route was planned: from where it is now,
  // if that leg is as clear on the newest map as the plan's own legs were
  // on theirs (RouteFromHere, mission.h). Gas-aware routes keep their
  // start: the leg is not checked against the gas.
  if (robot->pose && planning_map_ && !m.avoid_gas) {
    mapping::GridPlannerOptions grid = planning_map_->options.planner.grid;
    grid.margin_m += m.extra_margin_m;
    pts = RouteFromHere(std::move(pts), XyOf(*robot->pose),
                        planning_map_->raster, grid);
  }
  // In the robot's own odometry frame (RouteInOdometryFrame, mission.h):
  // moved by the correction now, the path lies where the station planned
  // it, relative to the walls near the robot; a changed correction comes
  // with the next plan.
  std::optional<mapping::Pose2D> odometry_from_site;
  if (robot->pose) odometry_from_site = robot->odometry_from_site;
  robot_link::FollowPath fp;
  fp.path_m = RouteInOdometryFrame(pts, odometry_from_site);
  fp.odometry_frame = odometry_from_site.has_value();
  if (fp.path_m.empty() || fp.path_m.size() > kMaxFollowPathPoints) {
    return End(m, MissionState::kFailed, "the route has no or too many points");
  }
  auto c = hooks_.issue_command(m.robot, fp, m.started_by + " (mission)");
  if (!c) return End(m, MissionState::kFailed, c.error().message);
  counters_.paths_sent++;
  m.command_id = *c;
  m.length_m = PathLength(pts, 0);
  m.path_index = pts.size() > 1 ? 1 : 0;
  m.path = std::move(pts);
  m.step_again = false;
  m.best_remaining_m = m.length_m;
  m.progress_at = clock_->SteadyNow();
  m.disconnected_since.reset();
  m.remaining_m = m.length_m;
  m.progress_pct = 0;
  m.state = MissionState::kDriving;
  // A mission uses up the bump test before it once it sets off (its first
  // path), whichever way it was started.
  if (!m.bump_counted) {
    m.bump_counted = true;
    hooks_.set_off(m);
  }
  m.planned_on_version = planning_map_ ? planning_map_->version : 0;
  m.eta_s = m.remaining_m / EtaSpeedMps(m, options_.default_speed_mps);
  Show(m);
}

void MissionControl::OnCommand(const storage::CommandRecord& c) {
  Mission* m = nullptr;
  for (auto& [id, mission] : missions_) {
    if (mission.command_id == c.id &&
        (mission.state == MissionState::kDriving ||
         mission.state == MissionState::kPlanning)) {
      m = &mission;
    }
  }
  if (!m) return;
  if (!IsFinal(c.state)) return;
  m->command_id = 0;
  if (c.state == CommandState::kDone) {
    if (m->mode == MissionMode::kGoal) {
      m->remaining_m = 0;
      m->progress_pct = 100;
      return End(*m, MissionState::kDone, "reached the goal");
    }
    m->goals_reached++;
    m->attempts = 0;
    m->extra_margin_m = 0;
    // Been there: if it is still a frontier, the laser cannot see into it
    // from there, and coming back would not help.
    if (m->goal) RememberGoal(*m, *m->goal, options_.max_attempts_per_goal);
    return ExploreStep(m->robot, "frontier goal reached");
  }
  if (c.state == CommandState::kCancelled) {
    // Superseded by a command of ours would have changed command_id first;
    // this is someone else's doing.
    return End(*m, MissionState::kStopped, "the robot cancelled the route");
  }
  // Rejected, failed or no answer: try another way, a few times.
  AttemptFailed(*m, "the robot reported " +
                        std::string(CommandStateName(c.state)) +
                        (c.message.empty() ? "" : ": " + c.message));
}

void MissionControl::AttemptFailed(Mission& m, const std::string& why) {
  if (m.mode == MissionMode::kExplore && m.goal) CountFailedGoal(m, *m.goal);
  if (++m.attempts > options_.max_replans) {
    return End(m, MissionState::kFailed, why);
  }
  // A robot refuses or gets stuck on a route the map has too close to a
  // wall (wall ends and corners map short): at once again with 10 cm more
  // room, up to kMaxExtraMarginM; after that the same map would give the
  // same route, so wait for the next one (the robot keeps scanning;
  // OnPlanningMap plans again).
  if (m.extra_margin_m + 1e-9 < kMaxExtraMarginM) {
    m.extra_margin_m = std::min(kMaxExtraMarginM, m.extra_margin_m + 0.1);
    if (m.mode == MissionMode::kExplore) return ExploreStep(m.robot, why);
    return ReplanGoal(m.robot, why);
  }
  m.extra_margin_m = 0;
  WaitForNextMap(m, why + "; planning again on the next map", false);
}

void MissionControl::WaitForNextMap(Mission& m, const std::string& why,
                                    bool unreachable) {
  if (m.state != MissionState::kWaiting) m.waiting_since = clock_->SteadyNow();
  m.state = MissionState::kWaiting;
  m.waiting_unreachable = unreachable;
  m.message = why;
  Show(m);
}

void MissionControl::Tick() {
  const auto now = clock_->SteadyNow();
  for (auto& [id, m] : missions_) {
    if (m.job_in_flight && now - m.job_started > kMaxPlanningJob) {
      // The planner never answered (it threw, or it was stopped).
      m.job_in_flight = false;
      m.step_again = false;
      if (m.state == MissionState::kPlanning) {
        End(m, MissionState::kFailed, "the planner did not answer");
        continue;
      }
    }
    if (m.state == MissionState::kWaiting && !m.job_in_flight &&
        now - m.waiting_since > kMaxWaitForMap) {
      // The map has not changed (the robot stands still): nothing new to
      // plan on.
      if (m.mode == MissionMode::kExplore && m.frontiers &&
          m.waiting_unreachable) {
        End(m, MissionState::kDone,
            "explored as far as the robot can reach: " +
                std::to_string(*m.frontiers) + " frontiers left out of reach");
      } else if (m.mode == MissionMode::kExplore && m.goal) {
        // The robot refused every route to this goal and stands still, so
        // the map will not change: give the goal up and take another
        // frontier (a mission with none left ends; one whose every goal
        // fails ends after max_replans).
        GiveUpGoal(m, *m.goal, options_.max_attempts_per_goal);
        m.extra_margin_m = 0;
        const std::string why =
            m.message + "; no new map came, so that goal is given up";
        m.state = MissionState::kPlanning;
        ExploreStep(m.robot, why);
      } else {
        End(m, MissionState::kFailed, m.message + "; no new map came");
      }
      continue;
    }
    if (m.state != MissionState::kDriving || m.path.empty()) continue;
    const auto r = hooks_.robot(id);
    if (!r) continue;
    // A robot that went quiet cannot report its route's end.
    if (!r->linked) {
      if (!m.disconnected_since) m.disconnected_since = now;
      if (now - *m.disconnected_since > kMaxDisconnected) {
        End(m, MissionState::kFailed,
            "the robot's link has been down for 30 s");
      }
      continue;
    }
    m.disconnected_since.reset();
    if (!r->pose) continue;
    const Point2D here = XyOf(*r->pose);
    if (m.last_xy) {
      const double step =
          std::hypot(here.x_m - (*m.last_xy)[0], here.y_m - (*m.last_xy)[1]);
      if (step < 5) m.driven_m += step;  // A jump is a SLAM correction.
      m.driving_s += 0.1;                // The robots tick.
    }
    m.last_xy = std::array<double, 2>{here.x_m, here.y_m};
    const RouteProgress progress =
        ProgressAlong(m, here, options_.default_speed_mps);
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
      AttemptFailed(m, "no progress along the route for 60 s");
      continue;
    }
    if (progress.changed &&
        now - m.last_progress_at > std::chrono::seconds(1)) {
      m.eta_s = progress.eta_s;
      Show(m);
    }
  }
}

void MissionControl::OnPlanningMap(
    std::shared_ptr<const mapping::PlanningMap> map) {
  planning_map_ = std::move(map);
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
      const std::string robot = id;
      const uint64_t generation = m.generation;
      const std::vector<Point2D> path = m.path;
      const std::size_t from = m.path_index;
      m.job_in_flight = true;
      const bool posted = planner_->Post(
          [this, robot, generation, path, from](const PlanningWorker::Map& pm) {
            const bool clear = !pm || RouteStillClear(*pm, path, from + 1);
            hooks_.post([this, robot, generation, clear] {
              auto it = missions_.find(robot);
              if (it == missions_.end() || it->second.generation != generation)
                return;
              it->second.job_in_flight = false;
              if (!clear)
                ReplanGoal(robot, "the map changed: the route is blocked");
            });
          });
      if (!posted) m.job_in_flight = false;
    }
  }
}

void MissionControl::ReplanGoal(const std::string& robot,
                                const std::string& why) {
  auto it = missions_.find(robot);
  if (it == missions_.end() || it->second.mode != MissionMode::kGoal ||
      !it->second.goal)
    return;
  Mission& m = it->second;
  const auto r = hooks_.robot(robot);
  if (!r || !r->pose) {
    return End(m, MissionState::kFailed,
               "no position for robot '" + robot + "'");
  }
  std::optional<mapping::GasAvoidance> avoid;
  if (m.avoid_gas) {
    auto rendered = hooks_.gas_avoidance(*m.avoid_gas);
    if (!rendered)
      return End(m, MissionState::kFailed, rendered.error().message);
    avoid = std::move(rendered.value());
  }
  auto planner = mapping::MakePathPlanner(m.planner);
  if (!planner) return End(m, MissionState::kFailed, planner.error().message);
  if (m.replans >= kMaxReplansPerMission) {
    return End(m, MissionState::kFailed,
               "replanned " + std::to_string(m.replans) + " times: " + why);
  }
  counters_.replans++;
  m.replans++;
  m.generation++;
  m.state = MissionState::kPlanning;
  m.message = "replanning: " + why;
  m.job_in_flight = true;
  m.job_started = clock_->SteadyNow();
  Show(m);
  const Point2D start = XyOf(*r->pose);
  const Point2D goal = *m.goal;
  const uint64_t generation = m.generation;
  std::shared_ptr<mapping::PathPlanner> p = std::move(planner.value());
  const double extra_margin_m = m.extra_margin_m;
  const bool posted =
      planner_->Post([this, robot, generation, start, goal, avoid, p,
                      extra_margin_m](const PlanningWorker::Map& map) {
        PlanAttempt a;
        try {  // The answer must go back, whatever happens here.
          if (map) {
            a = PlanFromRobot(*p, *map, start, goal, avoid ? &*avoid : nullptr,
                              extra_margin_m,
                              [this] { return planner_->stopping(); });
          }
        } catch (const std::exception& e) {
          a.outcome = MakeError("internal", e.what());
        }
        hooks_.post([this, robot, generation, a = std::move(a)] {
          auto mit = missions_.find(robot);
          if (mit == missions_.end() || mit->second.generation != generation)
            return;
          Mission& mm = mit->second;
          mm.job_in_flight = false;
          if (!a.outcome) {
            return End(mm, MissionState::kFailed,
                       "no route to the goal: " + a.outcome.error().message);
          }
          counters_.plans_made++;
          Dispatch(mm, *a.outcome);
        });
      });
  if (!posted) {
    m.job_in_flight = false;
    WaitForNextMap(m, "the planner is busy; planning again on the next map",
                   false);
  }
}

void MissionControl::ExploreStep(const std::string& robot,
                                 const std::string& why) {
  auto it = missions_.find(robot);
  if (it == missions_.end() || it->second.mode != MissionMode::kExplore) return;
  Mission& m = it->second;
  if (m.job_in_flight) {
    // Once the step under way answers, another, from where the robot is
    // then.
    m.step_again = true;
    return;
  }
  const auto r = hooks_.robot(robot);
  if (!r || !r->pose) {
    return End(m, MissionState::kFailed,
               "no position for robot '" + robot + "'");
  }
  auto planner = mapping::MakePathPlanner(m.planner);
  if (!planner) return End(m, MissionState::kFailed, planner.error().message);
  const Point2D here = XyOf(*r->pose);
  // Keeping the current goal is an option only while the robot drives to
  // it.
  const bool driving = m.state == MissionState::kDriving && m.command_id != 0;
  std::optional<Point2D> current_goal = driving ? m.goal : std::nullopt;
  const std::vector<Point2D> current_path =
      driving ? m.path : std::vector<Point2D>{};
  const std::size_t from = m.path_index;
  const std::vector<Point2D> given_up =
      GivenUpGoals(m, options_.max_attempts_per_goal);
  const std::optional<mapping::AreaBounds> bounds = m.bounds;
  const MissionOptions& opts = options_;
  const uint64_t generation = m.generation;
  m.job_in_flight = true;
  m.job_started = clock_->SteadyNow();
  CANARY_LOG(Debug) << "explore step for " << robot << ": " << why;
  std::shared_ptr<mapping::PathPlanner> p = std::move(planner.value());
  struct StepResult {
    bool have_map = false;
    int frontiers = 0;
    bool keep_current = false;
    std::optional<Point2D> goal;
    std::optional<mapping::PlanOutcome> outcome;
  };
  const double extra_margin_m = m.extra_margin_m;
  const bool posted =
      planner_->Post([this, robot, generation, here, current_goal, current_path,
                      from, given_up, bounds, &opts, p,
                      extra_margin_m](const PlanningWorker::Map& map) {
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
              const auto cancel = [this] { return planner_->stopping(); };
              for (std::size_t i = 0;
                   i < frontiers.size() &&
                   i < static_cast<std::size_t>(opts.explore_candidates);
                   ++i) {
                auto a = PlanFromRobot(*p, *map, here, frontiers[i].goal,
                                       nullptr, extra_margin_m, cancel);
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
        hooks_.post([this, robot, generation, res = std::move(res)] {
          auto mit = missions_.find(robot);
          if (mit == missions_.end() || mit->second.generation != generation)
            return;
          Mission& mm = mit->second;
          mm.job_in_flight = false;
          mm.frontiers = res.frontiers;
          if (mm.step_again) {
            mm.step_again = false;
            return ExploreStep(robot, "asked again while planning");
          }
          if (res.keep_current && mm.command_id != 0) return;  // Still going.
          if (res.outcome) {
            mm.idle_steps = 0;
            mm.goal = res.goal;
            mm.message =
                std::to_string(res.frontiers) + " frontiers; heading for (" +
                std::to_string(static_cast<int>(std::round(res.goal->x_m))) +
                ", " +
                std::to_string(static_cast<int>(std::round(res.goal->y_m))) +
                ")";
            counters_.plans_made++;
            return Dispatch(mm, *res.outcome);
          }
          // On the way to a goal: that route finishes first.
          if (mm.state == MissionState::kDriving && mm.command_id) return;
          if (res.have_map && res.frontiers == 0) {
            return End(mm, MissionState::kDone,
                       "explored: no frontier left in the area");
          }
          if (res.have_map && ++mm.idle_steps >= kMaxIdleExploreSteps) {
            return End(mm, MissionState::kDone,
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

const Mission& MissionControl::StartExplore(
    const std::string& robot, const std::optional<mapping::AreaBounds>& bounds,
    const MissionOperator& by) {
  Mission& m = Start(robot, MissionMode::kExplore, options_.planner, by);
  m.bounds = bounds;
  m.state = MissionState::kPlanning;
  m.message = "looking for frontiers";
  Show(m);
  ExploreStep(robot, "mission started");
  return missions_[robot];
}

void MissionControl::OperatorCommanded(const std::string& robot,
                                       const std::string& what) {
  auto m = missions_.find(robot);
  if (m != missions_.end() && IsUnderWay(m->second.state)) {
    End(m->second, MissionState::kStopped, "the operator sent " + what);
  }
}

void MissionControl::ExpirePlans() {
  const auto now = clock_->SteadyNow();
  std::erase_if(plans_, [&](const auto& kv) {
    return now - kv.second.created >
           std::chrono::duration<double>(options_.plan_lifetime_s);
  });
}

Result<const Mission*> MissionControl::DispatchPlan(int64_t plan_id,
                                                    const std::string& robot,
                                                    const MissionOperator& by) {
  auto pit = plans_.find(plan_id);
  if (pit == plans_.end()) {
    return MakeError(
        "unknown_plan",
        "no plan with this id (plans last " +
            std::to_string(static_cast<int>(options_.plan_lifetime_s)) +
            " s): plan again");
  }
  const StoredPlan plan = pit->second;
  if (plan.robot != robot) {
    return MakeError("plan_for_other_robot", "plan " + std::to_string(plan.id) +
                                                 " is for robot '" +
                                                 plan.robot + "'");
  }
  const auto r = hooks_.robot(robot);
  if (!r || !r->connected) {
    return MakeError("robot_not_connected",
                     "robot '" + robot + "' is not connected");
  }
  if (!r->pose ||
      Distance(XyOf(*r->pose), plan.start) > options_.max_start_drift_m) {
    return MakeError("plan_stale",
                     "the robot has moved since the plan was made: plan again");
  }
  Mission& m = Start(robot, MissionMode::kGoal, plan.planner, by);
  m.goal = plan.goal;
  m.avoid_gas = plan.avoid_gas;
  if (plan.avoid_gas)
    m.avoid_gas_cells_forbidden = plan.outcome.gas_cells_forbidden;
  Dispatch(m, plan.outcome);
  if (m.state != MissionState::kDriving) {
    return MakeError("not_dispatched", m.message);
  }
  plans_.erase(plan.id);  // Used up, once it went out.
  return &m;
}

bool MissionControl::Plan(PlanRequest request,
                          std::function<void(Result<PlanAnswer>)> done) {
  auto planner = mapping::MakePathPlanner(request.planner);
  if (!planner) {
    // The caller checks the name first; a failure here is still answered.
    hooks_.post([done, e = planner.error()] { done(Unexpected{e}); });
    return true;
  }
  std::shared_ptr<mapping::PathPlanner> p = std::move(planner.value());
  // A mission started while this plan was made wins over it.
  const auto before = missions_.find(request.robot);
  const uint64_t asked_at =
      before == missions_.end() ? 0 : before->second.generation;
  auto shared = std::make_shared<PlanRequest>(std::move(request));
  return planner_->Post([this, p, shared, done,
                         asked_at](const PlanningWorker::Map& map) {
    const PlanRequest& q = *shared;
    PlanAttempt a;
    try {  // The answer must go back, whatever happens here.
      if (map) {
        a = PlanFromRobot(*p, *map, q.start, q.goal,
                          q.avoid ? &*q.avoid : nullptr, 0,
                          [this] { return planner_->stopping(); });
      }
    } catch (const std::exception& e) {
      a.outcome = MakeError("internal", e.what());
    }
    const uint64_t version = map ? map->version : 0;
    std::vector<mapping::ObjectShape> shapes;
    if (map && a.outcome) {
      for (int s : a.outcome->shapes_used) {
        if (s >= 0 && static_cast<std::size_t>(s) < map->shapes.size()) {
          shapes.push_back(map->shapes[static_cast<std::size_t>(s)]);
        }
      }
    }
    hooks_.post([this, a = std::move(a), shapes = std::move(shapes), version,
                 shared, done, asked_at]() mutable {
      const PlanRequest& req = *shared;
      if (!a.outcome) {
        counters_.plans_failed++;
        return done(Unexpected{a.outcome.error()});
      }
      counters_.plans_made++;
      PlanAnswer answer;
      StoredPlan& plan = answer.plan;
      plan.id = next_plan_id_++;
      plan.robot = req.robot;
      plan.planner = req.planner;
      plan.start = req.start;
      plan.goal = req.goal;
      plan.outcome = std::move(a.outcome.value());
      plan.map_version = version;
      plan.created = clock_->SteadyNow();
      plan.start_moved_m = a.start_moved_m;
      plan.goal_moved_m = a.goal_moved_m;
      plan.shapes_used = std::move(shapes);
      plan.avoid_gas = req.avoid_request;
      if (!req.dispatch) {
        if (plans_.size() >= kMaxPlans) plans_.erase(plans_.begin());
        plans_.emplace(plan.id, plan);
        return done(std::move(answer));
      }
      const auto now_there = missions_.find(req.robot);
      if ((now_there == missions_.end() ? 0 : now_there->second.generation) !=
          asked_at) {
        return done(MakeError(
            "superseded", "another mission of this robot started meanwhile"));
      }
      Mission& m = Start(req.robot, MissionMode::kGoal, req.planner, req.by);
      m.goal = req.goal;
      m.avoid_gas = req.avoid_request;
      Dispatch(m, plan.outcome);
      if (m.state != MissionState::kDriving) {
        return done(MakeError("not_dispatched", m.message));
      }
      answer.mission = &m;
      done(std::move(answer));
    });
  });
}

}  // namespace canary::server
