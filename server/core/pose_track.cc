#include "server/core/pose_track.h"

#include <algorithm>
#include <cmath>

namespace canary::server {
namespace {

// The pose between a and b at 'stamp' (a_stamp <= stamp <= b_stamp).
Pose3 Interpolate(const Pose3& a, Time a_stamp, const Pose3& b, Time b_stamp,
                  Time stamp) {
  const double span = std::chrono::duration<double>(b_stamp - a_stamp).count();
  const double f =
      span > 0 ? std::chrono::duration<double>(stamp - a_stamp).count() / span
               : 0;
  const mapping::Pose2D p = mapping::Interpolate({a.x_m, a.y_m, a.yaw_rad},
                                                 {b.x_m, b.y_m, b.yaw_rad}, f);
  return {p.x_m, p.y_m, a.z_m + f * (b.z_m - a.z_m), p.yaw_rad};
}

std::chrono::nanoseconds Apart(Time a, Time b) { return a > b ? a - b : b - a; }

}  // namespace

void PoseTrack::Reset() {
  odometry_.clear();
  map_from_odometry_ = {};
  corrections_ = mapping::OdometryCorrections();
  corrections_lost_ = false;
  fixes_.clear();
}

void PoseTrack::AddOdometry(Time stamp, const Pose3& odometry_pose,
                            uint64_t link) {
  if (!odometry_.empty() && stamp < odometry_.back().stamp) {
    odometry_.clear();  // The robot's clock jumped back: start over.
  }
  if (!odometry_.empty() && odometry_.back().stamp == stamp) {
    odometry_.back().pose = odometry_pose;
    odometry_.back().link = link;
  } else {
    odometry_.push_back({stamp, odometry_pose, link});
  }
  if (odometry_.size() > options_.max_odometry) odometry_.pop_front();
  while (odometry_.size() > 2 &&
         odometry_.back().stamp - odometry_.front().stamp > options_.history) {
    odometry_.pop_front();
  }
}

Pose3 PoseTrack::Corrected(const Pose3& odometry) const {
  const mapping::Pose2D p = mapping::Compose(
      map_from_odometry_,
      mapping::Pose2D{odometry.x_m, odometry.y_m, odometry.yaw_rad});
  return {p.x_m, p.y_m, odometry.z_m, p.yaw_rad};
}

std::optional<Pose3> PoseTrack::OdometryPoseAt(Time stamp,
                                               bool* before_history) const {
  const auto& h = odometry_;
  if (h.empty()) return std::nullopt;
  if (stamp < h.front().stamp - options_.max_stamp_before_history) {
    if (before_history) *before_history = true;
    return std::nullopt;
  }
  if (stamp <= h.front().stamp) return h.front().pose;
  if (stamp >= h.back().stamp) return h.back().pose;
  for (std::size_t i = 1; i < h.size(); ++i) {
    if (h[i].stamp < stamp) continue;
    return Interpolate(h[i - 1].pose, h[i - 1].stamp, h[i].pose, h[i].stamp,
                       stamp);
  }
  return h.back().pose;
}

std::optional<Pose3> PoseTrack::HonestOdometryPoseAt(
    Time stamp, uint64_t current_link) const {
  const auto& h = odometry_;
  if (h.empty()) return std::nullopt;
  // One-sided: held from the nearest message only if it is close in time
  // and came on this link (after a cut the robot moved unseen).
  auto hold = [&](const Sample& s) -> std::optional<Pose3> {
    if (Apart(stamp, s.stamp) > options_.max_hold || s.link == 0 ||
        s.link != current_link) {
      return std::nullopt;
    }
    return s.pose;
  };
  if (stamp <= h.front().stamp) return hold(h.front());
  if (stamp >= h.back().stamp) return hold(h.back());
  const auto b =
      std::lower_bound(h.begin(), h.end(), stamp,
                       [](const Sample& p, Time t) { return p.stamp < t; });
  const auto a = b - 1;
  const bool close_in_time =
      b->stamp - a->stamp <= options_.max_interpolation_gap;
  const bool stood_still =
      std::hypot(b->pose.x_m - a->pose.x_m, b->pose.y_m - a->pose.y_m) <=
          options_.stood_still_m &&
      std::abs(mapping::NormalizeAngle(b->pose.yaw_rad - a->pose.yaw_rad)) <=
          options_.stood_still_rad;
  if (close_in_time || stood_still) {
    return Interpolate(a->pose, a->stamp, b->pose, b->stamp, stamp);
  }
  // A gap in the odometry: only a message close to the stamp places it.
  return hold(stamp - a->stamp <= b->stamp - stamp ? *a : *b);
}

bool PoseTrack::CorrectionKnown(double t_s) const {
  // After a failed read of a continuing boot's corrections, only those
  // recorded since place its poses.
  return !corrections_lost_ ||
         (!corrections_.empty() && t_s >= corrections_.samples().front().t_s);
}

Pose3 PoseTrack::CorrectReportedPose(
    double t_s, const robot_link::ReportedPose& reported) const {
  // Before the boot's first correction the odometry frame is the site
  // frame (docs/robot-link.md § 4), or what the station continues with.
  const mapping::Pose2D correction =
      corrections_.At(t_s).value_or(map_from_odometry_);
  const mapping::Pose2D p = mapping::Compose(
      correction, mapping::Pose2D{reported.x_m, reported.y_m,
                                  reported.yaw_rad.value_or(0)});
  return {p.x_m, p.y_m, reported.z_m, p.yaw_rad};
}

void PoseTrack::AddFix(Time stamp, const robot_link::GpsFix& fix,
                       uint64_t link) {
  fixes_.push_back({stamp, fix, link});
  while (fixes_.size() > std::max<std::size_t>(1, options_.fixes_kept)) {
    fixes_.pop_front();
  }
}

Placement PoseTrack::Place(
    Time stamp, const std::optional<robot_link::ReportedPose>& reported,
    uint64_t current_link, bool slam_tracks,
    const geo::LocalFrame& frame) const {
  Placement out;
  const std::optional<Pose3> history =
      HonestOdometryPoseAt(stamp, current_link);
  if (reported && CorrectionKnown(ToUnixSeconds(stamp))) {
    out.where = CorrectReportedPose(ToUnixSeconds(stamp), *reported);
    out.how = "robot_pose";
    out.tracked = slam_tracks;
    // Where the station's own odometry has a gap (a cut), SLAM's trajectory
    // has one too: the robot's pose is better than a line across it.
    out.strict = !history.has_value();
    return out;
  }
  if (history) {
    out.where = Corrected(*history);
    out.how = "odometry";
    out.tracked = slam_tracks;
    return out;
  }
  // The recent fix nearest the stamp, on this link, within max_gps_age.
  const StampedFix* nearest = nullptr;
  for (const auto& f : fixes_) {
    if (f.link != current_link || current_link == 0 ||
        Apart(stamp, f.stamp) > options_.max_gps_age) {
      continue;
    }
    if (nearest == nullptr ||
        Apart(stamp, f.stamp) < Apart(stamp, nearest->stamp)) {
      nearest = &f;
    }
  }
  if (nearest != nullptr) {
    Pose3 where;
    frame.ToLocal(
        {nearest->fix.lat_deg, nearest->fix.lon_deg, nearest->fix.alt_m},
        &where.x_m, &where.y_m, &where.z_m);
    out.where = where;
    out.how = "gps";
    return out;
  }
  out.how = "unknown";
  return out;
}

}  // namespace canary::server
