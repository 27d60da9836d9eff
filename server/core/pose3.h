#ifndef CANARY_SERVER_CORE_POSE3_H_
#define CANARY_SERVER_CORE_POSE3_H_

namespace canary::server {

// A robot's pose: position in metres and heading about z, in the frame its
// owner names (site frame unless it says odometry).
struct Pose3 {
  double x_m = 0, y_m = 0, z_m = 0, yaw_rad = 0;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_POSE3_H_
