// The mission layer of SimulatedRobot: motion commands and their states,
// return home, the battery and the link quality.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "sim/geometry.h"
#include "sim/robot_model.h"
#include "sim/scenario.h"

namespace canary::sim {
namespace {

constexpr double kDtS = 0.05;

Point2 Where(const SimulatedRobot& robot) {
  return {robot.true_pose().x_m, robot.true_pose().y_m};
}

// A robot in the mine that waits for commands.
SimulatedRobot IdleRobot(Scenario scenario = MineScenario()) {
  RobotOptions options;
  options.drive_route_at_start = false;
  return SimulatedRobot(std::move(scenario), options);
}

// A mine whose robot starts in the west crosscut at the middle entry.
Scenario MineFromCrosscut() {
  Scenario s = MineScenario();
  s.start_pose = mapping::Pose2D{.x_m = 2.5, .y_m = 15.5, .yaw_rad = 0};
  return s;
}

// Collects every command event while stepping.
class Driver {
 public:
  explicit Driver(SimulatedRobot* robot) : robot_(robot) {}

  // Steps until `id` reaches a final state (done, failed, cancelled) or
  // `limit_s` of simulated time has passed; returns that final state.
  std::optional<CommandState> RunUntilFinal(const std::string& id,
                                            double limit_s) {
    const double end_s = robot_->elapsed_s() + limit_s;
    while (robot_->elapsed_s() < end_s) {
      if (std::optional<CommandState> s = Final(id)) return s;
      Step();
    }
    return Final(id);
  }

  void Run(double duration_s) {
    const double end_s = robot_->elapsed_s() + duration_s;
    while (robot_->elapsed_s() < end_s - 1e-9) Step();
  }

  void Step() {
    robot_->Step(kDtS);
    Collect();
  }

  void Collect() {
    for (CommandEvent& e : robot_->TakeCommandEvents()) {
      events_.push_back(std::move(e));
    }
  }

  // States of `id`, in order.
  std::vector<CommandState> StatesOf(const std::string& id) {
    Collect();
    std::vector<CommandState> out;
    for (const CommandEvent& e : events_) {
      if (e.command_id == id) out.push_back(e.state);
    }
    return out;
  }

  // The progress_pct of `id`'s running events, in order.
  std::vector<double> ProgressOf(const std::string& id) {
    Collect();
    std::vector<double> out;
    for (const CommandEvent& e : events_) {
      if (e.command_id == id && e.progress_pct) out.push_back(*e.progress_pct);
    }
    return out;
  }

  std::string LastMessageOf(const std::string& id) {
    Collect();
    std::string message;
    for (const CommandEvent& e : events_) {
      if (e.command_id == id) message = e.message;
    }
    return message;
  }

 private:
  std::optional<CommandState> Final(const std::string& id) {
    Collect();
    for (const CommandEvent& e : events_) {
      if (e.command_id == id &&
          (e.state == CommandState::kDone || e.state == CommandState::kFailed ||
           e.state == CommandState::kCancelled)) {
        return e.state;
      }
    }
    return std::nullopt;
  }

  SimulatedRobot* robot_;
  std::vector<CommandEvent> events_;
};

using States = std::vector<CommandState>;
constexpr CommandState kAccepted = CommandState::kAccepted;
constexpr CommandState kRejected = CommandState::kRejected;
constexpr CommandState kRunning = CommandState::kRunning;
constexpr CommandState kDone = CommandState::kDone;
constexpr CommandState kFailed = CommandState::kFailed;
constexpr CommandState kCancelled = CommandState::kCancelled;

TEST(RobotCommandsTest, WithoutCommandsTheRouteRunsAsAutonomousThenIdle) {
  SimulatedRobot robot(MineScenario());
  EXPECT_EQ(robot.motion_state(), MotionState::kFollowingRoute);
  EXPECT_EQ(robot.StatusMode(), "autonomous");
  EXPECT_TRUE(robot.current_command_id().empty());
  while (!robot.route_done() && robot.elapsed_s() < 600) robot.Step(kDtS);
  EXPECT_TRUE(robot.route_done());
  EXPECT_EQ(robot.motion_state(), MotionState::kIdle);
  EXPECT_EQ(robot.StatusMode(), "idle");
  EXPECT_TRUE(robot.TakeCommandEvents().empty());  // No command, no state.

  SimulatedRobot waiting = IdleRobot();
  for (int i = 0; i < 100; ++i) waiting.Step(kDtS);
  EXPECT_EQ(waiting.motion_state(), MotionState::kIdle);
  EXPECT_EQ(waiting.distance_travelled_m(), 0);
}

TEST(RobotCommandsTest, GoToPoseInLineOfSightIsDone) {
  SimulatedRobot robot = IdleRobot();  // At (-10, 15.5) in the yard.
  Driver driver(&robot);
  const CommandResult r = robot.GoToPose("g1", {2.5, 15.5});
  EXPECT_TRUE(r.accepted) << r.message;
  EXPECT_EQ(robot.motion_state(), MotionState::kGoingToPose);
  EXPECT_EQ(robot.current_command_id(), "g1");
  EXPECT_EQ(driver.StatesOf("g1"), (States{kAccepted, kRunning}));
  // 12.5 m through the portal at 0.5 m/s: 25 s plus braking.
  EXPECT_EQ(driver.RunUntilFinal("g1", 35), kDone);
  EXPECT_LT(robot.elapsed_s(), 30);
  EXPECT_LT(Distance(Where(robot), {2.5, 15.5}), 0.3);
  EXPECT_EQ(driver.StatesOf("g1"), (States{kAccepted, kRunning, kDone}));
  EXPECT_EQ(robot.motion_state(), MotionState::kIdle);
  EXPECT_TRUE(robot.current_command_id().empty());
  EXPECT_EQ(robot.CommandStateOf("g1"), kDone);

  // With a yaw: south down the west crosscut, then face east.
  ASSERT_TRUE(robot.GoToPose("g2", {2.5, 8.0}, 0.0).accepted);
  EXPECT_EQ(driver.RunUntilFinal("g2", 30), kDone);
  EXPECT_LT(Distance(Where(robot), {2.5, 8.0}), 0.3);
  EXPECT_LT(std::abs(robot.true_pose().yaw_rad), 0.06);
  EXPECT_EQ(robot.collision_steps(), 0);
  // It stays there.
  const Point2 at = Where(robot);
  driver.Run(5);
  EXPECT_LT(Distance(Where(robot), at), 0.05);
}

TEST(RobotCommandsTest, GoToPoseRejectsTargetsItCannotReachStraight) {
  SimulatedRobot robot = IdleRobot(MineFromCrosscut());
  Driver driver(&robot);
  // Through the south-west pillar (5..13, 5..13).
  CommandResult r = robot.GoToPose("p1", {15.5, 2.5});
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.message.find("no line-of-sight path"), std::string::npos)
      << r.message;
  EXPECT_NE(r.message.find("planner"), std::string::npos) << r.message;
  EXPECT_EQ(driver.StatesOf("p1"), (States{kRejected}));
  EXPECT_EQ(driver.LastMessageOf("p1"), r.message);

  r = robot.GoToPose("p2", {9, 9});
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.message.find("inside an obstacle"), std::string::npos)
      << r.message;
  r = robot.GoToPose("p3", {100, 15.5});
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.message.find("outside the map"), std::string::npos) << r.message;
  r = robot.GoToPose("p4", {2.5, 30.9});  // 0.1 m from the north rib.
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.message.find("from a wall"), std::string::npos) << r.message;
  r = robot.GoToPose("p5", {std::nan(""), 15.5});
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.message.find("finite"), std::string::npos) << r.message;
  r = robot.GoToPose("p6", {2.5, 10}, std::numeric_limits<double>::infinity());
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.message.find("yaw"), std::string::npos) << r.message;
  EXPECT_FALSE(robot.GoToPose("", {2.5, 10}).accepted);

  // Nothing moved.
  EXPECT_EQ(robot.motion_state(), MotionState::kIdle);
  driver.Run(2);
  EXPECT_EQ(robot.distance_travelled_m(), 0);
  // Through the middle entry is fine.
  EXPECT_TRUE(robot.GoToPose("p7", {28.5, 15.5}).accepted);
}

TEST(RobotCommandsTest, StopHaltsQuicklyAndCancelsTheRunningCommand) {
  SimulatedRobot robot = IdleRobot();
  Driver driver(&robot);
  ASSERT_TRUE(robot.GoToPose("go", {2.5, 15.5}).accepted);
  driver.Run(10);
  ASSERT_GT(robot.linear_velocity_mps(), 0.45);  // Cruising.
  const Point2 at_stop = Where(robot);
  const double t_stop = robot.elapsed_s();
  EXPECT_TRUE(robot.Stop("halt").accepted);
  EXPECT_EQ(robot.StatusMode(), "stopped");
  EXPECT_EQ(driver.StatesOf("go"), (States{kAccepted, kRunning, kCancelled}));
  EXPECT_NE(driver.LastMessageOf("go").find("halt"), std::string::npos);
  EXPECT_EQ(driver.RunUntilFinal("halt", 2), kDone);
  // 0.5 m/s at 0.5 m/s^2: 1 s, 0.25 m.
  EXPECT_LE(robot.elapsed_s() - t_stop, 1.1);
  EXPECT_EQ(robot.linear_velocity_mps(), 0);
  EXPECT_LT(Distance(Where(robot), at_stop), 0.3);
  EXPECT_EQ(driver.StatesOf("halt"), (States{kAccepted, kRunning, kDone}));
  // Holds position.
  const Point2 held = Where(robot);
  driver.Run(10);
  EXPECT_EQ(Distance(Where(robot), held), 0);
  EXPECT_EQ(robot.motion_state(), MotionState::kStopped);
  EXPECT_EQ(robot.StatusMode(), "stopped");
}

TEST(RobotCommandsTest, ANewCommandCancelsTheOldOneARejectedOneDoesNot) {
  SimulatedRobot robot = IdleRobot();
  Driver driver(&robot);
  ASSERT_TRUE(robot.GoToPose("a", {-3, 15.5}).accepted);
  driver.Run(3);
  // Rejected: "a" keeps running.
  EXPECT_FALSE(robot.GoToPose("bad", {9, 9}).accepted);
  EXPECT_EQ(robot.current_command_id(), "a");
  EXPECT_EQ(driver.StatesOf("a"), (States{kAccepted, kRunning}));
  // Accepted: "a" is cancelled.
  ASSERT_TRUE(robot.GoToPose("b", {-10, 12}).accepted);
  EXPECT_EQ(driver.StatesOf("a"), (States{kAccepted, kRunning, kCancelled}));
  EXPECT_NE(driver.LastMessageOf("a").find("superseded by command b"),
            std::string::npos);
  EXPECT_EQ(robot.current_command_id(), "b");
  EXPECT_EQ(driver.RunUntilFinal("b", 30), kDone);
  EXPECT_LT(Distance(Where(robot), {-10, 12}), 0.3);
  EXPECT_EQ(driver.StatesOf("a").back(), kCancelled);  // Not done later.
}

TEST(RobotCommandsTest, AResentCommandIdIsAnsweredWithItsState) {
  SimulatedRobot robot = IdleRobot();
  Driver driver(&robot);
  ASSERT_TRUE(robot.GoToPose("17", {-3, 15.5}).accepted);
  driver.Run(1);
  // Resent (after a reconnect): not executed again, whatever it says.
  const CommandResult again = robot.GoToPose("17", {-10, 20});
  EXPECT_TRUE(again.accepted);
  EXPECT_EQ(driver.StatesOf("17"), (States{kAccepted, kRunning, kRunning}));
  ASSERT_EQ(robot.active_path().size(), 1u);
  EXPECT_EQ(robot.active_path()[0].x_m, -3);
  EXPECT_EQ(driver.RunUntilFinal("17", 20), kDone);
  EXPECT_TRUE(robot.Stop("17").accepted);  // Even as another command.
  EXPECT_EQ(driver.StatesOf("17").back(), kDone);
  EXPECT_EQ(robot.motion_state(), MotionState::kIdle);

  EXPECT_FALSE(robot.FollowPath("18", {}).accepted);
  const CommandResult rejected_again = robot.GoToPose("18", {-3, 12});
  EXPECT_FALSE(rejected_again.accepted);
  EXPECT_EQ(rejected_again.message, "empty path");
  EXPECT_EQ(driver.StatesOf("18"), (States{kRejected, kRejected}));
  EXPECT_EQ(robot.CommandStateOf("18"), kRejected);
  EXPECT_EQ(robot.CommandStateOf("19"), std::nullopt);
}

TEST(RobotCommandsTest, FollowPathDrivesThroughThePointsInOrder) {
  SimulatedRobot robot = IdleRobot();
  Driver driver(&robot);
  const std::vector<Point2> path = {
      {-3, 15.5}, {2.5, 15.5}, {2.5, 28.5}, {15.5, 28.5}};
  ASSERT_TRUE(robot.FollowPath("f", path).accepted);
  EXPECT_EQ(robot.motion_state(), MotionState::kFollowingPath);
  EXPECT_EQ(robot.StatusMode(), "autonomous");
  std::vector<double> closest(path.size(), kNoHit);
  std::size_t reached = 0;  // Points visited in order.
  while (!driver.StatesOf("f").empty() &&
         driver.StatesOf("f").back() == kRunning && robot.elapsed_s() < 90) {
    driver.Step();
    for (std::size_t i = 0; i < path.size(); ++i) {
      closest[i] = std::min(closest[i], Distance(Where(robot), path[i]));
    }
    if (reached < path.size() && Distance(Where(robot), path[reached]) < 0.3) {
      ++reached;
    }
  }
  EXPECT_EQ(driver.StatesOf("f").back(), kDone);
  EXPECT_EQ(reached, path.size());
  for (double d : closest) EXPECT_LT(d, 0.3);
  // 7 + 5.5 + 13 + 13 = 38.5 m: 77 s at full speed, plus two corners.
  EXPECT_LT(robot.elapsed_s(), 90);
  EXPECT_EQ(robot.collision_steps(), 0);
}

// Pure pursuit keeps to the path (a planner's clearance is on the path,
// not beside it) and reports how far along it is.
TEST(RobotCommandsTest, FollowPathTracksTheLegsAndReportsProgress) {
  SimulatedRobot robot = IdleRobot();
  Driver driver(&robot);
  const Point2 origin = Where(robot);
  // Into the mine and round the first pillar's corner (x 5, y 13).
  const std::vector<Point2> path = {
      {-1, 15.5}, {3.5, 15.5}, {3.5, 3.0}, {15.5, 3.0}};
  ASSERT_TRUE(robot.FollowPath("pp", path).accepted);
  double worst = 0;
  while (!driver.StatesOf("pp").empty() &&
         driver.StatesOf("pp").back() == kRunning && robot.elapsed_s() < 120) {
    driver.Step();
    // Distance from the polyline origin, path[0], ..., path[3].
    double d = kNoHit;
    Point2 a = origin;
    for (const Point2& b : path) {
      const double dx = b.x_m - a.x_m, dy = b.y_m - a.y_m;
      const Point2 p = Where(robot);
      const double t = std::clamp(
          ((p.x_m - a.x_m) * dx + (p.y_m - a.y_m) * dy) / (dx * dx + dy * dy),
          0.0, 1.0);
      d = std::min(d,
                   std::hypot(p.x_m - a.x_m - t * dx, p.y_m - a.y_m - t * dy));
      a = b;
    }
    worst = std::max(worst, d);
  }
  EXPECT_EQ(driver.StatesOf("pp").back(), kDone);
  EXPECT_LT(Distance(Where(robot), path.back()), 0.3);
  // Corners cut by centimetres, not by the 0.75 m lookahead at full
  // speed: well inside the 0.2 m between the legs' 0.5 m clearance and the
  // bumper's 0.3 m (and the station planner's 0.25 m margin).
  EXPECT_LT(worst, 0.2);
  EXPECT_EQ(robot.collision_steps(), 0);
  const std::vector<double> progress = driver.ProgressOf("pp");
  ASSERT_GE(progress.size(), 8u);
  for (std::size_t i = 1; i < progress.size(); ++i) {
    EXPECT_GT(progress[i], progress[i - 1]);
  }
  EXPECT_GE(progress.front(), 10);
  EXPECT_LE(progress.back(), 100);
}

TEST(RobotCommandsTest, FollowPathRejectsBadPaths) {
  SimulatedRobot robot = IdleRobot();
  CommandResult r = robot.FollowPath("e", {});
  EXPECT_FALSE(r.accepted);
  EXPECT_EQ(r.message, "empty path");
  // A point in the west rib.
  r = robot.FollowPath("w", {{-3, 15.5}, {0, 25}});
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.message.find("path[1]"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("from a wall"), std::string::npos) << r.message;
  // Each point fine, the last leg through the rib.
  r = robot.FollowPath("l", {{-3, 15.5}, {-3, 23}, {2.5, 23}});
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.message.find("from path[1] to path[2]"), std::string::npos)
      << r.message;
  // The first leg from the robot, through the mantrip (-12..-7, 19.5..21.5).
  r = robot.FollowPath("m", {{-9.5, 24}});
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.message.find("robot's position"), std::string::npos) << r.message;
  r = robot.FollowPath("n", {{-3, 15.5}, {std::nan(""), 1}});
  EXPECT_FALSE(r.accepted);
  r = robot.FollowPath("big", std::vector<Point2>(1001, Point2{-3, 15.5}));
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.message.find("1001"), std::string::npos) << r.message;
  EXPECT_EQ(robot.motion_state(), MotionState::kIdle);
  EXPECT_TRUE(
      robot.FollowPath("ok", std::vector<Point2>(1000, Point2{-3, 15.5}))
          .accepted);
}

// Drives the route for `out_s`, then returns home; returns the distance
// from the start pose when done (or a large number).
struct ReturnTrip {
  double error_m = kNoHit;
  double yaw_error_rad = kNoHit;
  double time_s = 0;
  double driven_out_m = 0;
  double driven_back_m = 0;
  int collision_steps = -1;
  int inside_obstacle_steps = 0;
};

ReturnTrip DriveOutAndReturn(double out_s) {
  const Scenario mine = MineScenario();
  SimulatedRobot robot(mine);
  Driver driver(&robot);
  driver.Run(out_s);
  ReturnTrip trip;
  trip.driven_out_m = robot.distance_travelled_m();
  const double t0 = robot.elapsed_s();
  if (!robot.ReturnHome("home").accepted) return trip;
  EXPECT_EQ(robot.StatusMode(), "returning");
  std::optional<CommandState> final;
  while (!(final = driver.RunUntilFinal("home", kDtS)) &&
         robot.elapsed_s() - t0 < 600) {
    if (InsideObstacle(mine, Where(robot))) ++trip.inside_obstacle_steps;
  }
  if (final != kDone) return trip;
  trip.time_s = robot.elapsed_s() - t0;
  trip.driven_back_m = robot.distance_travelled_m() - trip.driven_out_m;
  trip.error_m =
      Distance(Where(robot), {mine.start_pose.x_m, mine.start_pose.y_m});
  trip.yaw_error_rad = std::abs(mapping::NormalizeAngle(
      robot.true_pose().yaw_rad - mine.start_pose.yaw_rad));
  trip.collision_steps = robot.collision_steps();
  return trip;
}

TEST(RobotCommandsTest, ReturnHomeRetracesTheTrailToTheStart) {
  // Out for 60 s (in the west crosscut), 150 s (north entry), 200 s (past
  // the CH4 feeder), 280 s (the H2S crosscut, deepest in the loop).
  for (double out_s : {60.0, 150.0, 200.0, 280.0}) {
    const ReturnTrip trip = DriveOutAndReturn(out_s);
    SCOPED_TRACE("out " + std::to_string(out_s) + " s");
    EXPECT_LT(trip.error_m, 0.5);
    EXPECT_LT(trip.yaw_error_rad, 0.06);
    EXPECT_EQ(trip.collision_steps, 0);
    EXPECT_EQ(trip.inside_obstacle_steps, 0);
    // The short cuts make the way back no longer than the way out.
    EXPECT_LT(trip.driven_back_m, trip.driven_out_m + 1.0);
    EXPECT_LT(trip.time_s, out_s + 30);
  }
}

TEST(RobotCommandsTest, BreadcrumbsAreThinnedAndReturnHomeCutsCorners) {
  SimulatedRobot robot(MineScenario());
  for (int i = 0; i < 280 / kDtS; ++i) robot.Step(kDtS);
  // 135 m driven: 270 raw crumbs, but straight runs collapse.
  EXPECT_GT(robot.distance_travelled_m(), 120);
  EXPECT_LT(robot.breadcrumbs().size(), 60u);
  EXPECT_GE(robot.breadcrumbs().size(), 6u);  // At least one per corner.
  ASSERT_TRUE(robot.ReturnHome("h").accepted);
  const std::vector<Point2>& path = robot.active_path();
  EXPECT_LT(path.size(), robot.breadcrumbs().size());
  const Point2 start{robot.scenario().start_pose.x_m,
                     robot.scenario().start_pose.y_m};
  EXPECT_EQ(Distance(path.back(), start), 0);
  // Every leg keeps the path clearance.
  for (std::size_t i = 0; i + 1 < path.size(); ++i) {
    EXPECT_GE(SegmentClearance(robot.wall_segments(), {path[i], path[i + 1]}),
              0.5)
        << i;
  }
}

TEST(RobotCommandsTest, ReturnHomeFromHomeIsDoneAtOnce) {
  SimulatedRobot robot = IdleRobot();
  Driver driver(&robot);
  ASSERT_TRUE(robot.ReturnHome("h").accepted);
  EXPECT_EQ(driver.RunUntilFinal("h", 1), kDone);
  EXPECT_EQ(robot.distance_travelled_m(), 0);
}

TEST(RobotCommandsTest, ExploreResumesTheRouteWhereItWasStopped) {
  SimulatedRobot robot(MineScenario());
  Driver driver(&robot);
  driver.Run(100);
  const std::size_t waypoint = robot.next_waypoint();
  ASSERT_GT(waypoint, 2u);
  ASSERT_TRUE(robot.Stop("s").accepted);
  driver.Run(5);
  ASSERT_TRUE(robot.Explore("x").accepted);
  EXPECT_EQ(robot.next_waypoint(), waypoint);
  EXPECT_EQ(robot.motion_state(), MotionState::kFollowingRoute);
  EXPECT_EQ(robot.StatusMode(), "autonomous");
  EXPECT_EQ(driver.RunUntilFinal("x", 400), kDone);
  EXPECT_TRUE(robot.route_done());
  EXPECT_LT(Distance(Where(robot), robot.scenario().route.back()), 0.3);
  EXPECT_EQ(robot.collision_steps(), 0);
  // Explore again: the route starts over from its first waypoint.
  ASSERT_TRUE(robot.Explore("x2").accepted);
  EXPECT_EQ(robot.next_waypoint(), 0u);
  EXPECT_FALSE(robot.route_done());
}

TEST(RobotCommandsTest, ExploreStartsAtTheNearestWaypointInLineOfSight) {
  // In the middle entry east of the second pillar column, heading for
  // nothing: route waypoint 7 (15.5, 15.5) is 3.5 m west and in sight;
  // (28.5, 15.5), waypoint 6, is 9.5 m east.
  Scenario s = MineScenario();
  s.start_pose = mapping::Pose2D{.x_m = 19, .y_m = 15.5, .yaw_rad = 0};
  RobotOptions options;
  options.drive_route_at_start = false;
  SimulatedRobot robot(s, options);
  Driver driver(&robot);
  ASSERT_TRUE(robot.Explore("x").accepted);
  EXPECT_EQ(robot.next_waypoint(), 7u);
  EXPECT_EQ(driver.RunUntilFinal("x", 300), kDone);
  EXPECT_TRUE(robot.route_done());

  Scenario no_route = MineScenario();
  no_route.route.clear();
  SimulatedRobot lost(no_route);
  EXPECT_FALSE(lost.Explore("x").accepted);
}

TEST(RobotCommandsTest, ACommandBlockedByTheBumperFails) {
  // A robot whose bumper (1 m) is wider than the path clearance (0.5 m):
  // the target 0.5 m from the north wall is accepted but unreachable.
  Scenario room;
  room.walls = {{{0, 0}, {10, 0}, {10, 6}, {0, 6}, {0, 0}}};
  room.background = {{"O2", "%vol", 20.9}};
  room.bounds = Rect{0, 0, 10, 6};
  room.start_pose =
      mapping::Pose2D{.x_m = 3, .y_m = 2, .yaw_rad = std::numbers::pi / 2};
  RobotOptions options;
  options.drive.collision_radius_m = 1.0;
  SimulatedRobot robot(room, options);
  Driver driver(&robot);
  ASSERT_TRUE(robot.GoToPose("g", {3, 5.5}).accepted);
  EXPECT_EQ(driver.RunUntilFinal("g", 30), kFailed);
  EXPECT_NE(driver.LastMessageOf("g").find("blocked by the bumper"),
            std::string::npos)
      << driver.LastMessageOf("g");
  EXPECT_GT(robot.collision_steps(), 0);
  // 3 m at 0.5 m/s to the bump, then 5 s blocked.
  EXPECT_GT(robot.elapsed_s(), 5 + 3 / 0.5);
  EXPECT_LT(robot.elapsed_s(), 5 + 3 / 0.5 + 3);
  EXPECT_EQ(robot.motion_state(), MotionState::kIdle);
  const int bumps = robot.collision_steps();
  driver.Run(5);
  EXPECT_EQ(robot.collision_steps(), bumps);  // Gave up pushing.
}

TEST(RobotCommandsTest, SameCommandsSameTrajectory) {
  auto run = [](std::uint64_t seed) {
    RobotOptions options;
    options.seed = seed;
    SimulatedRobot robot(MineScenario(), options);
    for (int i = 0; i < 1200; ++i) {
      if (i == 400) robot.Stop("s");
      if (i == 500) robot.ReturnHome("h");
      robot.Step(kDtS);
    }
    return std::vector<double>{robot.true_pose().x_m, robot.true_pose().y_m,
                               robot.odometry_pose().x_m, robot.battery_pct()};
  };
  EXPECT_EQ(run(3), run(3));
}

TEST(RobotBatteryTest, DrainsMonotonicallyAndFasterWhenDriving) {
  SimulatedRobot driving(MineScenario());
  SimulatedRobot standing = IdleRobot();
  EXPECT_EQ(driving.battery_pct(), 100);
  EXPECT_NEAR(driving.battery_voltage_v(), 12.8, 1e-12);
  double last = 100;
  for (int i = 0; i < 120 / kDtS; ++i) {
    driving.Step(kDtS);
    standing.Step(kDtS);
    EXPECT_LT(driving.battery_pct(), last);
    last = driving.battery_pct();
  }
  const double idle_drain_pct = 100 - standing.battery_pct();
  const double driving_drain_pct = 100 - driving.battery_pct();
  // Idle: 36 W for 120 s of 259.2 Wh.
  EXPECT_NEAR(idle_drain_pct, 100 * 36.0 * 120 / (259.2 * 3600), 1e-9);
  EXPECT_GT(driving_drain_pct, 2 * idle_drain_pct);
  // Driving full speed (100 J/m at 0.5 m/s) plus idle: 3 h on a charge.
  const double full_speed_w = 36 + 100 * 0.5;
  EXPECT_NEAR(259.2 / full_speed_w, 3.0, 0.05);
  EXPECT_LT(driving.battery_voltage_v(), 12.8);
  EXPECT_GT(driving.battery_voltage_v(), 11.6);
}

TEST(RobotBatteryTest, AFlatBatteryHaltsTheRobot) {
  RobotOptions options;
  options.battery.start_pct = 0.05;  // 467 J: about 5 s of driving.
  SimulatedRobot robot(MineScenario(), options);
  Driver driver(&robot);
  ASSERT_TRUE(robot.GoToPose("g", {2.5, 15.5}).accepted);
  EXPECT_EQ(driver.RunUntilFinal("g", 30), kFailed);
  EXPECT_EQ(driver.LastMessageOf("g"), "battery flat");
  driver.Run(10);
  EXPECT_EQ(robot.battery_pct(), 0);
  EXPECT_EQ(robot.linear_velocity_mps(), 0);
  EXPECT_LT(robot.distance_travelled_m(), 5);
  EXPECT_NEAR(robot.battery_voltage_v(), 11.6, 1e-12);
  EXPECT_FALSE(robot.GoToPose("g2", {-3, 15.5}).accepted);
  EXPECT_FALSE(robot.ReturnHome("h").accepted);
  EXPECT_TRUE(robot.Stop("s").accepted);
}

TEST(RobotLinkQualityTest, FullInTheYardFallingWithDistanceAndWalls) {
  const Scenario mine = MineScenario();
  const std::vector<Segment> walls = WallSegments(mine);
  auto q = [&](Point2 p) { return LinkQualityPct(mine, walls, p); };
  EXPECT_EQ(q({-10, 15.5}), 100);  // Yard.
  EXPECT_EQ(q({-14, 37}), 100);
  // Along the middle entry, in sight of the portal: 1 % per metre.
  EXPECT_NEAR(q({2.5, 15.5}), 97.5, 1e-9);
  EXPECT_NEAR(q({15.5, 15.5}), 84.5, 1e-9);
  EXPECT_NEAR(q({28.5, 15.5}), 71.5, 1e-9);
  // As far as (15.5, 15.5) but behind the south-west pillar: two faces.
  EXPECT_NEAR(q({9, 2.5}), 100 - std::hypot(9, 13) - 20, 1e-9);
  EXPECT_LT(q({9, 2.5}), q({15.5, 15.5}) - 15);
  // The far end, behind three pillars.
  EXPECT_EQ(q({42, 28.5}), 0);
  EXPECT_EQ(q({42, 2.5}), 0);

  SimulatedRobot robot(mine);
  EXPECT_EQ(robot.link_quality_pct(), 100);
  double lowest = 100;
  while (!robot.route_done() && robot.elapsed_s() < 600) {
    robot.Step(kDtS);
    const double pct = robot.link_quality_pct();
    EXPECT_GE(pct, 0);
    EXPECT_LE(pct, 100);
    lowest = std::min(lowest, pct);
    if (UnderSky(mine, Where(robot))) {
      EXPECT_EQ(pct, 100);
    }
  }
  EXPECT_LT(lowest, 10);
  EXPECT_EQ(robot.link_quality_pct(), 100);  // Back in the yard.
}

TEST(RobotCommandsTest, StateNames) {
  EXPECT_EQ(CommandStateName(kAccepted), "accepted");
  EXPECT_EQ(CommandStateName(kRejected), "rejected");
  EXPECT_EQ(CommandStateName(kRunning), "running");
  EXPECT_EQ(CommandStateName(kDone), "done");
  EXPECT_EQ(CommandStateName(kFailed), "failed");
  EXPECT_EQ(CommandStateName(kCancelled), "cancelled");
  EXPECT_EQ(MotionStateName(MotionState::kReturningHome), "returning_home");
  EXPECT_EQ(MotionStateName(MotionState::kIdle), "idle");
}

}  // namespace
}  // namespace canary::sim
