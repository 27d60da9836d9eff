// MissionControl in-process: a real PlanningWorker on a mapped hall, a
// ManualClock the test moves, and a robot the test drives by hand. The
// test's thread is the owner's: what the worker posts back runs there.
#include "server/core/mission_control.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <mutex>

#include "mapping/testing/synthetic_world.h"
#include "server/core/testing/mission_harness.h"

namespace canary::server {
namespace {

using namespace std::chrono_literals;
using mapping::testing::ScannedHall;

using Harness = testing::MissionHarness;
using testing::Issued;

const robot_link::FollowPath& PathOf(const Issued& c) {
  return std::get<robot_link::FollowPath>(c.args);
}

TEST(MissionControlCoreTest, APlanWaitsForItsConfirmationThenDrivesTheRobot) {
  Harness h;
  h.MapTheHall();
  auto answer = h.PlanTo({8, 4.5}, /*dispatch=*/false);
  ASSERT_TRUE(answer) << answer.error().message;
  EXPECT_EQ(answer->mission, nullptr);
  EXPECT_TRUE(h.commands.empty());  // A preview moves nothing.
  const StoredPlan& plan = answer->plan;
  ASSERT_GE(plan.outcome.path.points.size(), 2u);
  // At least the straight line (6.7 m), hardly more in an empty hall.
  EXPECT_GE(plan.outcome.path.length_m, std::hypot(6.0, 3.0) - 1e-6);
  EXPECT_LT(plan.outcome.path.length_m, 7.5);
  // Confirmed: a goal mission whose route goes out to the robot.
  auto m = h.missions->DispatchPlan(plan.id, "ugv1", {"olga", "127.0.0.1"});
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ((*m)->state, MissionState::kDriving);
  EXPECT_EQ((*m)->mode, MissionMode::kGoal);
  ASSERT_EQ(h.commands.size(), 1u);
  const auto& fp = PathOf(h.commands[0]);
  EXPECT_TRUE(fp.odometry_frame);
  EXPECT_NEAR(fp.path_m.front()[0], 2, 0.3);
  EXPECT_NEAR(fp.path_m.back()[0], 8, 0.3);
  EXPECT_NEAR(fp.path_m.back()[1], 4.5, 0.3);
  EXPECT_EQ(h.commands[0].actor, "olga (mission)");
  EXPECT_EQ(h.set_off, 1);
  EXPECT_EQ(h.audited, std::vector<std::string>{"olga ugv1"});
  EXPECT_EQ(h.missions->counters().paths_sent.load(), 1u);
  // A plan is used once.
  EXPECT_EQ(
      h.missions->DispatchPlan(plan.id, "ugv1", {"olga", ""}).error().code,
      "unknown_plan");
  // Done when the robot says so.
  h.missions->OnCommand(h.Report(CommandState::kDone));
  EXPECT_EQ(h.mission().state, MissionState::kDone);
  EXPECT_EQ(h.mission().progress_pct, 100);
  EXPECT_EQ(h.missions->counters().done.load(), 1u);
  EXPECT_EQ(h.ended, 1);
}

TEST(MissionControlCoreTest,
     AConfirmationIsRefusedForAnotherRobotAStaleStartOrNoLink) {
  Harness h;
  h.MapTheHall();
  auto answer = h.PlanTo({8, 4.5}, false);
  ASSERT_TRUE(answer);
  const int64_t id = answer->plan.id;
  EXPECT_EQ(h.missions->DispatchPlan(id, "uav1", {}).error().code,
            "plan_for_other_robot");
  h.robot.connected = false;
  EXPECT_EQ(h.missions->DispatchPlan(id, "ugv1", {}).error().code,
            "robot_not_connected");
  h.robot.connected = true;
  h.robot.pose = mapping::Pose2D{4, 1.5, 0};  // Drove 2 m since.
  EXPECT_EQ(h.missions->DispatchPlan(id, "ugv1", {}).error().code,
            "plan_stale");
  EXPECT_TRUE(h.commands.empty());
  // Plans last their lifetime (300 s).
  h.clock.Advance(301s);
  h.missions->ExpirePlans();
  h.robot.pose = mapping::Pose2D{2, 1.5, 0};
  EXPECT_EQ(h.missions->DispatchPlan(id, "ugv1", {}).error().code,
            "unknown_plan");
}

TEST(MissionControlCoreTest,
     ARefusedRouteIsPlannedAgainWithMoreRoomUntilItFails) {
  Harness h;
  h.MapTheHall();
  ASSERT_TRUE(h.PlanTo({8, 4.5}, /*dispatch=*/true));
  ASSERT_EQ(h.commands.size(), 1u);
  // The robot refuses each route: 10 cm more room each time, then (at
  // 30 cm) the next map is waited for; after max_replans (6) it fails.
  h.missions->OnCommand(h.Report(CommandState::kRejected));
  ASSERT_TRUE(h.RunUntil([&] { return h.commands.size() == 2; }));
  EXPECT_NEAR(h.mission().extra_margin_m, 0.1, 1e-9);
  EXPECT_EQ(h.mission().state, MissionState::kDriving);
  EXPECT_EQ(h.missions->counters().replans.load(), 1u);
  h.missions->OnCommand(h.Report(CommandState::kRejected));
  ASSERT_TRUE(h.RunUntil([&] { return h.commands.size() == 3; }));
  h.missions->OnCommand(h.Report(CommandState::kFailed));
  ASSERT_TRUE(h.RunUntil([&] { return h.commands.size() == 4; }));
  EXPECT_NEAR(h.mission().extra_margin_m, 0.3, 1e-9);
  h.missions->OnCommand(h.Report(CommandState::kRejected));
  EXPECT_EQ(h.mission().state, MissionState::kWaiting);
  EXPECT_NE(h.mission().message.find("planning again on the next map"),
            std::string::npos);
  EXPECT_EQ(h.mission().attempts, 4);
  // Nothing new to plan on for 30 s: a goal mission fails.
  h.clock.Advance(31s);
  h.missions->Tick();
  EXPECT_EQ(h.mission().state, MissionState::kFailed);
  EXPECT_NE(h.mission().message.find("no new map came"), std::string::npos);
  EXPECT_EQ(h.missions->counters().failed.load(), 1u);
}

TEST(MissionControlCoreTest, WatchdogsEndAMissionWhoseRobotIsLostOrStuck) {
  Harness h;
  h.MapTheHall();
  ASSERT_TRUE(h.PlanTo({8, 4.5}, true));
  // Stuck: no progress along the route for 60 s is a failed attempt, and
  // a new route is planned.
  h.missions->Tick();
  h.clock.Advance(61s);
  h.missions->Tick();
  EXPECT_EQ(h.mission().attempts, 1);
  ASSERT_TRUE(h.RunUntil([&] { return h.commands.size() == 2; }));
  EXPECT_EQ(h.mission().state, MissionState::kDriving);
  // Lost: a link down for 30 s fails the mission; its route is stopped
  // only if the link is back (nothing to send it on).
  h.robot.linked = false;
  h.missions->Tick();
  h.clock.Advance(29s);
  h.missions->Tick();
  EXPECT_EQ(h.mission().state, MissionState::kDriving);
  h.clock.Advance(2s);
  h.missions->Tick();
  EXPECT_EQ(h.mission().state, MissionState::kFailed);
  EXPECT_EQ(h.mission().message, "the robot's link has been down for 30 s");
  EXPECT_EQ(h.commands.size(), 2u);
}

TEST(MissionControlCoreTest, ProgressAndEtaFollowTheRobotAlongItsRoute) {
  Harness h;
  h.MapTheHall();
  ASSERT_TRUE(h.PlanTo({8, 1.5}, true));
  const double length = h.mission().length_m;
  ASSERT_GT(length, 5.5);
  const std::size_t shown_before = h.shown.size();
  // The robot drives 0.4 m/s east, ticks every 0.1 s.
  for (int i = 1; i <= 50; ++i) {
    h.robot.pose = mapping::Pose2D{2 + 0.04 * i, 1.5, 0};
    h.clock.Advance(100ms);
    h.missions->Tick();
  }
  EXPECT_NEAR(h.mission().remaining_m, length - 2.0, 0.3);
  EXPECT_NEAR(h.mission().progress_pct, 100 * 2.0 / length, 5);
  ASSERT_TRUE(h.mission().eta_s);
  EXPECT_NEAR(*h.mission().eta_s, (length - 2.0) / 0.4, 2.5);
  // Shown as it went, but not at every tick.
  EXPECT_GT(h.shown.size(), shown_before);
  EXPECT_LT(h.shown.size(), shown_before + 10);
}

TEST(MissionControlCoreTest,
     ANewMissionOrTheOperatorsCommandStopsTheOneUnderWay) {
  Harness h;
  h.MapTheHall();
  // A plan asked for with dispatch, overtaken by a mission started while
  // it was planned: it is not dispatched.
  MissionControl::PlanRequest q;
  q.robot = "ugv1";
  q.planner = "grid";
  q.start = {2, 1.5};
  q.goal = {8, 4.5};
  q.dispatch = true;
  std::optional<Result<MissionControl::PlanAnswer>> answer;
  ASSERT_TRUE(h.missions->Plan(q, [&](auto a) { answer = std::move(a); }));
  h.missions->StartExplore("ugv1", std::nullopt, {"olga", ""});
  ASSERT_TRUE(h.RunUntil([&] { return answer.has_value(); }));
  ASSERT_FALSE(*answer);
  EXPECT_EQ(answer->error().code, "superseded");
  // The hall is closed and mapped: exploring it finds nothing to do.
  ASSERT_TRUE(h.RunUntil([&] { return !IsUnderWay(h.mission().state); }));
  EXPECT_EQ(h.mission().state, MissionState::kDone);
  EXPECT_EQ(h.mission().message, "explored: no frontier left in the area");
  // A goal, then the operator's own command.
  ASSERT_TRUE(h.PlanTo({8, 4.5}, true));
  EXPECT_EQ(h.mission().state, MissionState::kDriving);
  h.missions->OperatorCommanded("ugv1", "stop (#7)");
  EXPECT_EQ(h.mission().state, MissionState::kStopped);
  EXPECT_EQ(h.mission().message, "the operator sent stop (#7)");
}

TEST(MissionControlCoreTest, ACommandThatCannotBeRecordedFailsTheMission) {
  Harness h;
  h.MapTheHall();
  h.refuse_commands = true;
  auto answer = h.PlanTo({8, 4.5}, true);
  ASSERT_FALSE(answer);
  EXPECT_EQ(answer.error().code, "not_dispatched");
  EXPECT_EQ(h.mission().state, MissionState::kFailed);
  EXPECT_EQ(h.mission().message, "database refused it");
  // Without a map nothing is planned.
  Harness fresh;
  const auto none = fresh.PlanTo({8, 4.5}, false);
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().code, "no_map");
  EXPECT_EQ(fresh.missions->counters().plans_failed.load(), 1u);
}

}  // namespace
}  // namespace canary::server
