// What the station has a robot doing (mission control), as states rather
// than strings: names only at the edges (the API's and the live feed's
// JSON, the log).
#ifndef CANARY_SERVER_CORE_MISSION_STATE_H_
#define CANARY_SERVER_CORE_MISSION_STATE_H_

#include <string_view>

namespace canary::server {

enum class MissionMode { kNone, kGoal, kExplore };

enum class MissionState {
  kIdle,
  kPlanning,  // A route is being planned (the planning worker).
  kDriving,   // The robot follows a dispatched route.
  kWaiting,   // For the next map (a route was refused or out of reach).
  kDone,
  kFailed,
  kStopped,  // By the operator, a new mission or the robot.
};

// "none", "goal", "explore".
constexpr std::string_view MissionModeName(MissionMode mode) {
  switch (mode) {
    case MissionMode::kGoal:
      return "goal";
    case MissionMode::kExplore:
      return "explore";
    case MissionMode::kNone:
      break;
  }
  return "none";
}

// "idle", "planning", "driving", "waiting", "done", "failed", "stopped".
constexpr std::string_view MissionStateName(MissionState state) {
  switch (state) {
    case MissionState::kIdle:
      return "idle";
    case MissionState::kPlanning:
      return "planning";
    case MissionState::kDriving:
      return "driving";
    case MissionState::kWaiting:
      return "waiting";
    case MissionState::kDone:
      return "done";
    case MissionState::kFailed:
      return "failed";
    case MissionState::kStopped:
      return "stopped";
  }
  return "idle";
}

// Planning, driving or waiting: the mission still has the robot.
constexpr bool IsUnderWay(MissionState state) {
  return state == MissionState::kPlanning || state == MissionState::kDriving ||
         state == MissionState::kWaiting;
}

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_MISSION_STATE_H_
