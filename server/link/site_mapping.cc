#include "server/link/site_mapping.h"

#include <chrono>
#include <cmath>

#include "common/logging.h"
#include "mapping/features/known_rigs.h"
#include "server/core/gas_alarms.h"

namespace canary::server {

SiteMapping::SiteMapping(SiteMappingOptions options, Deps deps)
    : options_(std::move(options)),
      deps_(std::move(deps)),
      grid_(options_.grid),
      odometry_map_(options_.grid) {}

void SiteMapping::AddScan(RobotState& robot,
                          const robot_link::LaserScanMessage& msg, bool shed) {
  if (shed) {
    counters_.scans_shed++;
    return;
  }
  // Ground robots map through SLAM; a flying robot's 2D scans go in at its
  // odometry pose (no 2D SLAM for 3D motion).
  if (slam_ != nullptr && robot.view.kind == robot_link::RobotKind::kUgv) {
    if (!robot.track.has_odometry()) {
      counters_.scans_without_pose++;  // The filter needs odometry.
      return;
    }
    // The filter wants raw motion: odometry, uncorrected.
    const auto odometry = deps_.motion->OdometryPoseAt(robot, msg.scan.stamp);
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
  const auto pose = deps_.motion->PoseAt(robot, msg.scan.stamp);
  if (!pose) {
    counters_.scans_without_pose++;  // Nothing to place it with yet.
    return;
  }
  const mapping::Pose2D at{pose->x_m, pose->y_m, pose->yaw_rad};
  if (slam_ == nullptr) {
    counters_.grid_cells_dropped +=
        static_cast<uint64_t>(grid_.InsertScan(at, msg.scan));
  } else {
    counters_.grid_cells_dropped +=
        static_cast<uint64_t>(odometry_map_.InsertScan(at, msg.scan));
    ComposeSiteTiles(odometry_map_.TakeDirtyTiles());
  }
  counters_.scans_inserted++;
}

void SiteMapping::ComposeSiteTiles(
    const std::vector<mapping::TileIndex>& tiles) {
  std::vector<const mapping::OccupancyGrid*> maps = {&odometry_map_};
  for (const auto& [id, r] : *deps_.robots)
    if (r.slam_map) maps.push_back(&*r.slam_map);
  const auto tile_cells = static_cast<uint64_t>(options_.grid.tile_cells);
  for (const auto& tile : tiles) {
    if (!grid_.SetTileToSum(tile, maps))
      counters_.grid_cells_dropped += tile_cells * tile_cells;
  }
}

void SiteMapping::ApplySlamUpdate(SlamUpdate update) {
  RobotState* found = deps_.robots->Find(update.robot);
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
                        after[i].pose.y_m - before[i].pose.y_m) >
             options_.trail_redraw_m;
    if (redraw && i > 0) redraw_from_t_s = after[i - 1].t_s;
  }
  if (redraw) {
    robot.trajectory.clear();
    for (const auto& p : after)
      robot.trajectory.push_back({p.pose.x_m, p.pose.y_m});
    robot.trail_pending =
        Decimate(robot.trajectory, options_.redrawn_trail_points);
    robot.trail_reset = true;
  } else {
    for (std::size_t i = before.size(); i < after.size(); ++i) {
      robot.trajectory.push_back({after[i].pose.x_m, after[i].pose.y_m});
      robot.trail_pending.push_back(robot.trajectory.back());
    }
  }
  if (robot.trajectory.size() > options_.max_trail_points)
    robot.trajectory =
        Decimate(robot.trajectory, options_.max_trail_points / 2);
  robot.slam_trajectory = std::move(update.trajectory);
  if (redraw) ReplaceAlongTrajectory(robot, redraw_from_t_s);

  if (!update.map_patch) return;
  if (!robot.slam_map) robot.slam_map.emplace(options_.grid);
  std::vector<mapping::TileIndex> touched = update.map_patch->AllTiles();
  touched.insert(touched.end(), update.map_removed.begin(),
                 update.map_removed.end());
  robot.slam_map->ApplyPatch(std::move(*update.map_patch), update.map_removed);
  robot.slam_map->TakeDirtyTiles();  // Only the site map's are sent.
  ComposeSiteTiles(touched);
}

void SiteMapping::ReplaceAlongTrajectory(RobotState& robot, double from_t_s) {
  const auto& trajectory = robot.slam_trajectory;
  if (trajectory.size() < 2) return;
  deps_.gas->MoveAlongTrajectory(
      robot.gas, from_t_s, [&](double t_s, double max_gap_s) {
        return mapping::PoseOnTrajectory(trajectory, t_s, max_gap_s);
      });
  deps_.alarms->ForEachInMemory([&](storage::AlarmRecord& a) {
    // An alarm of unknown position stays unknown: its reading could not
    // be placed, and the trajectory across that moment is a guess.
    if (a.robot != robot.view.id || a.source != "station" || a.id <= 0 ||
        a.boot_id != robot.boot_id || !a.position_known) {
      return;
    }
    const double t_s = ToUnixSeconds(a.robot_time);
    const auto pose = mapping::PoseOnTrajectory(trajectory, t_s);
    if (!pose || std::hypot(pose->x_m - a.x_m, pose->y_m - a.y_m) <
                     options_.alarm_move_m) {
      return;
    }
    a.x_m = pose->x_m;
    a.y_m = pose->y_m;
    // The peak's moment on the robot's clock.
    const double peak_t_s =
        t_s + std::chrono::duration<double>(a.peak_time - a.time).count();
    if (const auto peak = mapping::PoseOnTrajectory(trajectory, peak_t_s);
        peak && a.peak_position_known) {
      a.peak_x_m = peak->x_m;
      a.peak_y_m = peak->y_m;
    }
    PlaceInWgs84(deps_.site_frame->frame(), a);
    if (auto s = deps_.store->UpdateAlarmPosition(a); !s) {
      deps_.health->Failed(s.error().message);
      return;
    }
    counters_.alarms_moved++;
    if (deps_.alarm_moved) deps_.alarm_moved(a);
  });
}

void SiteMapping::AddCloud(RobotState& robot, const robot_link::Envelope& env,
                           const robot_link::PointCloud& cloud) {
  // The sensor at the robot's base, level: the base pose at the cloud's
  // stamp (SLAM-corrected for a ground robot, odometry with height for a
  // UAV) moves the points into the site frame.
  const std::optional<Pose3> pose = deps_.motion->PoseAt(robot, env.stamp);
  if (!pose) {
    counters_.clouds_without_pose++;
    return;
  }
  const double c = std::cos(pose->yaw_rad), s = std::sin(pose->yaw_rad);
  const std::size_t stride = cloud.has_intensity ? 4 : 3;
  std::vector<Eigen::Vector3f> points;
  points.reserve(cloud.points());
  for (std::size_t i = 0; i + 2 < cloud.values.size(); i += stride) {
    const double x = cloud.values[i], y = cloud.values[i + 1],
                 z = cloud.values[i + 2];
    if (!std::isfinite(x)) continue;  // An organized cloud's hole.
    if (cloud.in_site_frame) {
      points.emplace_back(static_cast<float>(x), static_cast<float>(y),
                          static_cast<float>(z));
    } else {
      points.emplace_back(static_cast<float>(pose->x_m + c * x - s * y),
                          static_cast<float>(pose->y_m + s * x + c * y),
                          static_cast<float>(pose->z_m + z));
    }
  }
  deps_.site3d->SubmitCloud(robot.view.id,
                            Eigen::Vector3d(pose->x_m, pose->y_m, pose->z_m),
                            std::move(points));
}

void SiteMapping::AddStereoFrame(RobotState& robot,
                                 const robot_link::Envelope& env,
                                 const robot_link::StereoFrame& frame) {
  const std::optional<mapping::StereoRig> rig =
      mapping::KnownStereoRig(frame.calibration);
  if (!rig) {
    if (counters_.stereo_unknown_calibration++ == 0) {
      CANARY_LOG(Warning) << "robot " << robot.view.id
                          << ": stereo frames of unknown calibration '"
                          << frame.calibration << "' are not mapped";
    }
    return;
  }
  const std::optional<Pose3> pose = deps_.motion->PoseAt(robot, env.stamp);
  if (!pose) {
    counters_.stereo_frames_without_pose++;
    return;
  }
  EncodedStereoFrame e;
  e.robot = robot.view.id;
  e.encoding = frame.encoding == robot_link::ImageEncoding::kMono8 ? "mono8"
               : frame.encoding == robot_link::ImageEncoding::kPng ? "png"
                                                                   : "jpeg";
  e.width = frame.width;
  e.height = frame.height;
  e.left = frame.left;
  e.right = frame.right;
  e.rig = *rig;
  e.site_T_base.linear() =
      Eigen::AngleAxisd(pose->yaw_rad, Eigen::Vector3d::UnitZ())
          .toRotationMatrix();
  e.site_T_base.translation() =
      Eigen::Vector3d(pose->x_m, pose->y_m, pose->z_m);
  e.t_s = ToUnixSeconds(env.stamp);
  deps_.vision->Submit(std::move(e));
}

std::string SiteMapping::ApplyVisualPose(const std::string& robot_id,
                                         const mapping::Pose2D& seen,
                                         double frame_t_s) {
  const RobotState* robot = deps_.robots->Find(robot_id);
  if (slam_ == nullptr || robot == nullptr ||
      robot->view.kind != robot_link::RobotKind::kUgv ||
      !robot->track.has_odometry()) {
    return "refused: the robot has no laser SLAM to correct";
  }
  const auto at_frame =
      deps_.motion->OdometryPoseAt(*robot, FromUnixSeconds(frame_t_s));
  if (!at_frame) return "refused: no odometry at the frame's time";
  const Pose3& now = robot->track.latest_odometry();
  const mapping::Pose2D moved = mapping::Compose(
      mapping::Inverse({at_frame->x_m, at_frame->y_m, at_frame->yaw_rad}),
      {now.x_m, now.y_m, now.yaw_rad});
  const mapping::Pose2D hint = mapping::Compose(seen, moved);
  slam_->Reset(robot_id, hint);
  CANARY_LOG(Info) << "robot " << robot_id
                   << ": SLAM restarted at the visual pose (" << hint.x_m
                   << ", " << hint.y_m << ")";
  return "applied";
}

}  // namespace canary::server
