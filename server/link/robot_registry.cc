#include "server/link/robot_registry.h"

#include "mapping/pose/trajectory_pose.h"

namespace canary::server {

MissionRobot MissionRobotOf(const RobotState& robot) {
  MissionRobot r;
  r.linked = robot.session_id != 0;
  r.connected = r.linked && !robot.session.expired();
  if (robot.view.pose) {
    const auto& site = *robot.view.pose;
    r.pose = mapping::Pose2D{site.x_m, site.y_m, site.yaw_rad};
    if (robot.last_raw_odometry) {
      const auto& raw = *robot.last_raw_odometry;
      r.odometry_from_site = mapping::Compose({raw.x_m, raw.y_m, raw.yaw_rad},
                                              mapping::Inverse(*r.pose));
    }
  }
  return r;
}

RobotState* RobotRegistry::Find(const std::string& id) {
  const auto it = robots_.find(id);
  return it == robots_.end() ? nullptr : &it->second;
}

const RobotState* RobotRegistry::Find(const std::string& id) const {
  const auto it = robots_.find(id);
  return it == robots_.end() ? nullptr : &it->second;
}

RobotState* RobotRegistry::OfSession(uint64_t session_id) {
  const auto bound = robot_of_session_.find(session_id);
  return bound == robot_of_session_.end() ? nullptr : Find(bound->second);
}

RobotState* RobotRegistry::FindOrAdd(const std::string& id) {
  if (RobotState* known = Find(id)) return known;
  if (robots_.size() >= max_robots_) return nullptr;
  RobotState& robot = robots_[id];
  robot.view.id = id;
  return &robot;
}

std::shared_ptr<WebSocketSession> RobotRegistry::Bind(
    RobotState& robot, const std::shared_ptr<WebSocketSession>& session) {
  std::shared_ptr<WebSocketSession> replaced;
  if (robot.session_id != 0 && robot.session_id != session->id()) {
    replaced = robot.session.lock();
    robot_of_session_.erase(robot.session_id);
  }
  robot.session_id = session->id();
  robot.session = session;
  robot.view.connected = true;
  robot.dirty = true;
  robot_of_session_[session->id()] = robot.view.id;
  return replaced;
}

RobotState* RobotRegistry::Unbind(uint64_t session_id) {
  const auto bound = robot_of_session_.find(session_id);
  if (bound == robot_of_session_.end()) return nullptr;
  RobotState* robot = Find(bound->second);
  robot_of_session_.erase(bound);
  if (robot == nullptr || robot->session_id != session_id) return nullptr;
  robot->session_id = 0;
  robot->view.connected = false;
  robot->dirty = true;
  return robot;
}

std::vector<RobotView> RobotRegistry::Views() const {
  std::vector<RobotView> views;
  views.reserve(robots_.size());
  for (const auto& [id, r] : robots_) views.push_back(r.view);
  return views;
}

const std::vector<mapping::StampedPose>* RobotRegistry::SlamTrajectory(
    const std::string& id) const {
  const RobotState* robot = Find(id);
  return robot == nullptr ? nullptr : &robot->slam_trajectory;
}

std::optional<MissionRobot> RobotRegistry::MissionRobotOf(
    const std::string& id) const {
  const RobotState* robot = Find(id);
  if (robot == nullptr) return std::nullopt;
  return server::MissionRobotOf(*robot);
}

std::optional<mapping::Pose2D> RobotRegistry::SlamPoseAt(const std::string& id,
                                                         double t_s) const {
  const RobotState* robot = Find(id);
  if (robot == nullptr) return std::nullopt;
  return mapping::PoseOnTrajectory(robot->slam_trajectory, t_s);
}

}  // namespace canary::server
