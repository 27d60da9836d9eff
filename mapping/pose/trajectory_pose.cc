#include "mapping/pose/trajectory_pose.h"

#include <algorithm>

namespace canary::mapping {

std::optional<Pose2D> PoseOnTrajectory(
    const std::vector<StampedPose>& trajectory, double t_s, double max_gap_s) {
  if (trajectory.empty() || !(t_s >= trajectory.front().t_s) ||
      t_s > trajectory.back().t_s) {
    return std::nullopt;
  }
  auto it = std::lower_bound(
      trajectory.begin(), trajectory.end(), t_s,
      [](const StampedPose& p, double t) { return p.t_s < t; });
  if (it == trajectory.begin()) return it->pose;
  const auto& a = *(it - 1);
  const auto& b = *it;
  const double span = b.t_s - a.t_s;
  if (span > max_gap_s) return std::nullopt;
  return Interpolate(a.pose, b.pose, span > 0 ? (t_s - a.t_s) / span : 0);
}

}  // namespace canary::mapping
