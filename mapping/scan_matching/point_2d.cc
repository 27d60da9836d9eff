#include "mapping/scan_matching/point_2d.h"

#include <cmath>

namespace canary::mapping {

std::vector<Point2D> ScanToPoints(const LaserScan& scan, double max_range_m) {
  std::vector<Point2D> points;
  points.reserve(scan.ranges_m.size());
  for (std::size_t i = 0; i < scan.ranges_m.size(); ++i) {
    const float r = scan.ranges_m[i];
    if (!scan.IsValidReturn(r)) continue;
    if (max_range_m > 0 && r > max_range_m) continue;
    const double a = scan.AngleOf(i);
    const Point2D p{r * std::cos(a), r * std::sin(a)};
    if (std::isfinite(p.x_m) && std::isfinite(p.y_m)) points.push_back(p);
  }
  return points;
}

std::vector<Point2D> ThinPoints(const std::vector<Point2D>& points,
                                std::size_t step) {
  if (step <= 1) return points;
  std::vector<Point2D> out;
  out.reserve(points.size() / step + 1);
  for (std::size_t i = 0; i < points.size(); i += step)
    out.push_back(points[i]);
  return out;
}

std::vector<Point2D> TransformPoints(const Pose2D& pose,
                                     const std::vector<Point2D>& points) {
  std::vector<Point2D> out(points.size());
  const double c = std::cos(pose.yaw_rad), s = std::sin(pose.yaw_rad);
  for (std::size_t i = 0; i < points.size(); ++i) {
    out[i] = {pose.x_m + c * points[i].x_m - s * points[i].y_m,
              pose.y_m + s * points[i].x_m + c * points[i].y_m};
  }
  return out;
}

}  // namespace canary::mapping
