// Station, mission control's edges (server/core/mission_control.h): the
// site map handed to the planner, new planning maps to the dashboards and
// to mission control, commands issued and shown, what mission control sees
// of a robot, the gas map to keep out of (rendered now).

#include <limits>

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
  const RobotState* robot = robots_.Find(robot_id);
  if (robot == nullptr) return std::nullopt;
  return server::MissionRobotOf(*robot);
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

Result<mapping::GasAvoidance> Station::GasAvoidanceFor(
    const GasAvoidanceRequest& request) const {
  mapping::GasAvoidance a;
  a.level = request.above;
  a.sigmas = request.sigmas.value_or(config_.missions.gas_sigmas);
  // Rendering caches per gas version; the cast is for that cache only.
  auto rendered = const_cast<GasMaps&>(gas_maps_).Render(
      request.gas, std::numeric_limits<double>::quiet_NaN());
  if (!rendered) {
    return MakeError("bad_field", "no gas map for '" + request.gas +
                                      "': " + rendered.error().message);
  }
  a.gas = (*rendered)->raster;
  return a;
}

}  // namespace canary::server
