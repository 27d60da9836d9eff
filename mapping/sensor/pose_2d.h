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

// a ∘ b: the pose b, given in the frame of a, in a's parent frame.
inline bool IsFinite(const Pose2D& p) {
  return std::isfinite(p.x_m) && std::isfinite(p.y_m) &&
         std::isfinite(p.yaw_rad);
}

inline Pose2D Compose(const Pose2D& a, const Pose2D& b) {
  Pose2D out;
  a.Transform(b.x_m, b.y_m, &out.x_m, &out.y_m);
  out.yaw_rad = NormalizeAngle(a.yaw_rad + b.yaw_rad);
  return out;
}

// The pose a fraction f of the way from a to b (f in [0, 1]), the heading
// the short way round.
inline Pose2D Interpolate(const Pose2D& a, const Pose2D& b, double f) {
  return {
      a.x_m + f * (b.x_m - a.x_m), a.y_m + f * (b.y_m - a.y_m),
      NormalizeAngle(a.yaw_rad + f * NormalizeAngle(b.yaw_rad - a.yaw_rad))};
}

// The inverse: Compose(p, Inverse(p)) is the identity.
inline Pose2D Inverse(const Pose2D& p) {
  const double c = std::cos(p.yaw_rad), s = std::sin(p.yaw_rad);
  return {-c * p.x_m - s * p.y_m, s * p.x_m - c * p.y_m,
          NormalizeAngle(-p.yaw_rad)};
}

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_SENSOR_POSE_2D_H_
