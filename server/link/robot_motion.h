// Where each robot is and was: its odometry fused with its compass and
// corrected into the site frame (SLAM's correction once its filter runs),
// its trail for the dashboards, its GPS fixes (also paired with its poses to
// fit the site frame's tie to WGS84), and where a message stamped at some
// moment was taken (docs/robot-link.md § 3.10). Pipeline thread; not
// thread-safe, except counters().
#ifndef CANARY_SERVER_LINK_ROBOT_MOTION_H_
#define CANARY_SERVER_LINK_ROBOT_MOTION_H_

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "mapping/pose/odometry_compass_fusion.h"
#include "robot-link/protocol/messages.h"
#include "server/core/pose_track.h"
#include "server/core/readings_recorder.h"
#include "server/core/site_frame_service.h"
#include "server/link/robot_registry.h"

namespace canary::server {

struct RobotMotionOptions {
  mapping::OdometryCompassFusionOptions fusion;
  // Ground robots' scans go to laser SLAM, which then draws their trail
  // and corrects their odometry; UAVs move by odometry alone.
  bool slam_tracks_ugvs = true;
  // GPS fixes paired with poses refit the site frame's tie to WGS84.
  bool fit_site_frame = true;
  // A trail point per this much motion; a trail longer than
  // max_trail_points is thinned to half.
  double trail_step_m = 0.05;
  std::size_t max_trail_points = 50'000;
};

// Every n-th point (and the last), so a long trail still fits one frame.
std::vector<std::array<double, 2>> Decimate(
    const std::vector<std::array<double, 2>>& points, std::size_t max_points);

class RobotMotion {
 public:
  struct Counters {
    // Scans, clouds, stereo frames, readings and fixes stamped before the
    // odometry kept: not placed (they would be, where the robot was later).
    mutable std::atomic<uint64_t> stamps_before_history{0};
  };
  struct Deps {
    ReadingsRecorder* readings = nullptr;  // Odometry corrections kept.
    SiteFrameService* site_frame = nullptr;
    // The robot's pose changed (site frame, at 'stamp' on its clock): its
    // 3D track. May be empty.
    std::function<void(const RobotState& robot, const Pose3& pose, Time stamp)>
        moved;
  };

  // Everything in 'deps' outlives this.
  RobotMotion(RobotMotionOptions options, Deps deps)
      : options_(std::move(options)), deps_(std::move(deps)) {}

  // An odometry message: fused, corrected, shown; the correction from raw
  // odometry to the site frame recorded as it changes (it places the
  // robot's own poses later). O(1) amortised.
  void AddOdometry(RobotState& robot, const robot_link::Envelope& env,
                   const robot_link::Odometry& odometry);
  // A GPS fix: shown, kept to place readings of its moment, and paired with
  // the pose at its stamp for the site frame's fit.
  void AddFix(RobotState& robot, const robot_link::Envelope& env,
              const robot_link::GpsFix& fix);

  // The fused odometry pose at 'stamp' (robot clock), interpolated (the
  // live pose without odometry). None for a stamp more than 1 s before the
  // odometry kept (10 s): counted in stamps_before_history. O(n) in the
  // history kept.
  std::optional<Pose3> OdometryPoseAt(const RobotState& robot,
                                      Time stamp) const;
  // The site-frame pose at 'stamp': odometry with the SLAM correction.
  std::optional<Pose3> PoseAt(const RobotState& robot, Time stamp) const;
  // Where a gas reading or warning stamped 'stamp' was taken, by the rules
  // of docs/robot-link.md § 3.10; 'reported' is its odometry_pose.
  Placement Place(
      const RobotState& robot, Time stamp,
      const std::optional<robot_link::ReportedPose>& reported) const;

  const RobotMotionOptions& options() const { return options_; }
  const Counters& counters() const { return counters_; }

 private:
  const RobotMotionOptions options_;
  const Deps deps_;
  Counters counters_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_LINK_ROBOT_MOTION_H_
