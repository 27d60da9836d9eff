// Ties the site frame to the earth from GPS fixes: the rigid transform
// (heading and offset, no scale) that takes robot positions in the site
// frame (SLAM poses) onto the same moments' GPS fixes, expressed in a local
// east-north-up frame (ENU, metres) at a reference point. The station
// starts from a configured origin and heading and replaces them with this
// fit once the fixes span enough ground to pin the heading down.
//
// Frames: site frame x, y, z metres (SLAM); ENU east, north, up metres at
// the reference point. The fit is site → ENU:
//   east  = east0 + x cos(yaw) − y sin(yaw)
//   north = north0 + x sin(yaw) + y cos(yaw)
//   up    = up0 + z
// so yaw is the angle from east to the site x axis, counter-clockwise (as
// geo::SiteOrigin::x_axis_from_east_rad), and (east0, north0, up0) is the
// site origin in ENU.
#ifndef CANARY_MAPPING_POSE_SITE_FRAME_FIT_H_
#define CANARY_MAPPING_POSE_SITE_FRAME_FIT_H_

#include <cstdint>
#include <span>
#include <vector>

#include "common/result.h"

namespace canary::mapping {

// One robot position and the GPS fix taken at the same moment.
struct GpsCorrespondence {
  double x_m = 0, y_m = 0, z_m = 0;          // Site frame (SLAM pose).
  double east_m = 0, north_m = 0, up_m = 0;  // The fix, in ENU.
  double horizontal_sigma_m = 3.0;           // The fix's own 1-σ, per axis.
  // Whose track (a robot), and when (its clock, s): GPS errors correlate
  // along one track only, and the caller may look the pose up again when
  // SLAM revises the past.
  uint32_t track = 0;
  double t_s = 0;
};

struct SiteFrameFitOptions {
  // At least this many correspondences...
  int min_correspondences = 20;
  // ...whose site positions spread at least this far (RMS distance from
  // their centroid): GPS errors of a few metres over a short track would
  // leave the heading to chance.
  double min_spread_m = 10.0;
  // Robust weighting (Huber): residuals beyond this many of the fix's σ
  // count less, so multipath jumps do not drag the fit.
  double huber_k = 2.0;
  int max_iterations = 20;
  // GPS errors are correlated over tens of seconds, so neighbouring fixes
  // do not average out. The reported uncertainties count one independent
  // error per this much track, not one per fix.
  double error_correlation_length_m = 10.0;
};

struct SiteFrameFit {
  double yaw_rad = 0;  // Site x axis from east, counter-clockwise, (-π, π].
  double east_m = 0, north_m = 0, up_m = 0;  // Site origin in ENU.
  double rms_residual_m = 0;  // Horizontal, over all correspondences.
  double yaw_sigma_rad = 0;   // 1-σ, with correlated errors (see options).
  double origin_sigma_m = 0;  // 1-σ of the origin, per axis, likewise.
  double spread_m = 0;        // RMS distance of site positions from centroid.
  int correspondences = 0;
  int downweighted = 0;  // Correspondences the robust weights cut.

  // Site frame to ENU and back (metres).
  void SiteToEnu(double x_m, double y_m, double* east_m_out,
                 double* north_m_out) const;
};

// The least-squares rigid fit (2-D Procrustes, closed form per iteration),
// reweighted for robustness. Fails ("too_few_fixes", "too_little_spread")
// when the correspondences cannot pin the heading down, and ("bad_input")
// on a non-finite value or a non-positive σ. Cost O(n · iterations).
Result<SiteFrameFit> FitSiteFrame(std::span<const GpsCorrespondence> pairs,
                                  const SiteFrameFitOptions& options = {});

// Collects correspondences along a mission: one per min_spacing_m of robot
// travel (fixes come at 1-10 Hz, and a robot standing still adds nothing
// but weight on one spot), at most max_kept (then every other one is
// dropped, the newest kept, so the whole track stays evenly represented).
// Not thread-safe.
struct SiteFrameCollectorOptions {
  double min_spacing_m = 1.0;
  int max_kept = 4000;
};

class SiteFrameCollector {
 public:
  explicit SiteFrameCollector(const SiteFrameCollectorOptions& options = {})
      : options_(options) {}
  // True if kept. Non-finite input is refused (false). O(1) amortised.
  bool Add(const GpsCorrespondence& pair);
  std::span<const GpsCorrespondence> kept() const { return kept_; }
  std::span<GpsCorrespondence> kept() { return kept_; }
  // Drops all (e.g. when the site frame itself moved).
  void Clear() { kept_.clear(); }

 private:
  SiteFrameCollectorOptions options_;
  std::vector<GpsCorrespondence> kept_;
};

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_POSE_SITE_FRAME_FIT_H_
