// A planar laser scan with the conventions of ROS sensor_msgs/LaserScan:
// angles counter-clockwise about +z of the sensor frame, 0 along +x, radians;
// ranges in metres; a range outside [range_min_m, range_max_m] means "no
// return".
#ifndef CANARY_MAPPING_SENSOR_LASER_SCAN_H_
#define CANARY_MAPPING_SENSOR_LASER_SCAN_H_

#include <cmath>
#include <cstddef>
#include <vector>

#include "common/time.h"

namespace canary::mapping {

struct LaserScan {
  Time stamp{};  // Time of the first ray.
  double angle_min_rad = 0;
  double angle_max_rad = 0;
  double angle_increment_rad = 0;
  double time_increment_s = 0;  // Between rays.
  double scan_time_s = 0;       // Between scans.
  double range_min_m = 0;
  double range_max_m = 0;
  std::vector<float> ranges_m;
  std::vector<float> intensities;  // Device units; may be empty.

  double AngleOf(std::size_t i) const {
    return angle_min_rad + static_cast<double>(i) * angle_increment_rad;
  }
  bool IsValidReturn(float r) const {
    return std::isfinite(r) && r >= range_min_m && r <= range_max_m;
  }
};

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_SENSOR_LASER_SCAN_H_
