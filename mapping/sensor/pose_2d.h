// A planar rigid pose: position in metres, heading in radians
// (counter-clockwise from the frame's +x axis).
#ifndef CANARY_MAPPING_SENSOR_POSE_2D_H_
#define CANARY_MAPPING_SENSOR_POSE_2D_H_

#include <cmath>

namespace canary::mapping {

struct Pose2D {
  double x_m = 0;
  double y_m = 0;
  double yaw_rad = 0;

  // Applies this pose to a point given in its child frame.
  void Transform(double px, double py, double* out_x, double* out_y) const {
    const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
    *out_x = x_m + c * px - s * py;
    *out_y = y_m + s * px + c * py;
  }
};

inline double NormalizeAngle(double a) { return std::remainder(a, 2.0 * M_PI); }

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_SENSOR_POSE_2D_H_
