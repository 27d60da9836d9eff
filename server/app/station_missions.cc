// Station, mission control's edges (server/core/mission_control.h): new
// planning maps to the dashboards and to mission control, commands issued and
// shown, what mission control sees of a robot.

#include "common/logging.h"
#include "common/time.h"
#include "robot-link/protocol/codec.h"
#include "server/app/station.h"
#include "server/core/wall_clock.h"
#include "server/live/frames.h"
#include "server/views/mission_views.h"

namespace canary::server {

using Json = nlohmann::json;

void Station::OnPlanningMap(std::shared_ptr<const mapping::PlanningMap> map) {
  display_.ShowPlanningMap(*map);
  missions_->OnPlanningMap(std::move(map));
}

Result<storage::CommandRecord> Station::OperatorCommand(
    const std::string& id, const robot_link::CommandArgs& args,
    const Actor& actor) {
  RobotState& robot = *link_->robots.Find(id);  // Known: the API checked first.
  if (!robot.connected()) {
    return MakeError(
        "robot_not_connected",
        "robot '" + id + "' is not connected; the command was not sent");
  }
  auto c = IssueCommand(robot, args, actor);
  if (c && c->command != "set_thresholds") {
    missions_->OperatorCommanded(
        id, c->command + " (#" + std::to_string(c->id) + ")");
  }
  return c;
}

Result<storage::CommandRecord> Station::IssueCommand(
    RobotState& robot, const robot_link::CommandArgs& args,
    const Actor& actor) {
  auto c = core_->commands.Issue(robot.view.id, args, actor.name);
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
  display_.ShowCommand(*c);
  return c;
}

}  // namespace canary::server
