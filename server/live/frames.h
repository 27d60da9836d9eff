// Every frame the /live feed sends (docs/live-protocol.md), built from the
// station's plain values in one place: the hello and the snapshot a
// dashboard starts from, then robots, gas readings, alarms through their
// lifecycle, commands, missions, planning maps and stats. Any thread; pure.
#ifndef CANARY_SERVER_LIVE_FRAMES_H_
#define CANARY_SERVER_LIVE_FRAMES_H_

#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "common/time.h"
#include "mapping/gas/gas_alarm_rules.h"
#include "mapping/grid/occupancy_grid.h"
#include "mapping/planning/path_planner.h"
#include "server/core/gas_pipeline.h"
#include "server/core/gas_sensors.h"
#include "server/core/mission.h"
#include "server/core/robot_view.h"
#include "server/core/site_frame_service.h"
#include "storage/station_store.h"

namespace canary::server {

// Each point of a trail: [x_m, y_m] in the site frame.
using Trail = std::vector<std::array<double, 2>>;

// What the dashboard learns first: the station's version, the grid's
// geometry, the site frame's tie, the alarm thresholds, the server's time.
struct HelloInfo {
  std::string version;
  mapping::OccupancyGridOptions grid;
  SiteFrameService::View site;
  std::vector<mapping::GasThresholds> thresholds;
  Time server_time{};
};
std::string HelloFrame(const HelloInfo& hello);

// One robot of the snapshot: its state, its sensors' panel, its trail
// (already thinned to what a frame carries).
struct SnapshotRobot {
  const RobotView* view = nullptr;
  std::vector<SensorPanel> sensors;
  Trail trajectory;
};
// The whole state a dashboard (re)starts from. 'alarms' are the recent ones
// as held (id 0: refused by the database, shown with "stored": false).
std::string SnapshotFrame(const std::vector<SnapshotRobot>& robots,
                          const std::vector<const Mission*>& missions,
                          std::optional<uint64_t> planning_version,
                          const std::vector<storage::AlarmRecord>& alarms,
                          const std::vector<storage::CommandRecord>& commands);

// A robot's state and its trail since its last frame; 'trail_reset': the
// trail replaces the dashboard's (a loop closure moved the past).
std::string RobotFrame(const RobotView& robot,
                       const std::vector<SensorPanel>& sensors,
                       const Trail& trail, bool trail_reset);

// An accepted gas reading, placed or not.
std::string GasFrame(const GasShown& reading);

// An alarm raised ("alarm"), changed ("alarm_update": a new level or peak,
// cleared, moved by SLAM) or acknowledged ("alarm_ack"). 'stored': whether
// the database has it (false: shown anyway, its id null); none: not said.
enum class AlarmShown { kRaised, kUpdated, kAcknowledged };
std::string AlarmFrame(const storage::AlarmRecord& alarm, AlarmShown how,
                       std::optional<bool> stored);

std::string CommandFrame(const storage::CommandRecord& command);
std::string MissionFrame(const Mission& mission);
// A new planning map, in brief (the dashboard fetches the map itself).
std::string PlanningFrame(const mapping::PlanningMap& map);
// The station's health (its /api/health body) at 'now'.
std::string StatsFrame(nlohmann::json health, Time now);

}  // namespace canary::server

#endif  // CANARY_SERVER_LIVE_FRAMES_H_
