// The site frame's tie to WGS84: the configured origin and heading until GPS
// fixes along the robots' SLAM tracks pin down a better one
// (mapping/pose/site_frame_fit.h); then the new tie is stored and this run's
// stored alarms get their WGS84 positions from it, a page at a time so the
// pipeline never stalls. Pipeline thread only; not thread-safe.
#ifndef CANARY_SERVER_CORE_SITE_FRAME_SERVICE_H_
#define CANARY_SERVER_CORE_SITE_FRAME_SERVICE_H_

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>

#include "common/geo/local_frame.h"
#include "mapping/pose/site_frame_fit.h"
#include "mapping/sensor/pose_2d.h"
#include "robot-link/protocol/messages.h"
#include "server/core/clock.h"
#include "server/core/pose3.h"
#include "storage/station_store.h"

namespace canary::server {

struct SiteFrameOptions {
  bool enabled = true;
  mapping::SiteFrameFitOptions fit;
  mapping::SiteFrameCollectorOptions collect;
  // A fit replaces the tie in use only if it moves some point of the
  // robots' track this far (metres)...
  double min_change_m = 0.5;
  // ...is this sure of itself (1-σ)...
  double max_yaw_sigma_deg = 2.0;
  double max_origin_sigma_m = 3.0;
  // ...and the last change is this old (each change re-references every
  // stored alarm and resends the dashboards their state).
  double min_interval_s = 30;
  // A fix without a covariance is taken as this good (1-σ, metres).
  double default_fix_sigma_m = 3.0;
  // A refit after this many new correspondences.
  int refit_every = 10;
};

class SiteFrameService {
 public:
  struct Hooks {
    // Where SLAM now says 'robot' was at t_s (robot clock, s), if it knows.
    std::function<std::optional<mapping::Pose2D>(const std::string& robot,
                                                 double t_s)>
        slam_pose_at;
    // The tie changed: alarms held in memory take their WGS84 positions
    // from 'frame' now.
    std::function<void(const geo::LocalFrame& frame)> tie_changed;
    // Calls ContinueRegeoreference() on a later turn of the pipeline.
    std::function<void()> continue_later;
    // Every stored alarm of this run has its position from the new tie.
    std::function<void()> regeoreferenced;
    std::function<void(const std::string& message)> storage_failed;
  };
  // What the dashboard and /api/health show.
  struct View {
    geo::SiteOrigin site;
    std::string source;  // "configured" or "gps_fit".
    std::optional<mapping::SiteFrameFit> fit;
    Time applied_at{};
    std::string last_refusal;  // Why the latest fit was not taken.
    bool regeoreferencing = false;
  };
  struct Counters {
    uint64_t fixes_paired = 0;  // GPS fixes paired with a pose.
    uint64_t changes = 0;       // Times the tie changed.
    uint64_t alarms_regeoreferenced = 0;
  };

  // 'configured' is the origin and heading of the station's configuration
  // (its origin is also where fixes are fitted, east-north-up); 'store' and
  // 'clock' outlive the service.
  SiteFrameService(SiteFrameOptions options, const geo::LocalFrame& configured,
                   storage::StationStore* store, const Clock* clock,
                   Hooks hooks);

  // At start-up: the tie fitted by an earlier run against the same
  // configured site, and a re-referencing it left unfinished (resumed
  // through continue_later). This run's alarms are those stored from now.
  void Load();

  // The tie in use.
  const geo::LocalFrame& frame() const { return frame_; }
  View view() const;
  const Counters& counters() const { return counters_; }

  // A fix of 'robot' at t_s (robot clock, s) where the robot was at
  // 'pose_at_fix' (site frame): kept for the fit, refitted every
  // refit_every pairs. No-fix and non-finite fixes are ignored.
  void AddFix(const std::string& robot, const Pose3& pose_at_fix,
              const robot_link::GpsFix& fix, double t_s);
  // Drops a robot's pairs (a new boot: its poses are of a frame now gone).
  void ForgetRobot(const std::string& robot) { pairs_.erase(robot); }
  // One page of the re-referencing of stored alarms (through continue_later).
  void ContinueRegeoreference();

 private:
  void Refit();
  void Apply(const mapping::SiteFrameFit& fit, double moved_m);

  const SiteFrameOptions options_;
  const geo::SiteOrigin configured_;
  // East-north-up at the configured origin: the frame GPS fixes are fitted
  // in.
  const geo::LocalFrame enu_reference_;
  storage::StationStore* const store_;
  const Clock* const clock_;
  const Hooks hooks_;
  geo::LocalFrame frame_;
  std::string source_ = "configured";
  std::optional<mapping::SiteFrameFit> fit_;  // The one in use.
  std::string last_refusal_;
  int new_correspondences_ = 0;
  std::optional<std::chrono::steady_clock::time_point> last_applied_;
  Time applied_at_{};
  std::map<std::string, mapping::SiteFrameCollector> pairs_;  // By robot.
  // This run's first alarm id: a new tie re-references this run's alarms
  // only (earlier runs' were placed by the tie of their day).
  int64_t first_alarm_id_of_run_ = 1;
  // The re-referencing under way: alarms (after, until] to 'to'.
  bool regeoreferencing_ = false, regeoreference_again_ = false;
  int64_t regeoreference_after_id_ = 0, regeoreference_until_id_ = 0;
  std::optional<geo::LocalFrame> regeoreference_to_;
  Counters counters_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_SITE_FRAME_SERVICE_H_
