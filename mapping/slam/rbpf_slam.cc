#include "mapping/slam/rbpf_slam.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_set>

namespace canary::mapping {

namespace {

// A draw from N(mode, ClimbCovariance); the mode itself where there is no
// covariance or the draw lands beyond any plausible spread.
Pose2D SampleAroundMode(const LikelihoodField& field, const Pose2D& start,
                        const HillClimbResult& mode,
                        const std::vector<Point2D>& points,
                        const HillClimbOptions& climb, double gain,
                        std::mt19937_64& rng) {
  const std::optional<Eigen::Matrix3d> covariance =
      ClimbCovariance(field, start, mode, points, climb, gain);
  if (!covariance) return mode.pose;
  const Eigen::LLT<Eigen::Matrix3d> llt(*covariance);
  if (llt.info() != Eigen::Success) return mode.pose;
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Vector3d z(normal(rng), normal(rng), normal(rng));
  const Eigen::Vector3d d = llt.matrixL() * z;
  if (!d.allFinite() || std::hypot(d.x(), d.y()) > 0.2 || std::abs(d.z()) > 0.2)
    return mode.pose;
  return {mode.pose.x_m + d.x(), mode.pose.y_m + d.y(),
          NormalizeAngle(mode.pose.yaw_rad + d.z())};
}

}  // namespace

RbpfSlam::RbpfSlam(const RbpfOptions& options)
    : options_(options), rng_(options.seed) {
  options_.particles = std::max(1, options_.particles);
  options_.grid.max_insert_range_m =
      std::min(options_.grid.max_insert_range_m, options_.max_range_m);
  likelihood_model_ = std::make_shared<const LikelihoodModel>(
      options_.grid.resolution_m, options_.likelihood);
}

std::optional<IcpResult> RbpfSlam::Icp(
    const std::vector<Point2D>& reference_points,
    const std::vector<Point2D>& points, const Pose2D& odometry_step) const {
  const IcpReference reference(reference_points, options_.icp);
  auto match = MatchScans(reference, points, odometry_step, options_.icp);
  if (!match || match->inlier_fraction < 0.5) return std::nullopt;
  return std::move(match).value();
}

Pose2D RbpfSlam::WithOdometryAlong(const Pose2D& step, const Point2D& direction,
                                   const Pose2D& odometry_step) {
  Pose2D out = step;
  const double along = (odometry_step.x_m - step.x_m) * direction.x_m +
                       (odometry_step.y_m - step.y_m) * direction.y_m;
  out.x_m += along * direction.x_m;
  out.y_m += along * direction.y_m;
  return out;
}

Pose2D RbpfSlam::WithOdometryAlongWeakDirection(const IcpResult& match,
                                                const Pose2D& odometry_step) {
  // Along the weak direction the walls say nothing: take odometry's word.
  if (!match.degenerate) return match.reference_from_current;
  return WithOdometryAlong(match.reference_from_current, match.weak_direction,
                           odometry_step);
}

bool RbpfSlam::DisagreesWithOdometry(const Pose2D& icp_step,
                                     const Pose2D& odometry_step) const {
  const double turn_gate_rad =
      options_.icp_max_turn_disagreement_rad +
      options_.icp_disagreement_fraction * std::abs(odometry_step.yaw_rad);
  const double shift_gate_m =
      options_.icp_max_shift_disagreement_m +
      options_.icp_disagreement_fraction *
          std::hypot(odometry_step.x_m, odometry_step.y_m);
  return (options_.icp_max_turn_disagreement_rad > 0 &&
          std::abs(NormalizeAngle(icp_step.yaw_rad - odometry_step.yaw_rad)) >
              turn_gate_rad) ||
         (options_.icp_max_shift_disagreement_m > 0 &&
          std::hypot(icp_step.x_m - odometry_step.x_m,
                     icp_step.y_m - odometry_step.y_m) > shift_gate_m);
}

Pose2D RbpfSlam::Link(const std::vector<Point2D>& from_points,
                      const Pose2D& from_odometry,
                      const std::vector<Point2D>& to_points,
                      const Pose2D& to_odometry) const {
  // A link ICP cannot match takes odometry. Links are not gated: a slip
  // within one scan period (FR079: 8 degrees) is what the chain is for; the
  // chain as a whole is checked against odometry.
  const Pose2D odometry_link = Compose(Inverse(from_odometry), to_odometry);
  const auto match = Icp(from_points, to_points, odometry_link);
  return match ? WithOdometryAlongWeakDirection(*match, odometry_link)
               : odometry_link;
}

Pose2D RbpfSlam::ChainTo(std::size_t last) const {
  // With a collapsed chain, skipped_[0] is the scan it ends at.
  Pose2D chain = collapsed_chain_
                     ? *collapsed_chain_
                     : Link(last_points_, last_odometry_, skipped_[0].points,
                            skipped_[0].odometry);
  for (std::size_t i = 1; i <= last; ++i) {
    chain =
        Compose(chain, Link(skipped_[i - 1].points, skipped_[i - 1].odometry,
                            skipped_[i].points, skipped_[i].odometry));
  }
  return chain;
}

Pose2D RbpfSlam::ChainThroughSkipped(const std::vector<Point2D>& points,
                                     const Pose2D& odometry_pose) const {
  if (skipped_.empty())
    return Link(last_points_, last_odometry_, points, odometry_pose);
  return Compose(ChainTo(skipped_.size() - 1),
                 Link(skipped_.back().points, skipped_.back().odometry, points,
                      odometry_pose));
}

RbpfSlam::Motion RbpfSlam::MotionSinceLastProcessed(
    const std::vector<Point2D>& points, const Pose2D& odometry_pose) {
  const Pose2D odometry_step = Compose(Inverse(last_odometry_), odometry_pose);
  if (!options_.icp_odometry) return {odometry_step, std::nullopt};
  const std::optional<IcpResult> match =
      Icp(last_points_, points, odometry_step);
  if (!match) stats_.icp_failures++;
  // The gate looks at ICP's own answer: one that slid along a corridor is
  // as suspect as one that turned the wrong way.
  if (match &&
      !DisagreesWithOdometry(match->reference_from_current, odometry_step)) {
    if (match->degenerate) stats_.icp_degenerate++;
    return {WithOdometryAlongWeakDirection(*match, odometry_step),
            std::nullopt};
  }
  if (match) stats_.icp_refused++;
  if (!options_.icp_rechain_disputed || skipped_.empty())
    return {odometry_step, std::nullopt};  // Nothing to chain through.
  stats_.icp_rechained++;
  Pose2D chain = ChainThroughSkipped(points, odometry_pose);
  // Where the whole gap is a corridor its links are too, even when one of
  // them happened to see a little along it.
  if (match && match->degenerate)
    chain = WithOdometryAlong(chain, match->weak_direction, odometry_step);
  // A chain that disagrees with odometry too is a slip or a second false
  // match: the particles try both.
  if (options_.icp_dispute_split && particles_.size() > 1 &&
      DisagreesWithOdometry(chain, odometry_step)) {
    stats_.icp_split++;
    return {chain, odometry_step};
  }
  return {chain, std::nullopt};
}

Result<Pose2D> RbpfSlam::AddScan(const LaserScan& scan,
                                 const Pose2D& odometry_pose, double t_s) {
  if (!IsFinite(odometry_pose) || !std::isfinite(t_s))
    return MakeError("bad_input", "odometry pose or time is not finite");
  std::vector<Point2D> points = ScanToPoints(scan, options_.max_range_m);
  if (points.size() < options_.icp.min_correspondences)
    return MakeError("bad_input", "the scan has too few returns (" +
                                      std::to_string(points.size()) + ")");
  stats_.scans++;
  if (!initialized_) {
    OccupancyGrid map = start_map_ ? *start_map_ : OccupancyGrid(options_.grid);
    const Pose2D first = start_map_ ? start_pose_ : odometry_pose;
    start_map_.reset();
    map.InsertScan(first, scan);
    // One map, shared by every particle until they write.
    particles_.assign(static_cast<std::size_t>(options_.particles),
                      Particle{first, 0.0, map, {{t_s, first}}});
    initialized_ = true;
    last_odometry_ = odometry_pose;
    last_points_ = std::move(points);
    stats_.processed++;
    return first;
  }
  const Pose2D odometry_step = Compose(Inverse(last_odometry_), odometry_pose);
  if (std::hypot(odometry_step.x_m, odometry_step.y_m) <
          options_.linear_update_m &&
      std::abs(odometry_step.yaw_rad) < options_.angular_update_rad) {
    if (options_.icp_odometry && options_.icp_rechain_disputed) {
      if (skipped_.size() >= kMaxSkippedScans) {
        // The older half is registered now and kept as one motion (a robot
        // standing still for minutes, or creeping below the update rule).
        const std::size_t keep_from = skipped_.size() / 2;
        collapsed_chain_ = ChainTo(keep_from);
        skipped_.erase(
            skipped_.begin(),
            skipped_.begin() + static_cast<std::ptrdiff_t>(keep_from));
      }
      skipped_.push_back({odometry_pose, std::move(points)});
    }
    return Compose(particles_[best_].pose, odometry_step);
  }
  const Motion motion = MotionSinceLastProcessed(points, odometry_pose);
  skipped_.clear();
  collapsed_chain_.reset();
  // Matching does not need every beam of a dense scan.
  const std::vector<Point2D> match_points = ThinPoints(
      points, static_cast<std::size_t>(std::max(options_.beam_step, 1)));
  for (std::size_t i = 0; i < particles_.size(); ++i) {
    Particle& particle = particles_[i];
    // Copies of one particle sit side by side after a resampling, so a
    // lineage with two copies or more tries both motions of a split.
    const Pose2D& step =
        motion.alternative && i % 2 == 1 ? *motion.alternative : motion.step;
    const Pose2D predicted =
        SampleOdometryMotion(particle.pose, step, options_.motion, rng_);
    // The field is needed where the scan lands, plus what the hill climb
    // can move it (well under the margin).
    constexpr double kMarginM = 0.5;
    const LikelihoodField field(particle.map,
                                TransformPoints(predicted, match_points),
                                kMarginM, likelihood_model_);
    Pose2D pose = predicted;
    if (!field.empty()) {
      const HillClimbResult best =
          HillClimb(field, predicted, match_points, options_.climb);
      pose = options_.sample_around_mode
                 ? SampleAroundMode(field, predicted, best, match_points,
                                    options_.climb, options_.observation_gain,
                                    rng_)
                 : best.pose;
      particle.log_weight += best.log_likelihood;
    }
    particle.pose = pose;
    particle.trajectory.push_back({t_s, pose});
    particle.map.InsertScan(pose, scan);
  }
  best_ = 0;
  for (std::size_t i = 1; i < particles_.size(); ++i) {
    if (particles_[i].log_weight > particles_[best_].log_weight) best_ = i;
  }
  Resample();
  last_odometry_ = odometry_pose;
  last_points_ = std::move(points);
  stats_.processed++;
  return particles_[best_].pose;
}

bool RbpfSlam::StartIn(const OccupancyGrid& map,
                       const Pose2D& first_pose_in_map) {
  if (initialized_ || !IsFinite(first_pose_in_map) ||
      map.options().resolution_m != options_.grid.resolution_m ||
      map.options().tile_cells != options_.grid.tile_cells)
    return false;
  start_map_ = map;
  start_pose_ = first_pose_in_map;
  return true;
}

void RbpfSlam::Resample() {
  const std::size_t n = particles_.size();
  double max_lw = -std::numeric_limits<double>::infinity();
  for (const auto& p : particles_) max_lw = std::max(max_lw, p.log_weight);
  const double gain =
      1.0 / (options_.observation_gain * static_cast<double>(n));
  std::vector<double> w(n);
  double sum = 0;
  for (std::size_t i = 0; i < n; ++i) {
    w[i] = std::exp(gain * (particles_[i].log_weight - max_lw));
    sum += w[i];
  }
  double sum_sq = 0;
  for (double& x : w) {
    x /= sum;
    sum_sq += x * x;
  }
  stats_.last_neff = 1.0 / sum_sq;
  if (stats_.last_neff >= options_.resample_threshold * static_cast<double>(n))
    return;
  // Systematic resampling: one random offset, n evenly spaced pointers.
  std::uniform_real_distribution<double> u(0.0, 1.0 / static_cast<double>(n));
  const double start = u(rng_);
  std::vector<Particle> next;
  next.reserve(n);
  std::size_t new_best = n;
  double cumulative = w[0];
  std::size_t i = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double target =
        start + static_cast<double>(k) / static_cast<double>(n);
    while (target > cumulative && i + 1 < n) cumulative += w[++i];
    // The weights start again from zero, so the best particle is followed
    // through its first copy (a weight of at least 1/n is always drawn).
    if (i == best_ && new_best == n) new_best = next.size();
    next.push_back(particles_[i]);  // The map's tiles are shared, not copied.
    next.back().log_weight = 0;
  }
  particles_ = std::move(next);
  best_ = new_best < n ? new_best : 0;
  stats_.resamplings++;
}

const OccupancyGrid& RbpfSlam::BestMap() const {
  static const OccupancyGrid kEmpty{OccupancyGridOptions{}};
  return particles_.empty() ? kEmpty : particles_[best_].map;
}

const std::vector<StampedPose>& RbpfSlam::BestTrajectory() const {
  static const std::vector<StampedPose> kNone;
  return particles_.empty() ? kNone : particles_[best_].trajectory;
}

std::size_t RbpfSlam::UniqueTiles() const {
  std::unordered_set<const void*> tiles;
  for (const auto& p : particles_) p.map.CollectTiles(&tiles);
  return tiles.size();
}

}  // namespace canary::mapping
