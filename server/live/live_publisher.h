// What the dashboards on /live are sent, and when: the whole state to a
// dashboard that connects or fell behind (hello, snapshot, every map tile),
// each robot that changed at most 10 Hz (its trail as it grows, or redrawn
// after a loop closure), the map tiles that changed, the stats. The frames
// are live/frames.h; the feed's sessions live/live_feed.h. Pipeline
// thread; not thread-safe.
#ifndef CANARY_SERVER_LIVE_LIVE_PUBLISHER_H_
#define CANARY_SERVER_LIVE_LIVE_PUBLISHER_H_

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mapping/gas/gas_alarm_rules.h"
#include "mapping/grid/occupancy_grid.h"
#include "server/core/alarm_book.h"
#include "server/core/clock.h"
#include "server/core/gas_sensors.h"
#include "server/core/mission_control.h"
#include "server/core/site_frame_service.h"
#include "server/core/storage_health.h"
#include "server/link/robot_registry.h"
#include "server/live/live_feed.h"
#include "server/net/websocket_session.h"
#include "storage/station_store.h"

namespace canary::server {

struct LivePublisherOptions {
  std::size_t tiles_per_frame = 32;
  // A snapshot's trail per robot is thinned to this many points.
  std::size_t snapshot_trail_points = 5'000;
  int64_t snapshot_commands = 100;  // The newest, in the snapshot.
  // Robot frames go out every robot tick (100 ms in the station). While
  // more than half the dashboards lose frames (the station or the machine
  // cannot keep up, not one slow link), every 2nd, 4th... tick, at most
  // every max_robot_tick_divisor-th; the divisor halves again after
  // quiet_stats_to_speed_up stats ticks in which no more than half lost
  // any.
  int max_robot_tick_divisor = 5;
  int quiet_stats_to_speed_up = 5;
  // A dashboard that keeps losing frames is sent the whole state again at
  // most this often.
  std::chrono::steady_clock::duration min_resync_interval =
      std::chrono::seconds(10);
};

class LivePublisher {
 public:
  struct Deps {
    LiveFeed* feed = nullptr;
    RobotRegistry* robots = nullptr;
    mapping::OccupancyGrid* grid = nullptr;  // The site map.
    const AlarmBook* alarms = nullptr;       // The recent alarms.
    storage::StationStore* store = nullptr;  // The recent commands.
    StorageHealth* health = nullptr;
    const MissionControl* missions = nullptr;
    const SiteFrameService* site_frame = nullptr;
    const Clock* clock = nullptr;
    // The hello's constants: the station's version, the grid, the alarm
    // thresholds.
    std::string version;
    mapping::OccupancyGridOptions grid_options;
    std::vector<mapping::GasThresholds> thresholds;
    // A robot's gas sensors' panel now.
    std::function<std::vector<SensorPanel>(const RobotState&)> sensors_of;
  };

  // Everything in 'deps' outlives this.
  LivePublisher(LivePublisherOptions options, Deps deps)
      : options_(options), deps_(std::move(deps)) {}

  // The whole state to one dashboard, which takes it as a reset: hello,
  // snapshot (robots with their trails, missions, recent alarms and
  // commands), every tile. Must-deliver. Cost: the grid's tiles and one
  // database read.
  void SendSnapshot(const std::shared_ptr<WebSocketSession>& session);
  // The same to each of 'sessions', built once for all of them.
  void SendSnapshot(
      const std::vector<std::shared_ptr<WebSocketSession>>& sessions);
  // Every robot whose picture changed since the last call, to every
  // dashboard (droppable: a lagging one is resynced).
  void FlushRobots();
  // One robot tick: FlushRobots when robot frames are due (AdaptRobotRate).
  void RobotTick();
  // One stats tick: slows robot frames down while most dashboards lose
  // frames, speeds them up again once they keep up (logged either way).
  void AdaptRobotRate();
  // Robot frames go out every this many robot ticks (1 at full rate).
  int robot_tick_divisor() const { return robot_tick_divisor_.load(); }
  // The tiles that changed since the last call: whether there were any.
  bool FlushTiles();
  // The whole state again to each dashboard that lost frames (at most once
  // per min_resync_interval each). The state is built once for all of them.
  void ResyncLagging();
  // The stats frame (the /api/health body).
  void BroadcastStats(nlohmann::json health);

 private:
  // The frames of SendSnapshot, built once, to send to any number of
  // dashboards.
  std::vector<std::shared_ptr<const std::string>> SnapshotFrames();

  const LivePublisherOptions options_;
  const Deps deps_;
  // Written on the pipeline, read for /api/health from anywhere.
  std::atomic<int> robot_tick_divisor_{1};
  int robot_ticks_ = 0;
  int quiet_stats_ = 0;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_LIVE_LIVE_PUBLISHER_H_
