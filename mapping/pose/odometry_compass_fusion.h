// Dead reckoning with a compass: wheel odometry gives smooth relative motion
// but its heading drifts without bound (every turn of a skid-steer robot adds
// degrees of error); a compass is noisy but does not drift. A complementary
// filter takes the motion from odometry and pulls the heading slowly towards
// the compass. The pose the station maps with until SLAM replaces it.
//
// Caveat for real sites: steel (rails, roof bolts, machines) bends the
// magnetic field; a site with such disturbances should set the gain to 0.
#ifndef CANARY_MAPPING_POSE_ODOMETRY_COMPASS_FUSION_H_
#define CANARY_MAPPING_POSE_ODOMETRY_COMPASS_FUSION_H_

#include <optional>

#include "mapping/sensor/pose_2d.h"

namespace canary::mapping {

struct OdometryCompassFusionOptions {
  // Fraction of the heading error corrected per compass reading. At 10 Hz,
  // 0.05 is a time constant of about 2 s and averages compass noise down by
  // a factor of six. 0 disables the compass (pure odometry).
  double compass_gain = 0.05;
};

class OdometryCompassFusion {
 public:
  explicit OdometryCompassFusion(const OdometryCompassFusionOptions& options);

  // Feeds the robot's odometry pose (odometry frame, which in robot link v0
  // starts at the robot's surveyed pose in the site frame). Returns the fused
  // pose in the site frame. O(1).
  Pose2D AddOdometry(const Pose2D& odometry_pose);
  // Feeds a compass heading: site frame, radians counter-clockwise from +x.
  // Ignored before the first odometry pose.
  void AddCompass(double yaw_rad);

  std::optional<Pose2D> pose() const { return fused_; }
  void Reset();
  // Starts over with the first odometry pose fused as correction ∘ it (a
  // station restarted while the robot drove on: its boot's last correction
  // from odometry to the site frame, so the fusion goes on where it was
  // rather than from the raw odometry). O(1).
  void StartWith(const Pose2D& correction);

 private:
  OdometryCompassFusionOptions options_;
  std::optional<Pose2D> last_odometry_;
  std::optional<Pose2D> fused_;
  std::optional<Pose2D> start_correction_;
};

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_POSE_ODOMETRY_COMPASS_FUSION_H_
