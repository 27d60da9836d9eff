// The robots the station knows this run, and which link carries each: a
// robot's state is made at its first accepted hello and kept across its
// reconnects (its boot, sequence numbers, clock, poses, maps and gas state);
// one live link per robot, the newer winning. Pipeline thread; not
// thread-safe.
#ifndef CANARY_SERVER_LINK_ROBOT_REGISTRY_H_
#define CANARY_SERVER_LINK_ROBOT_REGISTRY_H_

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "common/time.h"
#include "mapping/evaluation/relation_metric.h"
#include "mapping/grid/occupancy_grid.h"
#include "mapping/pose/odometry_compass_fusion.h"
#include "mapping/sensor/pose_2d.h"
#include "server/core/gas_pipeline.h"
#include "server/core/mission_control.h"
#include "server/core/pose_track.h"
#include "server/core/robot_directory.h"
#include "server/core/robot_view.h"
#include "server/link/link_sequence.h"
#include "server/link/robot_clock.h"
#include "server/net/websocket_session.h"

namespace canary::server {

// A robot's latest raw odometry message (its own frame), for the speed
// check between messages.
struct RawOdometry {
  Time stamp{};
  double x_m = 0, y_m = 0;
  double yaw_rad = 0;
};

struct RobotState {
  RobotView view;
  uint64_t session_id = 0;  // 0 when disconnected.
  std::weak_ptr<WebSocketSession> session;
  // Decided, acknowledged, persisted (server/link/link_sequence.h).
  LinkSequence seq;
  std::string boot_id;
  RobotClock clock;  // Its clock against ours (server/link).
  // Its recent fused odometry, the correction to the site frame (SLAM)
  // and this boot's corrections as they changed (kept in the database:
  // they place readings that carry the robot's own pose), its recent GPS
  // fixes: stamps scans and readings (server/core/pose_track.h).
  PoseTrack track;
  // The fusion's start after a restart: the boot's last correction.
  std::optional<mapping::Pose2D> fusion_start;
  std::optional<mapping::OdometryCompassFusion> fusion;
  std::optional<RawOdometry> last_raw_odometry;
  // Its gas readings' state: what SLAM may move, its sensors' flags
  // (server/core/gas_pipeline.h).
  RobotGasState gas;
  // What the dashboards draw: SLAM poses once its filter runs, else the
  // (corrected) odometry. trail_reset: the next robot frame replaces the
  // dashboards' trail with trail_pending (a loop closure moved it).
  std::vector<std::array<double, 2>> trajectory;
  std::vector<std::array<double, 2>> trail_pending;
  bool trail_reset = false;
  // Laser SLAM: the map pose is track.map_from_odometry() ∘ the fused
  // odometry pose (the identity until the first update).
  std::vector<mapping::StampedPose> slam_trajectory;  // Robot clock.
  std::optional<mapping::OccupancyGrid> slam_map;     // Its best map.
  bool dirty = false;  // The dashboards' picture of it is out of date.

  // Its link is up and the session still open.
  bool connected() const { return session_id != 0 && !session.expired(); }
};

// What mission control sees of a robot now (server/core/mission_control.h):
// its link, its site pose and the odometry frame's place in the site frame.
MissionRobot MissionRobotOf(const RobotState& robot);

class RobotRegistry final : public RobotDirectory {
 public:
  using Map = std::map<std::string, RobotState>;

  // At most 'max_robots' robots are tracked in a run.
  explicit RobotRegistry(std::size_t max_robots = 64)
      : max_robots_(max_robots) {}

  // The robot, if it has said hello this run. O(log n).
  RobotState* Find(const std::string& id);
  const RobotState* Find(const std::string& id) const;
  bool contains(const std::string& id) const override {
    return robots_.contains(id);
  }
  // Every robot's view, in id order. O(n).
  std::vector<RobotView> Views() const override;
  // The robot's SLAM trajectory (robot clock); null for a robot not seen
  // this run.
  const std::vector<mapping::StampedPose>* SlamTrajectory(
      const std::string& id) const override;
  // What mission control sees of the robot; nullopt for one not seen.
  std::optional<MissionRobot> MissionRobotOf(
      const std::string& id) const override;
  // Its SLAM trajectory interpolated at t_s (robot clock).
  std::optional<mapping::Pose2D> SlamPoseAt(const std::string& id,
                                            double t_s) const override;
  // The robot whose hello link 'session_id' carried, while it carries it.
  // O(1).
  RobotState* OfSession(uint64_t session_id);
  // The robot's state, made (its view's id set) when new; null when
  // max_robots are tracked already.
  RobotState* FindOrAdd(const std::string& id);

  // 'robot' is now on 'session': the link it was on before, if it still
  // had one open, for the caller to close ("replaced by a newer
  // connection"). The robot is marked connected.
  std::shared_ptr<WebSocketSession> Bind(
      RobotState& robot, const std::shared_ptr<WebSocketSession>& session);
  // Link 'session_id' closed: the robot it carried, now disconnected (and
  // dirty), or null when it carried none or had been replaced.
  RobotState* Unbind(uint64_t session_id);

  Map::iterator begin() { return robots_.begin(); }
  Map::iterator end() { return robots_.end(); }
  Map::const_iterator begin() const { return robots_.begin(); }
  Map::const_iterator end() const { return robots_.end(); }
  std::size_t size() const { return robots_.size(); }
  std::size_t max_robots() const { return max_robots_; }

 private:
  const std::size_t max_robots_;
  Map robots_;
  std::unordered_map<uint64_t, std::string> robot_of_session_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_LINK_ROBOT_REGISTRY_H_
