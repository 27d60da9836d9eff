#include "mapping/testing/synthetic_world.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace canary::mapping::testing {

LaserScan CastScan(const std::vector<Segment>& world, const Pose2D& sensor_pose,
                   const ScanSpec& spec, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0,
                                         spec.noise_m > 0 ? spec.noise_m : 1);
  LaserScan scan;
  const bool full_circle = spec.fov_rad >= 2 * M_PI - 1e-9;
  scan.angle_increment_rad =
      full_circle ? spec.fov_rad / spec.beams : spec.fov_rad / (spec.beams - 1);
  scan.angle_min_rad = full_circle ? 0 : -spec.fov_rad / 2;
  scan.angle_max_rad = scan.AngleOf(static_cast<std::size_t>(spec.beams - 1));
  scan.range_min_m = 0.05;
  scan.range_max_m = spec.max_range_m;
  for (int i = 0; i < spec.beams; ++i) {
    const double a =
        sensor_pose.yaw_rad + scan.AngleOf(static_cast<std::size_t>(i));
    const double dx = std::cos(a), dy = std::sin(a);
    double best = std::numeric_limits<double>::infinity();
    for (const Segment& s : world) {
      // sensor + t (dx, dy) = s0 + u (s1 - s0)
      const double ex = s.x1 - s.x0, ey = s.y1 - s.y0;
      const double det = -dx * ey + dy * ex;
      if (std::abs(det) < 1e-12) continue;
      const double rx = s.x0 - sensor_pose.x_m, ry = s.y0 - sensor_pose.y_m;
      const double t = (-rx * ey + ry * ex) / det;
      const double u = (dx * ry - dy * rx) / det;
      if (t > scan.range_min_m && u >= 0 && u <= 1) best = std::min(best, t);
    }
    double r = best > spec.max_range_m ? spec.max_range_m + 1 : best;
    if (best <= spec.max_range_m && spec.noise_m > 0) r += noise(rng);
    scan.ranges_m.push_back(static_cast<float>(r));
  }
  return scan;
}

double DistanceToWalls(const std::vector<Segment>& world, double x, double y) {
  double best = std::numeric_limits<double>::infinity();
  for (const Segment& s : world) {
    const double ex = s.x1 - s.x0, ey = s.y1 - s.y0;
    const double len2 = ex * ex + ey * ey;
    double u = len2 > 0 ? ((x - s.x0) * ex + (y - s.y0) * ey) / len2 : 0;
    u = std::clamp(u, 0.0, 1.0);
    best = std::min(best, std::hypot(s.x0 + u * ex - x, s.y0 + u * ey - y));
  }
  return best;
}

std::vector<Segment> SmallRoom() {
  return {{0.025, 0.025, 4.025, 0.025},
          {4.025, 0.025, 4.025, 3.025},
          {4.025, 3.025, 0.025, 3.025},
          {0.025, 3.025, 0.025, 0.025}};
}

OccupancyGrid ScannedSmallRoom() {
  OccupancyGrid grid({});
  ScanSpec spec;
  spec.beams = 361;
  spec.fov_rad = 2 * M_PI - 0.01;
  spec.max_range_m = 10;
  spec.noise_m = 0;
  for (int i = 0; i < 5; ++i) {
    const Pose2D at{2.0, 1.5, 0};
    grid.InsertScan(at, CastScan(SmallRoom(), at, spec, i + 1));
  }
  return grid;
}

OccupancyGrid HallWithDoor(double door_m) {
  const double y0 = 3 - door_m / 2, y1 = 3 + door_m / 2;
  const std::vector<Segment> world = {
      {0.025, 0.025, 10.025, 0.025}, {10.025, 0.025, 10.025, 6.025},
      {10.025, 6.025, 0.025, 6.025}, {0.025, 6.025, 0.025, 0.025},
      {5.025, 0.025, 5.025, y0},     {5.025, y1, 5.025, 6.025}};
  OccupancyGrid grid({});
  ScanSpec spec;
  spec.beams = 721;
  spec.fov_rad = 2 * M_PI - 0.01;
  spec.max_range_m = 15;
  for (const Pose2D at :
       {Pose2D{2.5, 3, 0}, Pose2D{7.5, 3, 0}, Pose2D{2.5, 1.5, 0},
        Pose2D{7.5, 4.5, 0}, Pose2D{5.0, 3, 0}, Pose2D{1.2, 5, 0},
        Pose2D{8.8, 1, 0}}) {
    for (int i = 0; i < 3; ++i) {
      grid.InsertScan(at, CastScan(world, at, spec, i + 1));
    }
  }
  return grid;
}

OccupancyGrid ScannedHall(std::optional<std::pair<double, double>> crate) {
  std::vector<Segment> world = {{0.025, 0.025, 10.025, 0.025},
                                {10.025, 0.025, 10.025, 6.025},
                                {10.025, 6.025, 0.025, 6.025},
                                {0.025, 6.025, 0.025, 0.025}};
  if (crate) {
    const auto [x, y] = *crate;
    world.push_back({x, y, x + 0.6, y});
    world.push_back({x + 0.6, y, x + 0.6, y + 0.6});
    world.push_back({x + 0.6, y + 0.6, x, y + 0.6});
    world.push_back({x, y + 0.6, x, y});
  }
  OccupancyGrid grid({});
  ScanSpec spec;
  spec.beams = 721;
  spec.fov_rad = 2 * M_PI - 0.01;
  spec.max_range_m = 15;
  for (const Pose2D at : {Pose2D{2, 1.5, 0}, Pose2D{8, 4.5, 0},
                          Pose2D{2, 4.5, 0}, Pose2D{8, 1.5, 0}}) {
    for (int i = 0; i < 3; ++i)
      grid.InsertScan(at, CastScan(world, at, spec, i + 1));
  }
  return grid;
}

}  // namespace canary::mapping::testing
