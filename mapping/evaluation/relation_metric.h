// The relation metric of Kümmerle et al. 2009 ("On measuring the accuracy of
// SLAM algorithms", Autonomous Robots 27): a trajectory is scored by how well
// the relative motion between pairs of its poses matches reference relations
// (hand-verified, or from a reference run), not by absolute positions, so a
// map that is right but rotated as a whole is not punished.
//
// Relation files: one relation per line, "t1 t2 x y z roll pitch yaw": the
// pose at t2 in the frame of the pose at t1, metres and radians; in 2D z,
// roll and pitch are 0. The timestamps must be those of the log under
// evaluation (for CARMEN logs, the IPC timestamp of each laser line).
#ifndef CANARY_MAPPING_EVALUATION_RELATION_METRIC_H_
#define CANARY_MAPPING_EVALUATION_RELATION_METRIC_H_

#include <string_view>
#include <vector>

#include "common/result.h"
#include "mapping/sensor/pose_2d.h"

namespace canary::mapping {

struct Relation {
  double t1_s = 0;
  double t2_s = 0;
  Pose2D second_in_first;
};

// Parses a relation file's text. '#' comments and blank lines are skipped; a
// malformed line is an error naming its number.
Result<std::vector<Relation>> ParseRelations(std::string_view text);

struct StampedPose {
  double t_s = 0;
  Pose2D pose;
};

struct ErrorStats {
  double mean = 0;
  double stddev = 0;
  double max = 0;
};

struct RelationScore {
  std::size_t relations = 0;  // Scored.
  std::size_t unmatched = 0;  // A timestamp with no pose within tolerance.
  ErrorStats translation_m;
  ErrorStats rotation_deg;
  ErrorStats translation_sq_m2;
  ErrorStats rotation_sq_deg2;
};

// Scores 'trajectory' (sorted by time) against 'relations': each relation's
// poses are the trajectory's poses nearest to t1 and t2 within
// 'tolerance_s'; the error is the pose difference between the estimated and
// the reference relative motion. Cost: O(r log n).
RelationScore ScoreRelations(const std::vector<StampedPose>& trajectory,
                             const std::vector<Relation>& relations,
                             double tolerance_s = 1e-3);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_EVALUATION_RELATION_METRIC_H_
