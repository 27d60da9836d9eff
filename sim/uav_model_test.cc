#include "sim/uav_model.h"

#include <gtest/gtest.h>

#include <cmath>

namespace canary::sim {
namespace {

// A room 10 m x 6 m under a 3 m roof, a wall across it at x = 5.
Scenario Room() {
  Scenario s;
  s.name = "room";
  s.walls.push_back({{{-2, -3}, {10, -3}, {10, 3}, {-2, 3}, {-2, -3}}});
  s.walls.push_back({{{5, -3}, {5, 3}}});
  s.roof_height_m = 3.0;
  s.wall_height_m = 3.0;
  s.bounds = Rect{-2, -3, 10, 3};
  s.start_pose = {0, 0, 0};
  s.route = {{0.0, 0.0}};  // Take off and hover.
  return s;
}

UavOptions HoverOptions() {
  UavOptions o;
  o.start_offset_y_m = 0;
  o.fly_route_at_start = false;
  return o;
}

TEST(UavModelTest, TakesOffToCruiseAltitudeAndSeesWallFloorAndRoof) {
  SimulatedUav uav(Room(), HoverOptions());
  EXPECT_EQ(uav.true_pose().z_m, 0);
  EXPECT_EQ(uav.StatusMode(), "idle");
  uav.GoToPose("up", 0, 0);  // Take off where it stands.
  for (int i = 0; i < 200; ++i) uav.Step(0.05);
  EXPECT_NEAR(uav.true_pose().z_m, 1.8, 0.05);
  EXPECT_EQ(uav.StatusMode(), "stopped");  // Hovering at the goal.
  const auto cloud = uav.ReadDepthCloud();
  ASSERT_GT(cloud.size(), 1000u);
  int wall = 0, floor = 0, roof = 0;
  for (const auto& p : cloud) {
    // Facing +x from (0, 0, 1.8): base frame = site frame shifted.
    const double x = p[0], z = p[2] + 1.8;
    if (std::abs(x - 5) < 0.25) {  // Noise: 1 cm + 0.15 % of range^2.
      ++wall;
      EXPECT_GE(z, -0.1);
      EXPECT_LE(z, 3.1);
    } else if (std::abs(z) < 0.2) {
      ++floor;
    } else if (std::abs(z - 3) < 0.2) {
      ++roof;
    } else {
      ADD_FAILURE() << "a point in mid-air at " << p[0] << " " << p[1] << " "
                    << p[2];
    }
  }
  EXPECT_GT(wall, 300);
  EXPECT_GT(floor, 100);
  // The camera looks 20 degrees down: its top rows meet the wall (at 2 m)
  // before the roof.
  EXPECT_EQ(roof, 0);
  EXPECT_FALSE(uav.ReadGps());  // Under the roof.
}

TEST(UavModelTest, GoesToAGoalAndReportsTheCommand) {
  SimulatedUav uav(Room(), HoverOptions());
  uav.GoToPose("c1", 3.0, 2.0);
  for (int i = 0; i < 400; ++i) uav.Step(0.05);
  EXPECT_NEAR(uav.true_pose().x_m, 3.0, 0.35);
  EXPECT_NEAR(uav.true_pose().y_m, 2.0, 0.35);
  const auto events = uav.TakeCommandEvents();
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.front().state, CommandState::kAccepted);
  EXPECT_EQ(events.back().state, CommandState::kDone);
  // The odometry drifts, but little over a few metres.
  EXPECT_LT(std::hypot(uav.odometry_pose().x_m - uav.true_pose().x_m,
                       uav.odometry_pose().y_m - uav.true_pose().y_m),
            0.3);
  uav.ReturnHome("c2");
  for (int i = 0; i < 600; ++i) uav.Step(0.05);
  EXPECT_NEAR(uav.true_pose().z_m, 0, 0.05);
  EXPECT_EQ(uav.StatusMode(), "idle");
  EXPECT_EQ(uav.TakeCommandEvents().back().state, CommandState::kDone);
  // A path: flown point by point at altitude.
  uav.FollowPath("c4", {{2.0, -1.0}, {4.0, -1.0}, {4.0, 1.0}});
  for (int i = 0; i < 600; ++i) uav.Step(0.05);
  EXPECT_NEAR(uav.true_pose().x_m, 4.0, 0.35);
  EXPECT_NEAR(uav.true_pose().y_m, 1.0, 0.35);
  EXPECT_NEAR(uav.true_pose().z_m, 1.8, 0.05);
  EXPECT_EQ(uav.TakeCommandEvents().back().state, CommandState::kDone);
  uav.FollowPath("c5", {});
  EXPECT_EQ(uav.TakeCommandEvents().back().state, CommandState::kRejected);
  uav.GoToPose("c3", std::nan(""), 0);
  EXPECT_EQ(uav.TakeCommandEvents().back().state, CommandState::kRejected);
}

TEST(UavModelTest, FliesTheMineRouteAndComesBack) {
  UavOptions options;
  options.seed = 3;
  SimulatedUav uav(MineScenario(), options);
  double max_x = -1e9;
  bool gps_in_yard = false;
  for (int i = 0; i < 20 * 600 && uav.StatusMode() != "idle"; ++i) {
    uav.Step(0.05);
    max_x = std::max(max_x, uav.true_pose().x_m);
    if (i % 20 == 0 && uav.ReadGps()) gps_in_yard = true;
  }
  EXPECT_EQ(uav.StatusMode(), "idle");  // Landed back home.
  EXPECT_GT(max_x, 40);                 // Reached the east end.
  EXPECT_TRUE(gps_in_yard);
  EXPECT_LT(uav.battery_pct(), 95);  // About 200 s of a 1500 s endurance.
}

TEST(UavModelTest, MethaneLayersUnderTheRoofAndHydrogenSulphideSinks) {
  EXPECT_DOUBLE_EQ(GasHeightFactor("CH4", 0.5, 3.2), 1.0);
  EXPECT_NEAR(GasHeightFactor("CH4", 3.2, 3.2), 2.5, 1e-12);
  EXPECT_GT(GasHeightFactor("CH4", 1.8, 3.2), 1.5);
  EXPECT_LT(GasHeightFactor("H2S", 1.8, 3.2), 0.6);
  EXPECT_DOUBLE_EQ(GasHeightFactor("O2", 1.8, 3.2), 1.0);
}

}  // namespace
}  // namespace canary::sim
