#include "mapping/features/known_rigs.h"

namespace canary::mapping {
namespace {

// Optical frame (x right, y down, z forward) in the base frame (x forward,
// y left, z up).
Eigen::Matrix3d BaseRotationOfOptical() {
  Eigen::Matrix3d r;
  r << 0, 0, 1,  //
      -1, 0, 0,  //
      0, -1, 0;
  return r;
}

PinholeCamera SimCamera() {
  PinholeCamera c;
  c.width_px = 640;
  c.height_px = 480;
  c.fx = c.fy = 460;
  c.cx = 319.5;
  c.cy = 239.5;
  return c;
}

StereoRig EurocRig() {
  // ../shared/datasets/vision/euroc_v1_01/lcd_pairs/sensor{Left,Right}.yaml.
  StereoRig rig;
  rig.left = {752,     480,         458.654,    457.296,    367.215,
              248.375, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05};
  rig.right = {752,     480,         457.587,    456.134,     379.999,
               255.238, -0.28368365, 0.07451284, -0.00010473, -3.55590700e-05};
  Eigen::Matrix4d left, right;
  left << 0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
      0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,
      -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949, 0,
      0, 0, 1;
  right << 0.0125552670891, -0.999755099723, 0.0182237714554, -0.0198435579556,
      0.999598781151, 0.0130119051815, 0.0251588363115, 0.0453689425024,
      -0.0253898008918, 0.0179005838253, 0.999517347078, 0.00786212447038, 0, 0,
      0, 1;
  rig.body_T_left.matrix() = left;
  rig.body_T_right.matrix() = right;
  return rig;
}

}  // namespace

StereoRig SimStereoRig() {
  StereoRig rig;
  rig.left = rig.right = SimCamera();
  rig.body_T_left.linear() = BaseRotationOfOptical();
  rig.body_T_left.translation() = Eigen::Vector3d(0.2, 0.06, 0.5);
  rig.body_T_right.linear() = BaseRotationOfOptical();
  rig.body_T_right.translation() = Eigen::Vector3d(0.2, -0.06, 0.5);
  return rig;
}

std::optional<StereoRig> KnownStereoRig(std::string_view name) {
  if (name == kSimStereoRig) return SimStereoRig();
  if (name == "euroc_v1_01") return EurocRig();
  return std::nullopt;
}

}  // namespace canary::mapping
