#include "sim/mission_recorder.h"

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>
#include <variant>

#include "mapping/evaluation/relation_metric.h"
#include "mapping/sensor/carmen_log.h"
#include "sim/scenario.h"

namespace canary::sim {
namespace {

struct Recording {
  std::string log, truth, local, loops;
  RecordStats stats;
};

Recording Record(const Scenario& scenario, uint64_t seed) {
  RobotOptions options;
  options.seed = seed;
  SimulatedRobot robot(scenario, options);
  std::ostringstream log, truth, local, loops;
  Recording r;
  r.stats = RecordMission(&robot, {}, &log, &truth, &local, &loops);
  r.log = log.str();
  r.truth = truth.str();
  r.local = local.str();
  r.loops = loops.str();
  return r;
}

// The mine's route: in by the portal, round the outer entries and out
// again, passing its first crosscut twice.
TEST(MissionRecorderTest, TheMineMissionIsAParsableLogWithItsTruth) {
  const Recording r = Record(MineScenario(), 1);
  EXPECT_TRUE(r.stats.route_done);
  EXPECT_EQ(r.stats.collision_steps, 0);
  EXPECT_NEAR(r.stats.distance_m, RouteLength(MineScenario()), 10.0);
  // 5 Hz over the mission.
  EXPECT_NEAR(static_cast<double>(r.stats.scans), r.stats.duration_s / 0.2,
              2.0);

  std::istringstream lines(r.log);
  std::string line;
  std::size_t lasers = 0, odometry = 0;
  mapping::Pose2D last_odometry;
  while (std::getline(lines, line)) {
    auto record = mapping::ParseCarmenLine(line);
    ASSERT_TRUE(record.has_value()) << line.substr(0, 80);
    if (!record->has_value()) continue;
    if (const auto* laser = std::get_if<mapping::CarmenLaser>(&**record)) {
      ++lasers;
      EXPECT_EQ(laser->scan.ranges_m.size(), 181u);
      EXPECT_NEAR(laser->scan.angle_increment_rad, M_PI / 180, 1e-12);
      last_odometry = laser->odometry_pose;
    } else {
      ++odometry;
    }
  }
  EXPECT_EQ(lasers, r.stats.scans);
  EXPECT_GT(odometry, lasers);  // 10 Hz against 5 Hz.

  // The truth has one pose per scan and ends near the route's end, while the
  // logged odometry has drifted away from it (a 1 % wheel scale error and a
  // yaw bias): the log carries raw odometry, as a real one.
  std::istringstream truth(r.truth);
  std::size_t truth_lines = 0;
  double t, x, y, yaw;
  while (truth >> t >> x >> y >> yaw) ++truth_lines;
  EXPECT_EQ(truth_lines, r.stats.scans);
  const Point2 end = MineScenario().route.back();
  EXPECT_LT(std::hypot(x - end.x_m, y - end.y_m), 0.5);
  EXPECT_GT(std::hypot(last_odometry.x_m - x, last_odometry.y_m - y), 0.5);

  auto local = mapping::ParseRelations(r.local);
  auto loops = mapping::ParseRelations(r.loops);
  ASSERT_TRUE(local.has_value());
  ASSERT_TRUE(loops.has_value());
  EXPECT_EQ(local->size(), r.stats.local_relations);
  EXPECT_EQ(loops->size(), r.stats.loop_relations);
  // About one local pair per metre driven, each about a metre long or a
  // turn.
  EXPECT_GT(local->size(), r.stats.distance_m * 0.6);
  for (const auto& rel : *local) {
    const double d =
        std::hypot(rel.second_in_first.x_m, rel.second_in_first.y_m);
    EXPECT_TRUE(d < 1.2 || std::abs(rel.second_in_first.yaw_rad) >= 0.5) << d;
    EXPECT_GT(rel.t2_s, rel.t1_s);
  }
}

TEST(MissionRecorderTest, TheSameSeedRecordsTheSameBytes) {
  RecordOptions short_run;
  short_run.max_duration_s = 20;
  std::string logs[2];
  for (std::string& out : logs) {
    RobotOptions options;
    options.seed = 9;
    SimulatedRobot robot(MineScenario(), options);
    std::ostringstream log, truth, local, loops;
    const RecordStats stats =
        RecordMission(&robot, short_run, &log, &truth, &local, &loops);
    EXPECT_FALSE(stats.route_done);
    EXPECT_NEAR(stats.duration_s, 20, 0.1);
    out = log.str();
  }
  EXPECT_EQ(logs[0], logs[1]);
  EXPECT_GT(logs[0].size(), 10000u);
}

// Gas readings go to the callback every gas_period_s, one per sensor, with
// the robot's true pose; recording them leaves the log as it was.
TEST(MissionRecorderTest, GasReadingsComeWithTheTruePose) {
  RecordOptions short_run;
  short_run.max_duration_s = 20;
  std::string logs[2];
  int calls = 0;
  double last_t = -1;
  for (int with_gas = 0; with_gas < 2; ++with_gas) {
    RobotOptions options;
    options.seed = 9;
    SimulatedRobot robot(MineScenario(), options);
    std::ostringstream log, truth, local, loops;
    RecordGasFn gas;
    if (with_gas == 1) {
      gas = [&](const GasReading& g, const mapping::Pose2D& p, double t_s) {
        ++calls;
        EXPECT_GE(t_s, last_t);
        last_t = t_s;
        EXPECT_FALSE(g.gas.empty());
        EXPECT_TRUE(std::isfinite(g.value));
        EXPECT_EQ(p.x_m, robot.true_pose().x_m);
      };
    }
    RecordMission(&robot, short_run, &log, &truth, &local, &loops, {}, gas);
    logs[with_gas] = log.str();
  }
  // 0 to 19.5 s at 2 Hz, three sensors (CH4, H2S, O2).
  EXPECT_EQ(calls, 40 * 3);
  EXPECT_EQ(logs[0], logs[1]);
}

// The drift's straights are longer than the laser's reach, and the route
// runs 30 m past its start: loop-closure pairs there.
TEST(MissionRecorderTest, TheDriftClosesALoopAfterStraightsBeyondTheLaser) {
  const Scenario drift = DriftScenario();
  EXPECT_NEAR(RouteLength(drift), 400, 5);
  {
    SimulatedRobot robot(drift, RobotOptions{});
    // To the middle of the south straight, facing east.
    RecordOptions to_middle;
    to_middle.max_duration_s = 160;
    std::ostringstream log, truth, local, loops;
    RecordMission(&robot, to_middle, &log, &truth, &local, &loops);
    ASSERT_GT(robot.true_pose().x_m, 40);
    ASSERT_LT(robot.true_pose().x_m, 110);
    const mapping::LaserScan scan = robot.ScanLaser();
    int no_return = 0;
    for (float r : scan.ranges_m) no_return += std::isinf(r) ? 1 : 0;
    EXPECT_GT(no_return, 5);  // Straight ahead and near it.
  }
  const Recording r = Record(drift, 1);
  EXPECT_TRUE(r.stats.route_done);
  EXPECT_EQ(r.stats.collision_steps, 0);
  auto loops = mapping::ParseRelations(r.loops);
  ASSERT_TRUE(loops.has_value());
  // 36 m of overlap (from 2 m before the start pose, down the west side and
  // 30 m along the south one), one pair per 2 m.
  EXPECT_GE(loops->size(), 12u);
  EXPECT_LE(loops->size(), 20u);
  for (const auto& rel : *loops) {
    EXPECT_LE(std::hypot(rel.second_in_first.x_m, rel.second_in_first.y_m),
              2.0);
    EXPECT_LE(std::abs(rel.second_in_first.yaw_rad), 0.8);
    // A lap is 364 m: minutes apart.
    EXPECT_GT(rel.t2_s - rel.t1_s, 600);
  }
}

}  // namespace
}  // namespace canary::sim
