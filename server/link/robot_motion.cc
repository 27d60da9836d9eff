#include "server/link/robot_motion.h"

#include <cmath>

namespace canary::server {

std::vector<std::array<double, 2>> Decimate(
    const std::vector<std::array<double, 2>>& points, std::size_t max_points) {
  if (points.size() <= max_points) return points;
  std::vector<std::array<double, 2>> out;
  const double step =
      static_cast<double>(points.size()) / static_cast<double>(max_points);
  for (std::size_t i = 0; i < max_points; ++i) {
    out.push_back(points[static_cast<std::size_t>(i * step)]);
  }
  out.push_back(points.back());
  return out;
}

void RobotMotion::AddOdometry(RobotState& robot,
                              const robot_link::Envelope& env,
                              const robot_link::Odometry& odom) {
  robot.last_raw_odometry =
      RawOdometry{env.stamp, odom.x_m, odom.y_m, odom.yaw_rad};
  if (!robot.fusion) {
    robot.fusion.emplace(options_.fusion);
    if (robot.fusion_start) robot.fusion->StartWith(*robot.fusion_start);
    robot.fusion_start.reset();
  }
  const mapping::Pose2D fused =
      robot.fusion->AddOdometry({odom.x_m, odom.y_m, odom.yaw_rad});
  const Pose3 odometry_pose{fused.x_m, fused.y_m, odom.z_m, fused.yaw_rad};
  const Pose3 pose = robot.track.Corrected(odometry_pose);
  robot.view.pose = pose;
  robot.dirty = true;
  if (deps_.moved) deps_.moved(robot, pose, env.stamp);
  robot.track.AddOdometry(env.stamp, odometry_pose, robot.session_id);
  // The correction from the raw odometry to the site frame now (fusion and
  // SLAM), kept as it changes: it places the robot's own poses later.
  const mapping::Pose2D raw{odom.x_m, odom.y_m, odom.yaw_rad};
  const mapping::Pose2D correction = mapping::Compose(
      mapping::Pose2D{pose.x_m, pose.y_m, pose.yaw_rad}, mapping::Inverse(raw));
  if (robot.track.corrections().Record(ToUnixSeconds(env.stamp), correction)) {
    for (const auto& c : robot.track.corrections().TakeNew()) {
      deps_.readings->AddCorrection({robot.view.id, robot.boot_id,
                                     FromUnixSeconds(c.t_s), c.correction.x_m,
                                     c.correction.y_m, c.correction.yaw_rad});
    }
  }
  if (robot.view.slam) return;  // The trail comes from the filter.
  const bool moved = robot.trajectory.empty() ||
                     std::hypot(pose.x_m - robot.trajectory.back()[0],
                                pose.y_m - robot.trajectory.back()[1]) >=
                         options_.trail_step_m;
  if (moved) {
    robot.trajectory.push_back({pose.x_m, pose.y_m});
    robot.trail_pending.push_back({pose.x_m, pose.y_m});
    if (robot.trajectory.size() > options_.max_trail_points) {
      robot.trajectory =
          Decimate(robot.trajectory, options_.max_trail_points / 2);
    }
  }
}

void RobotMotion::AddFix(RobotState& robot, const robot_link::Envelope& env,
                         const robot_link::GpsFix& fix) {
  robot.view.gps = fix;
  // The latest fix itself, kept past later no-fix messages: a reading of
  // its moment is placed by it.
  if (fix.status != robot_link::GpsStatus::kNoFix) {
    robot.track.AddFix(env.stamp, fix, robot.session_id);
  }
  robot.dirty = true;
  if (!options_.fit_site_frame || fix.status == robot_link::GpsStatus::kNoFix)
    return;
  if (auto pose = PoseAt(robot, env.stamp)) {
    deps_.site_frame->AddFix(robot.view.id, *pose, fix,
                             ToUnixSeconds(env.stamp));
  }
}

std::optional<Pose3> RobotMotion::OdometryPoseAt(const RobotState& robot,
                                                 Time stamp) const {
  if (!robot.track.has_odometry()) return robot.view.pose;
  bool before_history = false;
  auto pose = robot.track.OdometryPoseAt(stamp, &before_history);
  if (before_history) counters_.stamps_before_history++;
  return pose;
}

std::optional<Pose3> RobotMotion::PoseAt(const RobotState& robot,
                                         Time stamp) const {
  const auto odometry = OdometryPoseAt(robot, stamp);
  if (!odometry || !robot.track.has_odometry()) return odometry;
  return robot.track.Corrected(*odometry);
}

Placement RobotMotion::Place(
    const RobotState& robot, Time stamp,
    const std::optional<robot_link::ReportedPose>& reported) const {
  const bool slam_tracks = options_.slam_tracks_ugvs &&
                           robot.view.kind == robot_link::RobotKind::kUgv;
  return robot.track.Place(stamp, reported, robot.session_id, slam_tracks,
                           deps_.site_frame->frame());
}

}  // namespace canary::server
