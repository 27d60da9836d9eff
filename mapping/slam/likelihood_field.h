// The likelihood-field sensor model (Thrun et al., Probabilistic Robotics,
// 6.4) on a window of an occupancy grid, and a scan matcher on it: a beam
// end point near an occupied cell is likely, one in open space is not. The
// field is a dense window built around where a scan will be matched, so
// scoring a pose is one interpolated lookup per beam; the window is built
// once per particle and update and scored many times by the matcher.
#ifndef CANARY_MAPPING_SLAM_LIKELIHOOD_FIELD_H_
#define CANARY_MAPPING_SLAM_LIKELIHOOD_FIELD_H_

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "mapping/grid/occupancy_grid.h"
#include "mapping/scan_matching/point_2d.h"
#include "mapping/sensor/pose_2d.h"

namespace canary::mapping {

struct LikelihoodFieldOptions {
  // Spread of the end point around the wall it hit.
  double sigma_m = 0.05;
  // A cell counts as a wall above this occupancy probability.
  double occupied_probability = 0.6;
  // Beam model mixture: z_hit * field + z_rand; z_rand keeps one beam
  // through a new opening from vetoing a pose.
  // (A z_rand under 1e-6 counts as 1e-6: no beam makes a log infinite.)
  double z_hit = 0.95;
  double z_rand = 0.05;
};

// What every field of one map resolution and one set of options shares: the
// kernel splatted around each wall cell, as field values and as beam log
// likelihoods log(z_hit f + z_rand). Immutable; build it once (RbpfSlam
// does, per filter) rather than once per particle and scan. Cost:
// (6 sigma / resolution)^2 exp and log.
class LikelihoodModel {
 public:
  LikelihoodModel(double resolution_m, const LikelihoodFieldOptions& options);

  const LikelihoodFieldOptions& options() const { return options_; }
  double resolution_m() const { return resolution_m_; }
  // Kernel radius in cells (3 sigma).
  int64_t reach() const { return reach_; }
  // The field value at offset (dx, dy) cells from a wall cell, |d| <= reach:
  // KernelRow(dy)[dx].
  const float* KernelRow(int64_t dy) const { return &kernel_[Offset(dy)]; }
  // log(z_hit KernelRow(dy)[dx] + z_rand).
  const float* LogKernelRow(int64_t dy) const {
    return &log_kernel_[Offset(dy)];
  }
  // log(z_rand): a beam far from every wall.
  float log_floor() const { return log_floor_; }

 private:
  std::size_t Offset(int64_t dy) const {
    return static_cast<std::size_t>((dy + reach_) * (2 * reach_ + 1) + reach_);
  }
  LikelihoodFieldOptions options_;
  double resolution_m_;
  int64_t reach_;
  std::vector<float> kernel_;      // (2 reach + 1)^2 field values.
  std::vector<float> log_kernel_;  // The same as log likelihoods.
  float log_floor_;
};

class LikelihoodField {
 public:
  // The field of 'grid' over the box [min_x_m, max_x_m] x [min_y_m, max_y_m]
  // (map frame). Cost: O(cells in the box + walls x (3 sigma / resolution)^2)
  // plus building a LikelihoodModel.
  LikelihoodField(const OccupancyGrid& grid, double min_x_m, double min_y_m,
                  double max_x_m, double max_y_m,
                  const LikelihoodFieldOptions& options);
  // The field where a scan is about to be matched: within 'margin_m' of the
  // scan's end points 'points_in_map' (map frame), 0 elsewhere. The margin
  // must cover how far the matcher may move the scan. Cost: proportional to
  // the cells near the points, not to their bounding box.
  LikelihoodField(const OccupancyGrid& grid,
                  const std::vector<Point2D>& points_in_map, double margin_m,
                  const LikelihoodFieldOptions& options);
  // The same with a shared model, which must be of the grid's resolution.
  LikelihoodField(const OccupancyGrid& grid,
                  const std::vector<Point2D>& points_in_map, double margin_m,
                  std::shared_ptr<const LikelihoodModel> model);

  // One beam end point's log likelihood log(z_hit f + z_rand), with f =
  // exp(-d^2 / 2 sigma^2) for the distance d to the nearest wall (0 beyond
  // 3 sigma or outside the window): exact at cell centres, bilinearly
  // interpolated between them. The field holds logs, so scoring a beam is
  // one interpolation and no log (the matcher's hot path). Map frame, metres.
  double LogAt(double x_m, double y_m) const;
  // f itself, from LogAt (in [0, 1]; exactly 0 where LogAt is log(z_rand)).
  double At(double x_m, double y_m) const;

  // Log likelihood of the scan 'points' (sensor frame) seen from
  // 'sensor_pose' (map frame): the sum of LogAt over the points.
  double LogLikelihood(const Pose2D& sensor_pose,
                       const std::vector<Point2D>& points) const;

  // Whether the window holds any wall at all (an empty map matches nothing).
  bool empty() const { return walls_ == 0; }

 private:
  LikelihoodField(const OccupancyGrid& grid,
                  std::shared_ptr<const LikelihoodModel> model);
  void FillNear(const OccupancyGrid& grid,
                const std::vector<Point2D>& points_in_map, double margin_m);
  // Sizes the (zeroed) field to cells lo..hi; false if that is empty.
  bool SetWindow(const CellIndex& lo, const CellIndex& hi);
  // Splats the walls near window cells x0..x1, y0..y1 into them.
  void Fill(const OccupancyGrid& grid, int64_t x0, int64_t y0, int64_t x1,
            int64_t y1);
  double Cell(int64_t x, int64_t y) const;  // log(z_rand) off the window.

  static constexpr int64_t kBlockCells = 16;
  static constexpr int64_t kMaxWindowCells = int64_t{4000} * 4000;

  std::shared_ptr<const LikelihoodModel> model_;
  double inv_resolution_;
  int64_t reach_;                        // Kernel radius, cells (3 sigma).
  int64_t origin_x_ = 0, origin_y_ = 0;  // Cell index of window cell (0, 0).
  int64_t width_ = 0, height_ = 0;
  std::vector<float> field_;  // log(z_hit f + z_rand) per cell.
  std::size_t walls_ = 0;
};

struct HillClimbOptions {
  double linear_step_m = 0.05;
  double angular_step_rad = 0.02;
  int halvings = 5;  // Steps halve this often when nothing improves.
  int max_evaluations = 400;
  // A Gaussian prior around the start pose (the motion model's sample): the
  // climb maximises log likelihood - prior_weight x 0.5 x ((d / sigma_m)^2 +
  // (dyaw / sigma_rad)^2). Where the scan cannot tell (along a featureless
  // corridor) the pose then stays where the motion put it instead of sliding
  // down the slope of the noise. prior_weight is in log-likelihood units:
  // neighbouring beams are not independent, so the scan's log likelihood
  // counts its evidence several times (GMapping's obsSigmaGain, 3).
  // A sigma of 0 leaves that axis free.
  double prior_sigma_m = 0;
  double prior_sigma_rad = 0;
  double prior_weight = 3.0;
};

struct HillClimbResult {
  Pose2D pose;
  double log_likelihood = 0;  // Of the scan at 'pose', without the prior.
  double objective = 0;       // What was maximised: with the prior.
  int evaluations = 0;
};

// What HillClimb maximises at 'pose' when it started from 'start': the scan's
// log likelihood minus the prior's penalty. Cost: points lookups.
double ClimbObjective(const LikelihoodField& field, const Pose2D& start,
                      const Pose2D& pose, const std::vector<Point2D>& points,
                      const HillClimbOptions& options);

// The spread of the improved proposal around a climb's 'mode' (Grisetti et
// al. 2007): the Gaussian that fits exp(objective / gain) there, covariance
// gain x (-H)^-1 over (x_m, y_m, yaw_rad) in the map frame, H the
// objective's Hessian by central differences of 2.5 cm and 0.01 rad (wide
// enough not to read the bilinear field's kinks as curvature). With the
// climb's prior and gain = prior_weight it is never wider than the prior.
// nullopt where -H is not positive definite (a flat or saddle-shaped
// objective tells no spread). Cost: 18 scorings.
std::optional<Eigen::Matrix3d> ClimbCovariance(
    const LikelihoodField& field, const Pose2D& start,
    const HillClimbResult& mode, const std::vector<Point2D>& points,
    const HillClimbOptions& options, double gain);

// GMapping's matcher: from 'start', move in x, y or yaw by the step while the
// objective (the likelihood, plus the prior if one is set) improves, then
// halve the steps. Deterministic. Cost: up to max_evaluations x points
// lookups.
HillClimbResult HillClimb(const LikelihoodField& field, const Pose2D& start,
                          const std::vector<Point2D>& points,
                          const HillClimbOptions& options);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_SLAM_LIKELIHOOD_FIELD_H_
