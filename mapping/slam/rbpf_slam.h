// 2D SLAM with a Rao-Blackwellized particle filter (Murphy 1999; Grisetti,
// Stachniss & Burgard 2007, "GMapping"): each particle is a trajectory
// hypothesis with its own occupancy map. Per processed scan:
//  1. the motion since the last processed scan comes from scan-to-scan ICP
//     (point to line), with odometry along any direction ICP cannot see
//     (a corridor); where that match fails or contradicts odometry, from
//     ICP chained scan by scan through the scans in between, and where the
//     chain contradicts odometry too, half the particles take each;
//  2. each particle samples from the odometry motion model around that
//     motion, then climbs its own map's likelihood field times a Gaussian
//     around the sample to the mode (the improved proposal: the scan
//     decides, the motion model spreads and holds what the scan cannot see;
//     sample_around_mode then draws the pose from the Gaussian fitted there);
//  3. each particle's weight gains the scan's likelihood at its pose;
//  4. the scan goes into each particle's map at its pose;
//  5. when the effective sample size N_eff falls below a threshold the
//     particles are resampled (systematic); copies share map tiles until
//     they write (OccupancyGrid is copy on write), so 30-100 fit in memory.
// Loops close by selection: particles whose maps agree with the revisited
// place outweigh the rest. Deterministic for a seed.
//
// Frames: scans in the robot (= laser) frame; odometry and results in the
// map frame, which starts at the first odometry pose.
#ifndef CANARY_MAPPING_SLAM_RBPF_SLAM_H_
#define CANARY_MAPPING_SLAM_RBPF_SLAM_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <vector>

#include "common/result.h"
#include "mapping/evaluation/relation_metric.h"
#include "mapping/grid/occupancy_grid.h"
#include "mapping/scan_matching/icp_2d.h"
#include "mapping/sensor/laser_scan.h"
#include "mapping/sensor/pose_2d.h"
#include "mapping/slam/likelihood_field.h"
#include "mapping/slam/motion_model.h"

namespace canary::mapping {

struct RbpfOptions {
  int particles = 30;
  uint64_t seed = 1;
  OccupancyGridOptions grid;  // 5 cm cells.
  // A scan is processed after the robot has moved this far or turned this
  // much since the last processed one (GMapping: 1 m / 0.5 rad).
  double linear_update_m = 0.5;
  double angular_update_rad = 0.25;
  // Beams beyond this are not used for matching or for the map.
  double max_range_m = 20.0;
  // Matching uses every beam_step-th beam (the map gets them all).
  int beam_step = 2;
  // Resample when N_eff < resample_threshold x particles.
  double resample_threshold = 0.5;
  // Log weights are scaled by 1 / (observation_gain x particles) before they
  // are compared, because neighbouring beams are not independent
  // (GMapping's obsSigmaGain, 3).
  double observation_gain = 3.0;
  bool icp_odometry = true;
  // An ICP step that turns or shifts this much more or less than odometry
  // (plus a share of odometry's own turn or distance) is taken for a false
  // match and odometry is used instead: wheels do not lose 30 degrees or
  // 40 cm in half a metre, a matcher on a corridor's end or on passers-by
  // can. 0 = no gate on that part.
  double icp_max_turn_disagreement_rad = 0.1;
  double icp_max_shift_disagreement_m = 0.1;
  double icp_disagreement_fraction = 0.2;
  // A step whose ICP fails or is disputed is registered again scan by scan
  // through the scans skipped since the last processed one: small steps
  // with most of the scan in common, which ICP gets right where one match
  // across the whole gap does not (wheels that spun on a threshold, a turn
  // on the spot the encoders half missed: FR079 is full of both). Where
  // the chain fails the gate too, half the particles follow it and half
  // odometry when icp_dispute_split is set (the map decides), all of them
  // otherwise. Off: odometry is used for such a step.
  bool icp_rechain_disputed = true;
  bool icp_dispute_split = true;
  // The improved proposal as Grisetti et al. 2007 describe it: each
  // particle's pose is drawn from the Gaussian fitted to the climb's
  // objective at its mode (covariance observation_gain x (-Hessian)^-1, by
  // central differences: 18 more scorings per particle), not set to the mode
  // as GMapping's code does. The spread keeps the particles' headings apart
  // over a long loop, so one of them can still meet the old map.
  bool sample_around_mode = false;
  IcpOptions icp;
  // Measured best of the tried sets (docs/BENCHMARKS.md): on Intel, FR079
  // and both simulated missions better than {0.02, 0.005, 0.02, 0.005}.
  OdometryMotionOptions motion{0.01, 0.0025, 0.0025, 0.0025};
  LikelihoodFieldOptions likelihood;
  // The matcher pulled back to each particle's motion sample with 5 cm and
  // 0.05 rad: the scan corrects the motion where it can tell, and does not
  // wander where it cannot (down the drift scenario's straights that took
  // the loop error from 16.5 m to 0.5 m; docs/BENCHMARKS.md).
  HillClimbOptions climb = [] {
    HillClimbOptions o;
    o.prior_sigma_m = 0.05;
    o.prior_sigma_rad = 0.05;
    return o;
  }();
};

struct RbpfStats {
  std::size_t scans = 0;      // Given to AddScan.
  std::size_t processed = 0;  // Processed (moved far enough).
  std::size_t resamplings = 0;
  // Per processed step, of the one match across the gap:
  std::size_t icp_failures = 0;    // It failed.
  std::size_t icp_refused = 0;     // It disagreed with odometry (disputed).
  std::size_t icp_degenerate = 0;  // Used, with odometry along a corridor.
  // Failed or disputed steps registered again scan by scan, and those of
  // them whose chain disagreed too (particles split between both motions).
  std::size_t icp_rechained = 0;
  std::size_t icp_split = 0;
  double last_neff = 0;  // N_eff after the last update.
};

class RbpfSlam {
 public:
  explicit RbpfSlam(const RbpfOptions& options);

  // Adds a scan taken at 'odometry_pose' (the robot's odometry, any frame) at
  // time 't_s'. Returns the best particle's pose now (map frame). Errors:
  // "bad_input" for a non-finite pose or a scan without returns (nothing is
  // changed then). Cost per processed scan: particles x (likelihood window +
  // hill climb + scan insertion), plus one ICP per scan in between when the
  // step is disputed; a skipped scan costs storing its points (at most 64
  // are kept; a robot standing still costs one ICP per skipped scan).
  Result<Pose2D> AddScan(const LaserScan& scan, const Pose2D& odometry_pose,
                         double t_s);

  // Before the first scan: the filter continues 'map' (a map frame of an
  // earlier filter, e.g. this robot's before its odometry restarted) with
  // the first scan taken at 'first_pose_in_map' there, instead of starting
  // an empty map at the first odometry pose. False, and nothing changed,
  // after the first scan, for a non-finite pose, or for a map of other
  // cells or tiles. O(tiles): the map's tiles are shared until written.
  bool StartIn(const OccupancyGrid& map, const Pose2D& first_pose_in_map);

  // The most likely particle's map and trajectory (one pose per processed
  // scan, map frame).
  const OccupancyGrid& BestMap() const;
  const std::vector<StampedPose>& BestTrajectory() const;
  const RbpfStats& stats() const { return stats_; }
  // Distinct map tiles over all particles (what the maps take in memory).
  std::size_t UniqueTiles() const;

 private:
  struct Particle {
    Pose2D pose;
    double log_weight = 0;
    OccupancyGrid map;
    std::vector<StampedPose> trajectory;
  };
  struct Motion {
    Pose2D step;
    std::optional<Pose2D> alternative;  // For every second particle.
  };
  Motion MotionSinceLastProcessed(const std::vector<Point2D>& points,
                                  const Pose2D& odometry_pose);
  // ICP of 'points' onto 'reference_points' from 'odometry_step'; nullopt
  // where it fails or matches under half of the points.
  std::optional<IcpResult> Icp(const std::vector<Point2D>& reference_points,
                               const std::vector<Point2D>& points,
                               const Pose2D& odometry_step) const;
  // 'step' with odometry's component along the unit vector 'direction'.
  static Pose2D WithOdometryAlong(const Pose2D& step, const Point2D& direction,
                                  const Pose2D& odometry_step);
  static Pose2D WithOdometryAlongWeakDirection(const IcpResult& match,
                                               const Pose2D& odometry_step);
  // The ICP motion from one scan to the next (odometry where it fails).
  Pose2D Link(const std::vector<Point2D>& from_points,
              const Pose2D& from_odometry,
              const std::vector<Point2D>& to_points,
              const Pose2D& to_odometry) const;
  // The chained motion from the last processed scan to skipped_[last].
  Pose2D ChainTo(std::size_t last) const;
  // ... and on to the scan 'points' at 'odometry_pose'.
  Pose2D ChainThroughSkipped(const std::vector<Point2D>& points,
                             const Pose2D& odometry_pose) const;
  bool DisagreesWithOdometry(const Pose2D& icp_step,
                             const Pose2D& odometry_step) const;
  void Resample();

  RbpfOptions options_;
  // Shared by every particle's field (kernel and log table).
  std::shared_ptr<const LikelihoodModel> likelihood_model_;
  std::mt19937_64 rng_;
  std::vector<Particle> particles_;
  std::size_t best_ = 0;  // The particle with the highest weight.
  bool initialized_ = false;
  std::optional<OccupancyGrid> start_map_;  // From StartIn.
  Pose2D start_pose_;
  Pose2D last_odometry_;              // At the last processed scan.
  std::vector<Point2D> last_points_;  // Of the last processed scan.
  struct SkippedScan {
    Pose2D odometry;
    std::vector<Point2D> points;
  };
  // Since the last processed scan, at most kMaxSkippedScans: when full, the
  // older half is chained into collapsed_chain_ (the motion from the last
  // processed scan to skipped_[0]; none while nothing was collapsed).
  std::vector<SkippedScan> skipped_;
  std::optional<Pose2D> collapsed_chain_;
  static constexpr std::size_t kMaxSkippedScans = 64;
  RbpfStats stats_;
};

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_SLAM_RBPF_SLAM_H_
