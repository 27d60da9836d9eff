#ifndef CANARY_SERVER_CORE_POSE_TRACK_H_
#define CANARY_SERVER_CORE_POSE_TRACK_H_

// One robot's poses over time, and where its gas readings were taken: its
// fused odometry of the last seconds, the correction from its odometry
// frame to the site frame now (SLAM), its boot's corrections as they
// changed (they place a pose the robot reports for a past moment), and its
// recent GPS fixes. The placement rules are docs/robot-link.md § 3.10.
// Pipeline thread; not thread-safe. Stamps are the robot's clock.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>

#include "common/geo/local_frame.h"
#include "common/time.h"
#include "mapping/pose/odometry_corrections.h"
#include "mapping/sensor/pose_2d.h"
#include "robot-link/protocol/messages.h"
#include "server/core/pose3.h"

namespace canary::server {

struct PoseTrackOptions {
  // Odometry kept: this long, and at most this many messages.
  std::chrono::nanoseconds history = std::chrono::seconds(10);
  std::size_t max_odometry = 1000;
  // A stamp this long before the oldest odometry kept has no pose (the
  // oldest would place it where the robot was later).
  std::chrono::nanoseconds max_stamp_before_history = std::chrono::seconds(1);
  // § 3.10 rule 2: interpolated between messages at most this far apart,
  // or between two this close (the robot stood still)...
  std::chrono::nanoseconds max_interpolation_gap = std::chrono::seconds(1);
  double stood_still_m = 0.05;
  double stood_still_rad = 0.06;
  // ...or held from the nearest message, on the same link, this close.
  std::chrono::nanoseconds max_hold = std::chrono::milliseconds(500);
  // Rule 3: a GPS fix on the same link this close to the stamp.
  std::chrono::nanoseconds max_gps_age = std::chrono::seconds(1);
  std::size_t fixes_kept = 32;  // Some 30 s at 1 Hz.
};

// Where a gas reading or warning was taken (docs/robot-link.md § 3.10).
struct Placement {
  std::optional<Pose3> where;  // Site frame; none: unknown.
  std::string how;             // "robot_pose", "odometry", "gps", "unknown".
  // By the robot's pose, so SLAM may move it when it corrects the past;
  // 'strict': only where its trajectory has nodes within 1 s around it (a
  // reading placed by its own pose across a gap in the scans stays).
  bool tracked = false, strict = false;
};

class PoseTrack {
 public:
  PoseTrack() = default;
  explicit PoseTrack(PoseTrackOptions options) : options_(options) {}

  // A new boot: everything forgotten (the correction back to the identity).
  void Reset();

  // The fused odometry pose at 'stamp' that arrived on link 'link' (0: none).
  // A stamp before the newest starts the history over (the robot's clock
  // jumped back); the same stamp replaces it. O(1) amortised.
  void AddOdometry(Time stamp, const Pose3& odometry_pose, uint64_t link);
  bool has_odometry() const { return !odometry_.empty(); }
  // The newest fused odometry pose; has_odometry() first.
  const Pose3& latest_odometry() const { return odometry_.back().pose; }

  // The odometry-to-site correction now (the identity until SLAM gives one).
  const mapping::Pose2D& map_from_odometry() const {
    return map_from_odometry_;
  }
  void set_map_from_odometry(const mapping::Pose2D& p) {
    map_from_odometry_ = p;
  }
  // 'odometry' in the site frame by the correction now.
  Pose3 Corrected(const Pose3& odometry) const;

  // The fused odometry pose at 'stamp', interpolated; held from the ends
  // outside the history. None without odometry, and for a stamp more than
  // max_stamp_before_history before it (then *before_history is set).
  // O(n) in the history kept.
  std::optional<Pose3> OdometryPoseAt(Time stamp,
                                      bool* before_history = nullptr) const;
  // The fused odometry pose at 'stamp' only where the history places it
  // honestly (§ 3.10 rule 2): between two messages at most
  // max_interpolation_gap apart or showing the robot standing still, or
  // within max_hold of the nearest one when it came on 'current_link'.
  // O(log n).
  std::optional<Pose3> HonestOdometryPoseAt(Time stamp,
                                            uint64_t current_link) const;

  // This boot's corrections from its raw odometry to the site frame, as
  // recorded (and loaded after a station restart).
  mapping::OdometryCorrections& corrections() { return corrections_; }
  const mapping::OdometryCorrections& corrections() const {
    return corrections_;
  }
  // A continuing boot's corrections could not be read: only those recorded
  // since place its own poses.
  void MarkCorrectionsLost() { corrections_lost_ = true; }
  // Whether the boot's correction at robot time t_s is known.
  bool CorrectionKnown(double t_s) const;
  // The robot's raw odometry pose 'reported' in the site frame, through the
  // boot's correction at robot time t_s (the correction now before the
  // first recorded).
  Pose3 CorrectReportedPose(double t_s,
                            const robot_link::ReportedPose& reported) const;

  // A GPS fix with a position (callers skip no-fix messages).
  void AddFix(Time stamp, const robot_link::GpsFix& fix, uint64_t link);

  // Where a reading stamped 'stamp' was taken (§ 3.10): the robot's own
  // 'reported' pose through its correction, else the honest odometry
  // history, else a GPS fix within max_gps_age on 'current_link' (put into
  // the site frame by 'frame'), else unknown. 'slam_tracks': the robot's
  // SLAM may move what its pose placed.
  Placement Place(Time stamp,
                  const std::optional<robot_link::ReportedPose>& reported,
                  uint64_t current_link, bool slam_tracks,
                  const geo::LocalFrame& frame) const;

 private:
  struct Sample {
    Time stamp;
    Pose3 pose;
    uint64_t link = 0;
  };
  struct StampedFix {
    Time stamp;
    robot_link::GpsFix fix;
    uint64_t link = 0;
  };

  PoseTrackOptions options_;
  std::deque<Sample> odometry_;
  mapping::Pose2D map_from_odometry_;
  mapping::OdometryCorrections corrections_;
  bool corrections_lost_ = false;
  std::deque<StampedFix> fixes_;  // Newest last.
};

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_POSE_TRACK_H_
