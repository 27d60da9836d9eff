#include "sim/robot_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "common/time.h"
#include "sim/gas_field.h"
#include "sim/geometry.h"
#include "sim/scenario.h"

namespace canary::sim {
namespace {

constexpr double kDtS = 0.05;
// The route is 175 m; at 0.5 m/s plus turns it takes about 6 min.
constexpr double kRouteTimeLimitS = 600;

double PositionError(const mapping::Pose2D& a, const mapping::Pose2D& b) {
  return std::hypot(a.x_m - b.x_m, a.y_m - b.y_m);
}

// A 10 m x 6 m room with nothing in it.
Scenario Room() {
  Scenario s;
  s.name = "room";
  s.walls = {{{0, 0}, {10, 0}, {10, 6}, {0, 6}, {0, 0}}};
  s.background = {{"O2", "%vol", 20.9}, {"CH4", "%vol", 0.0}};
  s.bounds = Rect{0, 0, 10, 6};
  s.start_pose =
      mapping::Pose2D{.x_m = 3, .y_m = 2, .yaw_rad = std::numbers::pi / 2};
  return s;
}

TEST(RobotModelTest, DrivesTheWholeRouteWithoutTouchingAnything) {
  const Scenario mine = MineScenario();
  SimulatedRobot robot(mine);
  const std::vector<Segment> walls = WallSegments(mine);
  double min_clearance = kNoHit;
  int inside_steps = 0;
  std::size_t last_waypoint = 0;
  while (!robot.route_done() && robot.elapsed_s() < kRouteTimeLimitS) {
    robot.Step(kDtS);
    const Point2 p{robot.true_pose().x_m, robot.true_pose().y_m};
    if (InsideObstacle(mine, p)) ++inside_steps;
    min_clearance = std::min(min_clearance, DistanceToNearestWall(walls, p));
    EXPECT_GE(robot.next_waypoint(), last_waypoint);  // Never goes back.
    last_waypoint = robot.next_waypoint();
    EXPECT_LE(std::abs(robot.linear_velocity_mps()), 0.5 + 1e-9);
    EXPECT_LE(std::abs(robot.angular_velocity_radps()), 0.8 + 1e-9);
  }
  EXPECT_TRUE(robot.route_done());
  EXPECT_GT(robot.elapsed_s(), 175 / 0.5);  // Cannot beat full speed.
  EXPECT_LT(robot.elapsed_s(), 420);
  EXPECT_EQ(inside_steps, 0);
  EXPECT_GE(min_clearance, 1.0);  // The route's clearance, nearly kept.
  EXPECT_EQ(robot.collision_steps(), 0);
  EXPECT_NEAR(robot.distance_travelled_m(), RouteLength(mine), 5.0);
  // Stops near the last waypoint and stays.
  for (int i = 0; i < 100; ++i) robot.Step(kDtS);
  EXPECT_LT(Distance({robot.true_pose().x_m, robot.true_pose().y_m},
                     mine.route.back()),
            0.5);
  EXPECT_EQ(robot.linear_velocity_mps(), 0);
}

TEST(RobotModelTest, OdometryDriftsWithinAFewPercentOfDistance) {
  const Scenario mine = MineScenario();
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    RobotOptions options;
    options.seed = seed;
    SimulatedRobot robot(mine, options);
    EXPECT_EQ(PositionError(robot.odometry_pose(), robot.true_pose()), 0);
    double worst_excess_m = -1e9;
    while (!robot.route_done() && robot.elapsed_s() < kRouteTimeLimitS) {
      robot.Step(kDtS);
      const double error =
          PositionError(robot.odometry_pose(), robot.true_pose());
      worst_excess_m = std::max(
          worst_excess_m, error - (0.3 + 0.05 * robot.distance_travelled_m()));
    }
    ASSERT_TRUE(robot.route_done());
    EXPECT_LE(worst_excess_m, 0) << "seed " << seed;
    const double final_error =
        PositionError(robot.odometry_pose(), robot.true_pose());
    // It does drift: more than 0.2 % of the distance by the end...
    EXPECT_GT(final_error, 0.002 * robot.distance_travelled_m());
    EXPECT_GT(std::abs(mapping::NormalizeAngle(robot.odometry_pose().yaw_rad -
                                               robot.true_pose().yaw_rad)),
              0.005);
    // ... but stays within a few percent.
    EXPECT_LT(final_error, 0.04 * robot.distance_travelled_m());
  }
}

TEST(RobotModelTest, RosOdometryStartsAtZero) {
  const Scenario mine = MineScenario();
  RobotOptions options;
  options.odometry_in_site_frame = false;
  SimulatedRobot robot(mine, options);
  EXPECT_EQ(robot.odometry_pose().x_m, 0);
  EXPECT_EQ(robot.odometry_pose().y_m, 0);
  EXPECT_EQ(robot.odometry_pose().yaw_rad, 0);
  for (int i = 0; i < 400; ++i) robot.Step(kDtS);  // 20 s, east.
  double x = 0, y = 0;
  mine.start_pose.Transform(robot.odometry_pose().x_m,
                            robot.odometry_pose().y_m, &x, &y);
  EXPECT_NEAR(x, robot.true_pose().x_m, 0.5);
  EXPECT_NEAR(y, robot.true_pose().y_m, 0.5);
  EXPECT_GT(robot.odometry_linear_velocity_mps(), 0.4);
}

// Everything a client would read, for comparing runs.
struct Trace {
  std::vector<double> numbers;
  std::vector<float> ranges;
};

Trace RecordRun(std::uint64_t seed, double duration_s) {
  RobotOptions options;
  options.seed = seed;
  SimulatedRobot robot(MineScenario(), options);
  Trace trace;
  int step = 0;
  while (robot.elapsed_s() < duration_s) {
    robot.Step(kDtS);
    if (++step % 4 != 0) continue;
    const mapping::Pose2D& odom = robot.odometry_pose();
    trace.numbers.insert(trace.numbers.end(),
                         {odom.x_m, odom.y_m, odom.yaw_rad,
                          robot.true_pose().x_m, robot.ReadCompassYaw()});
    for (const GasReading& g : robot.ReadGasSensors()) {
      trace.numbers.push_back(g.value);
    }
    if (const std::optional<GpsFix> fix = robot.ReadGps()) {
      trace.numbers.insert(trace.numbers.end(), {fix->x_m, fix->y_m});
    }
    const mapping::LaserScan scan = robot.ScanLaser();
    trace.ranges.insert(trace.ranges.end(), scan.ranges_m.begin(),
                        scan.ranges_m.end());
  }
  return trace;
}

TEST(RobotModelTest, SameSeedSameOutputOtherSeedOtherOutput) {
  const Trace a = RecordRun(7, 30);
  const Trace b = RecordRun(7, 30);
  const Trace c = RecordRun(8, 30);
  ASSERT_FALSE(a.numbers.empty());
  ASSERT_EQ(a.numbers.size(), b.numbers.size());
  EXPECT_EQ(a.numbers, b.numbers);  // Bit-identical.
  EXPECT_EQ(a.ranges, b.ranges);
  EXPECT_NE(a.numbers, c.numbers);
  EXPECT_NE(a.ranges, c.ranges);
}

TEST(RobotModelTest, OneLongStepEqualsManyShortOnes) {
  SimulatedRobot a(MineScenario()), b(MineScenario());
  for (int i = 0; i < 10; ++i) a.Step(1.0);
  for (int i = 0; i < 200; ++i) b.Step(kDtS);
  EXPECT_NEAR(a.true_pose().x_m, b.true_pose().x_m, 1e-9);
  EXPECT_NEAR(a.true_pose().y_m, b.true_pose().y_m, 1e-9);
  EXPECT_NEAR(a.odometry_pose().x_m, b.odometry_pose().x_m, 1e-9);
  EXPECT_NEAR(a.elapsed_s(), 10.0, 1e-9);
  a.Step(0);
  a.Step(-1);
  EXPECT_NEAR(a.elapsed_s(), 10.0, 1e-9);
}

TEST(RobotModelTest, StampsFollowSimulatedTime) {
  RobotOptions options;
  options.start_time = FromUnixSeconds(1797052180.0);
  SimulatedRobot robot(MineScenario(), options);
  EXPECT_EQ(robot.Now(), options.start_time);
  for (int i = 0; i < 30; ++i) robot.Step(kDtS);
  EXPECT_EQ(robot.Now(), FromUnixSeconds(1797052181.5));
  EXPECT_EQ(robot.ScanLaser().stamp, robot.Now());
}

TEST(RobotModelTest, ScanIsInTheRobotFrame) {
  // At (3, 2) facing north in a 10 x 6 room: ahead 4 m, right (east) 7 m,
  // left (west) 3 m.
  RobotOptions options;
  options.laser.noise_sigma_m = 0;
  options.laser.noise_sigma_per_m = 0;
  options.laser.dropout_probability = 0;
  SimulatedRobot robot(Room(), options);
  const mapping::LaserScan scan = robot.ScanLaser();
  ASSERT_EQ(scan.ranges_m.size(), 181u);
  EXPECT_NEAR(scan.angle_min_rad, -std::numbers::pi / 2, 1e-12);
  EXPECT_NEAR(scan.angle_max_rad, std::numbers::pi / 2, 1e-12);
  EXPECT_NEAR(scan.angle_increment_rad, std::numbers::pi / 180, 1e-12);
  EXPECT_NEAR(scan.AngleOf(180), std::numbers::pi / 2, 1e-12);
  EXPECT_EQ(scan.range_min_m, 0.1);
  EXPECT_EQ(scan.range_max_m, 30.0);
  EXPECT_NEAR(scan.ranges_m[90], 4.0, 1e-5);
  EXPECT_NEAR(scan.ranges_m[0], 7.0, 1e-5);
  EXPECT_NEAR(scan.ranges_m[180], 3.0, 1e-5);
  // 45 degrees left of ahead: the west wall, 3 / cos 45.
  EXPECT_NEAR(scan.ranges_m[135], 3.0 * std::sqrt(2.0), 1e-5);
}

TEST(RobotModelTest, LaserMatchesRayCastWithinNoise) {
  const Scenario mine = MineScenario();
  SimulatedRobot robot(mine);
  int compared = 0, dropped = 0, far = 0;
  while (!robot.route_done() && robot.elapsed_s() < kRouteTimeLimitS) {
    robot.Step(kDtS);
    if (static_cast<int>(std::lround(robot.elapsed_s() / kDtS)) % 100 != 0) {
      continue;  // Every 5 s.
    }
    const mapping::LaserScan scan = robot.ScanLaser();
    const mapping::Pose2D& pose = robot.true_pose();
    for (std::size_t i = 0; i < scan.ranges_m.size(); ++i) {
      const RayHit truth = CastRay(robot.wall_segments(), {pose.x_m, pose.y_m},
                                   pose.yaw_rad + scan.AngleOf(i));
      const float r = scan.ranges_m[i];
      if (!truth.hit() || truth.range_m > 30.5) {
        EXPECT_EQ(r, std::numeric_limits<float>::infinity());
        ++far;
        continue;
      }
      if (std::isinf(r) && r > 0) {
        ++dropped;  // Dropout, grazing, or noise pushed it past range_max.
        continue;
      }
      ASSERT_TRUE(scan.IsValidReturn(r)) << r;
      const double sigma = 0.01 + 0.005 * truth.range_m;
      EXPECT_NEAR(r, truth.range_m, 5 * sigma) << "beam " << i;
      ++compared;
    }
  }
  EXPECT_GT(compared, 5000);
  EXPECT_GT(far, 100);  // Long entries: no return beyond 30 m.
  EXPECT_LT(dropped, compared / 20);
}

TEST(RobotModelTest, GasSensorLagReaches63PercentAfterTau) {
  for (GasSensorSpec spec : DefaultGasSensors()) {
    spec.noise_sigma = 0;
    spec.resolution = 0;
    GasSensor sensor(spec, 1);
    const double step = 0.5 * spec.max_value;
    sensor.Settle(0);
    EXPECT_EQ(sensor.Read(), 0);
    const double dt = 0.01;
    const int n = static_cast<int>(std::lround(spec.time_constant_s / dt));
    for (int i = 0; i < n; ++i) sensor.Update(step, dt);
    EXPECT_NEAR(sensor.response() / step, 1 - std::exp(-1.0), 1e-9) << spec.gas;
    EXPECT_NEAR(sensor.Read() / step, 0.632, 0.001) << spec.gas;
    for (int i = 0; i < 2 * n; ++i) sensor.Update(step, dt);
    EXPECT_NEAR(sensor.response() / step, 0.95, 0.001) << spec.gas;  // 3 tau.
  }
  // Lag constants by sensor kind: NDIR fastest, H2S electrochemical slowest.
  EXPECT_EQ(Ch4NdirSensor().technology, "NDIR");
  EXPECT_EQ(H2sElectrochemicalSensor().technology, "electrochemical");
  EXPECT_LT(Ch4NdirSensor().time_constant_s,
            O2ElectrochemicalSensor().time_constant_s);
  EXPECT_LT(O2ElectrochemicalSensor().time_constant_s,
            H2sElectrochemicalSensor().time_constant_s);
  for (const GasSensorSpec& spec : DefaultGasSensors()) {
    EXPECT_GE(spec.time_constant_s, 2.0);
    EXPECT_LE(spec.time_constant_s, 5.0);
  }
}

TEST(RobotModelTest, GasSensorQuantisesClampsAndIsNoisy) {
  GasSensor sensor(Ch4NdirSensor(), 3);
  sensor.Settle(1.234567);
  double sum = 0, sum2 = 0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    const double v = sensor.Read();
    EXPECT_NEAR(v / 0.01, std::round(v / 0.01), 1e-6);  // 0.01 %vol steps.
    sum += v;
    sum2 += v * v;
  }
  const double mean = sum / n;
  const double sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 1.2346, 0.003);
  EXPECT_NEAR(sd, 0.02, 0.003);
  sensor.Settle(80);
  EXPECT_EQ(sensor.Read(), 5.0);  // Top of range.
  sensor.Settle(-1);
  EXPECT_EQ(sensor.Read(), 0.0);
}

TEST(RobotModelTest, GasReadingsRaiseAlarmsNearTheSourcesOnly) {
  const Scenario mine = MineScenario();
  SimulatedRobot robot(mine);
  ASSERT_EQ(robot.gas_sensors().size(), 3u);
  // The true alarm regions lie within 6 m of the sources; the lagging
  // reading stays above the alarm level a few seconds (a metre or two of
  // driving) after the robot has left them.
  constexpr double kAlarmRadiusM = 8.0;
  double max_ch4 = 0, max_h2s = 0, min_o2 = 100;
  double max_true_ch4_time = 0, max_ch4_time = 0, max_true_ch4 = 0;
  while (!robot.route_done() && robot.elapsed_s() < kRouteTimeLimitS) {
    robot.Step(kDtS);
    const mapping::Pose2D& p = robot.true_pose();
    const double true_ch4 = *robot.gas_field().Concentration(
        "CH4", p.x_m, p.y_m, robot.elapsed_s());
    if (true_ch4 > max_true_ch4) {
      max_true_ch4 = true_ch4;
      max_true_ch4_time = robot.elapsed_s();
    }
    for (const GasReading& g : robot.ReadGasSensors()) {
      if (g.gas == "CH4") {
        EXPECT_EQ(g.unit, "%vol");
        if (g.value > max_ch4) {
          max_ch4 = g.value;
          max_ch4_time = robot.elapsed_s();
        }
        if (g.value > 1.0) {
          EXPECT_LT(std::hypot(p.x_m - 42.9, p.y_m - 21.5), kAlarmRadiusM);
        }
      } else if (g.gas == "H2S") {
        EXPECT_EQ(g.unit, "ppm");
        max_h2s = std::max(max_h2s, g.value);
        if (g.value > 10.0) {
          EXPECT_LT(std::hypot(p.x_m - 27.2, p.y_m - 9.0), kAlarmRadiusM);
        }
      } else {
        EXPECT_EQ(g.gas, "O2");
        min_o2 = std::min(min_o2, g.value);
      }
    }
  }
  EXPECT_GT(max_ch4, 1.0);
  EXPECT_GT(max_h2s, 10.0);
  EXPECT_LT(min_o2, 20.75);  // Displaced by the methane.
  EXPECT_GT(min_o2, 20.0);
  // The reading peaks after the robot passed the peak: sensor lag.
  EXPECT_GT(max_ch4_time, max_true_ch4_time);
  EXPECT_LT(max_ch4, max_true_ch4);
}

TEST(RobotModelTest, SensorsForUnknownGasesAreLeftOut) {
  SimulatedRobot robot(Room());  // O2 and CH4 only.
  ASSERT_EQ(robot.gas_sensors().size(), 2u);
  EXPECT_EQ(robot.gas_sensors()[0].spec().gas, "CH4");
  EXPECT_EQ(robot.gas_sensors()[1].spec().gas, "O2");
  EXPECT_TRUE(robot.route_done());  // No route.
}

TEST(RobotModelTest, CompassIsTrueYawPlusNoise) {
  SimulatedRobot robot(Room());
  double sum = 0, sum2 = 0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    const double e =
        mapping::NormalizeAngle(robot.ReadCompassYaw() - std::numbers::pi / 2);
    sum += e;
    sum2 += e * e;
  }
  EXPECT_NEAR(sum / n, 0, 0.003);
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.035, 0.003);
}

TEST(RobotModelTest, GpsOnlyUnderOpenSky) {
  const Scenario mine = MineScenario();
  SimulatedRobot robot(mine);
  int fixes = 0, no_fixes = 0;
  double max_error = 0;
  while (!robot.route_done() && robot.elapsed_s() < kRouteTimeLimitS) {
    robot.Step(kDtS);
    const Point2 p{robot.true_pose().x_m, robot.true_pose().y_m};
    const std::optional<GpsFix> fix = robot.ReadGps();
    ASSERT_EQ(fix.has_value(), UnderSky(mine, p)) << p.x_m << "," << p.y_m;
    if (fix) {
      ++fixes;
      EXPECT_EQ(fix->sigma_m, 2.0);
      max_error = std::max(max_error, Distance(p, {fix->x_m, fix->y_m}));
      EXPECT_LE(p.x_m, 0);
    } else {
      ++no_fixes;
    }
  }
  EXPECT_GT(fixes, 100);  // In the yard at the start and the end.
  EXPECT_GT(no_fixes, 10 * fixes);
  EXPECT_GT(max_error, 0.1);   // Noisy ...
  EXPECT_LT(max_error, 10.0);  // ... about 2 m.
}

}  // namespace
}  // namespace canary::sim
