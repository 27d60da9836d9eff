// Station, depth clouds and stereo frames: to the 3D and vision workers,
// and the visual feature map to the database.

#include <boost/beast/http.hpp>
#include <cmath>

#include "common/logging.h"
#include "mapping/features/known_rigs.h"
#include "server/app/station.h"
#include "server/core/wall_clock.h"

namespace canary::server {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using Json = nlohmann::json;
using robot_link::RobotKind;

void Station::HandlePointCloud(RobotState& robot,
                               const robot_link::Envelope& env,
                               const robot_link::PointCloud& cloud) {
  // The sensor at the robot's base, level: the base pose at the cloud's
  // stamp (SLAM-corrected for a ground robot, odometry with height for a
  // UAV) moves the points into the site frame.
  const std::optional<Pose3> pose = PoseAt(robot, env.stamp);
  if (!pose) {
    counters_.clouds_without_pose++;
    return;
  }
  const double c = std::cos(pose->yaw_rad), s = std::sin(pose->yaw_rad);
  const size_t stride = cloud.has_intensity ? 4 : 3;
  std::vector<Eigen::Vector3f> points;
  points.reserve(cloud.points());
  for (size_t i = 0; i + 2 < cloud.values.size(); i += stride) {
    const double x = cloud.values[i], y = cloud.values[i + 1],
                 z = cloud.values[i + 2];
    if (!std::isfinite(x)) continue;  // An organized cloud's hole.
    if (cloud.in_site_frame) {
      points.emplace_back(static_cast<float>(x), static_cast<float>(y),
                          static_cast<float>(z));
    } else {
      points.emplace_back(static_cast<float>(pose->x_m + c * x - s * y),
                          static_cast<float>(pose->y_m + s * x + c * y),
                          static_cast<float>(pose->z_m + z));
    }
  }
  site3d_->SubmitCloud(robot.view.id,
                       Eigen::Vector3d(pose->x_m, pose->y_m, pose->z_m),
                       std::move(points));
}

void Station::HandleStereoFrame(RobotState& robot,
                                const robot_link::Envelope& env,
                                const robot_link::StereoFrame& frame) {
  const std::optional<mapping::StereoRig> rig =
      mapping::KnownStereoRig(frame.calibration);
  if (!rig) {
    if (counters_.stereo_unknown_calibration++ == 0) {
      CANARY_LOG(Warning) << "robot " << robot.view.id
                          << ": stereo frames of unknown calibration '"
                          << frame.calibration << "' are not mapped";
    }
    return;
  }
  const std::optional<Pose3> pose = PoseAt(robot, env.stamp);
  if (!pose) {
    counters_.stereo_frames_without_pose++;
    return;
  }
  EncodedStereoFrame e;
  e.robot = robot.view.id;
  e.encoding = frame.encoding == robot_link::ImageEncoding::kMono8 ? "mono8"
               : frame.encoding == robot_link::ImageEncoding::kPng ? "png"
                                                                   : "jpeg";
  e.width = frame.width;
  e.height = frame.height;
  e.left = frame.left;
  e.right = frame.right;
  e.rig = *rig;
  e.site_T_base.linear() =
      Eigen::AngleAxisd(pose->yaw_rad, Eigen::Vector3d::UnitZ())
          .toRotationMatrix();
  e.site_T_base.translation() =
      Eigen::Vector3d(pose->x_m, pose->y_m, pose->z_m);
  e.t_s = ToUnixSeconds(env.stamp);
  vision_->Submit(std::move(e));
}

void Station::SaveFeatureMap(bool force) {
  // The worker writes the text form every minute or so; only the last save
  // at shutdown serialises here.
  const std::optional<std::string> text =
      force ? vision_->TakeChangedMap() : vision_->TakeSnapshot();
  if (!text) return;
  if (auto st = store_.SaveFeatureMap(
          *text, static_cast<int64_t>(vision_->landmark_count()), Now());
      !st) {
    vision_->MarkMapUnsaved();  // Saved again at the next chance.
    storage_health_.Failed(st.error().message);
  }
}

}  // namespace canary::server
