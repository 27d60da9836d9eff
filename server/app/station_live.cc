// Station, what goes to the live feed (/live) and /api/health: the
// snapshot, robots and tiles at their rates, acks at theirs, lagging
// dashboards resynced, the stats; the frames are server/live/frames.h, the
// health body server/app/health.h.

#include <boost/beast/http.hpp>

#include "common/logging.h"
#include "robot-link/protocol/codec.h"
#include "server/app/station.h"
#include "server/app/station_internal.h"
#include "server/core/wall_clock.h"
#include "server/views/views_3d.h"

namespace canary::server {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using Json = nlohmann::json;
using robot_link::RobotKind;
using station_internal::kSnapshotCommands;
using station_internal::kSnapshotTrajectoryPoints;
using station_internal::kTilesPerFrame;

void Station::SendLiveSnapshot(
    const std::shared_ptr<WebSocketSession>& session) {
  auto send = [&](std::string frame) {
    session->Send(std::make_shared<const std::string>(std::move(frame)), true);
  };
  send(HelloFrame({CANARY_VERSION, config_.grid, site_frame_->view(),
                   config_.thresholds, Now()}));
  std::vector<SnapshotRobot> robots;
  for (const auto& [id, r] : robots_) {
    robots.push_back({&r.view, SensorsOf(r),
                      Decimate(r.trajectory, kSnapshotTrajectoryPoints)});
  }
  std::vector<storage::CommandRecord> commands;
  if (auto list = store_.ListCommands("", kSnapshotCommands)) {
    commands = std::move(*list);
  } else {
    storage_health_.Failed(list.error().message);
  }
  std::vector<const Mission*> missions;
  for (const auto& [id, m] : missions_->missions()) missions.push_back(&m);
  const auto& planning = missions_->planning_map();
  send(SnapshotFrame(
      robots, missions,
      planning ? std::optional<uint64_t>(planning->version) : std::nullopt,
      {alarms_->recent().begin(), alarms_->recent().end()}, commands));
  for (auto& f : TileFrames(mapping_->grid(), mapping_->grid().AllTiles(),
                            kTilesPerFrame))
    send(std::move(f));
}

void Station::FlushRobots() {
  alarms_->RetryUnstored();
  link_->SendAcks();
  for (auto& [id, r] : robots_) {
    if (!r.dirty) continue;
    r.dirty = false;
    live_.Broadcast(
        RobotFrame(r.view, SensorsOf(r), r.trail_pending, r.trail_reset),
        false);
    r.trail_pending.clear();
    r.trail_reset = false;
  }
}

void Station::FlushTiles() {
  const auto dirty = mapping_->grid().TakeDirtyTiles();
  if (!dirty.empty()) ++site_map_version_;
  for (auto& f : TileFrames(mapping_->grid(), dirty, kTilesPerFrame))
    live_.Broadcast(std::move(f), false);
  SubmitPlanningMap();
}

void Station::ResyncLaggingDashboards() {
  // A dashboard that lost frames (slow link) has holes in its map and
  // trails; send it the whole state again, which it takes as a reset.
  for (const auto& s : live_.TakeLagging()) {
    CANARY_LOG(Info) << "dashboard " << s->remote()
                     << " fell behind: sending the full state again";
    SendLiveSnapshot(s);
  }
}

void Station::BroadcastStats() {
  counters_.live_frames_dropped = live_.dropped_frames();
  live_.Broadcast(StatsFrame(HealthJson(), Now()), false);
}

Json Station::HealthJson() const {
  HealthSources h;
  h.station = &counters_;
  h.link = &link_->counters();
  h.motion = &motion_->counters();
  h.mapping = &mapping_->counters();
  h.storage = &storage_health_;
  h.alarms = &*alarms_;
  h.gas_alarms = &*gas_alarms_;
  h.gas = &*gas_pipeline_;
  h.sensors = &gas_sensors_;
  h.readings = &*readings_;
  h.site_frame = &*site_frame_;
  h.api = &api_counters_;
  h.missions = &*missions_;
  h.planning = planning_.get();
  h.planner = config_.missions.planner;
  h.slam = slam_.get();
  h.grid = &mapping_->grid();
  h.auth = auth_.get();
  h.connection_limit = connection_limit_.get();
  h.http = http_counters_.get();
  h.site3d = site3d_->Health();
  h.vision = vision_->Health();
  for (const auto& [id, r] : robots_) {
    if (r.view.connected) h.connected_robots.push_back(id);
  }
  h.rejected_by_code = link_->rejected_by_code();
  h.live_clients = live_.size();
  h.uptime_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started_)
          .count();
  return server::HealthJson(h);
}

}  // namespace canary::server
