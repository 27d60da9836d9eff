// Camera calibrations in the EuRoC / Kalibr sensor.yaml form (the form of
// ../shared/datasets/vision/euroc_v1_01): T_BS (body_T_sensor, 4 x 4 row
// major), resolution, intrinsics [fu, fv, cu, cv], a pinhole camera with
// radial-tangential distortion [k1, k2, p1, p2]. Only that subset of YAML
// is read; anything else is an error that names the field.
#ifndef CANARY_MAPPING_FEATURES_CAMERA_CALIBRATION_H_
#define CANARY_MAPPING_FEATURES_CAMERA_CALIBRATION_H_

#include <Eigen/Geometry>
#include <istream>
#include <vector>

#include "common/result.h"
#include "mapping/features/stereo.h"

namespace canary::mapping {

struct CameraSensor {
  PinholeCamera camera;
  Eigen::Isometry3d body_T_camera = Eigen::Isometry3d::Identity();
};

Result<CameraSensor> ReadEurocCamera(std::istream& yaml);

// A rig from the left and right sensor files.
Result<StereoRig> ReadEurocStereoRig(std::istream& left_yaml,
                                     std::istream& right_yaml);

// Ground-truth poses as in lcd_pairs/gt_poses.csv: '#' comments, a header
// line, then "index,role,timestamp_ns,qw,qx,qy,qz,px,py,pz" rows;
// world_T_body per row, in file order. A malformed row is an error naming
// its line.
Result<std::vector<Eigen::Isometry3d>> ReadPoseCsv(std::istream& csv);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_FEATURES_CAMERA_CALIBRATION_H_
