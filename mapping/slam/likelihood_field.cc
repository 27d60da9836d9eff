#include "mapping/slam/likelihood_field.h"

#include <algorithm>
#include <cmath>

namespace canary::mapping {

LikelihoodField::LikelihoodField(const OccupancyGrid& grid, double min_x_m,
                                 double min_y_m, double max_x_m, double max_y_m,
                                 const LikelihoodFieldOptions& options)
    : options_(options), resolution_m_(grid.options().resolution_m) {
  const int64_t reach =
      static_cast<int64_t>(std::ceil(3 * options.sigma_m / resolution_m_));
  const CellIndex lo = grid.CellOf(min_x_m, min_y_m);
  const CellIndex hi = grid.CellOf(max_x_m, max_y_m);
  origin_x_ = lo.x;
  origin_y_ = lo.y;
  width_ = std::max<int64_t>(0, hi.x - lo.x + 1);
  height_ = std::max<int64_t>(0, hi.y - lo.y + 1);
  field_.assign(static_cast<std::size_t>(width_ * height_), 0.0f);
  if (width_ == 0 || height_ == 0) return;
  // The kernel: the field value at each offset from a wall cell.
  const int64_t k = 2 * reach + 1;
  std::vector<float> kernel(static_cast<std::size_t>(k * k));
  const double inv = 1.0 / (2 * options.sigma_m * options.sigma_m);
  for (int64_t dy = -reach; dy <= reach; ++dy) {
    for (int64_t dx = -reach; dx <= reach; ++dx) {
      const double d2 = static_cast<double>(dx * dx + dy * dy) * resolution_m_ *
                        resolution_m_;
      kernel[static_cast<std::size_t>((dy + reach) * k + dx + reach)] =
          d2 > 9 * options.sigma_m * options.sigma_m
              ? 0.0f
              : static_cast<float>(std::exp(-d2 * inv));
    }
  }
  // Walls just outside the window still shape the field inside it.
  grid.ForEachOccupied(
      {lo.x - reach, lo.y - reach}, {hi.x + reach, hi.y + reach},
      options.occupied_probability, [&](const CellIndex& c) {
        walls_++;
        const int64_t cx = c.x - origin_x_, cy = c.y - origin_y_;
        for (int64_t dy = -reach; dy <= reach; ++dy) {
          const int64_t y = cy + dy;
          if (y < 0 || y >= height_) continue;
          for (int64_t dx = -reach; dx <= reach; ++dx) {
            const int64_t x = cx + dx;
            if (x < 0 || x >= width_) continue;
            float& f = field_[static_cast<std::size_t>(y * width_ + x)];
            f = std::max(f, kernel[static_cast<std::size_t>((dy + reach) * k +
                                                            dx + reach)]);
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
  const double gx = x_m / resolution_m_ - 0.5 - static_cast<double>(origin_x_);
  const double gy = y_m / resolution_m_ - 0.5 - static_cast<double>(origin_y_);
  if (!std::isfinite(gx) || !std::isfinite(gy)) return 0;
  const double fx = std::floor(gx), fy = std::floor(gy);
  if (fx < -1 || fy < -1 || fx > static_cast<double>(width_) ||
      fy > static_cast<double>(height_))
    return 0;
  const int64_t x = static_cast<int64_t>(fx), y = static_cast<int64_t>(fy);
  const double ax = gx - fx, ay = gy - fy;
  return (1 - ay) * ((1 - ax) * Cell(x, y) + ax * Cell(x + 1, y)) +
         ay * ((1 - ax) * Cell(x, y + 1) + ax * Cell(x + 1, y + 1));
}

double LikelihoodField::LogLikelihood(
    const Pose2D& sensor_pose, const std::vector<Point2D>& points) const {
  const double c = std::cos(sensor_pose.yaw_rad),
               s = std::sin(sensor_pose.yaw_rad);
  double sum = 0;
  for (const Point2D& p : points) {
    const double x = sensor_pose.x_m + c * p.x_m - s * p.y_m;
    const double y = sensor_pose.y_m + s * p.x_m + c * p.y_m;
    sum += std::log(options_.z_hit * At(x, y) + options_.z_rand);
  }
  return sum;
}

HillClimbResult HillClimb(const LikelihoodField& field, const Pose2D& start,
                          const std::vector<Point2D>& points,
                          const HillClimbOptions& options) {
  HillClimbResult best{start, field.LogLikelihood(start, points), 1};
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
      const double score = field.LogLikelihood(candidate, points);
      best.evaluations++;
      if (score > best.log_likelihood) {
        best.pose = candidate;
        best.log_likelihood = score;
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
