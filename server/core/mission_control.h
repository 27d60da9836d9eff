// Mission control: plans shown to the operator and confirmed, goals driven,
// frontiers explored, routes replanned when the map changes or the robot
// is stuck or refuses, and watchdogs (a planner that does not answer, a
// link that stays down, no progress along the route). Plain types in and
// out: the robots, their commands, the gas maps and the dashboards are
// the owner's, reached through Hooks.
//
// Not thread-safe: one thread owns it (the station's pipeline). Planning
// runs on the PlanningWorker; each job's answer comes back to the owner's
// thread through Hooks::post, and an answer for a mission that has since
// moved on (a new mission, a stop, a replan: its generation) is dropped.
#ifndef CANARY_SERVER_CORE_MISSION_CONTROL_H_
#define CANARY_SERVER_CORE_MISSION_CONTROL_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "common/result.h"
#include "mapping/planning/path_planner.h"
#include "mapping/sensor/pose_2d.h"
#include "robot-link/protocol/messages.h"
#include "server/core/clock.h"
#include "server/core/mission.h"
#include "server/workers/planning_worker.h"
#include "storage/station_store.h"

namespace canary::server {

// What mission control needs to know of a robot now.
struct MissionRobot {
  bool linked = false;     // Its link is up (the station's view).
  bool connected = false;  // Linked, and the link's session is still open.
  std::optional<mapping::Pose2D> pose;  // Site frame.
  // The robot's odometry pose composed with the inverse of its site pose
  // (both now): routes go out in its odometry frame. Unset until it has
  // sent odometry.
  std::optional<mapping::Pose2D> odometry_from_site;
};

// Who asked, for the audit log.
struct MissionOperator {
  std::string name;
  std::string remote;
};

struct MissionControlCounters {
  std::atomic<uint64_t> plans_made{0};
  // Plans that failed, and mission requests the API refused.
  std::atomic<uint64_t> plans_failed{0};
  std::atomic<uint64_t> paths_sent{0};
  std::atomic<uint64_t> replans{0};
  std::atomic<uint64_t> done{0};
  std::atomic<uint64_t> failed{0};
};

class MissionControl {
 public:
  struct Hooks {
    // The robot now; nullopt for one that never connected.
    std::function<std::optional<MissionRobot>(const std::string& robot)> robot;
    // Records and sends a command on behalf of 'actor' (audited, shown):
    // its id, or why it was not sent.
    std::function<Result<int64_t>(const std::string& robot,
                                  const robot_link::CommandArgs& args,
                                  const std::string& actor)>
        issue_command;
    // A mission changed: the dashboards' picture.
    std::function<void(const Mission&)> show;
    // An operator started a mission (audited).
    std::function<void(const MissionOperator&, const Mission&)> started;
    // A mission's first route went out (it uses up the gas sensors' bump
    // test), and a mission ended.
    std::function<void(const Mission&)> set_off;
    std::function<void(const std::string& robot)> ended;
    // The gas map to keep out of, rendered now.
    std::function<Result<mapping::GasAvoidance>(const GasAvoidanceRequest&)>
        gas_avoidance;
    // Runs 'fn' later on the owner's thread.
    std::function<void(std::function<void()>)> post;
  };

  // 'planner' and 'clock' outlive it.
  MissionControl(const MissionOptions& options, PlanningWorker* planner,
                 const Clock* clock, Hooks hooks);

  // --- Operator requests (the API) ---

  // A plan asked for: from 'start' to 'goal' on the newest planning map,
  // with 'planner' ("ellipse" or "grid"), out of 'avoid' if set (rendered
  // from 'avoid_request', which the plan shows).
  struct PlanRequest {
    std::string robot, planner;
    mapping::Point2D start, goal;
    std::optional<GasAvoidanceRequest> avoid_request;
    std::optional<mapping::GasAvoidance> avoid;
    // Dispatch at once (a goal confirmed with its position) rather than
    // keep the plan for a confirmation.
    bool dispatch = false;
    MissionOperator by;
  };
  struct PlanAnswer {
    StoredPlan plan;
    const Mission* mission = nullptr;  // When dispatched.
  };
  // Plans on the worker and answers 'done' on the owner's thread with the
  // plan (kept for PlanLifetime unless dispatched) or an error: the
  // planner's ("no_map", "bad_argument", "internal", "no_path", ...),
  // "superseded" (a mission of this robot started meanwhile) or
  // "not_dispatched" (the route could not be sent). False, and no answer,
  // when the planner's queue is full.
  bool Plan(PlanRequest request, std::function<void(Result<PlanAnswer>)> done);
  // Dispatches stored plan 'plan_id' to 'robot': a goal mission. Errors:
  // "unknown_plan", "plan_for_other_robot", "robot_not_connected",
  // "plan_stale" (the robot moved away from its start), "not_dispatched".
  Result<const Mission*> DispatchPlan(int64_t plan_id, const std::string& robot,
                                      const MissionOperator& by);
  // Explore: the robot drives to frontiers, nearest first, inside 'bounds'
  // if set, until none it can reach is left.
  const Mission& StartExplore(const std::string& robot,
                              const std::optional<mapping::AreaBounds>& bounds,
                              const MissionOperator& by);
  // The operator's own motion command ('what') took the robot over.
  void OperatorCommanded(const std::string& robot, const std::string& what);
  // Plans older than their lifetime go.
  void ExpirePlans();

  // --- Events ---

  // A new planning map: missions that wait or drive plan again where they
  // must (explore: always; goal: after a failed attempt, or when the route
  // is now blocked).
  void OnPlanningMap(std::shared_ptr<const mapping::PlanningMap> map);
  // A command changed state: a mission's route done, refused, failed.
  void OnCommand(const storage::CommandRecord& command);
  // Progress, ETA and watchdogs; call at the robots' tick (0.1 s).
  void Tick();

  const std::map<std::string, Mission>& missions() const { return missions_; }
  const std::shared_ptr<const mapping::PlanningMap>& planning_map() const {
    return planning_map_;
  }
  MissionControlCounters& counters() { return counters_; }
  const MissionControlCounters& counters() const { return counters_; }

 private:
  // A new mission of 'mode' for 'robot' (one under way is stopped).
  Mission& Start(const std::string& robot, MissionMode mode,
                 const std::string& planner, const MissionOperator& by);
  void Show(Mission& m);
  void End(Mission& m, MissionState state, const std::string& message);
  void Dispatch(Mission& m, const mapping::PlanOutcome& outcome);
  // A route refused, failed or given up: again with more room, or wait
  // for the next map, or (after max_replans) fail.
  void AttemptFailed(Mission& m, const std::string& why);
  void WaitForNextMap(Mission& m, const std::string& why, bool unreachable);
  // Explore: the next frontier goal, planned on the worker.
  void ExploreStep(const std::string& robot, const std::string& why);
  // Goal: a new route to the same goal.
  void ReplanGoal(const std::string& robot, const std::string& why);

  const MissionOptions options_;
  PlanningWorker* const planner_;
  const Clock* const clock_;
  const Hooks hooks_;
  std::map<std::string, Mission> missions_;
  std::map<int64_t, StoredPlan> plans_;
  int64_t next_plan_id_ = 1;
  std::shared_ptr<const mapping::PlanningMap> planning_map_;  // Newest.
  MissionControlCounters counters_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_MISSION_CONTROL_H_
