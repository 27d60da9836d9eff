#include "mapping/slam/motion_model.h"

#include <cmath>

namespace canary::mapping {

Pose2D SampleOdometryMotion(const Pose2D& pose, const Pose2D& odometry_step,
                            const OdometryMotionOptions& options,
                            std::mt19937_64& rng) {
  double trans = std::hypot(odometry_step.x_m, odometry_step.y_m);
  // Turning in place: the heading of the (zero) translation is meaningless,
  // so all of the rotation is the second one.
  double rot1 = 0;
  if (trans >= 1e-6) {
    rot1 = std::atan2(odometry_step.y_m, odometry_step.x_m);
    // Reversing is a negative translation, not a half turn and back (which
    // would put a half turn's worth of rotation noise on it).
    if (std::abs(rot1) > M_PI / 2) {
      rot1 = NormalizeAngle(rot1 + M_PI);
      trans = -trans;
    }
  }
  const double rot2 = NormalizeAngle(odometry_step.yaw_rad - rot1);
  auto noise = [&rng](double variance) {
    if (!(variance > 0)) return 0.0;
    std::normal_distribution<double> n(0.0, std::sqrt(variance));
    return n(rng);
  };
  const double r1 = std::abs(rot1), r2 = std::abs(rot2);
  const double rot1_hat =
      rot1 - noise(options.alpha1 * r1 * r1 + options.alpha2 * trans * trans);
  const double trans_hat = trans - noise(options.alpha3 * trans * trans +
                                         options.alpha4 * (r1 * r1 + r2 * r2));
  const double rot2_hat =
      rot2 - noise(options.alpha1 * r2 * r2 + options.alpha2 * trans * trans);
  const double heading = pose.yaw_rad + rot1_hat;
  return {pose.x_m + trans_hat * std::cos(heading),
          pose.y_m + trans_hat * std::sin(heading),
          NormalizeAngle(heading + rot2_hat)};
}

}  // namespace canary::mapping
