// Station, laser SLAM and the site frame: scans into the maps, the SLAM
// worker's updates (the past re-placed), GPS fixes for the tie to WGS84.

#include <boost/beast/http.hpp>
#include <cmath>
#include <limits>

#include "common/logging.h"
#include "server/app/station.h"
#include "server/app/station_internal.h"
#include "server/live/frames.h"

namespace canary::server {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using Json = nlohmann::json;
using robot_link::RobotKind;
using station_internal::Decimate;
using station_internal::kAlarmMoveM;
using station_internal::kMaxTrajectoryPoints;
using station_internal::kSnapshotTrajectoryPoints;
using station_internal::kTrailRedrawM;
using station_internal::PoseOnTrajectory;

void Station::HandleScan(RobotState& robot,
                         const robot_link::LaserScanMessage& msg) {
  if (shed_this_scan_) {
    counters_.scans_shed++;
    return;
  }
  // Ground robots map through SLAM; a flying robot's 2D scans go in at its
  // odometry pose (no 2D SLAM for 3D motion).
  if (slam_ && robot.view.kind == robot_link::RobotKind::kUgv) {
    if (!robot.track.has_odometry()) {
      counters_.scans_without_pose++;  // The filter needs odometry.
      return;
    }
    // The filter wants raw motion: odometry, uncorrected.
    const auto odometry = OdometryPoseAt(robot, msg.scan.stamp);
    if (!odometry) {
      counters_.scans_without_pose++;  // Stamped before the history.
      return;
    }
    slam_->Submit(robot.view.id, msg.scan,
                  {odometry->x_m, odometry->y_m, odometry->yaw_rad},
                  ToUnixSeconds(msg.scan.stamp));
    counters_.scans_inserted++;
    return;
  }
  const auto pose = PoseAt(robot, msg.scan.stamp);
  if (!pose) {
    counters_.scans_without_pose++;  // Nothing to place it with yet.
    return;
  }
  const mapping::Pose2D at{pose->x_m, pose->y_m, pose->yaw_rad};
  if (!slam_) {
    counters_.grid_cells_dropped +=
        static_cast<uint64_t>(grid_.InsertScan(at, msg.scan));
  } else {
    counters_.grid_cells_dropped +=
        static_cast<uint64_t>(odometry_map_.InsertScan(at, msg.scan));
    ComposeSiteTiles(odometry_map_.TakeDirtyTiles());
  }
  counters_.scans_inserted++;
}

void Station::ComposeSiteTiles(const std::vector<mapping::TileIndex>& tiles) {
  std::vector<const mapping::OccupancyGrid*> maps = {&odometry_map_};
  for (const auto& [id, r] : robots_)
    if (r.slam_map) maps.push_back(&*r.slam_map);
  const auto tile_cells = static_cast<uint64_t>(config_.grid.tile_cells);
  for (const auto& tile : tiles) {
    if (!grid_.SetTileToSum(tile, maps))
      counters_.grid_cells_dropped += tile_cells * tile_cells;
  }
}

void Station::ApplySlamUpdate(SlamUpdate update) {
  RobotState* found = robots_.Find(update.robot);
  if (found == nullptr) return;
  RobotState& robot = *found;
  robot.track.set_map_from_odometry(update.map_from_odometry);
  if (robot.track.has_odometry())
    robot.view.pose = robot.track.Corrected(robot.track.latest_odometry());
  const mapping::Pose2D odometry = mapping::Compose(
      mapping::Inverse(update.map_from_odometry), update.pose_in_map);
  robot.view.slam = RobotView::Slam{
      update.particles,
      update.stats.processed,
      update.stats.resamplings,
      update.stats.last_neff,
      std::hypot(update.pose_in_map.x_m - odometry.x_m,
                 update.pose_in_map.y_m - odometry.y_m),
      mapping::NormalizeAngle(update.pose_in_map.yaw_rad - odometry.yaw_rad)};
  robot.dirty = true;

  // The trail: extended while the past stays put; redrawn when the filter
  // moved it (a loop closed, another particle became the best).
  const auto& before = robot.slam_trajectory;
  const auto& after = update.trajectory;
  bool redraw = robot.slam_trajectory.empty() || after.size() < before.size();
  // The robot time from which the past changed (the node before the first
  // that moved): readings before it stay where they are.
  double redraw_from_t_s = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; !redraw && i < before.size(); ++i) {
    redraw = std::hypot(after[i].pose.x_m - before[i].pose.x_m,
                        after[i].pose.y_m - before[i].pose.y_m) > kTrailRedrawM;
    if (redraw && i > 0) redraw_from_t_s = after[i - 1].t_s;
  }
  if (redraw) {
    robot.trajectory.clear();
    for (const auto& p : after)
      robot.trajectory.push_back({p.pose.x_m, p.pose.y_m});
    robot.trail_pending = Decimate(robot.trajectory, kSnapshotTrajectoryPoints);
    robot.trail_reset = true;
  } else {
    for (std::size_t i = before.size(); i < after.size(); ++i) {
      robot.trajectory.push_back({after[i].pose.x_m, after[i].pose.y_m});
      robot.trail_pending.push_back(robot.trajectory.back());
    }
  }
  if (robot.trajectory.size() > kMaxTrajectoryPoints)
    robot.trajectory = Decimate(robot.trajectory, kMaxTrajectoryPoints / 2);
  robot.slam_trajectory = std::move(update.trajectory);
  if (redraw) ReplaceAlongTrajectory(robot, redraw_from_t_s);

  if (!update.map_patch) return;
  if (!robot.slam_map) robot.slam_map.emplace(config_.grid);
  std::vector<mapping::TileIndex> touched = update.map_patch->AllTiles();
  touched.insert(touched.end(), update.map_removed.begin(),
                 update.map_removed.end());
  robot.slam_map->ApplyPatch(std::move(*update.map_patch), update.map_removed);
  robot.slam_map->TakeDirtyTiles();  // Only the site map's are sent.
  ComposeSiteTiles(touched);
}

void Station::ReplaceAlongTrajectory(RobotState& robot, double from_t_s) {
  const auto& trajectory = robot.slam_trajectory;
  if (trajectory.size() < 2) return;
  gas_pipeline_->MoveAlongTrajectory(
      robot.gas, from_t_s, [&](double t_s, double max_gap_s) {
        return PoseOnTrajectory(trajectory, t_s, max_gap_s);
      });
  alarms_->ForEachInMemory([&](storage::AlarmRecord& a) {
    // An alarm of unknown position stays unknown: its reading could not
    // be placed, and the trajectory across that moment is a guess.
    if (a.robot != robot.view.id || a.source != "station" || a.id <= 0 ||
        a.boot_id != robot.boot_id || !a.position_known) {
      return;
    }
    const double t_s = ToUnixSeconds(a.robot_time);
    const auto pose = PoseOnTrajectory(trajectory, t_s);
    if (!pose || std::hypot(pose->x_m - a.x_m, pose->y_m - a.y_m) < kAlarmMoveM)
      return;
    a.x_m = pose->x_m;
    a.y_m = pose->y_m;
    // The peak's moment on the robot's clock.
    const double peak_t_s =
        t_s + std::chrono::duration<double>(a.peak_time - a.time).count();
    if (const auto peak = PoseOnTrajectory(trajectory, peak_t_s);
        peak && a.peak_position_known) {
      a.peak_x_m = peak->x_m;
      a.peak_y_m = peak->y_m;
    }
    PlaceInWgs84(site_frame_->frame(), a);
    if (auto s = store_.UpdateAlarmPosition(a); !s) {
      storage_health_.Failed(s.error().message);
      return;
    }
    counters_.alarms_moved++;
    live_.Broadcast(AlarmFrame(a, AlarmShown::kUpdated, true), false);
  });
}

void Station::HandleGpsFix(RobotState& robot, const robot_link::Envelope& env,
                           const robot_link::GpsFix& fix) {
  robot.view.gps = fix;
  // The latest fix itself, kept past later no-fix messages: a reading of
  // its moment is placed by it.
  if (fix.status != robot_link::GpsStatus::kNoFix) {
    robot.track.AddFix(env.stamp, fix, robot.session_id);
  }
  robot.dirty = true;
  if (!config_.site_fit.enabled || fix.status == robot_link::GpsStatus::kNoFix)
    return;
  if (auto pose = PoseAt(robot, env.stamp)) {
    site_frame_->AddFix(robot.view.id, *pose, fix, ToUnixSeconds(env.stamp));
  }
}

}  // namespace canary::server
