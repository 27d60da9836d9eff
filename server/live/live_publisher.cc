#include "server/live/live_publisher.h"

#include <algorithm>
#include <optional>

#include "common/logging.h"
#include "server/link/robot_motion.h"
#include "server/live/frames.h"
#include "server/views/json_views.h"

namespace canary::server {

std::vector<std::shared_ptr<const std::string>>
LivePublisher::SnapshotFrames() {
  std::vector<std::shared_ptr<const std::string>> frames;
  auto add = [&](std::string frame) {
    frames.push_back(std::make_shared<const std::string>(std::move(frame)));
  };
  add(HelloFrame({deps_.version, deps_.grid_options, deps_.site_frame->view(),
                  deps_.thresholds, deps_.clock->Now()}));
  std::vector<SnapshotRobot> robots;
  for (const auto& [id, r] : *deps_.robots) {
    robots.push_back({&r.view, deps_.sensors_of(r),
                      Decimate(r.trajectory, options_.snapshot_trail_points)});
  }
  std::vector<storage::CommandRecord> commands;
  if (auto list = deps_.store->ListCommands("", options_.snapshot_commands)) {
    commands = std::move(*list);
  } else {
    deps_.health->Failed(list.error().message);
  }
  std::vector<const Mission*> missions;
  for (const auto& [id, m] : deps_.missions->missions()) missions.push_back(&m);
  const auto& planning = deps_.missions->planning_map();
  const auto& recent = deps_.alarms->recent();
  add(SnapshotFrame(
      robots, missions,
      planning ? std::optional<uint64_t>(planning->version) : std::nullopt,
      {recent.begin(), recent.end()}, commands));
  for (auto& f : TileFrames(*deps_.grid, deps_.grid->AllTiles(),
                            options_.tiles_per_frame)) {
    add(std::move(f));
  }
  return frames;
}

void LivePublisher::SendSnapshot(
    const std::shared_ptr<WebSocketSession>& session) {
  SendSnapshot(std::vector<std::shared_ptr<WebSocketSession>>{session});
}

void LivePublisher::SendSnapshot(
    const std::vector<std::shared_ptr<WebSocketSession>>& sessions) {
  if (sessions.empty()) return;
  const auto frames = SnapshotFrames();
  for (const auto& s : sessions)
    for (const auto& f : frames) s->Send(f, true);
}

void LivePublisher::FlushRobots() {
  for (auto& [id, r] : *deps_.robots) {
    if (!r.dirty) continue;
    r.dirty = false;
    deps_.feed->Broadcast(
        RobotFrame(r.view, deps_.sensors_of(r), r.trail_pending, r.trail_reset),
        false);
    r.trail_pending.clear();
    r.trail_reset = false;
  }
}

void LivePublisher::RobotTick() {
  if (++robot_ticks_ % robot_tick_divisor_ == 0) FlushRobots();
}

void LivePublisher::AdaptRobotRate() {
  const auto losing = deps_.feed->TakeLosing();
  // More than half: the station or its machine cannot keep up. Fewer are
  // slow links, which their own queues take care of.
  if (2 * losing.losing > losing.of) {
    quiet_stats_ = 0;
    const int slower = std::min(options_.max_robot_tick_divisor,
                                2 * robot_tick_divisor_.load());
    if (slower != robot_tick_divisor_.load()) {
      robot_tick_divisor_ = slower;
      CANARY_LOG(Warning) << losing.losing << " of " << losing.of
                          << " dashboards are losing frames: robot updates "
                             "slowed to one every "
                          << robot_tick_divisor_ << " ticks";
    }
    return;
  }
  if (robot_tick_divisor_ > 1 &&
      ++quiet_stats_ >= options_.quiet_stats_to_speed_up) {
    quiet_stats_ = 0;
    robot_tick_divisor_ = std::max(1, robot_tick_divisor_.load() / 2);
    CANARY_LOG(Info) << "dashboards keep up again: robot updates every "
                     << robot_tick_divisor_ << " ticks";
  }
}

bool LivePublisher::FlushTiles() {
  const auto dirty = deps_.grid->TakeDirtyTiles();
  for (auto& f : TileFrames(*deps_.grid, dirty, options_.tiles_per_frame)) {
    deps_.feed->Broadcast(std::move(f), false);
  }
  return !dirty.empty();
}

void LivePublisher::ResyncLagging() {
  // A dashboard that lost frames (slow link) has holes in its map and
  // trails; the whole state again, which it takes as a reset.
  const auto lagging = deps_.feed->TakeLagging(deps_.clock->SteadyNow(),
                                               options_.min_resync_interval);
  for (const auto& s : lagging) {
    CANARY_LOG(Info) << "dashboard " << s->remote()
                     << " fell behind: sending the full state again";
  }
  SendSnapshot(lagging);
}

void LivePublisher::BroadcastStats(nlohmann::json health) {
  deps_.feed->Broadcast(StatsFrame(std::move(health), deps_.clock->Now()),
                        false);
}

}  // namespace canary::server
