#include "server/live/frames.h"

#include "common/rounding.h"
#include "server/views/json_views.h"
#include "server/views/mission_views.h"

namespace canary::server {

using Json = nlohmann::json;

std::string HelloFrame(const HelloInfo& hello) {
  Json thresholds = Json::array();
  for (const auto& t : hello.thresholds) {
    thresholds.push_back({{"gas", t.gas},
                          {"unit", t.unit},
                          {"direction", t.oxygen ? "o2" : "rising"},
                          {"a1", t.a1},
                          {"a2", t.a2},
                          {"idlh", t.idlh ? Json(*t.idlh) : Json(nullptr)}});
  }
  return Dump({{"type", "hello"},
               {"version", hello.version},
               {"grid",
                {{"resolution_m", hello.grid.resolution_m},
                 {"tile_cells", hello.grid.tile_cells}}},
               {"site", SiteFrameJson(hello.site)},
               {"thresholds", std::move(thresholds)},
               {"server_time", FormatIso8601(hello.server_time)}});
}

std::string SnapshotFrame(const std::vector<SnapshotRobot>& robots,
                          const std::vector<const Mission*>& missions,
                          std::optional<uint64_t> planning_version,
                          const std::vector<storage::AlarmRecord>& alarms,
                          const std::vector<storage::CommandRecord>& commands) {
  Json robot_list = Json::array();
  Json trajectories = Json::object();
  for (const SnapshotRobot& r : robots) {
    robot_list.push_back(RobotJson(*r.view, r.sensors));
    trajectories[r.view->id] = PointsJson(r.trajectory);
  }
  Json alarm_list = Json::array();
  for (const auto& a : alarms) {
    Json j = AlarmJson(a);
    j["stored"] = a.id != 0;  // Refused by the database: shown, flagged.
    if (a.id == 0) j["id"] = nullptr;
    alarm_list.push_back(std::move(j));
  }
  Json command_list = Json::array();
  for (const auto& c : commands) command_list.push_back(CommandJson(c));
  Json mission_list = Json::array();
  for (const Mission* m : missions) mission_list.push_back(MissionJson(*m));
  return Dump({{"type", "snapshot"},
               {"robots", std::move(robot_list)},
               {"missions", std::move(mission_list)},
               {"planning_version",
                planning_version ? Json(*planning_version) : Json(nullptr)},
               {"alarms", std::move(alarm_list)},
               {"commands", std::move(command_list)},
               {"trajectories", std::move(trajectories)}});
}

std::string RobotFrame(const RobotView& robot,
                       const std::vector<SensorPanel>& sensors,
                       const Trail& trail, bool trail_reset) {
  Json frame = {{"type", "robot"},
                {"robot", RobotJson(robot, sensors)},
                {"trail", PointsJson(trail)}};
  if (trail_reset) frame["trail_reset"] = true;
  return Dump(frame);
}

std::string GasFrame(const GasShown& g) {
  const auto& w = g.where;
  auto place = [&](double v) {
    return w ? Json(RoundToPlaces(v, 3)) : Json(nullptr);
  };
  return Dump({{"type", "gas"},
               {"robot", g.robot},
               {"gas", g.gas},
               {"value", g.value},
               {"unit", g.unit},
               {"stamp", FormatIso8601(g.stamp)},
               {"seq", g.seq},
               {"x_m", place(w ? w->x_m : 0)},
               {"y_m", place(w ? w->y_m : 0)},
               {"z_m", place(w ? w->z_m : 0)},
               {"placement", g.placement},
               {"sensor_id", g.sensor_id},
               {"calibration_id", g.calibration_id},
               {"sensor_flags", g.flags}});
}

std::string AlarmFrame(const storage::AlarmRecord& alarm, AlarmShown how,
                       std::optional<bool> stored) {
  Json j = AlarmJson(alarm);
  if (stored) {
    j["stored"] = *stored;
    if (!*stored) j["id"] = nullptr;
  }
  const char* type = how == AlarmShown::kRaised    ? "alarm"
                     : how == AlarmShown::kUpdated ? "alarm_update"
                                                   : "alarm_ack";
  return Dump({{"type", type}, {"alarm", std::move(j)}});
}

std::string CommandFrame(const storage::CommandRecord& command) {
  return Dump({{"type", "command"}, {"command", CommandJson(command)}});
}

std::string MissionFrame(const Mission& mission) {
  return Dump({{"type", "mission"}, {"mission", MissionJson(mission)}});
}

std::string PlanningFrame(const mapping::PlanningMap& map) {
  return Dump({{"type", "planning"},
               {"version", map.version},
               {"objects", map.objects.size()},
               {"shapes", map.shapes.size()},
               {"waypoints", map.graph.nodes.size()},
               {"edges", map.graph.edges.size()}});
}

std::string StatsFrame(Json health, Time now) {
  health["type"] = "stats";
  health["server_time"] = FormatIso8601(now);
  return Dump(health);
}

}  // namespace canary::server
