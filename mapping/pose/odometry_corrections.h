// The correction from one robot boot's odometry frame to the site frame,
// over time: site pose = correction(t) ∘ odometry pose(t). The station
// refines it as laser SLAM and the compass correct the robot's pose.
// Recorded as it changes, it places a reading that carries the robot's own
// odometry pose at the reading's stamp, however late the reading arrives
// (docs/robot-link.md § 3.10). Times are the robot's clock, in seconds.
#ifndef CANARY_MAPPING_POSE_ODOMETRY_CORRECTIONS_H_
#define CANARY_MAPPING_POSE_ODOMETRY_CORRECTIONS_H_

#include <cstddef>
#include <optional>
#include <vector>

#include "mapping/sensor/pose_2d.h"

namespace canary::mapping {

struct OdometryCorrectionOptions {
  // A correction is kept when it moved this far from the last one kept
  // (its translation, or its rotation), so a robot standing still, or a
  // correction that does not change, costs nothing.
  double min_change_m = 0.01;
  double min_change_rad = 0.002;  // 2 cm at 10 m from the odometry origin.
  // Beyond this many, every second sample of the older half is dropped:
  // the recent past stays dense, the early past thins out.
  std::size_t max_samples = 100'000;
};

struct StampedCorrection {
  double t_s = 0;  // Robot clock.
  Pose2D correction;
};

class OdometryCorrections {
 public:
  OdometryCorrections() : OdometryCorrections(OdometryCorrectionOptions{}) {}
  explicit OdometryCorrections(OdometryCorrectionOptions options);

  // The correction in force from t_s on. Kept (true) when it is the first,
  // or it changed beyond the options' thresholds since the last kept one
  // (then the last one not kept goes in before it, at its own time, so
  // that At() interpolates across one odometry interval, never across a
  // long steady stretch before a jump); refused (false, nothing changed)
  // when t_s or the pose is not finite, or t_s is before the last kept
  // sample. Amortised O(1).
  bool Record(double t_s, const Pose2D& correction);

  // Replaces what is held with 'samples' (as loaded from the database):
  // sorted by time, non-finite ones dropped, at most max_samples of the
  // newest kept. Not reported by TakeNew. O(n log n).
  void Assign(std::vector<StampedCorrection> samples);

  // The correction at t_s: interpolated between the samples around it (the
  // correction moved between them), the first before the first sample, the
  // last after the last one; nullopt when none is held. O(log n).
  std::optional<Pose2D> At(double t_s) const;

  // The samples kept by Record since the last call, oldest first (for the
  // database).
  std::vector<StampedCorrection> TakeNew();

  bool empty() const { return samples_.empty(); }
  std::size_t size() const { return samples_.size(); }
  const std::vector<StampedCorrection>& samples() const { return samples_; }

 private:
  void Thin();

  OdometryCorrectionOptions options_;
  std::vector<StampedCorrection> samples_;  // By time.
  std::vector<StampedCorrection> new_;
  std::optional<StampedCorrection> unkept_;  // The latest not kept.
};

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_POSE_ODOMETRY_CORRECTIONS_H_
