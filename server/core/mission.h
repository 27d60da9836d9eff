// A mission as mission control keeps it: what the station has a robot
// doing (drive to a goal, or explore), the plans shown to the operator and
// waiting for a confirmation, and the bookkeeping along a route (which leg
// the robot is on, what remains, the ETA, the goals given up). Plain
// values in the site frame (metres) and on the steady clock; JSON only at
// the edges (the API and the live feed).
#ifndef CANARY_SERVER_CORE_MISSION_H_
#define CANARY_SERVER_CORE_MISSION_H_

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common/time.h"
#include "mapping/clustering/ellipse_fit.h"
#include "mapping/planning/ellipse_planner.h"
#include "mapping/planning/frontiers.h"
#include "mapping/planning/grid_planner.h"
#include "mapping/planning/path_planner.h"
#include "mapping/sensor/pose_2d.h"
#include "server/core/mission_state.h"

namespace canary::server {

using SteadyTime = std::chrono::steady_clock::time_point;

// A gas to keep out of, as the operator asked: cells whose mean (plus
// 'sigmas' standard deviations) is at or above 'above', in the gas map's
// unit. The gas map itself is rendered when the route is planned.
struct GasAvoidanceRequest {
  std::string gas;
  double above = 0;
  std::optional<double> sigmas;  // Unset: the configured default.
};

// A plan shown to the operator (POST /api/plan, a goal without confirm),
// waiting for a confirmation.
struct StoredPlan {
  int64_t id = 0;
  std::string robot, planner;
  mapping::Point2D start, goal;  // As asked (before snapping to free space).
  mapping::PlanOutcome outcome;
  uint64_t map_version = 0;
  SteadyTime created;
  // How far the start and goal moved to the nearest cells the robot may
  // stand on, and the planning map's shapes the route passes.
  double start_moved_m = 0, goal_moved_m = 0;
  std::vector<mapping::ObjectShape> shapes_used;
  std::optional<GasAvoidanceRequest> avoid_gas;
};

// What the station has a robot doing.
struct Mission {
  std::string robot;
  MissionMode mode = MissionMode::kNone;
  MissionState state = MissionState::kIdle;
  bool bump_counted = false;  // Told the gas sensors it set off.
  std::string message;
  std::string planner;
  std::optional<mapping::Point2D> goal;
  std::vector<mapping::Point2D> path;
  double length_m = 0, remaining_m = 0, progress_pct = 0;
  std::optional<double> eta_s;
  std::size_t path_index = 0;  // The leg the robot is on.
  int64_t command_id = 0;
  int replans = 0, goals_reached = 0, attempts = 0;
  std::optional<int> frontiers;  // Explore: left at the last step.
  // Explore: goals tried, and how often each failed.
  std::vector<std::pair<mapping::Point2D, int>> failed_goals;
  std::optional<mapping::AreaBounds> bounds;
  std::optional<GasAvoidanceRequest> avoid_gas;
  // Cells the confirmed plan's route kept out of (a mission dispatched
  // from a plan shows it, as the plan did).
  std::optional<int64_t> avoid_gas_cells_forbidden;
  std::string started_by;
  Time started{}, updated{};
  // Bumped by every new mission, stop or replan: a planning job's answer
  // for an older generation is dropped.
  uint64_t generation = 0;
  bool job_in_flight = false;
  bool step_again = false;    // Explore: asked for a step while one ran.
  double extra_margin_m = 0;  // Asked for after refused routes.
  SteadyTime waiting_since{};
  bool waiting_unreachable = false;  // Explore: frontiers out of reach.
  SteadyTime job_started{};
  // Watchdogs while driving.
  double best_remaining_m = 0;
  SteadyTime progress_at{};
  std::optional<SteadyTime> disconnected_since;
  int idle_steps = 0;  // Explore steps in a row that reached nothing.
  uint64_t planned_on_version = 0;
  // For the ETA: distance driven and time spent driving.
  double driven_m = 0;
  double driving_s = 0;
  std::optional<std::array<double, 2>> last_xy;
  SteadyTime last_progress_at{};
};

// Explore: goals within this of a failed one are that goal.
inline constexpr double kFailedGoalRadiusM = 1.0;
// At most this many failed goals are remembered per mission.
inline constexpr std::size_t kMaxFailedGoals = 1024;

// A route to 'goal' failed once more: its count rises (every remembered
// goal within kFailedGoalRadiusM of it), or it is remembered with 1.
void CountFailedGoal(Mission& m, const mapping::Point2D& goal);
// 'goal' is given up: every remembered goal near it counts at least
// 'max_attempts', or it is remembered with that count.
void GiveUpGoal(Mission& m, const mapping::Point2D& goal, int max_attempts);
// Remembered with 'count' as it is (a goal reached: the laser cannot see
// into it from there, so it is not tried again).
void RememberGoal(Mission& m, const mapping::Point2D& goal, int count);
// The goals tried at least 'max_attempts' times.
std::vector<mapping::Point2D> GivenUpGoals(const Mission& m, int max_attempts);

// The speed an ETA is reckoned at: the robot's own average once it has
// driven for more than 5 s at more than 5 cm/s, else 'default_speed_mps'.
double EtaSpeedMps(const Mission& m, double default_speed_mps);

// Where the robot is along its route, from its position 'here'.
struct RouteProgress {
  std::size_t leg = 0;  // The nearest of the current leg and the next two.
  double remaining_m = 0;
  double progress_pct = 0;  // Of the route's length, 0..100.
  double eta_s = 0;
  // Whether what the dashboards show moved enough to be sent again (1 %
  // of the route, or 2 s of ETA).
  bool changed = false;
};
// O(1): three legs are looked at. Needs a route (m.path not empty).
RouteProgress ProgressAlong(const Mission& m, const mapping::Point2D& here,
                            double default_speed_mps);

// A route planned from where the robot stood, while it drove on (a replan
// while it drives). From 'here', straight to the route's third point or
// else its second (it may have passed that too), if that leg is clear on
// 'raster' with 'grid''s room; otherwise the route as planned (a first leg
// from here straight to the next waypoint could cut a corner the plan went
// round). Unchanged when 'here' is within kMovedSincePlannedM of its start.
inline constexpr double kMovedSincePlannedM = 0.1;
std::vector<mapping::Point2D> RouteFromHere(
    std::vector<mapping::Point2D> route, const mapping::Point2D& here,
    const mapping::ClearanceRaster& raster,
    const mapping::GridPlannerOptions& grid);

// The route's points in the robot's odometry frame, to the millimetre, by
// 'odometry_from_site' (the robot's odometry pose composed with the inverse
// of its site pose, both now): the robot knows nothing of the station's
// map, and its odometry drifts from it by the SLAM correction (a degree of
// yaw is 0.5 m at 30 m). Without it, the site frame's points as they are.
std::vector<std::array<double, 2>> RouteInOdometryFrame(
    const std::vector<mapping::Point2D>& route,
    const std::optional<mapping::Pose2D>& odometry_from_site);

// Geometry of routes, in metres.
double Distance(const mapping::Point2D& a, const mapping::Point2D& b);
// Length from point 'from' to the end.
double PathLength(const std::vector<mapping::Point2D>& path, std::size_t from);
// Distance from 'p' to segment a-b; 't_out' (may be null): where along it.
double DistanceToSegment(const mapping::Point2D& p, const mapping::Point2D& a,
                         const mapping::Point2D& b, double* t_out);

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_MISSION_H_
