// For the core and api tests: MissionControl in-process, on a real
// PlanningWorker, with a ManualClock the test moves and a robot ("ugv1") the
// test drives by hand. The test's thread is the owner's: what the worker
// posts back runs there, in RunUntil.
#ifndef CANARY_SERVER_CORE_TESTING_MISSION_HARNESS_H_
#define CANARY_SERVER_CORE_TESTING_MISSION_HARNESS_H_

#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "mapping/testing/synthetic_world.h"
#include "server/core/mission_control.h"

namespace canary::server::testing {

using mapping::testing::ScannedHall;

// A command mission control issued, as the harness recorded it.
struct Issued {
  std::string robot;
  robot_link::CommandArgs args;
  std::string actor;
  int64_t id;
};

class MissionHarness {
 public:
  MissionHarness()
      : worker_(options_, [this](const PlanningWorker::Map& map) {
          Post([this, map] { missions->OnPlanningMap(map); });
        }) {
    missions.emplace(
        options_, &worker_, &clock,
        MissionControl::Hooks{
            [this](const std::string& id) -> std::optional<MissionRobot> {
              if (id != "ugv1") return std::nullopt;
              return robot;
            },
            [this](const std::string& id, const robot_link::CommandArgs& args,
                   const std::string& actor) -> Result<int64_t> {
              if (refuse_commands)
                return MakeError("storage_error", "database refused it");
              commands.push_back({id, args, actor, next_command_id});
              return next_command_id++;
            },
            [this](const Mission& m) { shown.push_back(m); },
            [this](const MissionOperator& by, const Mission& m) {
              audited.push_back(by.name + " " + m.robot);
            },
            [this](const Mission&) { ++set_off; },
            [this](const std::string&) { ++ended; },
            [](const GasAvoidanceRequest& r) -> Result<mapping::GasAvoidance> {
              return MakeError("bad_field", "no gas map for '" + r.gas + "'");
            },
            [this](std::function<void()> fn) { Post(std::move(fn)); }});
  }
  ~MissionHarness() { worker_.Stop(); }

  // Thread-safe: queues 'fn' for the owner (this test's thread).
  void Post(std::function<void()> fn) {
    std::lock_guard lock(mutex_);
    posted_.push_back(std::move(fn));
    cv_.notify_all();
  }
  // Runs what was posted until 'done' holds (or 20 s pass).
  template <class F>
  bool RunUntil(F done) {
    const auto until =
        std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (!done()) {
      std::function<void()> fn;
      {
        std::unique_lock lock(mutex_);
        if (!cv_.wait_until(lock, until, [&] { return !posted_.empty(); }))
          return false;
        fn = std::move(posted_.front());
        posted_.pop_front();
      }
      fn();
    }
    return true;
  }
  void MapTheHall() {
    worker_.SubmitMap(ScannedHall(), 1);  // Closed: nothing to explore.
    ASSERT_TRUE(RunUntil([&] { return missions->planning_map() != nullptr; }));
  }
  const Mission& mission() const { return missions->missions().at("ugv1"); }
  // Plans from the robot to 'goal' and waits for the answer.
  Result<MissionControl::PlanAnswer> PlanTo(mapping::Point2D goal,
                                            bool dispatch) {
    MissionControl::PlanRequest q;
    q.robot = "ugv1";
    q.planner = "grid";
    q.start = {robot.pose->x_m, robot.pose->y_m};
    q.goal = goal;
    q.dispatch = dispatch;
    q.by = {"olga", "127.0.0.1"};
    std::optional<Result<MissionControl::PlanAnswer>> answer;
    EXPECT_TRUE(missions->Plan(q, [&](Result<MissionControl::PlanAnswer> a) {
      answer = std::move(a);
    }));
    EXPECT_TRUE(RunUntil([&] { return answer.has_value(); }));
    if (!answer) return MakeError("test", "no answer");
    return std::move(*answer);
  }
  storage::CommandRecord Report(CommandState state) const {
    storage::CommandRecord c;
    c.id = commands.back().id;
    c.robot = "ugv1";
    c.state = state;
    return c;
  }

  ManualClock clock;
  MissionRobot robot{true, true, mapping::Pose2D{2, 1.5, 0},
                     mapping::Pose2D{0, 0, 0}};
  bool refuse_commands = false;
  std::vector<Issued> commands;
  int64_t next_command_id = 100;
  std::vector<Mission> shown;
  std::vector<std::string> audited;
  int set_off = 0, ended = 0;
  std::optional<MissionControl> missions;

 private:
  MissionOptions options_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> posted_;
  PlanningWorker worker_;
};

}  // namespace canary::server::testing

#endif  // CANARY_SERVER_CORE_TESTING_MISSION_HARNESS_H_
