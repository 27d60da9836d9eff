// A pose between the nodes of a stamped trajectory (a SLAM filter's best
// particle's, one node per processed scan): where the robot was at a moment
// between two scans, for a reading or an alarm of that moment.
#ifndef CANARY_MAPPING_POSE_TRAJECTORY_POSE_H_
#define CANARY_MAPPING_POSE_TRAJECTORY_POSE_H_

#include <limits>
#include <optional>
#include <vector>

#include "mapping/evaluation/relation_metric.h"
#include "mapping/sensor/pose_2d.h"

namespace canary::mapping {

// The pose at t_s (the trajectory's clock, s), interpolated between the
// nodes around it (its frame); nullopt outside the trajectory, or where the
// nodes around t_s are more than max_gap_s apart (the robot's path across
// a gap is a guess). 'trajectory' is in time order. O(log n).
std::optional<Pose2D> PoseOnTrajectory(
    const std::vector<StampedPose>& trajectory, double t_s,
    double max_gap_s = std::numeric_limits<double>::infinity());

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_POSE_TRAJECTORY_POSE_H_
