#include "mapping/slam/likelihood_field.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace canary::mapping {

LikelihoodModel::LikelihoodModel(double resolution_m,
                                 const LikelihoodFieldOptions& options)
    : options_(options),
      resolution_m_(resolution_m),
      reach_(
          static_cast<int64_t>(std::ceil(3 * options.sigma_m / resolution_m))) {
  for (int i = 0; i <= kLogTableSize; ++i) {
    log_table_[static_cast<std::size_t>(i)] = static_cast<float>(
        std::log(options.z_hit * i / static_cast<double>(kLogTableSize) +
                 options.z_rand));
  }
  const int64_t k = 2 * reach_ + 1;
  kernel_.resize(static_cast<std::size_t>(k * k));
  const double inv = 1.0 / (2 * options.sigma_m * options.sigma_m);
  for (int64_t dy = -reach_; dy <= reach_; ++dy) {
    for (int64_t dx = -reach_; dx <= reach_; ++dx) {
      const double d2 =
          static_cast<double>(dx * dx + dy * dy) * resolution_m * resolution_m;
      kernel_[static_cast<std::size_t>((dy + reach_) * k + dx + reach_)] =
          d2 > 9 * options.sigma_m * options.sigma_m
              ? 0.0f
              : static_cast<float>(std::exp(-d2 * inv));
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
  for (int64_t by = 0; by < bh; ++by) {
    for (int64_t bx = 0; bx < bw; ++bx) {
      if (!marked[static_cast<std::size_t>(by * bw + bx)]) continue;
      Fill(grid, bx * kBlockCells, by * kBlockCells,
           std::min(width_, (bx + 1) * kBlockCells) - 1,
           std::min(height_, (by + 1) * kBlockCells) - 1);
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
  field_.assign(static_cast<std::size_t>(width_ * height_), 0.0f);
  return width_ > 0 && height_ > 0;
}

void LikelihoodField::Fill(const OccupancyGrid& grid, int64_t x0, int64_t y0,
                           int64_t x1, int64_t y1) {
  // Walls just outside the part still shape the field inside it.
  grid.ForEachOccupied(
      {origin_x_ + x0 - reach_, origin_y_ + y0 - reach_},
      {origin_x_ + x1 + reach_, origin_y_ + y1 + reach_},
      model_->options().occupied_probability, [&](const CellIndex& c) {
        walls_++;
        const int64_t cx = c.x - origin_x_, cy = c.y - origin_y_;
        for (int64_t y = std::max(y0, cy - reach_);
             y <= std::min(y1, cy + reach_); ++y) {
          const float* krow = model_->KernelRow(y - cy);
          float* row = &field_[static_cast<std::size_t>(y * width_)];
          for (int64_t x = std::max(x0, cx - reach_);
               x <= std::min(x1, cx + reach_); ++x) {
            row[x] = std::max(row[x], krow[x - cx]);
          }
        }
      });
}

double LikelihoodField::Cell(int64_t x, int64_t y) const {
  if (x < 0 || y < 0 || x >= width_ || y >= height_) return 0;
  return field_[static_cast<std::size_t>(y * width_ + x)];
}

double LikelihoodField::At(double x_m, double y_m) const {
  // Cell centres are at (i + 0.5) * resolution.
  const double gx =
      x_m * inv_resolution_ - 0.5 - static_cast<double>(origin_x_);
  const double gy =
      y_m * inv_resolution_ - 0.5 - static_cast<double>(origin_y_);
  if (!(gx > -2 && gy > -2 && gx < static_cast<double>(width_) + 1 &&
        gy < static_cast<double>(height_) + 1))
    return 0;  // Also NaN.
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

double LikelihoodField::LogAt(double x_m, double y_m) const {
  return model_->LogOf(At(x_m, y_m));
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

HillClimbResult HillClimb(const LikelihoodField& field, const Pose2D& start,
                          const std::vector<Point2D>& points,
                          const HillClimbOptions& options) {
  // The prior's cost per squared unit of displacement; 0 leaves it free.
  const auto cost_of = [&](double sigma) {
    return sigma > 0 ? 0.5 * options.prior_weight / (sigma * sigma) : 0.0;
  };
  const double kx = cost_of(options.prior_sigma_m);
  const double kyaw = cost_of(options.prior_sigma_rad);
  auto penalty = [&](const Pose2D& p) {
    const double dx = p.x_m - start.x_m, dy = p.y_m - start.y_m;
    const double dyaw = NormalizeAngle(p.yaw_rad - start.yaw_rad);
    return kx * (dx * dx + dy * dy) + kyaw * dyaw * dyaw;
  };
  const double start_ll = field.LogLikelihood(start, points);
  HillClimbResult best{start, start_ll, start_ll, 1};
  double step_m = options.linear_step_m;
  double step_rad = options.angular_step_rad;
  int halvings = 0;
  while (halvings <= options.halvings &&
         best.evaluations < options.max_evaluations) {
    bool improved = false;
    const Pose2D moves[6] = {{step_m, 0, 0},   {-step_m, 0, 0},
                             {0, step_m, 0},   {0, -step_m, 0},
                             {0, 0, step_rad}, {0, 0, -step_rad}};
    for (const Pose2D& m : moves) {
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
      }
    }
    if (!improved) {
      step_m /= 2;
      step_rad /= 2;
      halvings++;
    }
  }
  return best;
}

}  // namespace canary::mapping
