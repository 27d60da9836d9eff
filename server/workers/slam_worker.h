// Each ground robot's laser SLAM (mapping::RbpfSlam) on a worker thread of
// its own, so a filter update (tens of milliseconds with 30 particles) never
// holds up the network threads or the station's pipeline. The pipeline
// submits scans with the robot's odometry pose; after each scan the filter
// processes, the worker hands back the correction from odometry to the map,
// the best particle's trajectory and, at most once per map_period_s, the
// map tiles that changed (deep copies: nothing is shared across threads).
#ifndef CANARY_SERVER_WORKERS_SLAM_WORKER_H_
#define CANARY_SERVER_WORKERS_SLAM_WORKER_H_

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "mapping/evaluation/relation_metric.h"
#include "mapping/grid/occupancy_grid.h"
#include "mapping/scan_matching/correlative_matcher_2d.h"
#include "mapping/sensor/laser_scan.h"
#include "mapping/sensor/pose_2d.h"
#include "mapping/slam/rbpf_slam.h"
#include "server/workers/worker_thread.h"

namespace canary::server {

struct SlamWorkerOptions {
  mapping::RbpfOptions slam;
  // Scans waiting per robot. Only scans the filter will process are queued
  // (the robot moved linear_update_m or turned angular_update_rad since the
  // last one queued); beyond this many the oldest is dropped. The filter
  // needs only the odometry between the scans it processes, so a dropped
  // scan costs one observation, never the pose, and the wait stays short.
  int max_queued_scans = 8;
  // Map tiles go back at most this often per robot; the correction and the
  // trajectory after every processed scan.
  double map_period_s = 1.0;
  // After a reset (the robot's odometry restarted: a reboot), the first
  // scan of its new filter is searched for in the old filter's map around
  // the old filter's last pose (any heading: new odometry knows nothing of
  // the old one's); found, the new filter continues that map and frame,
  // so the robot keeps one map. Not found, or off, the new filter starts
  // a new frame at its odometry, as the very first filter does.
  bool relocalize_after_reset = true;
  mapping::CorrelativeMatcherOptions relocalization = [] {
    mapping::CorrelativeMatcherOptions o;
    o.linear_window_m = 5.0;
    o.angular_window_rad = M_PI;
    // A wrong match would draw the robot's next scans over the wrong walls:
    // better a new frame than that.
    o.min_score = 0.6;
    return o;
  }();
};

struct SlamUpdate {
  std::string robot;
  double t_s = 0;               // Of the processed scan, as submitted.
  mapping::Pose2D pose_in_map;  // The best particle's pose then.
  // pose_in_map = map_from_odometry ∘ odometry pose: applied to the
  // odometry that follows, until the next update.
  mapping::Pose2D map_from_odometry;
  // The best particle's, one pose per processed scan (map frame).
  std::vector<mapping::StampedPose> trajectory;
  // When the map is due: deep copies of the best map's tiles that changed
  // since the last patch, and the tiles it no longer has.
  std::optional<mapping::OccupancyGrid> map_patch;
  std::vector<mapping::TileIndex> map_removed;
  mapping::RbpfStats stats;
  int particles = 0;
};

struct SlamWorkerCounters {
  std::atomic<uint64_t> scans_submitted{0};
  std::atomic<uint64_t> scans_skipped{0};   // Too close to the last one.
  std::atomic<uint64_t> scans_dropped{0};   // The queue was full.
  std::atomic<uint64_t> scans_rejected{0};  // The filter refused them.
  std::atomic<uint64_t> updates{0};         // Processed scans handed back.
  // New filters after a reset found in the old map, or not.
  std::atomic<uint64_t> relocalized{0};
  std::atomic<uint64_t> relocalization_failed{0};
};

class SlamWorker {
 public:
  // Called on the worker thread; must not block for long (post it on).
  using UpdateHandler = std::function<void(SlamUpdate)>;

  // Starts the thread. The map frame of each robot's filter starts at the
  // odometry pose of its first scan, so with odometry in the site frame the
  // corrections start at the identity.
  SlamWorker(const SlamWorkerOptions& options, UpdateHandler on_update);
  ~SlamWorker();
  SlamWorker(const SlamWorker&) = delete;
  SlamWorker& operator=(const SlamWorker&) = delete;

  // Any thread; O(1) apart from moving the scan, never waits for the
  // filter. 'odometry_pose' is the robot's odometry at the scan's time.
  void Submit(const std::string& robot, mapping::LaserScan scan,
              const mapping::Pose2D& odometry_pose, double t_s);
  // Drops the robot's filter and its waiting scans (its odometry frame
  // restarted, or it was removed). The next scan starts a new filter (in
  // the old map, with relocalize_after_reset), searched for around the
  // old filter's last pose, or around pose_hint_in_map (the visual map's
  // answer for a robot that is lost).
  void Reset(const std::string& robot,
             std::optional<mapping::Pose2D> pose_hint_in_map = std::nullopt);
  // Waiting scans are dropped; the scan being processed finishes. Joins.
  void Stop();

  const SlamWorkerCounters& counters() const { return counters_; }
  // Scans waiting over all robots (for /api/health).
  std::size_t queued() const;

 private:
  struct Job {
    mapping::LaserScan scan;
    mapping::Pose2D odometry_pose;
    double t_s = 0;
  };
  struct Filter {
    std::unique_ptr<mapping::RbpfSlam> slam;
    mapping::OccupancyGrid published{mapping::OccupancyGridOptions{}};
    std::chrono::steady_clock::time_point last_map{};
    bool any_map_sent = false;
    // Processed scans changed the map since the last patch.
    bool map_pending = false;
    double last_t_s = 0;
    mapping::Pose2D last_pose, last_map_from_odometry;
  };
  // What a reset filter leaves for its successor to be found in.
  struct Relocalization {
    mapping::OccupancyGrid map;
    mapping::OccupancyGrid published;
    mapping::Pose2D last_pose;
  };
  // Under the worker's lock: the next scan, round robin over robots.
  std::function<void()> TakeNext() CANARY_REQUIRES(worker_.mutex());
  void Process(const std::string& robot, Job job);
  // Starts 'filter' in 'from''s map where 'scan' fits it, if it does.
  void Relocalize(const std::string& robot, Filter& filter, Relocalization from,
                  const mapping::LaserScan& scan);
  // Sends the filter's state, with the map patch when 'with_map'.
  void Publish(const std::string& robot, Filter& filter, bool with_map);
  // Patches whose period has passed while their robot stood still.
  void PublishOverdueMaps();
  // Runs 'work' for 'robot'; if it throws, that robot's filter starts over.
  void RunOrRestart(const std::string& robot,
                    const std::function<void()>& work);

  const SlamWorkerOptions options_;
  const UpdateHandler on_update_;
  std::map<std::string, std::deque<Job>> queues_
      CANARY_GUARDED_BY(worker_.mutex());
  std::map<std::string, uint64_t> resets_
      CANARY_GUARDED_BY(worker_.mutex());  // Generations.
  std::map<std::string, mapping::Pose2D> hints_
      CANARY_GUARDED_BY(worker_.mutex());
  // The odometry of each robot's last queued scan.
  std::map<std::string, mapping::Pose2D> last_queued_odometry_
      CANARY_GUARDED_BY(worker_.mutex());
  // Worker thread only.
  std::map<std::string, Filter> filters_;
  std::map<std::string, uint64_t> filter_generation_;
  std::map<std::string, Relocalization> relocalize_;
  std::string last_served_;  // Round robin over robots.
  SlamWorkerCounters counters_;
  WorkerThread worker_;  // Last: its thread reads the members above.
};

}  // namespace canary::server

#endif  // CANARY_SERVER_WORKERS_SLAM_WORKER_H_
