// What the robots' range sensors add to the site's maps. Laser scans: a
// ground robot's to its laser SLAM (workers/slam_worker.h), a UAV's (or,
// with SLAM off, every robot's) into the grid at its odometry pose. SLAM's
// updates: the robot's pose and trail, its map summed into the site map, and
// when the filter changes the past, its gas readings and alarms moved to
// where it now says they were. Depth clouds to the 3D map, stereo frames to
// the visual map, each at the robot's pose of its stamp. Pipeline thread;
// not thread-safe, except counters().
#ifndef CANARY_SERVER_LINK_SITE_MAPPING_H_
#define CANARY_SERVER_LINK_SITE_MAPPING_H_

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "mapping/grid/occupancy_grid.h"
#include "mapping/pose/trajectory_pose.h"
#include "mapping/slam/rbpf_slam.h"
#include "robot-link/protocol/messages.h"
#include "server/core/alarm_book.h"
#include "server/core/gas_pipeline.h"
#include "server/core/site_frame_service.h"
#include "server/core/storage_health.h"
#include "server/link/robot_motion.h"
#include "server/link/robot_registry.h"
#include "server/workers/site_3d.h"
#include "server/workers/slam_worker.h"
#include "server/workers/vision_worker.h"
#include "storage/station_store.h"

namespace canary::server {

struct SiteMappingOptions {
  mapping::OccupancyGridOptions grid;
  // A SLAM update that moves a past trail point this far redraws the trail
  // (sent as up to redrawn_trail_points).
  double trail_redraw_m = 0.05;
  std::size_t redrawn_trail_points = 5'000;
  std::size_t max_trail_points = 50'000;
  // Alarms follow SLAM corrections beyond this (each move is a database
  // write and a dashboard frame; gas readings: GasPipelineOptions).
  double alarm_move_m = 0.25;
};

class SiteMapping {
 public:
  // For /api/health; any thread.
  struct Counters {
    std::atomic<uint64_t> scans_inserted{0};
    std::atomic<uint64_t> scans_without_pose{0};
    std::atomic<uint64_t> scans_shed{0};  // Skipped under overload.
    std::atomic<uint64_t> grid_cells_dropped{0};
    // Alarms moved by SLAM corrections of the past (readings: GasPipeline).
    std::atomic<uint64_t> alarms_moved{0};
    std::atomic<uint64_t> clouds_without_pose{0};
    std::atomic<uint64_t> stereo_frames_without_pose{0};
    std::atomic<uint64_t> stereo_unknown_calibration{0};
  };
  struct Deps {
    RobotRegistry* robots = nullptr;
    const RobotMotion* motion = nullptr;
    Site3d* site3d = nullptr;
    VisionWorker* vision = nullptr;
    GasPipeline* gas = nullptr;
    AlarmBook* alarms = nullptr;
    storage::StationStore* store = nullptr;
    StorageHealth* health = nullptr;
    const SiteFrameService* site_frame = nullptr;
    // An alarm SLAM moved (stored): to the dashboards.
    std::function<void(const storage::AlarmRecord&)> alarm_moved;
  };

  // Everything in 'deps' outlives this.
  SiteMapping(SiteMappingOptions options, Deps deps);

  // The laser SLAM worker (null: SLAM off, the default); set before the
  // first scan.
  void set_slam(SlamWorker* slam) { slam_ = slam; }

  // A laser scan; 'shed' when the pipeline is too far behind to map it
  // (counted, dropped). O(beams) into the grid, or a queued job.
  void AddScan(RobotState& robot, const robot_link::LaserScanMessage& scan,
               bool shed);
  // The SLAM worker's latest for one robot.
  void ApplySlamUpdate(SlamUpdate update);
  // A depth cloud, in the robot's base frame (level) or the site frame.
  void AddCloud(RobotState& robot, const robot_link::Envelope& env,
                const robot_link::PointCloud& cloud);
  void AddStereoFrame(RobotState& robot, const robot_link::Envelope& env,
                      const robot_link::StereoFrame& frame);
  // The robot's laser SLAM started again around 'seen' (site frame), the
  // visual pose of its stereo frame stamped frame_t_s, carried forward to
  // now by odometry: "applied", or why it was refused.
  std::string ApplyVisualPose(const std::string& robot,
                              const mapping::Pose2D& seen, double frame_t_s);

  // The site map: the sum of the robots' SLAM maps and the odometry map
  // (with SLAM off, every scan at its odometry pose).
  mapping::OccupancyGrid& grid() { return grid_; }
  const mapping::OccupancyGrid& grid() const { return grid_; }
  const Counters& counters() const { return counters_; }

 private:
  // Site-map tiles become the sum of the maps that make it up.
  void ComposeSiteTiles(const std::vector<mapping::TileIndex>& tiles);
  // The trajectory changed its past from robot time from_t_s on: the
  // robot's gas readings and recent alarms move to where it now says they
  // were.
  void ReplaceAlongTrajectory(RobotState& robot, double from_t_s);

  const SiteMappingOptions options_;
  const Deps deps_;
  SlamWorker* slam_ = nullptr;
  mapping::OccupancyGrid grid_;
  // With SLAM on: the scans of robots without SLAM (UAVs), at their
  // odometry poses.
  mapping::OccupancyGrid odometry_map_;
  Counters counters_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_LINK_SITE_MAPPING_H_
