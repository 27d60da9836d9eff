// Station, mission control's edges: the site map handed to the planner,
// new planning maps to the dashboards and to mission control
// (server/core/mission_control.h), commands issued and shown, and a
// mission as the API and the live feed show it.

#include "common/logging.h"
#include "common/time.h"
#include "robot-link/protocol/codec.h"
#include "server/app/station.h"
#include "server/core/wall_clock.h"
#include "server/live/frames.h"
#include "server/views/mission_views.h"

namespace canary::server {

using Json = nlohmann::json;

void Station::SubmitPlanningMap() {
  if (!planning_ || site_map_version_ == submitted_map_version_) return;
  const auto now = std::chrono::steady_clock::now();
  if (submitted_map_version_ != 0 &&
      now - last_map_submit_ <
          std::chrono::duration<double>(config_.missions.rebuild_period_s)) {
    return;
  }
  last_map_submit_ = now;
  submitted_map_version_ = site_map_version_;
  const auto& grid = mapping_->grid();
  planning_->SubmitMap(grid.CopyOfTiles(grid.AllTiles()), site_map_version_);
}

void Station::OnPlanningMap(std::shared_ptr<const mapping::PlanningMap> map) {
  live_.Broadcast(PlanningFrame(*map), false);
  missions_->OnPlanningMap(std::move(map));
}

std::optional<MissionRobot> Station::MissionRobotOf(
    const std::string& robot_id) const {
  const RobotState* found = robots_.Find(robot_id);
  if (found == nullptr) return std::nullopt;
  const RobotState& robot = *found;
  MissionRobot r;
  r.linked = robot.session_id != 0;
  r.connected = r.linked && !robot.session.expired();
  if (robot.view.pose) {
    const auto& site = *robot.view.pose;
    r.pose = mapping::Pose2D{site.x_m, site.y_m, site.yaw_rad};
    if (robot.last_raw_odometry) {
      const auto& raw = *robot.last_raw_odometry;
      r.odometry_from_site = mapping::Compose({raw.x_m, raw.y_m, raw.yaw_rad},
                                              mapping::Inverse(*r.pose));
    }
  }
  return r;
}

Result<storage::CommandRecord> Station::IssueCommand(
    RobotState& robot, const robot_link::CommandArgs& args,
    const Actor& actor) {
  auto c = commands_->Issue(robot.view.id, args, actor.name);
  if (!c) {
    auth_->Audit(
        actor, "command", robot.view.id, "failed",
        std::string(robot_link::CommandName(args)) + ": " + c.error().message,
        Now());
    return c;
  }
  auth_->Audit(
      actor, "command", c->robot, "ok",
      "#" + std::to_string(c->id) + " " + c->command + " " + c->args_json,
      c->created);
  live_.Broadcast(CommandFrame(*c), true);
  return c;
}

}  // namespace canary::server
