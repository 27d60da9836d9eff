#include "server/core/site_frame_service.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

#include "common/logging.h"

namespace canary::server {
namespace {

// Start-up only: the configured origin was validated with the config.
geo::LocalFrame EnuAt(const geo::GeodeticPosition& origin) {
  auto frame = geo::LocalFrame::Create({origin, 0.0});
  if (!frame) throw std::runtime_error(frame.error().message);
  return std::move(frame.value());
}

bool SameSite(const geo::SiteOrigin& a, const geo::SiteOrigin& b) {
  return a.origin.lat_deg == b.origin.lat_deg &&
         a.origin.lon_deg == b.origin.lon_deg &&
         a.origin.alt_m == b.origin.alt_m &&
         a.x_axis_from_east_rad == b.x_axis_from_east_rad;
}

}  // namespace

SiteFrameService::SiteFrameService(SiteFrameOptions options,
                                   const geo::LocalFrame& configured,
                                   storage::StationStore* store,
                                   const Clock* clock, Hooks hooks)
    : options_(std::move(options)),
      configured_(configured.site()),
      enu_reference_(EnuAt(configured.site().origin)),
      store_(store),
      clock_(clock),
      hooks_(std::move(hooks)),
      frame_(configured) {}

void SiteFrameService::Load() {
  if (auto last = store_->LastAlarmId()) first_alarm_id_of_run_ = *last + 1;
  auto saved = store_->LoadSiteFrame();
  if (!saved) {
    CANARY_LOG(Warning) << "could not read the fitted site frame: "
                        << saved.error().message;
    return;
  }
  if (!saved->has_value()) return;
  const storage::SiteFrameRecord& record = **saved;
  if (record.pending_until_id > 0) {
    // The last run stopped while re-referencing alarms: finish the job.
    if (auto to = geo::LocalFrame::Create(record.fitted)) {
      regeoreference_to_ = std::move(to.value());
      regeoreference_after_id_ = record.pending_after_id;
      regeoreference_until_id_ = record.pending_until_id;
      regeoreferencing_ = true;
      if (hooks_.continue_later) hooks_.continue_later();
    }
  }
  // A tie fitted from GPS in an earlier run holds while the configuration
  // it was fitted against does (a new configured origin means the crew
  // surveyed the site again).
  if (!options_.enabled || !SameSite(record.configured, configured_)) return;
  auto frame = geo::LocalFrame::Create(record.fitted);
  if (!frame) return;
  frame_ = std::move(frame.value());
  source_ = "gps_fit";
  mapping::SiteFrameFit fit;
  fit.rms_residual_m = record.rms_residual_m;
  fit.yaw_sigma_rad = record.yaw_sigma_rad;
  fit.origin_sigma_m = record.origin_sigma_m;
  fit.correspondences = static_cast<int>(record.correspondences);
  fit.yaw_rad = record.fitted.x_axis_from_east_rad;
  enu_reference_.ToLocal(record.fitted.origin, &fit.east_m, &fit.north_m,
                         &fit.up_m);
  fit_ = fit;
  applied_at_ = record.fitted_at;
  CANARY_LOG(Info) << "site frame: the GPS fit of "
                   << FormatIso8601(record.fitted_at) << " ("
                   << fit.correspondences << " fixes)";
}

SiteFrameService::View SiteFrameService::view() const {
  return {frame_.site(), source_,       fit_,
          applied_at_,   last_refusal_, regeoreferencing_};
}

void SiteFrameService::AddFix(const std::string& robot, const Pose3& pose,
                              const robot_link::GpsFix& fix, double t_s) {
  if (!options_.enabled || fix.status == robot_link::GpsStatus::kNoFix) return;
  mapping::GpsCorrespondence c;
  c.x_m = pose.x_m;
  c.y_m = pose.y_m;
  c.z_m = pose.z_m;
  enu_reference_.ToLocal({fix.lat_deg, fix.lon_deg, fix.alt_m}, &c.east_m,
                         &c.north_m, &c.up_m);
  c.horizontal_sigma_m = options_.default_fix_sigma_m;
  const auto& cov = fix.position_covariance_m2;
  if (fix.covariance_type > 0 && std::isfinite(cov[0]) &&
      std::isfinite(cov[4]) && cov[0] > 0 && cov[4] > 0) {
    c.horizontal_sigma_m = std::max(0.05, std::sqrt(std::max(cov[0], cov[4])));
  }
  c.t_s = t_s;
  auto [it, inserted] = pairs_.try_emplace(robot, options_.collect);
  if (!it->second.Add(c)) return;
  counters_.fixes_paired++;
  if (++new_correspondences_ < options_.refit_every) return;
  new_correspondences_ = 0;
  Refit();
}

void SiteFrameService::Refit() {
  std::vector<mapping::GpsCorrespondence> all;
  uint32_t track = 0;
  for (auto& [robot, pairs] : pairs_) {
    for (auto& p : pairs.kept()) {
      // Where SLAM now says the robot was at the fix.
      if (hooks_.slam_pose_at) {
        if (const auto pose = hooks_.slam_pose_at(robot, p.t_s)) {
          p.x_m = pose->x_m;
          p.y_m = pose->y_m;
        }
      }
      all.push_back(p);
      all.back().track = track;
    }
    ++track;
  }
  auto fit = mapping::FitSiteFrame(all, options_.fit);
  if (!fit) {
    last_refusal_ = fit.error().message;
    return;
  }
  const auto& o = options_;
  if (!(fit->yaw_sigma_rad <= o.max_yaw_sigma_deg * M_PI / 180) ||
      !(fit->origin_sigma_m <= o.max_origin_sigma_m)) {
    std::ostringstream why;
    why << std::fixed << std::setprecision(2) << "not sure enough: heading ±"
        << fit->yaw_sigma_rad * 180 / M_PI << "°, origin ±"
        << fit->origin_sigma_m << " m";
    last_refusal_ = why.str();
    return;
  }
  // How far the new tie moves the robots' track from where the tie in use
  // puts it.
  mapping::SiteFrameFit in_use;
  enu_reference_.ToLocal(frame_.site().origin, &in_use.east_m, &in_use.north_m,
                         &in_use.up_m);
  in_use.yaw_rad = frame_.site().x_axis_from_east_rad;
  double moved_m = 0;
  for (const auto& p : all) {
    double e, n, e0, n0;
    fit->SiteToEnu(p.x_m, p.y_m, &e, &n);
    in_use.SiteToEnu(p.x_m, p.y_m, &e0, &n0);
    moved_m = std::max(moved_m, std::hypot(e - e0, n - n0));
  }
  last_refusal_.clear();
  // A change must be more than the fit's own noise, and a fit in use is
  // replaced only by one at least as sure of itself.
  if (!(moved_m >= std::max(o.min_change_m, 2 * fit->origin_sigma_m))) return;
  if (source_ == "gps_fit" && fit_ &&
      fit->origin_sigma_m > fit_->origin_sigma_m) {
    last_refusal_ = "less sure than the tie in use";
    return;
  }
  const auto now = clock_->SteadyNow();
  if (last_applied_ &&
      now - *last_applied_ < std::chrono::duration<double>(o.min_interval_s)) {
    last_refusal_ = "waits: the tie changed less than " +
                    std::to_string(o.min_interval_s) + " s ago";
    return;
  }
  Apply(*fit, moved_m);
}

void SiteFrameService::Apply(const mapping::SiteFrameFit& fit, double moved_m) {
  geo::SiteOrigin site;
  site.origin = enu_reference_.ToGeodetic(fit.east_m, fit.north_m, fit.up_m);
  site.x_axis_from_east_rad = fit.yaw_rad;
  auto frame = geo::LocalFrame::Create(site);
  if (!frame) {
    last_refusal_ = frame.error().message;
    return;
  }
  frame_ = std::move(frame.value());
  source_ = "gps_fit";
  fit_ = fit;
  last_applied_ = clock_->SteadyNow();
  applied_at_ = clock_->Now();
  counters_.changes++;
  CANARY_LOG(Info) << std::fixed << std::setprecision(6)
                   << "site frame tied to GPS: origin " << site.origin.lat_deg
                   << ", " << site.origin.lon_deg << std::setprecision(2)
                   << ", heading " << fit.yaw_rad * 180 / M_PI << "° (±"
                   << fit.yaw_sigma_rad * 180 / M_PI << "°), from "
                   << fit.correspondences << " fixes, rms "
                   << fit.rms_residual_m << " m; the track moves up to "
                   << moved_m << " m";
  storage::SiteFrameRecord record;
  record.fitted = site;
  record.configured = configured_;
  record.rms_residual_m = fit.rms_residual_m;
  record.yaw_sigma_rad = fit.yaw_sigma_rad;
  record.origin_sigma_m = fit.origin_sigma_m;
  record.correspondences = fit.correspondences;
  record.fitted_at = applied_at_;
  // This run's stored alarms, up to now (later ones get the new tie).
  const int64_t until = store_->LastAlarmId().value_or(0);
  if (until >= first_alarm_id_of_run_) {
    record.pending_after_id = first_alarm_id_of_run_ - 1;
    record.pending_until_id = until;
  }
  if (auto s = store_->SaveSiteFrame(record); !s) {
    CANARY_LOG(Warning) << "could not store the fitted site frame: "
                        << s.error().message;
  }
  if (hooks_.tie_changed) hooks_.tie_changed(frame_);
  if (regeoreferencing_) {
    regeoreference_again_ = true;  // From the start, new tie.
    return;
  }
  regeoreferencing_ = true;
  regeoreference_to_ = frame_;
  regeoreference_after_id_ = first_alarm_id_of_run_ - 1;
  regeoreference_until_id_ = until;
  if (hooks_.continue_later) hooks_.continue_later();
}

void SiteFrameService::ContinueRegeoreference() {
  constexpr int64_t kPage = 500;
  if (regeoreference_again_) {
    // A newer tie came meanwhile: from the start, to it.
    regeoreference_again_ = false;
    regeoreference_to_ = frame_;
    regeoreference_after_id_ = first_alarm_id_of_run_ - 1;
    regeoreference_until_id_ = store_->LastAlarmId().value_or(0);
  }
  if (!regeoreference_to_) {
    regeoreferencing_ = false;
    return;
  }
  auto last = store_->RegeoreferenceAlarms(*regeoreference_to_,
                                           regeoreference_after_id_,
                                           regeoreference_until_id_, kPage);
  if (!last) {
    // The pending range stays in the database: the next tie or the next
    // start takes it up again.
    if (hooks_.storage_failed) hooks_.storage_failed(last.error().message);
    CANARY_LOG(Warning) << "alarms keep their old WGS84 positions for now: "
                        << last.error().message;
    regeoreferencing_ = false;
    return;
  }
  counters_.alarms_regeoreferenced += static_cast<uint64_t>(last->updated);
  if (last->last_id != 0 || regeoreference_again_) {
    if (last->last_id != 0) regeoreference_after_id_ = last->last_id;
    if (hooks_.continue_later) hooks_.continue_later();
    return;
  }
  if (auto s = store_->FinishRegeoreference(); !s) {
    if (hooks_.storage_failed) hooks_.storage_failed(s.error().message);
  }
  regeoreferencing_ = false;
  regeoreference_to_.reset();
  if (hooks_.regeoreferenced) hooks_.regeoreferenced();
}

}  // namespace canary::server
