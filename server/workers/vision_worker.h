// The station's visual map, off the pipeline thread: stereo frames from the
// robots become SURF points, matched left to right and triangulated
// (mapping/features/stereo.h); a frame taken a keyframe's distance or turn
// away from the robot's last one is moved into the site frame by the
// robot's pose at its stamp (SLAM for a ground robot) and merged into the
// global feature map (mapping/features/feature_map.h). Between keyframes, a
// frame now and then is localised against the map and compared with that
// pose: how far the visual and laser estimates agree is in /api/health.
// Relocalize localises a robot's newest frame on request (a robot that was
// lost or restarted). Frames wait in a bounded queue; when it is full the
// oldest is dropped (a newer view is worth more). Thread-safe.
#ifndef CANARY_SERVER_WORKERS_VISION_WORKER_H_
#define CANARY_SERVER_WORKERS_VISION_WORKER_H_

#include <Eigen/Geometry>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "common/mutex.h"
#include "common/result.h"
#include "mapping/features/feature_map.h"
#include "mapping/features/stereo.h"
#include "mapping/features/surf.h"
#include "server/workers/worker_thread.h"

namespace canary::server {

struct VisionOptions {
  // U-SURF: the ground robot's cameras do not roll, and upright
  // descriptors are faster and tell more points apart (docs/BENCHMARKS.md).
  bool upright = true;
  mapping::SurfOptions surf;
  mapping::StereoOptions stereo;
  mapping::FeatureMapOptions map;
  mapping::LocalizationOptions localization;
  double keyframe_distance_m = 0.5;
  double keyframe_angle_rad = 0.26;  // 15 degrees.
  size_t max_queued_frames = 2;
  // Every n-th frame between keyframes is localised against the map.
  int check_every_frames = 3;
  size_t min_landmarks_to_check = 100;
  // The worker writes the map's text form (about 0.7 KB a landmark) at
  // most this often, when it changed, for TakeSnapshot.
  double snapshot_period_s = 60;
};

struct VisionCounters {
  std::atomic<uint64_t> frames_received{0};
  std::atomic<uint64_t> frames_processed{0};
  std::atomic<uint64_t> frames_dropped{0};  // Queue full: the oldest went.
  std::atomic<uint64_t> frames_refused{0};  // Undecodable or bad size.
  std::atomic<uint64_t> keyframes{0};
  std::atomic<uint64_t> landmarks_added{0};
  std::atomic<uint64_t> landmarks_merged{0};
  std::atomic<uint64_t> checks{0};
  std::atomic<uint64_t> checks_failed{0};  // No consensus.
  std::atomic<uint64_t> relocalizations{0};
  std::atomic<double> last_frame_ms{0};
  std::atomic<uint64_t> last_stereo_points{0};
};

// An encoded stereo pair as it came over the link.
struct EncodedStereoFrame {
  std::string robot;
  std::string encoding;  // "mono8", "png" or "jpeg".
  int width = 0, height = 0;
  std::vector<uint8_t> left, right;
  mapping::StereoRig rig;
  // The robot's base in the site frame at the frame's stamp.
  Eigen::Isometry3d site_T_base = Eigen::Isometry3d::Identity();
  double t_s = 0;
};

struct Relocalization {
  std::string robot;
  mapping::Localization localization;
  Eigen::Isometry3d site_T_base = Eigen::Isometry3d::Identity();  // Visual.
  // What the station believed at the frame's stamp.
  Eigen::Isometry3d believed_site_T_base = Eigen::Isometry3d::Identity();
  double frame_t_s = 0;
  size_t landmarks = 0;
  // Found only by searching the whole map (not near the believed pose).
  bool global_search = false;
};

// The map's landmarks, for drawing (VisionWorker::Landmarks).
struct Landmarks3d {
  size_t count = 0;                     // In the map.
  std::vector<Eigen::Vector3d> points;  // Site frame, the most observed.
};

struct VisionHealth {
  uint64_t frames_received = 0, frames_processed = 0, frames_dropped = 0;
  uint64_t frames_refused = 0, keyframes = 0, landmarks_merged = 0;
  size_t landmarks = 0;
  double last_frame_ms = 0;
  uint64_t last_stereo_points = 0, checks = 0, checks_failed = 0;
  uint64_t relocalizations = 0;
  // Visual localisation against the map vs the robot's pose, over the
  // last checks.
  double visual_vs_pose_median_m = 0, visual_vs_pose_median_deg = 0;
  size_t visual_vs_pose_checks = 0;
};

class VisionWorker {
 public:
  explicit VisionWorker(VisionOptions options = {});
  ~VisionWorker();
  VisionWorker(const VisionWorker&) = delete;
  VisionWorker& operator=(const VisionWorker&) = delete;

  // Queues a frame; drops the oldest waiting one when full (counted).
  void Submit(EncodedStereoFrame frame);
  // Localises the robot's newest processed frame against the map, on the
  // worker; `done` runs there (with a "stopping" error if the worker stops
  // first). False (done not called) when stopping or 4 requests wait.
  bool Relocalize(const std::string& robot,
                  std::function<void(Result<Relocalization>)> done);

  // At most 'max' landmarks (the most observed when there are more).
  // O(landmarks).
  Landmarks3d Landmarks(size_t max) const;
  void WritePly(std::ostream& out) const;
  void WritePcd(std::ostream& out) const;
  size_t landmark_count() const;
  // The newest text form the worker wrote (snapshot_period_s), once: for
  // saving, without serialising on the caller's thread. O(1).
  std::optional<std::string> TakeSnapshot();
  // The map's text form now when it changed since the last snapshot or
  // call (else the snapshot waiting, if any), serialised on the caller's
  // thread: for the last save at shutdown. O(landmarks).
  std::optional<std::string> TakeChangedMap();
  // What was taken could not be saved: offer it again next time.
  void MarkMapUnsaved();
  // Replaces the map (a saved one at start-up).
  Status LoadMap(const std::string& text);
  VisionHealth Health() const;
  const VisionCounters& counters() const { return counters_; }
  // Drops what waits and joins.
  void Stop();

 private:
  struct RobotFrames {
    std::optional<Eigen::Isometry3d> last_keyframe;
    int since_check = 0;
    // The newest processed frame, for Relocalize.
    std::shared_ptr<const mapping::StereoFrame> latest;
    Eigen::Isometry3d latest_site_T_base = Eigen::Isometry3d::Identity();
    mapping::StereoRig rig;
    double latest_t_s = 0;
    int64_t latest_frame_id = -1;  // Its keyframe id, if it was one.
  };
  // Under the worker's lock: an operator's request before the frames.
  std::function<void()> TakeNext() CANARY_REQUIRES(worker_.mutex());
  void Process(EncodedStereoFrame frame);
  Result<Relocalization> LocaliseLatest(const std::string& robot);
  // On the worker: a new snapshot when the map changed and the period is up.
  void MaybeSnapshot();
  std::string SerializeMap() const;

  const VisionOptions options_;
  VisionCounters counters_;
  mapping::SurfExtractor extractor_;

  std::deque<EncodedStereoFrame> frames_ CANARY_GUARDED_BY(worker_.mutex());
  struct Job {
    std::function<void()> run;
    std::function<void()> cancel;  // Answers the request when it cannot run.
    explicit operator bool() const { return static_cast<bool>(run); }
  };
  std::deque<Job> jobs_ CANARY_GUARDED_BY(worker_.mutex());

  // Only the worker changes the map (exclusive, briefly); searches (a
  // global relocalisation takes some 0.5 s) and readers share it.
  mutable SharedMutex map_mutex_;
  mapping::FeatureMap3D map_ CANARY_GUARDED_BY(map_mutex_);
  std::atomic<bool> map_changed_{false};
  int64_t next_frame_id_ CANARY_GUARDED_BY(map_mutex_) = 1;
  std::map<std::string, RobotFrames> robots_;            // Worker thread only.
  std::chrono::steady_clock::time_point last_snapshot_;  // Worker only.

  mutable Mutex stats_mutex_;
  std::deque<double> check_errors_m_ CANARY_GUARDED_BY(stats_mutex_);
  std::deque<double> check_errors_deg_ CANARY_GUARDED_BY(stats_mutex_);

  Mutex snapshot_mutex_;
  std::optional<std::string> snapshot_ CANARY_GUARDED_BY(snapshot_mutex_);

  WorkerThread worker_;  // Last: its thread reads the members above.
};

}  // namespace canary::server

#endif  // CANARY_SERVER_WORKERS_VISION_WORKER_H_
