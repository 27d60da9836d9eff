#include "mapping/slam/likelihood_field.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>

namespace canary::mapping {

LikelihoodModel::LikelihoodModel(double resolution_m,
                                 const LikelihoodFieldOptions& options)
    : options_(options),
      resolution_m_(resolution_m),
      reach_(
          static_cast<int64_t>(std::ceil(3 * options.sigma_m / resolution_m))),
      log_floor_(static_cast<float>(std::log(std::max(options.z_rand, 1e-6)))) {
  const int64_t k = 2 * reach_ + 1;
  kernel_.resize(static_cast<std::size_t>(k * k));
  log_kernel_.resize(kernel_.size());
  const double inv = 1.0 / (2 * options.sigma_m * options.sigma_m);
  for (int64_t dy = -reach_; dy <= reach_; ++dy) {
    for (int64_t dx = -reach_; dx <= reach_; ++dx) {
      const double d2 =
          static_cast<double>(dx * dx + dy * dy) * resolution_m * resolution_m;
      const double f = d2 > 9 * options.sigma_m * options.sigma_m
                           ? 0.0
                           : std::exp(-d2 * inv);
      const auto i = static_cast<std::size_t>((dy + reach_) * k + dx + reach_);
      kernel_[i] = static_cast<float>(f);
      log_kernel_[i] = static_cast<float>(
          std::log(options.z_hit * f + std::max(options.z_rand, 1e-6)));
    }
  }
}

LikelihoodField::LikelihoodField(const OccupancyGrid& grid,
                                 std::shared_ptr<const LikelihoodModel> model)
    : model_(std::move(model)),
      inv_resolution_(1.0 / grid.options().resolution_m),
      reach_(model_->reach()) {}

LikelihoodField::LikelihoodField(const OccupancyGrid& grid, double min_x_m,
                                 double min_y_m, double max_x_m, double max_y_m,
                                 const LikelihoodFieldOptions& options)
    : LikelihoodField(grid, std::make_shared<const LikelihoodModel>(
                                grid.options().resolution_m, options)) {
  const CellIndex lo = grid.CellOf(min_x_m, min_y_m);
  const CellIndex hi = grid.CellOf(max_x_m, max_y_m);
  if (!SetWindow(lo, hi)) return;
  Fill(grid, 0, 0, width_ - 1, height_ - 1);
}

LikelihoodField::LikelihoodField(const OccupancyGrid& grid,
                                 const std::vector<Point2D>& points_in_map,
                                 double margin_m,
                                 const LikelihoodFieldOptions& options)
    : LikelihoodField(grid, points_in_map, margin_m,
                      std::make_shared<const LikelihoodModel>(
                          grid.options().resolution_m, options)) {}

LikelihoodField::LikelihoodField(const OccupancyGrid& grid,
                                 const std::vector<Point2D>& points_in_map,
                                 double margin_m,
                                 std::shared_ptr<const LikelihoodModel> model)
    : LikelihoodField(grid, std::move(model)) {
  FillNear(grid, points_in_map, margin_m);
}

void LikelihoodField::FillNear(const OccupancyGrid& grid,
                               const std::vector<Point2D>& points_in_map,
                               double margin_m) {
  double min_x = std::numeric_limits<double>::infinity(), min_y = min_x;
  double max_x = -min_x, max_y = -min_x;
  for (const Point2D& p : points_in_map) {
    if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m)) continue;
    min_x = std::min(min_x, p.x_m);
    min_y = std::min(min_y, p.y_m);
    max_x = std::max(max_x, p.x_m);
    max_y = std::max(max_y, p.y_m);
  }
  if (!(min_x <= max_x)) return;  // No finite point.
  const CellIndex lo = grid.CellOf(min_x - margin_m, min_y - margin_m);
  const CellIndex hi = grid.CellOf(max_x + margin_m, max_y + margin_m);
  if (!SetWindow(lo, hi)) return;
  // Only the blocks within the margin of a point: scan end points lie along
  // walls, so that is a band around them, a fraction of the box's area.
  const int64_t bw = (width_ + kBlockCells - 1) / kBlockCells;
  const int64_t bh = (height_ + kBlockCells - 1) / kBlockCells;
  std::vector<uint8_t> marked(static_cast<std::size_t>(bw * bh), 0);
  const int64_t m = static_cast<int64_t>(std::ceil(margin_m * inv_resolution_));
  for (const Point2D& p : points_in_map) {
    if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m)) continue;
    const CellIndex c = grid.CellOf(p.x_m, p.y_m);
    const int64_t x = c.x - origin_x_, y = c.y - origin_y_;
    const int64_t bx0 = std::max<int64_t>(0, (x - m) / kBlockCells);
    const int64_t bx1 = std::min<int64_t>(bw - 1, (x + m) / kBlockCells);
    const int64_t by0 = std::max<int64_t>(0, (y - m) / kBlockCells);
    const int64_t by1 = std::min<int64_t>(bh - 1, (y + m) / kBlockCells);
    for (int64_t by = by0; by <= by1; ++by)
      for (int64_t bx = bx0; bx <= bx1; ++bx)
        marked[static_cast<std::size_t>(by * bw + bx)] = 1;
  }
  // A run of marked blocks in a row is filled at once: the walls around
  // each block's edge are then read once, not once per block.
  for (int64_t by = 0; by < bh; ++by) {
    const uint8_t* row = &marked[static_cast<std::size_t>(by * bw)];
    for (int64_t bx = 0; bx < bw; ++bx) {
      if (!row[bx]) continue;
      int64_t end = bx;
      while (end + 1 < bw && row[end + 1]) ++end;
      Fill(grid, bx * kBlockCells, by * kBlockCells,
           std::min(width_, (end + 1) * kBlockCells) - 1,
           std::min(height_, (by + 1) * kBlockCells) - 1);
      bx = end;
    }
  }
}

bool LikelihoodField::SetWindow(const CellIndex& lo, const CellIndex& hi) {
  origin_x_ = lo.x;
  origin_y_ = lo.y;
  width_ = std::max<int64_t>(0, hi.x - lo.x + 1);
  height_ = std::max<int64_t>(0, hi.y - lo.y + 1);
  // A window of more than 200 x 200 m of 5 cm cells (64 MB) is a bad pose,
  // not a scan.
  if (width_ * height_ > kMaxWindowCells) width_ = height_ = 0;
  field_.assign(static_cast<std::size_t>(width_ * height_),
                model_->log_floor());
  return width_ > 0 && height_ > 0;
}

void LikelihoodField::Fill(const OccupancyGrid& grid, int64_t x0, int64_t y0,
                           int64_t x1, int64_t y1) {
  // Locals, not members, in the splat loop: the compiler keeps them in
  // registers instead of reloading them around every store to the field.
  const int64_t reach = reach_, width = width_;
  const int64_t origin_x = origin_x_, origin_y = origin_y_;
  float* const field = field_.data();
  const LikelihoodModel& model = *model_;
  std::size_t walls = 0;
  // Walls just outside the part still shape the field inside it.
  grid.ForEachOccupied({origin_x + x0 - reach, origin_y + y0 - reach},
                       {origin_x + x1 + reach, origin_y + y1 + reach},
                       model.options().occupied_probability,
                       [&](const CellIndex& c) {
                         walls++;
                         const int64_t cx = c.x - origin_x, cy = c.y - origin_y;
                         const int64_t xa = std::max(x0, cx - reach);
                         const int64_t xb = std::min(x1, cx + reach);
                         const int64_t ya = std::max(y0, cy - reach);
                         const int64_t yb = std::min(y1, cy + reach);
                         for (int64_t y = ya; y <= yb; ++y) {
                           // The larger log likelihood is the larger field
                           // value.
                           const float* krow = model.LogKernelRow(y - cy) - cx;
                           float* row = field + y * width;
                           for (int64_t x = xa; x <= xb; ++x)
                             row[x] = std::max(row[x], krow[x]);
                         }
                       });
  walls_ += walls;
}

double LikelihoodField::Cell(int64_t x, int64_t y) const {
  if (x < 0 || y < 0 || x >= width_ || y >= height_) return model_->log_floor();
  return field_[static_cast<std::size_t>(y * width_ + x)];
}

double LikelihoodField::LogAt(double x_m, double y_m) const {
  // Cell centres are at (i + 0.5) * resolution.
  const double gx =
      x_m * inv_resolution_ - 0.5 - static_cast<double>(origin_x_);
  const double gy =
      y_m * inv_resolution_ - 0.5 - static_cast<double>(origin_y_);
  if (!(gx > -2 && gy > -2 && gx < static_cast<double>(width_) + 1 &&
        gy < static_cast<double>(height_) + 1))
    return model_->log_floor();  // Also NaN.
  const double fx = std::floor(gx), fy = std::floor(gy);
  const int64_t x = static_cast<int64_t>(fx), y = static_cast<int64_t>(fy);
  const double ax = gx - fx, ay = gy - fy;
  if (x >= 0 && y >= 0 && x + 1 < width_ && y + 1 < height_) {
    // Inside: no bounds checks.
    const float* row = &field_[static_cast<std::size_t>(y * width_ + x)];
    const float* next = row + width_;
    return (1 - ay) * ((1 - ax) * row[0] + ax * row[1]) +
           ay * ((1 - ax) * next[0] + ax * next[1]);
  }
  return (1 - ay) * ((1 - ax) * Cell(x, y) + ax * Cell(x + 1, y)) +
         ay * ((1 - ax) * Cell(x, y + 1) + ax * Cell(x + 1, y + 1));
}

double LikelihoodField::At(double x_m, double y_m) const {
  const double log_likelihood = LogAt(x_m, y_m);
  if (log_likelihood <= model_->log_floor()) return 0;
  const LikelihoodFieldOptions& o = model_->options();
  return std::clamp((std::exp(log_likelihood) - o.z_rand) / o.z_hit, 0.0, 1.0);
}

double LikelihoodField::LogLikelihood(
    const Pose2D& sensor_pose, const std::vector<Point2D>& points) const {
  const double c = std::cos(sensor_pose.yaw_rad),
               s = std::sin(sensor_pose.yaw_rad);
  double sum = 0;
  for (const Point2D& p : points) {
    sum += LogAt(sensor_pose.x_m + c * p.x_m - s * p.y_m,
                 sensor_pose.y_m + s * p.x_m + c * p.y_m);
  }
  return sum;
}

namespace {

// The climb's prior penalty at 'p' for a climb from 'start'.
class ClimbPenalty {
 public:
  ClimbPenalty(const Pose2D& start, const HillClimbOptions& options)
      : start_(start),
        kx_(CostOf(options.prior_sigma_m, options)),
        kyaw_(CostOf(options.prior_sigma_rad, options)) {}
  double operator()(const Pose2D& p) const {
    const double dx = p.x_m - start_.x_m, dy = p.y_m - start_.y_m;
    const double dyaw = NormalizeAngle(p.yaw_rad - start_.yaw_rad);
    return kx_ * (dx * dx + dy * dy) + kyaw_ * dyaw * dyaw;
  }

 private:
  // The cost per squared unit of displacement; a sigma of 0 leaves it free.
  static double CostOf(double sigma, const HillClimbOptions& options) {
    return sigma > 0 ? 0.5 * options.prior_weight / (sigma * sigma) : 0.0;
  }
  Pose2D start_;
  double kx_, kyaw_;
};

}  // namespace

double ClimbObjective(const LikelihoodField& field, const Pose2D& start,
                      const Pose2D& pose, const std::vector<Point2D>& points,
                      const HillClimbOptions& options) {
  return field.LogLikelihood(pose, points) - ClimbPenalty(start, options)(pose);
}

HillClimbResult HillClimb(const LikelihoodField& field, const Pose2D& start,
                          const std::vector<Point2D>& points,
                          const HillClimbOptions& options) {
  const ClimbPenalty penalty(start, options);
  const double start_ll = field.LogLikelihood(start, points);
  HillClimbResult best{start, start_ll, start_ll, 1};
  double step_m = options.linear_step_m;
  double step_rad = options.angular_step_rad;
  int halvings = 0;
  // The move taken last: its reverse leads back to a pose known to be worse,
  // so it is not scored again (a tenth of the evaluations).
  int last_move = -1;
  while (halvings <= options.halvings &&
         best.evaluations < options.max_evaluations) {
    bool improved = false;
    // Reverse pairs side by side: move i undoes move i ^ 1.
    const Pose2D moves[6] = {{step_m, 0, 0},   {-step_m, 0, 0},
                             {0, step_m, 0},   {0, -step_m, 0},
                             {0, 0, step_rad}, {0, 0, -step_rad}};
    for (int i = 0; i < 6; ++i) {
      if (i == (last_move ^ 1)) continue;
      const Pose2D& m = moves[i];
      const Pose2D candidate{best.pose.x_m + m.x_m, best.pose.y_m + m.y_m,
                             NormalizeAngle(best.pose.yaw_rad + m.yaw_rad)};
      const double ll = field.LogLikelihood(candidate, points);
      const double objective = ll - penalty(candidate);
      best.evaluations++;
      if (objective > best.objective) {
        best.pose = candidate;
        best.log_likelihood = ll;
        best.objective = objective;
        improved = true;
        last_move = i;
      }
    }
    if (!improved) {
      last_move = -1;  // The steps change: no pose of the new size was seen.
      step_m /= 2;
      step_rad /= 2;
      halvings++;
    }
  }
  return best;
}

std::optional<Eigen::Matrix3d> ClimbCovariance(
    const LikelihoodField& field, const Pose2D& start,
    const HillClimbResult& mode, const std::vector<Point2D>& points,
    const HillClimbOptions& options, double gain) {
  if (!(gain > 0)) return std::nullopt;
  const Eigen::Vector3d h(0.025, 0.025, 0.01);
  const auto f = [&](const Eigen::Vector3d& d) {
    return ClimbObjective(field, start,
                          {mode.pose.x_m + d.x(), mode.pose.y_m + d.y(),
                           NormalizeAngle(mode.pose.yaw_rad + d.z())},
                          points, options);
  };
  const double f0 = mode.objective;
  Eigen::Matrix3d hessian;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d ei = h[i] * Eigen::Vector3d::Unit(i);
    hessian(i, i) = (f(ei) + f(-ei) - 2 * f0) / (h[i] * h[i]);
    for (int j = 0; j < i; ++j) {
      const Eigen::Vector3d ej = h[j] * Eigen::Vector3d::Unit(j);
      hessian(i, j) = hessian(j, i) =
          (f(ei + ej) - f(ei - ej) - f(ej - ei) + f(-ei - ej)) /
          (4 * h[i] * h[j]);
    }
  }
  const Eigen::LLT<Eigen::Matrix3d> precision(-hessian / gain);
  if (precision.info() != Eigen::Success) return std::nullopt;
  Eigen::Matrix3d covariance = precision.solve(Eigen::Matrix3d::Identity());
  if (!covariance.allFinite()) return std::nullopt;
  return covariance;
}

}  // namespace canary::mapping
