#include "mapping/pose/odometry_compass_fusion.h"

#include <algorithm>
#include <cmath>

namespace canary::mapping {

OdometryCompassFusion::OdometryCompassFusion(
    const OdometryCompassFusionOptions& options)
    : options_(options) {
  options_.compass_gain = std::clamp(options_.compass_gain, 0.0, 1.0);
}

void OdometryCompassFusion::Reset() {
  last_odometry_.reset();
  fused_.reset();
  start_correction_.reset();
}

void OdometryCompassFusion::StartWith(const Pose2D& correction) {
  Reset();
  start_correction_ = correction;
}

Pose2D OdometryCompassFusion::AddOdometry(const Pose2D& odom) {
  if (!fused_) {
    fused_ = start_correction_ ? Compose(*start_correction_, odom) : odom;
    last_odometry_ = odom;
    return *fused_;
  }
  // Motion since the last pose, in the robot frame of that pose.
  const Pose2D& prev = *last_odometry_;
  const double dx = odom.x_m - prev.x_m, dy = odom.y_m - prev.y_m;
  const double c = std::cos(prev.yaw_rad), s = std::sin(prev.yaw_rad);
  const double forward = c * dx + s * dy;
  const double left = -s * dx + c * dy;
  const double turn = NormalizeAngle(odom.yaw_rad - prev.yaw_rad);
  // Replayed from the fused pose, so a heading correction bends the path.
  double ox, oy;
  fused_->Transform(forward, left, &ox, &oy);
  fused_ = Pose2D{ox, oy, NormalizeAngle(fused_->yaw_rad + turn)};
  last_odometry_ = odom;
  return *fused_;
}

void OdometryCompassFusion::AddCompass(double yaw_rad) {
  if (!fused_ || !std::isfinite(yaw_rad)) return;
  fused_->yaw_rad = NormalizeAngle(
      fused_->yaw_rad +
      options_.compass_gain * NormalizeAngle(yaw_rad - fused_->yaw_rad));
}

}  // namespace canary::mapping
