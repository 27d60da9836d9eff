// What the services above the link may read of the robots of this run
// (link/robot_registry.h keeps them): the API's lists and downloads,
// mission control's view, SLAM's past poses. Pipeline thread.
#ifndef CANARY_SERVER_CORE_ROBOT_DIRECTORY_H_
#define CANARY_SERVER_CORE_ROBOT_DIRECTORY_H_

#include <optional>
#include <string>
#include <vector>

#include "mapping/evaluation/relation_metric.h"
#include "mapping/sensor/pose_2d.h"
#include "server/core/mission_control.h"
#include "server/core/robot_view.h"

namespace canary::server {

class RobotDirectory {
 public:
  virtual ~RobotDirectory() = default;
  // Whether the robot has said hello this run. O(log n).
  virtual bool contains(const std::string& robot) const = 0;
  // Every robot's view, in id order. O(n).
  virtual std::vector<RobotView> Views() const = 0;
  // What mission control sees of the robot; nullopt for one not seen.
  virtual std::optional<MissionRobot> MissionRobotOf(
      const std::string& robot) const = 0;
  // Its SLAM trajectory (robot clock), valid until the pipeline's next
  // change to the robot; null for one not seen. O(log n).
  virtual const std::vector<mapping::StampedPose>* SlamTrajectory(
      const std::string& robot) const = 0;
  // Where SLAM says it was at t_s (robot clock, s), if it knows. O(log
  // poses).
  virtual std::optional<mapping::Pose2D> SlamPoseAt(const std::string& robot,
                                                    double t_s) const = 0;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_ROBOT_DIRECTORY_H_
