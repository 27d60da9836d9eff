// The odometry motion model of Thrun, Burgard & Fox, "Probabilistic
// Robotics" (2005), table 5.6: a relative odometry motion is split into a
// first rotation, a translation and a second rotation, each perturbed with
// noise whose variance grows with the motion (alpha1..alpha4).
#ifndef CANARY_MAPPING_SLAM_MOTION_MODEL_H_
#define CANARY_MAPPING_SLAM_MOTION_MODEL_H_

#include <random>

#include "mapping/sensor/pose_2d.h"

namespace canary::mapping {

struct OdometryMotionOptions {
  // Standard deviations are sqrt(alpha_a * motion_a^2 + alpha_b * motion_b^2)
  // with rotations in radians and translations in metres (Thrun's alphas are
  // variances per squared motion).
  double alpha1 = 0.05;  // Rotation noise from rotation (rad^2/rad^2).
  double alpha2 = 0.01;  // Rotation noise from translation (rad^2/m^2).
  double alpha3 = 0.05;  // Translation noise from translation (m^2/m^2).
  double alpha4 = 0.01;  // Translation noise from rotation (m^2/rad^2).
};

// A sample of where the robot is, given it was at 'pose' and the odometry
// reports the relative motion 'odometry_step' (Compose(Inverse(previous
// odometry pose), current odometry pose)). Deterministic for a given 'rng'
// state. Cost: O(1).
Pose2D SampleOdometryMotion(const Pose2D& pose, const Pose2D& odometry_step,
                            const OdometryMotionOptions& options,
                            std::mt19937_64& rng);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_SLAM_MOTION_MODEL_H_
