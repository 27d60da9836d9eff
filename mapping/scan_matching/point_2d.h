// Points of a planar scan, and the scan turned into them.
#ifndef CANARY_MAPPING_SCAN_MATCHING_POINT_2D_H_
#define CANARY_MAPPING_SCAN_MATCHING_POINT_2D_H_

#include <cstddef>
#include <vector>

#include "mapping/sensor/laser_scan.h"
#include "mapping/sensor/pose_2d.h"

namespace canary::mapping {

struct Point2D {
  double x_m = 0;
  double y_m = 0;
};

// The returns of 'scan' as points in the sensor frame, in beam order.
// Beams without a return (out of [range_min_m, range_max_m], non-finite) and
// beyond 'max_range_m' (when > 0) are left out.
std::vector<Point2D> ScanToPoints(const LaserScan& scan,
                                  double max_range_m = 0);

// 'pose' applied to every point (child frame to parent frame).
// Every step-th point, from the first (all of them for step <= 1).
std::vector<Point2D> ThinPoints(const std::vector<Point2D>& points,
                                std::size_t step);

std::vector<Point2D> TransformPoints(const Pose2D& pose,
                                     const std::vector<Point2D>& points);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_SCAN_MATCHING_POINT_2D_H_
